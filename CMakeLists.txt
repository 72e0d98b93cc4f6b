cmake_minimum_required(VERSION 3.22)
project(tracevol VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TRACEVOL_BUILD_TESTS "Build the GoogleTest suites" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer on every target (docs/testing.md); any UB aborts,
# so it fails the test it happens in. Tests then run with tests/sanitize/'s options.
option(TRACEVOL_SANITIZE "Build with -fsanitize=address,undefined" OFF)
# The libFuzzer targets of tests/fuzz (clang only); implies the sanitizers, and every library
# gets libFuzzer's coverage instrumentation. With the tests on too, one build serves both
# (make test-sanitize, make fuzz-smoke).
option(TRACEVOL_FUZZ "Build the libFuzzer targets in tests/fuzz" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
if(TRACEVOL_SANITIZE OR TRACEVOL_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(TRACEVOL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TRACEVOL_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(nanoflann 1.4 REQUIRED)
# The job server's persistent job store (jobs/store); CMake's own FindSQLite3.
find_package(SQLite3 REQUIRED)
# OpenImageIO's CMake config on Debian 12 wants openimageio-tools; pkg-config does not. Only the
# image module links it (core/image/CMakeLists.txt).
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO>=2.2)
# FFmpeg 5.1 (Debian 12), for the video module only (core/video/CMakeLists.txt).
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat>=59 libavcodec>=59 libswscale>=6
  libavutil>=57)
# Debian 12's cpp-httplib is a compiled library (with OpenSSL, zlib, brotli) found by pkg-config.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib>=0.11)

# Every target includes from the repository root: #include "core/field/vector_field.h".
set(TRACEVOL_ROOT ${CMAKE_CURRENT_SOURCE_DIR})

if(TRACEVOL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(shaders)
add_subdirectory(core)
add_subdirectory(jobs)
add_subdirectory(server)

# The one binary: every subcommand, the server's included (jobs/cli/main.cpp composes them).
add_executable(tracevol jobs/cli/main.cpp)
target_link_libraries(tracevol PRIVATE tracevol_server tracevol_submit_http tracevol_jobs)
set_target_properties(tracevol PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# `cmake --install`: the binary in bin/, its image module (OpenImageIO, opened on first use) in
# lib/tracevol/, the second place the binary looks for it (core/image/image_io_module.h).
install(TARGETS tracevol RUNTIME DESTINATION bin)
install(TARGETS tracevol_image_oiio LIBRARY DESTINATION lib/tracevol)
install(FILES $<TARGET_FILE:tracevol_image_oiio>.libs DESTINATION lib/tracevol)
# The video module (FFmpeg), opened only to write a video (core/video/video_module.h).
install(TARGETS tracevol_video_ffmpeg LIBRARY DESTINATION lib/tracevol)
if(TRACEVOL_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(TRACEVOL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
