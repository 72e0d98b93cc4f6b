# tracevol_core: fields, readers, integration, streamlines and their I/O. It links no GL, JSON
# or HTTP library; `*_test.cpp` files beside the sources form the unit-test binary.
file(GLOB_RECURSE core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER core_sources EXCLUDE REGEX "_test\\.cpp$|/core/render/|/core/image/|/core/video/")
file(GLOB_RECURSE core_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(FILTER core_tests EXCLUDE REGEX "/core/render/|/core/image/|/core/video/")

add_library(tracevol_core STATIC ${core_sources})
target_include_directories(tracevol_core PUBLIC ${TRACEVOL_ROOT})
target_link_libraries(tracevol_core PUBLIC Threads::Threads
  PRIVATE ZLIB::ZLIB nanoflann::nanoflann)

if(TRACEVOL_BUILD_TESTS AND core_tests)
  add_executable(tracevol_core_tests ${core_tests})
  target_link_libraries(tracevol_core_tests PRIVATE tracevol_core GTest::gtest_main ZLIB::ZLIB)
  target_compile_definitions(tracevol_core_tests PRIVATE
    TRACEVOL_TEST_DATA_DIR="${TRACEVOL_ROOT}/tests/data")
  gtest_discover_tests(tracevol_core_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()

# Frames in and out through OpenImageIO, and golden-image comparison: their own target, so the
# unit tests above do not load OpenImageIO's ~260 shared libraries at every start.
add_subdirectory(image)

# Frames into MP4 or WebM through FFmpeg, in a module of its own, loaded only to write a video.
add_subdirectory(video)

# The render backends (EGL, OSMesa) and the raycaster: their own target, so the algorithms above
# build and test without GL. GL libraries are opened at run time, never linked.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/render/CMakeLists.txt)
  add_subdirectory(render)
endif()
