# End-to-end tests: run the real `tracevol` binary on builtin fields and fixture files.
file(GLOB e2e_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/*_test.cpp)
if(e2e_tests)
  add_executable(tracevol_e2e_tests ${e2e_tests})
  target_link_libraries(tracevol_e2e_tests PRIVATE tracevol_core tracevol_image GTest::gtest_main
    nlohmann_json::nlohmann_json)
  target_compile_definitions(tracevol_e2e_tests PRIVATE
    TRACEVOL_BINARY="$<TARGET_FILE:tracevol>"
    TRACEVOL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    TRACEVOL_DOCS_DIR="${TRACEVOL_ROOT}/docs"
    TRACEVOL_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
    TRACEVOL_GOLDEN_OUT="${CMAKE_BINARY_DIR}/golden_out")
  add_dependencies(tracevol_e2e_tests tracevol)
  gtest_discover_tests(tracevol_e2e_tests PROPERTIES LABELS e2e DISCOVERY_TIMEOUT 60)
endif()

# Server tests: the real `tracevol serve` on loopback, driven by cpp-httplib's client.
file(GLOB server_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server/*_test.cpp)
if(server_tests)
  add_executable(tracevol_server_tests ${server_tests})
  target_link_libraries(tracevol_server_tests PRIVATE GTest::gtest_main PkgConfig::HTTPLIB
    nlohmann_json::nlohmann_json Threads::Threads)
  target_compile_definitions(tracevol_server_tests PRIVATE
    TRACEVOL_BINARY="$<TARGET_FILE:tracevol>"
    TRACEVOL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  add_dependencies(tracevol_server_tests tracevol)
  gtest_discover_tests(tracevol_server_tests PROPERTIES LABELS server DISCOVERY_TIMEOUT 60)
endif()

# The container image's packages (docker/Dockerfile, docker/deps.txt) against what the built
# binary loads; a static check, so CI needs no Docker engine.
add_test(NAME DockerImage.RuntimeRoleCoversTheBinary
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docker/check_image_deps.sh $<TARGET_FILE:tracevol>
    ${TRACEVOL_ROOT})
set_tests_properties(DockerImage.RuntimeRoleCoversTheBinary PROPERTIES LABELS unit)

# Under TRACEVOL_SANITIZE: the sanitizer options every test runs with (tests/sanitize/).
if(TRACEVOL_SANITIZE OR TRACEVOL_FUZZ)
  add_subdirectory(sanitize)
endif()
