# End-to-end tests: run the real `tracevol` binary on builtin fields and fixture files.
find_program(TRACEVOL_FFPROBE ffprobe)
find_program(TRACEVOL_FFMPEG ffmpeg)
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
    TRACEVOL_GOLDEN_OUT="${CMAKE_BINARY_DIR}/golden_out"
    # ffprobe and ffmpeg read the videos back (the ffmpeg package, docker/deps.txt's test role).
    TRACEVOL_FFPROBE="${TRACEVOL_FFPROBE}" TRACEVOL_FFMPEG="${TRACEVOL_FFMPEG}")
  add_dependencies(tracevol_e2e_tests tracevol)
  gtest_discover_tests(tracevol_e2e_tests PROPERTIES LABELS e2e DISCOVERY_TIMEOUT 60)
endif()

# Server tests: the real `tracevol serve` on loopback, driven by cpp-httplib's client.
file(GLOB server_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/server/*_test.cpp)
if(server_tests)
  add_executable(tracevol_server_tests ${server_tests})
  target_include_directories(tracevol_server_tests PRIVATE ${TRACEVOL_ROOT})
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

# docs/openapi.yaml: valid OpenAPI 3.0 by the official schema, and what the real server answers,
# route by route and status by status (tests/server/openapi_check.py). Debian's interpreter, for
# its python3-yaml, python3-jsonschema and openapi-specification (docker/deps.txt, role test):
# a pyenv or venv python3 earlier on PATH has none of them.
find_program(TRACEVOL_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(TRACEVOL_SYSTEM_PYTHON)
  set(openapi_check ${TRACEVOL_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/server/openapi_check.py)
else()
  message(WARNING "no /usr/bin/python3: the OpenApi tests fail until docker/install-deps.sh "
    "installs the test role of docker/deps.txt")
  set(openapi_check sh -c "echo 'no /usr/bin/python3: run docker/install-deps.sh test' >&2; exit 1"
    openapi_check)
endif()
add_test(NAME OpenApi.DocumentIsValid
  COMMAND ${openapi_check} static ${TRACEVOL_ROOT}/docs/openapi.yaml)
set_tests_properties(OpenApi.DocumentIsValid PROPERTIES LABELS unit TIMEOUT 60)
add_test(NAME OpenApi.ServerAnswersAsDocumented
  COMMAND ${openapi_check} live ${TRACEVOL_ROOT}/docs/openapi.yaml
    --binary $<TARGET_FILE:tracevol>
    --vtk ${CMAKE_CURRENT_SOURCE_DIR}/data/vtk/legacy_binary_v42.vtk)
set_tests_properties(OpenApi.ServerAnswersAsDocumented PROPERTIES LABELS server TIMEOUT 180)

# Under TRACEVOL_SANITIZE: the sanitizer options every test runs with (tests/sanitize/).
if(TRACEVOL_SANITIZE OR TRACEVOL_FUZZ)
  add_subdirectory(sanitize)
endif()

# `tracevol submit --to slurm` on a one-node Slurm cluster that the script starts as root and
# stops at exit (tests/slurm/); skipped (77) when not root or without slurm-wlm outside CI.
add_test(NAME Slurm.SubmitChain
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/run_slurm_tests.sh $<TARGET_FILE:tracevol>
    ${TRACEVOL_ROOT})
set_tests_properties(Slurm.SubmitChain PROPERTIES LABELS slurm TIMEOUT 240 SKIP_RETURN_CODE 77
  RESOURCE_LOCK slurm_cluster)
# `tracevol serve --executor slurm` on its own one-node cluster: round trip, cancel, restarts.
add_test(NAME Slurm.ServeExecutor
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/run_serve_slurm_tests.sh $<TARGET_FILE:tracevol>
    ${TRACEVOL_ROOT})
set_tests_properties(Slurm.ServeExecutor PROPERTIES LABELS slurm TIMEOUT 300 SKIP_RETURN_CODE 77
  RESOURCE_LOCK slurm_cluster)
# The workflow examples of docs/cluster.md (docs/examples/workflows/) run on their own one-node
# cluster: the sbatch script, the Snakefile with Snakemake, the Nextflow process's script.
add_test(NAME Slurm.WorkflowExamples
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/run_workflow_tests.sh $<TARGET_FILE:tracevol>
    ${TRACEVOL_ROOT})
set_tests_properties(Slurm.WorkflowExamples PROPERTIES LABELS slurm TIMEOUT 300
  SKIP_RETURN_CODE 77 RESOURCE_LOCK slurm_cluster)
# docs/cluster.md shows those files word for word (no copy of them that drifts).
add_test(NAME Docs.ClusterPageShowsTheWorkflowExamples
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/slurm/workflow_examples.py docs
    ${TRACEVOL_ROOT}/docs/cluster.md ${TRACEVOL_ROOT}/docs/examples/workflows)
set_tests_properties(Docs.ClusterPageShowsTheWorkflowExamples PROPERTIES LABELS unit TIMEOUT 30)
