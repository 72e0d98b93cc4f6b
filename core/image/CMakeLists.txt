# tracevol_image: PNG/EXR frames and golden-image comparison. OpenImageIO (which pulls in ~260
# shared libraries: OpenCV, FFmpeg, GDAL, ...) lives only in the module tracevol_image_oiio,
# which image_io_module.cpp opens with dlopen on first use, so that no process pays for it
# before it reads or writes an image (docs/performance.md, "Start-up").
file(GLOB image_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER image_sources EXCLUDE REGEX "_test\\.cpp$")
file(GLOB image_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)

# libtracevol_image_oiio.so, beside the tracevol binary (the first place searched; installed
# into lib/tracevol/, the second). Only its entry symbol is exported.
add_library(tracevol_image_oiio MODULE ${CMAKE_CURRENT_SOURCE_DIR}/oiio/image_codec_oiio.cpp)
target_include_directories(tracevol_image_oiio PRIVATE ${TRACEVOL_ROOT})
target_link_libraries(tracevol_image_oiio PRIVATE PkgConfig::OIIO)
set_target_properties(tracevol_image_oiio PROPERTIES PREFIX "lib" OUTPUT_NAME tracevol_image_oiio
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR} CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)

# Beside it, libtracevol_image_oiio.so.libs: its libraries in an order that loads each after its
# dependencies, so that the loader can take them one at a time (oiio/library_order.sh says why).
add_custom_command(TARGET tracevol_image_oiio POST_BUILD
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/oiio/library_order.sh $<TARGET_FILE:tracevol_image_oiio>
  COMMENT "Listing the image module's libraries in load order" VERBATIM)

add_library(tracevol_image STATIC ${image_sources})
target_link_libraries(tracevol_image PUBLIC tracevol_core PRIVATE ${CMAKE_DL_LIBS} Threads::Threads)
# Whatever links tracevol_image is built after the module, so a fresh build can write images.
add_dependencies(tracevol_image tracevol_image_oiio)
if(TRACEVOL_BUILD_TESTS)
  # The test binaries live in subfolders of the build tree, away from the module; a build with
  # tests also looks for the module at its place in this build tree, from executables inside
  # it (image_io_module.h). A
  # build without tests (the container's) searches only beside the binary and in lib/tracevol.
  target_compile_definitions(tracevol_image PRIVATE
    TRACEVOL_IMAGE_MODULE_BUILD_PATH="$<TARGET_FILE:tracevol_image_oiio>"
    TRACEVOL_BUILD_DIR="${CMAKE_BINARY_DIR}")
endif()

if(TRACEVOL_BUILD_TESTS AND image_tests)
  add_executable(tracevol_image_tests ${image_tests})
  # zlib: a test inflates a written PNG's rows to check how they were filtered.
  target_link_libraries(tracevol_image_tests PRIVATE tracevol_image GTest::gtest_main
    ZLIB::ZLIB ${CMAKE_DL_LIBS})
  gtest_discover_tests(tracevol_image_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
