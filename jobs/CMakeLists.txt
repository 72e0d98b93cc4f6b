# tracevol_jobs: the command-line front end (and, later, the render spec and pipeline). The only
# place that knows JSON. The `tracevol` binary is built from cli/main.cpp.
file(GLOB_RECURSE jobs_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER jobs_sources EXCLUDE REGEX "_test\\.cpp$|/cli/main\\.cpp$")

add_library(tracevol_jobs STATIC ${jobs_sources})
target_include_directories(tracevol_jobs PUBLIC ${TRACEVOL_ROOT})
target_link_libraries(tracevol_jobs PUBLIC tracevol_core tracevol_render PRIVATE nlohmann_json::nlohmann_json)

add_executable(tracevol cli/main.cpp)
target_link_libraries(tracevol PRIVATE tracevol_jobs)
set_target_properties(tracevol PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
