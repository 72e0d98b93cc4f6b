# tracevol_shaders: every *.vert / *.frag / *.glsl here, embedded as strings at build time.
file(GLOB shader_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.vert
  ${CMAKE_CURRENT_SOURCE_DIR}/*.frag ${CMAKE_CURRENT_SOURCE_DIR}/*.glsl)
list(SORT shader_files)
string(REPLACE ";" "|" shader_list "${shader_files}")
set(embedded ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp)
add_custom_command(OUTPUT ${embedded}
  COMMAND ${CMAKE_COMMAND} -DOUT=${embedded} -DFILES=${shader_list}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${shader_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  COMMENT "Embedding GLSL shaders" VERBATIM)
add_library(tracevol_shaders STATIC ${embedded})
target_include_directories(tracevol_shaders PUBLIC ${TRACEVOL_ROOT})
