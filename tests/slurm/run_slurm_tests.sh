#!/usr/bin/env bash
# The `slurm` CTest label: `tracevol submit --to slurm` on a one-node cluster (cluster.sh).
#  1. an example spec with --tasks 4 renders frames byte-equal to a local `tracevol render`,
#     and report.json merges the tasks (nodes, job ids, timings);
#  2. a cancelled array task, then --resume: only its frames are rendered again;
#  3. a prepare job that fails (a bad field) fails the chain, its error in report.json;
#  4. `tracevol cancel DIR` ends the chain, and `submit --wait` exits 1;
#  5. a spec with a video and "frames": false: finalize encodes the video from the tasks'
#     frames, byte-equal to a local render's, and removes the frames; status and --resume
#     count them as present.
# Usage: run_slurm_tests.sh TRACEVOL REPO_ROOT. Exit 77 (skipped) when not root or without
# slurm-wlm outside CI. The cluster is stopped at exit, whatever failed.
set -uo pipefail
bin=${1:?usage: run_slurm_tests.sh TRACEVOL REPO_ROOT}
root=${2:?usage: run_slurm_tests.sh TRACEVOL REPO_ROOT}
here=$(cd "$(dirname "$0")" && pwd)

# shellcheck source=cluster.sh
source "$here/cluster.sh"
require_cluster_tools "$root"  # exits 77 (skipped) when not root or without Slurm outside CI
work=$(mktemp -d /tmp/tracevol-slurm.XXXXXX)
trap 'stop_cluster "$work/cluster"; rm -rf "$work"' EXIT
start_cluster "$work/cluster" || { echo "FAIL: the cluster did not start"; exit 1; }

failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
pass() { echo "ok: $*"; }

# A small copy of an example (tiny frames and volumes), in a folder with a space and a quote.
data="$work/data dir 'x'"
mkdir -p "$data"
/usr/bin/python3 - "$root/docs/examples/animation_l_offset_orbit.json" "$data/spec.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["output"]["width"], j["output"]["height"] = 64, 48
j["animation"]["frames"] = 8
j["volumes"] = {"coherence": 24, "trace": 32}
j["field"] = "builtin:tornado:24"
json.dump(j, open(sys.argv[2], "w"), indent=2)
PY
"$bin" render "$data/spec.json" --quiet --no-cache --out "$work/local" || fail "local render"

same_frames() {  # DIR: every frame byte-equal to the local render's
    local f n=0
    for f in "$work"/local/frames/*.png; do
        cmp -s "$f" "$1/frames/$(basename "$f")" || { echo "  differs: $(basename "$f")"; return 1; }
        n=$((n + 1))
    done
    [[ $n -eq 8 ]]
}

wait_chain_end() {  # DIR: until no job of the chain is pending or running (60 s at most)
    local i
    for i in $(seq 240); do
        "$bin" status "$1" 2>/dev/null | grep -q 'state: running' || return 0
        sleep 0.25
    done
    return 1
}

# ---- 1. four tasks, byte-equal frames ------------------------------------------------------
out1="$work/out one 'q'"
t0=$(date +%s.%N)
if "$bin" submit "$data/spec.json" --to slurm --out "$out1" --tasks 4 --wait; then
    pass "submit --tasks 4 --wait exits 0 ($(echo "$(date +%s.%N) - $t0" | bc) s)"
else
    fail "submit --tasks 4 --wait"
    tail -5 "$out1"/.tracevol/logs/* 2>/dev/null
fi
same_frames "$out1" && pass "4 tasks: frames byte-equal to a local render" \
    || fail "4 tasks: frames differ from a local render"
/usr/bin/python3 - "$out1/report.json" <<'PY' && pass "report.json merges 4 tasks" || fail "report.json"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["status"] == "ok", r.get("status")
c = r["cluster"]
assert c["scheduler"] == "slurm" and c["id"].startswith("tv-")
assert len(c["tasks"]) == 4, len(c["tasks"])
assert sorted(tuple(t["frames"]) for t in c["tasks"]) == [(0, 1), (2, 3), (4, 5), (6, 7)]
for t in c["tasks"]:
    assert t["node"] == "localhost" and t["job_id"] and t["array_job_id"] and t["seconds"] > 0, t
    stages = {s["name"]: s for s in t["stages"]}
    # A frames task computes no stage that prepare cached.
    for n in ("lines", "trace_volume", "normals"):
        assert stages[n]["cached"] or not stages[n]["run"], (n, stages[n])
assert c["prepare"]["job_id"] and c["finalize"]["job_id"]
assert len([f for f in r["files"] if f.startswith("frames/")]) == 8
PY
grep -q "tracevol-tv-" "$work/cluster/jobcomp.txt" && pass "job names carry the tracevol id" \
    || fail "no tracevol id in the jobcomp file's job names"

# ---- 2. a cancelled array task, then --resume ------------------------------------------------
out2="$work/out two"
"$bin" submit "$data/spec.json" --to slurm --out "$out2" --tasks 4 >"$work/submit2.txt" || fail "submit 2"
frames_job=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["submissions"][0]["jobs"]["frames"])' "$out2/.tracevol/chain.json")
# Task 3 waits for a CPU behind tasks 0 and 1 (2 CPUs): cancelled before it starts.
scancel "${frames_job}_3" || fail "scancel task 3"
wait_chain_end "$out2" || fail "chain 2 did not end"
n=$(ls "$out2"/frames/*.png 2>/dev/null | wc -l)
[[ $n -eq 6 ]] && pass "cancelled task 3: 6 of 8 frames" || fail "after the cancel: $n frames, expected 6"
"$bin" status "$out2" | grep -q "missing 6-7" && pass "status names the missing frames" \
    || { fail "status"; "$bin" status "$out2"; }
stat -c '%n %Y %i' "$out2"/frames/*.png >"$work/before.txt"
if "$bin" submit --resume "$out2" --wait; then pass "resume --wait exits 0"; else fail "resume"; fi
stat -c '%n %Y %i' "$out2"/frames/frame_000[0-5].png | diff -q - "$work/before.txt" >/dev/null \
    && pass "resume left the 6 present frames alone" || fail "resume rewrote present frames"
same_frames "$out2" && pass "after resume: frames byte-equal" || fail "after resume: frames differ"
/usr/bin/python3 - "$out2" <<'PY' && pass "resume ran only frames 6-7, no prepare" || fail "resume plan"
import json, sys
c = json.load(open(sys.argv[1] + "/.tracevol/chain.json"))
s = c["submissions"][1]
assert s["prepare"] is False and s["tasks"] == [[6, 7]], s
r = json.load(open(sys.argv[1] + "/report.json"))
assert r["status"] == "ok"
PY

# ---- 3. a prepare that fails -------------------------------------------------------------------
printf '# vtk DataFile Version 3.0\nnot a field\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2\n' >"$data/bad.vtk"
out3="$work/out three"
"$bin" submit "$data/spec.json" --field "$data/bad.vtk" --to slurm --out "$out3" --tasks 2 --wait \
    >"$work/submit3.txt" 2>&1
rc=$?
[[ $rc -eq 1 ]] && pass "a failing prepare: --wait exits 1" || { fail "bad field: exit $rc"; cat "$work/submit3.txt"; }
/usr/bin/python3 - "$out3/report.json" <<'PY' && pass "report.json has prepare's error" || fail "failed report"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["status"] == "failed", r
assert r["failed"]["part"] == "prepare", r["failed"]
assert "bad.vtk" in r["error"], r["error"]
PY
grep -q "failed" "$work/submit3.txt" && pass "submit --wait prints the failure" || fail "no failure line"
[[ ! -d $out3/frames ]] && pass "no frames job ran" || fail "frames ran after a failed prepare"

# ---- 4. cancel DIR ends the whole chain; --wait says so --------------------------------------
out4="$work/out four"
"$bin" submit "$data/spec.json" --to slurm --out "$out4" --tasks 2 --wait >"$work/submit4.txt" 2>&1 &
waiter=$!
for i in $(seq 100); do
    grep -q '"finalize"' "$out4/.tracevol/chain.json" 2>/dev/null && break
    sleep 0.1
done
"$bin" cancel "$out4" && pass "cancel DIR exits 0" || fail "cancel DIR"
wait "$waiter"
rc=$?
[[ $rc -eq 1 ]] && pass "a cancelled chain: --wait exits 1" || { fail "cancelled chain: --wait exit $rc"; cat "$work/submit4.txt"; }
ids=$(/usr/bin/python3 -c 'import json,sys; print(",".join(json.load(open(sys.argv[1]))["submissions"][0]["jobs"].values()))' "$out4/.tracevol/chain.json")
[[ -z $(squeue -h -j "$ids" -t pending,running 2>/dev/null) ]] && pass "no job of the cancelled chain left" \
    || fail "jobs left after cancel: $(squeue -h -j "$ids")"
"$bin" status "$out4" | grep -q "state: failed" && pass "status of a cancelled chain: failed" \
    || { fail "status after cancel"; "$bin" status "$out4"; }

# ---- 5. a video, encoded by finalize from the frames tasks' files ---------------------------
/usr/bin/python3 - "$data/spec.json" "$data/video.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["output"]["video"] = {"format": "webm", "fps": 8}
j["output"]["frames"] = False
json.dump(j, open(sys.argv[2], "w"), indent=2)
PY
"$bin" render "$data/video.json" --quiet --no-cache --out "$work/local video" || fail "local video render"
out5="$work/out five"
if "$bin" submit "$data/video.json" --to slurm --out "$out5" --tasks 3 --wait >"$work/submit5.txt" 2>&1; then
    pass "a video chain: --wait exits 0"
else
    fail "video chain"; cat "$work/submit5.txt"; tail -5 "$out5"/.tracevol/logs/* 2>/dev/null
fi
cmp -s "$out5/video.webm" "$work/local video/video.webm" \
    && pass "finalize's video is byte-equal to a local render's" || fail "the chain's video differs"
[[ ! -d $out5/frames ]] && pass "frames: false: no frame left" || fail "frames left: $(ls "$out5/frames" | head -3)"
/usr/bin/python3 - "$out5/report.json" <<'PY' && pass "report.json lists the video" || fail "video report"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["status"] == "ok", r
assert r["files"] == ["video.webm", "report.json"], r["files"]
v = r["videos"][0]
assert v["codec"] == "vp9" and v["frames"] == 8 and v["frame_rate"] == "8/1", v
PY
"$bin" status "$out5" | grep -q "frames: 8 of 8 present" && pass "status: the video holds every frame" \
    || { fail "status of the video chain"; "$bin" status "$out5"; }
"$bin" submit --resume "$out5" | grep -q "nothing missing" && pass "resume: nothing missing" \
    || fail "resume of a finished video chain"

echo "slurm tests: $failures failure(s)"
[[ $failures -eq 0 ]]
