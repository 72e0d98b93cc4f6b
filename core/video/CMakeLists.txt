# tracevol_video: an animation's frames as an MP4 or WebM file. FFmpeg (libavformat, libavcodec,
# libswscale) lives only in the module tracevol_video_ffmpeg, which video_module.cpp opens with
# dlopen the first time a video is written, so that no other process maps it through tracevol
# (docs/performance.md, "Start-up").
file(GLOB video_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER video_sources EXCLUDE REGEX "_test\\.cpp$")
file(GLOB video_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)

# libtracevol_video_ffmpeg.so, beside the tracevol binary (installed into lib/tracevol/). Only
# its entry symbol is exported.
add_library(tracevol_video_ffmpeg MODULE ${CMAKE_CURRENT_SOURCE_DIR}/ffmpeg/video_codec_ffmpeg.cpp)
target_include_directories(tracevol_video_ffmpeg PRIVATE ${TRACEVOL_ROOT})
target_link_libraries(tracevol_video_ffmpeg PRIVATE PkgConfig::FFMPEG)
set_target_properties(tracevol_video_ffmpeg PROPERTIES PREFIX "lib"
  OUTPUT_NAME tracevol_video_ffmpeg LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_library(tracevol_video STATIC ${video_sources})
target_link_libraries(tracevol_video PUBLIC tracevol_image PRIVATE ${CMAKE_DL_LIBS})
# Whatever links tracevol_video is built after the module, so a fresh build can write videos.
add_dependencies(tracevol_video tracevol_video_ffmpeg)
if(TRACEVOL_BUILD_TESTS)
  # As for the image module (core/image/CMakeLists.txt): test binaries in the build tree's
  # subfolders also find the module at its place in this build tree.
  target_compile_definitions(tracevol_video PRIVATE
    TRACEVOL_VIDEO_MODULE_BUILD_PATH="$<TARGET_FILE:tracevol_video_ffmpeg>"
    TRACEVOL_BUILD_DIR="${CMAKE_BINARY_DIR}")
endif()

if(TRACEVOL_BUILD_TESTS AND video_tests)
  find_program(TRACEVOL_FFPROBE ffprobe)
  find_program(TRACEVOL_FFMPEG ffmpeg)
  add_executable(tracevol_video_tests ${video_tests})
  target_link_libraries(tracevol_video_tests PRIVATE tracevol_video GTest::gtest_main)
  # ffprobe and ffmpeg (the `ffmpeg` package, docker/deps.txt's test role) read the videos back
  # independently of the module; a missing one fails the tests that need it, saying so.
  target_compile_definitions(tracevol_video_tests PRIVATE
    TRACEVOL_FFPROBE="${TRACEVOL_FFPROBE}" TRACEVOL_FFMPEG="${TRACEVOL_FFMPEG}")
  gtest_discover_tests(tracevol_video_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
