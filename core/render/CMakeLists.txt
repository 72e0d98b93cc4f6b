# tracevol_render: headless OpenGL (EGL and OSMesa backends), offscreen framebuffers, shader
# programs. libEGL / libOSMesa are opened with dlopen at run time and never linked, so one
# binary serves hosts with and without GL, and a GL-less host gets a clear tracevol::Error.
file(GLOB render_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER render_sources EXCLUDE REGEX "_test\\.cpp$")
file(GLOB render_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)

add_library(tracevol_render STATIC ${render_sources})
target_include_directories(tracevol_render PUBLIC ${TRACEVOL_ROOT})
target_link_libraries(tracevol_render PUBLIC tracevol_core tracevol_image
  PRIVATE tracevol_shaders ${CMAKE_DL_LIBS} Threads::Threads)

if(TRACEVOL_BUILD_TESTS AND render_tests)
  add_executable(tracevol_render_tests ${render_tests})
  target_link_libraries(tracevol_render_tests PRIVATE tracevol_render GTest::gtest_main Threads::Threads)
  target_compile_definitions(tracevol_render_tests PRIVATE
    TRACEVOL_GOLDEN_DIR="${TRACEVOL_ROOT}/tests/golden"
    TRACEVOL_GOLDEN_OUT="${CMAKE_BINARY_DIR}/golden_out")
  gtest_discover_tests(tracevol_render_tests PROPERTIES LABELS render DISCOVERY_TIMEOUT 60)
endif()
