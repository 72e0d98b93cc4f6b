# tracevol_jobs: the command-line front end, the render spec, the pipeline, the job store
# (SQLite) and the job service. The only place that knows JSON. The `tracevol` binary is built
# from cli/main.cpp at the top level, with the server's commands.
file(GLOB_RECURSE jobs_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER jobs_sources EXCLUDE REGEX "_test\\.cpp$|/cli/main\\.cpp$|/cli/submit_http\\.cpp$")

add_library(tracevol_jobs STATIC ${jobs_sources})
target_include_directories(tracevol_jobs PUBLIC ${TRACEVOL_ROOT})
target_link_libraries(tracevol_jobs PUBLIC tracevol_core tracevol_render tracevol_video PRIVATE nlohmann_json::nlohmann_json
  SQLite::SQLite3)

# The HTTP client of `tracevol submit --to http://...`: its own target, so that tracevol_jobs
# still links no HTTP library; only the binary links it.
add_library(tracevol_submit_http STATIC ${CMAKE_CURRENT_SOURCE_DIR}/cli/submit_http.cpp)
target_link_libraries(tracevol_submit_http PUBLIC tracevol_jobs PRIVATE PkgConfig::HTTPLIB
  nlohmann_json::nlohmann_json)

# Unit tests of jobs/ (`*_test.cpp` beside their sources): the render spec and, later, the
# pipeline's pieces. TRACEVOL_DOCS_DIR lets them read docs/ (the schema and the examples).
file(GLOB_RECURSE jobs_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(TRACEVOL_BUILD_TESTS AND jobs_tests)
  add_executable(tracevol_jobs_tests ${jobs_tests})
  # SQLite directly too: the job store's tests fake databases of other schema versions.
  target_link_libraries(tracevol_jobs_tests PRIVATE tracevol_jobs GTest::gtest_main
    nlohmann_json::nlohmann_json SQLite::SQLite3)
  target_compile_definitions(tracevol_jobs_tests PRIVATE
    TRACEVOL_DOCS_DIR="${TRACEVOL_ROOT}/docs")
  gtest_discover_tests(tracevol_jobs_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
