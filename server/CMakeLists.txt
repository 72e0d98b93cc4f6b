# tracevol_server: the HTTP edge (cpp-httplib routes, `tracevol serve`, `bench serve`). The
# only target that knows HTTP; the job service it serves lives in jobs/service.
file(GLOB server_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER server_sources EXCLUDE REGEX "_test\\.cpp$")

add_library(tracevol_server STATIC ${server_sources})
target_include_directories(tracevol_server PUBLIC ${TRACEVOL_ROOT})
target_link_libraries(tracevol_server PUBLIC tracevol_jobs PRIVATE PkgConfig::HTTPLIB Threads::Threads)

if(TRACEVOL_BUILD_TESTS)
  file(GLOB server_unit_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  add_executable(tracevol_server_unit_tests ${server_unit_tests})
  target_link_libraries(tracevol_server_unit_tests PRIVATE tracevol_server GTest::gtest_main)
  gtest_discover_tests(tracevol_server_unit_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
