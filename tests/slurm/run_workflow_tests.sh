#!/usr/bin/env bash
# The `slurm` CTest label, part 3: the workflow examples docs/cluster.md shows
# (docs/examples/workflows/), run for real on a one-node cluster (cluster.sh), with the
# `tracevol` under test first on PATH:
#  1. render.sbatch, submitted with sbatch as its usage line says: the job completes, its
#     frames are byte-equal to a local `tracevol render`;
#  2. the Snakefile, run by Snakemake (Debian's, its local executor, as on a login node): its
#     rule submits the chain with `tracevol submit --to slurm --wait`; frames byte-equal, the
#     report merges the chain's tasks, and a second run has nothing to do;
#  3. render.nf: Nextflow is not in Debian 12, so its process's script block, interpolated as
#     Nextflow would for one task (workflow_examples.py), runs with bash in a task folder of
#     staged inputs: frames byte-equal, the declared output there.
# Usage: run_workflow_tests.sh TRACEVOL REPO_ROOT. Exit 77 (skipped) when not root or without
# slurm-wlm or snakemake outside CI (CI installs them). The cluster is stopped at exit.
set -uo pipefail
bin=${1:?usage: run_workflow_tests.sh TRACEVOL REPO_ROOT}
root=${2:?usage: run_workflow_tests.sh TRACEVOL REPO_ROOT}
here=$(cd "$(dirname "$0")" && pwd)
examples=$root/docs/examples/workflows

# shellcheck source=cluster.sh
source "$here/cluster.sh"
require_cluster_tools "$root"  # exits 77 (skipped) when not root or without Slurm outside CI
require_test_tool "$root" snakemake snakemake
work=$(mktemp -d /tmp/tracevol-workflows.XXXXXX)
trap 'stop_cluster "$work/cluster"; rm -rf "$work"' EXIT
start_cluster "$work/cluster" || { echo "FAIL: the cluster did not start"; exit 1; }
# The examples call `tracevol`: this build's, also in the jobs (sbatch passes the environment).
mkdir -p "$work/bin"
ln -s "$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")" "$work/bin/tracevol"
export PATH="$work/bin:$PATH"

failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
pass() { echo "ok: $*"; }
py() { /usr/bin/python3 "$@"; }

# One small run: a spec (8 frames of the orbit example, tiny) and a field file of its own.
py - "$root/docs/examples/animation_l_offset_orbit.json" "$work/small.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["output"]["width"], j["output"]["height"] = 64, 48
j["animation"]["frames"] = 8
j["volumes"] = {"coherence": 24, "trace": 32}
j["views"][0]["thickness"] = "1.5 voxels"
json.dump(j, open(sys.argv[2], "w"), indent=2)
PY
field=$root/tests/data/solver/burgers_points.vti
tracevol render "$work/small.json" --quiet --no-cache --out "$work/local-builtin" || fail "local render"
tracevol render "$work/small.json" --field "$field" --quiet --no-cache --out "$work/local-field" \
    || fail "local render with the field"

same_frames() {  # LOCAL_DIR DIR: 8 frames, every one byte-equal
    local f n=0
    for f in "$1"/frames/*.png; do
        cmp -s "$f" "$2/frames/$(basename "$f")" || { echo "  differs: $2/frames/$(basename "$f")"; return 1; }
        n=$((n + 1))
    done
    [[ $n -eq 8 ]] || { echo "  $n frames in $1"; return 1; }
}

# ---- 1. render.sbatch --------------------------------------------------------------------------
# As its usage line says; --cpus-per-task on the command line overrides its #SBATCH line (8 CPUs
# are more than this node has), as a user's would.
job=$(cd "$work" && sbatch --parsable --cpus-per-task=2 --output="$work/sbatch-%j.log" \
    "$examples/render.sbatch" "$work/small.json" "$work/out sbatch")
[[ $job =~ ^[0-9]+$ ]] && pass "render.sbatch submitted (job $job)" || fail "sbatch render.sbatch: '$job'"
for i in $(seq 600); do
    [[ -z $(squeue -h -j "$job" -t pending,running,completing 2>/dev/null) ]] && break
    sleep 0.1
done
grep -q "JobId=$job .*JobState=COMPLETED" "$work/cluster/jobcomp.txt" \
    && pass "render.sbatch: the job completed" \
    || { fail "render.sbatch: $(grep "JobId=$job " "$work/cluster/jobcomp.txt")"; cat "$work"/sbatch-*.log; }
same_frames "$work/local-builtin" "$work/out sbatch" && pass "render.sbatch: frames byte-equal to a local render" \
    || fail "render.sbatch: frames"
py - "$work/out sbatch/report.json" <<'PY' && pass "render.sbatch: report.json lists the 8 frames" || fail "render.sbatch report"
import json, sys
r = json.load(open(sys.argv[1]))
assert len([f for f in r["files"] if f.startswith("frames/")]) == 8, r["files"]
PY

# ---- 2. the Snakefile ---------------------------------------------------------------------------
wf="$work/snakemake"
mkdir -p "$wf/specs" "$wf/fields"
cp "$work/small.json" "$wf/specs/small.json"
cp "$field" "$wf/fields/small.vti"
t0=$(date +%s.%N)
if (cd "$wf" && snakemake -s "$examples/Snakefile" --cores 1 --config tasks=2 >"$work/snakemake.log" 2>&1); then
    pass "snakemake ran the Snakefile ($(echo "$(date +%s.%N) - $t0" | bc) s)"
else
    fail "snakemake"; tail -30 "$work/snakemake.log"
fi
same_frames "$work/local-field" "$wf/renders/small" && pass "Snakefile: frames byte-equal to a local render" \
    || fail "Snakefile: frames"
py - "$wf/renders/small/report.json" <<'PY' && pass "Snakefile: report.json of a 2-task chain" || fail "Snakefile report"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["status"] == "ok" and r["cluster"]["scheduler"] == "slurm", r.get("status")
assert len(r["cluster"]["tasks"]) == 2, r["cluster"]["tasks"]
PY
(cd "$wf" && snakemake -s "$examples/Snakefile" --cores 1 --config tasks=2 >"$work/snakemake2.log" 2>&1)
grep -q "Nothing to be done" "$work/snakemake2.log" && pass "Snakefile: a second run has nothing to do" \
    || { fail "Snakefile: a second run did something"; tail -20 "$work/snakemake2.log"; }

# ---- 3. render.nf's process, as Nextflow runs it --------------------------------------------------
task="$work/nextflow/work/ab/0123"  # a task folder, the inputs staged as links, as Nextflow does
mkdir -p "$task" "$work/nextflow/renders"
ln -s "$work/small.json" "$task/small.json"
ln -s "$field" "$task/small.vti"
py "$here/workflow_examples.py" nextflow-script "$examples/render.nf" render \
    run=small spec=small.json field=small.vti params.renders="$work/nextflow/renders" \
    >"$task/.command.sh" || fail "render.nf: no script to run"
if (cd "$task" && bash -ue .command.sh >"$work/nextflow.log" 2>&1); then
    pass "render.nf: the process's script ran"
else
    fail "render.nf: the script"; cat "$task/.command.sh"; tail -20 "$work/nextflow.log"
fi
same_frames "$work/local-field" "$work/nextflow/renders/small" \
    && pass "render.nf: frames byte-equal to a local render" || fail "render.nf: frames"
py -c 'import json,sys; r=json.load(open(sys.argv[1])); assert r["status"] == "ok"' "$task/small.report.json" \
    && pass "render.nf: the declared output, small.report.json" || fail "render.nf: no small.report.json"

echo "workflow example tests: $failures failure(s)"
[[ $failures -eq 0 ]]
