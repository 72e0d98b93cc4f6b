#!/usr/bin/env bash
# Fails if a TRACEVOL_SANITIZE test run left sanitizer reports (ASan, UBSan, LeakSanitizer; one
# file per process) in BUILD_DIR/sanitizer-reports, and prints them: the reports of `tracevol`
# processes that tests spawn land only here. Usage: check_reports.sh BUILD_DIR
set -uo pipefail
dir=${1:?usage: check_reports.sh BUILD_DIR}/sanitizer-reports
[[ -d $dir ]] || { echo "check_reports: no $dir (is this a TRACEVOL_SANITIZE build, run by ctest?)" >&2; exit 2; }
mapfile -t found < <(find "$dir" -type f | sort)
# LeakSanitizer's own crash at exit ("Tracer caught signal 11" in the thread that stops the
# world, then "LeakSanitizer has encountered a fatal error") is a failure of the sanitizer, not a
# report about the program: clang 14's __tls_get_addr interceptor misreads a dynamic TLS block
# that malloc put 16 bytes past a page boundary (tests/sanitize/CMakeLists.txt, which turns the
# interceptor off since 2026-12-21; google/sanitizers#1353). Such a file is listed and left out;
# the test whose process crashed has failed on its exit status already, if it checks it.
reports=()
for r in "${found[@]}"; do
    if ! grep -qv -e '^Tracer caught signal 11:' -e 'LeakSanitizer has encountered a fatal error' \
        -e '==HINT: ' "$r"; then
        echo "check_reports: $r is LeakSanitizer's own crash at exit (google/sanitizers#1353): left out"
        continue
    fi
    reports+=("$r")
done
if ((${#reports[@]} == 0)); then
    echo "check_reports: no sanitizer reports"
    exit 0
fi
for r in "${reports[@]}"; do
    echo "==== $r"
    head -c 20000 "$r"
done
echo "check_reports: FAILED: ${#reports[@]} sanitizer reports in $dir" >&2
exit 1
