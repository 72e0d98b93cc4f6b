#!/usr/bin/env bash
# Fails if a TRACEVOL_SANITIZE test run left sanitizer reports (ASan, UBSan, LeakSanitizer; one
# file per process) in BUILD_DIR/sanitizer-reports, and prints them: the reports of `tracevol`
# processes that tests spawn land only here. Usage: check_reports.sh BUILD_DIR
set -uo pipefail
dir=${1:?usage: check_reports.sh BUILD_DIR}/sanitizer-reports
[[ -d $dir ]] || { echo "check_reports: no $dir (is this a TRACEVOL_SANITIZE build, run by ctest?)" >&2; exit 2; }
mapfile -t found < <(find "$dir" -type f | sort)
# LeakSanitizer's own crash at exit ("Tracer caught signal 11" in the thread that stops the
# world, then "LeakSanitizer has encountered a fatal error") is a known intermittent failure of
# the sanitizer itself, not a report about the program (google/sanitizers#1353; seen once here,
# in Pipeline.RunsOnlyTheStagesTheSpecNeeds, which passed on every other run). A report that is
# nothing else is listed and left out; `make test-sanitize` reruns a failed test once, so its
# test still has to pass.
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
