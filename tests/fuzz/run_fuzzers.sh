#!/usr/bin/env bash
# Runs every libFuzzer target of a TRACEVOL_FUZZ build on its seed corpus and fails if any of
# them finds a crash, a sanitizer report, a leak, an exception other than tracevol::Error, a
# timeout or an out-of-memory. Usage:
#   run_fuzzers.sh [--seconds N] [--jobs J] [--only NAME[,NAME...]] BUILD_DIR
# Each target NAME (tests/fuzz/fuzz_NAME.cpp) first runs every input of tests/fuzz/corpus/NAME/
# (which it never writes), so a committed regression input fails at once, then mutates for N
# seconds (default 30); J targets run at a time (default 1; one core each). What a run finds
# new goes to BUILD_DIR/fuzz/corpus/NAME/, so longer runs build on earlier ones; crashes go to
# BUILD_DIR/fuzz/artifacts/NAME/, logs to BUILD_DIR/fuzz/NAME.log.
# Optional per target: tests/fuzz/NAME.dict (a libFuzzer dictionary) and tests/fuzz/NAME.options
# (more libFuzzer flags, one per line).
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
seconds=30
parallel=1
only=""
while [[ $# -gt 0 ]]; do
    case $1 in
        --seconds) seconds=$2; shift 2 ;;
        --jobs) parallel=$2; shift 2 ;;
        --only) only=$2; shift 2 ;;
        -h | --help) sed -n '2,12p' "$0"; exit 0 ;;
        *) break ;;
    esac
done
build=${1:?usage: run_fuzzers.sh [--seconds N] [--jobs J] [--only NAME[,NAME...]] BUILD_DIR}
out=$build/fuzz
mkdir -p "$out"

# UBSan aborts (the build has -fno-sanitize-recover); the stack says where.
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
symbolizer=$(command -v llvm-symbolizer || command -v llvm-symbolizer-14 ||
    ls /usr/lib/llvm-14/bin/llvm-symbolizer 2>/dev/null || true)
[[ -n $symbolizer ]] && export ASAN_SYMBOLIZER_PATH=${ASAN_SYMBOLIZER_PATH:-$symbolizer}

targets=()
for src in "$here"/fuzz_*.cpp; do
    name=$(basename "$src" .cpp)
    name=${name#fuzz_}
    if [[ -n $only && ",$only," != *",$name,"* ]]; then continue; fi
    targets+=("$name")
done
((${#targets[@]} > 0)) || { echo "run_fuzzers: no target matches '$only'" >&2; exit 2; }

# One target; its line of the table goes to $out/NAME.result, "ok" or not on its last line.
run_one() {
    local name=$1
    local exe=$build/tests/fuzz/fuzz_$name seeds=$here/corpus/$name
    local work=$out/corpus/$name artifacts=$out/artifacts/$name log=$out/$name.log
    local result=$out/$name.result
    if [[ ! -x $exe ]]; then
        printf '%-16s  FAILED: %s is not built (cmake --build %s)\n' "$name" "$exe" "$build" >"$result"
        return
    fi
    if [[ ! -d $seeds ]] || [[ -z $(ls -A "$seeds") ]]; then
        printf '%-16s  FAILED: no seed corpus in tests/fuzz/corpus/%s\n' "$name" "$name" >"$result"
        return
    fi
    mkdir -p "$work" "$artifacts"
    local flags=(-max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -malloc_limit_mb=512
        -print_final_stats=1 -artifact_prefix="$artifacts/")
    [[ -f $here/$name.dict ]] && flags+=(-dict="$here/$name.dict")
    if [[ -f $here/$name.options ]]; then
        local flag
        while read -r flag; do
            [[ -z $flag || $flag == \#* ]] || flags+=("$flag")
        done <"$here/$name.options"
    fi
    local start=$SECONDS rc
    timeout --kill-after=10 $((seconds + 120)) "$exe" "${flags[@]}" "$work" "$seeds" >"$log" 2>&1
    rc=$?
    local execs size
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    size=$(($(ls "$work" | wc -l) + $(ls "$seeds" | wc -l)))
    {
        printf '%-16s %8d %10s %8s  ' "$name" $((SECONDS - start)) "${execs:-?}" "$size"
        if ((rc == 0)); then
            echo ok
        else
            echo "FAILED (exit $rc), log $log"
            grep -E 'ERROR|SUMMARY|runtime error|terminate|deadly|Test unit written' "$log" |
                head -20 | sed 's/^/    /'
            echo "FAILED"
        fi
    } >"$result"
}

rm -f "$out"/*.result
for name in "${targets[@]}"; do
    while (($(jobs -rp | wc -l) >= parallel)); do wait -n; done
    run_one "$name" &
done
wait

printf '%-16s %8s %10s %8s  %s\n' target seconds execs corpus result
failed=()
for name in "${targets[@]}"; do
    cat "$out/$name.result"
    [[ $(tail -1 "$out/$name.result") == *ok ]] || failed+=("$name")
done
if ((${#failed[@]} > 0)); then
    echo "run_fuzzers: FAILED: ${failed[*]}" >&2
    echo "run_fuzzers: reproduce with $build/tests/fuzz/fuzz_NAME ARTIFACT; commit the input" \
        "under tests/fuzz/corpus/NAME/ with the fix (docs/testing.md)" >&2
    exit 1
fi
