# Under TRACEVOL_SANITIZE, every test runs with the sanitizer options below: ctest reads
# sanitizer_env.cmake (a TEST_INCLUDE_FILES of the top directory) and sets them in its own
# environment, so every test, and every `tracevol` a test spawns, inherits them. One include
# rather than an ENVIRONMENT property per gtest_discover_tests call: it reaches every test of
# every directory, also ones added later. Options already in the environment come last and win.

# Reports go to files, one per process (NAME.PID), not to stderr: the e2e and server tests send
# the stderr of the `tracevol` they spawn to /dev/null or a log, and mostly do not check how a
# server exited. check_reports.sh (make test-sanitize) fails on any report there; ctest clears
# the folder when it starts.
set(TRACEVOL_SANITIZER_REPORTS ${CMAKE_BINARY_DIR}/sanitizer-reports)
# exitcode=86: a sanitizer report must not look like tracevol's own exit codes (1 and 2), which
# the e2e tests expect for bad inputs.
set(common "exitcode=86:log_path=${TRACEVOL_SANITIZER_REPORTS}/report")
# intercept_tls_get_addr=0: clang 14's __tls_get_addr interceptor takes a dynamic TLS block
# (Mesa's, OpenImageIO's: libraries we dlopen) that malloc happened to place 16 bytes past a
# page boundary for a glibc 2.19 block with a header, and records the two words before it as the
# block's start and size; LeakSanitizer's stop-the-world thread then scans that range at exit
# and dies of SIGSEGV ("Tracer caught signal 11"). It depends on where malloc puts the block, so
# a run where it strikes strikes again on a rerun (CI, 2026-12-21: 6 crashes in 3 tests). glibc
# 2.25 and later allocate those blocks with malloc, which LeakSanitizer sees anyway (reachable
# from each thread's DTV), so nothing is lost without the interceptor. LLVM 17 no longer
# guesses (the same crash and fix: Mudlet/Mudlet#9930).
set(TRACEVOL_ASAN_OPTIONS
  "${common}:detect_leaks=1:check_initialization_order=1:strict_init_order=1:intercept_tls_get_addr=0")
set(TRACEVOL_UBSAN_OPTIONS "${common}:print_stacktrace=1")
# Leaks Mesa keeps inside its own libraries after our contexts are destroyed (lsan.supp says which).
set(TRACEVOL_LSAN_OPTIONS "suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp:print_suppressions=0")

# Symbolised reports (file:line) need llvm-symbolizer (Debian's llvm-14 package).
find_program(TRACEVOL_LLVM_SYMBOLIZER NAMES llvm-symbolizer llvm-symbolizer-14
  PATHS /usr/lib/llvm-14/bin)
if(TRACEVOL_LLVM_SYMBOLIZER)
  string(APPEND TRACEVOL_ASAN_OPTIONS ":external_symbolizer_path=${TRACEVOL_LLVM_SYMBOLIZER}")
endif()

configure_file(sanitizer_env.cmake.in ${CMAKE_BINARY_DIR}/sanitizer_env.cmake @ONLY)
set_property(DIRECTORY ${CMAKE_SOURCE_DIR} APPEND PROPERTY TEST_INCLUDE_FILES
  ${CMAKE_BINARY_DIR}/sanitizer_env.cmake)
