# libFuzzer targets (TRACEVOL_FUZZ, clang): one per tests/fuzz/fuzz_NAME.cpp, each with its seed
# corpus in corpus/NAME/, run by run_fuzzers.sh (make fuzz-smoke, make fuzz). A new target is
# one new file: every target links the server library, which brings jobs/, render/ and core/
# (a static library gives each target only the objects it uses).
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
add_custom_target(fuzzers)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE tracevol_server tracevol_jobs tracevol_core
    PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzzers ${name})
endforeach()
