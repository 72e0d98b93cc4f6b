#!/usr/bin/env bash
# Fails if a TRACEVOL_SANITIZE test run left sanitizer reports (ASan, UBSan, LeakSanitizer; one
# file per process) in BUILD_DIR/sanitizer-reports, and prints them: the reports of `tracevol`
# processes that tests spawn land only here. Usage: check_reports.sh BUILD_DIR
set -uo pipefail
dir=${1:?usage: check_reports.sh BUILD_DIR}/sanitizer-reports
[[ -d $dir ]] || { echo "check_reports: no $dir (is this a TRACEVOL_SANITIZE build, run by ctest?)" >&2; exit 2; }
mapfile -t reports < <(find "$dir" -type f | sort)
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
