# tracevol_image: PNG/EXR frames through OpenImageIO and golden-image comparison.
file(GLOB image_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER image_sources EXCLUDE REGEX "_test\\.cpp$")
file(GLOB image_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)

add_library(tracevol_image STATIC ${image_sources})
target_link_libraries(tracevol_image PUBLIC tracevol_core PRIVATE PkgConfig::OIIO)

if(TRACEVOL_BUILD_TESTS AND image_tests)
  add_executable(tracevol_image_tests ${image_tests})
  target_link_libraries(tracevol_image_tests PRIVATE tracevol_image GTest::gtest_main)
  gtest_discover_tests(tracevol_image_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
