#!/usr/bin/env bash
# Runs every libFuzzer target of a TRACEVOL_FUZZ build on its seed corpus, one after another,
# and fails if any of them finds a crash, a sanitizer report, a leak, an exception other than
# tracevol::Error, a timeout or an out-of-memory. Usage:
#   run_fuzzers.sh [--seconds N] [--only NAME[,NAME...]] BUILD_DIR
# Each target NAME (tests/fuzz/fuzz_NAME.cpp) starts from tests/fuzz/corpus/NAME/ (which it
# never writes) and keeps what it finds new in BUILD_DIR/fuzz/corpus/NAME/, so longer runs
# build on earlier ones; crashes go to BUILD_DIR/fuzz/artifacts/NAME/, logs to BUILD_DIR/fuzz/.
# Optional per target: tests/fuzz/NAME.dict (a libFuzzer dictionary) and tests/fuzz/NAME.options
# (more libFuzzer flags, one per line).
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
seconds=30
only=""
while [[ $# -gt 0 ]]; do
    case $1 in
        --seconds) seconds=$2; shift 2 ;;
        --only) only=$2; shift 2 ;;
        -h | --help) sed -n '2,11p' "$0"; exit 0 ;;
        *) break ;;
    esac
done
build=${1:?usage: run_fuzzers.sh [--seconds N] [--only NAME[,NAME...]] BUILD_DIR}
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

failed=()
printf '%-16s %8s %10s %8s  %s\n' target seconds execs corpus result
for name in "${targets[@]}"; do
    exe=$build/tests/fuzz/fuzz_$name
    seeds=$here/corpus/$name
    if [[ ! -x $exe ]]; then
        echo "run_fuzzers: $exe is not built (cmake --build $build --target fuzzers)" >&2
        failed+=("$name (not built)")
        continue
    fi
    if [[ ! -d $seeds ]] || [[ -z $(ls -A "$seeds") ]]; then
        failed+=("$name (no seed corpus in tests/fuzz/corpus/$name)")
        continue
    fi
    work=$out/corpus/$name
    artifacts=$out/artifacts/$name
    log=$out/$name.log
    mkdir -p "$work" "$artifacts"
    flags=(-max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -malloc_limit_mb=512
        -print_final_stats=1 -artifact_prefix="$artifacts/")
    [[ -f $here/$name.dict ]] && flags+=(-dict="$here/$name.dict")
    if [[ -f $here/$name.options ]]; then
        while read -r flag; do
            [[ -z $flag || $flag == \#* ]] || flags+=("$flag")
        done <"$here/$name.options"
    fi
    start=$SECONDS
    # libFuzzer first runs every seed (so a committed reproducer fails at once), then mutates.
    timeout --kill-after=10 $((seconds + 120)) "$exe" "${flags[@]}" "$work" "$seeds" >"$log" 2>&1
    rc=$?
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    size=$(ls "$work" | wc -l)
    if ((rc == 0)); then
        result=ok
    else
        result="FAILED (exit $rc), log $log"
        failed+=("$name")
    fi
    printf '%-16s %8d %10s %8s  %s\n' "$name" $((SECONDS - start)) "${execs:-?}" \
        "$((size + $(ls "$seeds" | wc -l)))" "$result"
    if ((rc != 0)); then
        grep -E 'ERROR|SUMMARY|runtime error|terminate|deadly|Test unit written' "$log" |
            head -20 | sed 's/^/    /'
    fi
done
if ((${#failed[@]} > 0)); then
    echo "run_fuzzers: FAILED: ${failed[*]}" >&2
    echo "run_fuzzers: reproduce with BUILD_DIR/tests/fuzz/fuzz_NAME ARTIFACT; commit the input" \
        "under tests/fuzz/corpus/NAME/ with the fix (docs/testing.md)" >&2
    exit 1
fi
