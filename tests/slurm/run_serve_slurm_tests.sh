#!/usr/bin/env bash
# The `slurm` CTest label, part 2: `tracevol serve --executor slurm` on a one-node cluster
# (cluster.sh), over HTTP with curl.
#  0. without sbatch on PATH the server refuses to start, saying so;
#  1. round trip: a job submitted over HTTP runs as a Slurm chain; its frames, downloaded,
#     are byte-equal to a local `tracevol render`; the chain's ids are in the job store and the
#     Slurm jobs carry the job id and the user's name in their comment;
#  2. DELETE of a job whose chain waits in the queue cancels every job of the chain;
#  3. SIGTERM while the chain waits, a new server follows it to the end (no second chain);
#  4. kill -9 right after submission, the ids wiped from the store and chain.json (as a crash
#     between sbatch and the store's write would leave them), Slurm finishes the chain while
#     no server runs; the next start finds the chain by its jobs' names: succeeded, outputs
#     served, and still one chain;
#  5. an upload that fails to read in the chain's prepare task: the job's error is the one a
#     local run gives (bad_field, the client's file name and byte, no server path).
# Usage: run_serve_slurm_tests.sh TRACEVOL REPO_ROOT. Exit 77 (skipped) when not root or
# without slurm-wlm outside CI. The cluster and the servers are stopped at exit, whatever failed.
set -uo pipefail
bin=${1:?usage: run_serve_slurm_tests.sh TRACEVOL REPO_ROOT}
root=${2:?usage: run_serve_slurm_tests.sh TRACEVOL REPO_ROOT}
here=$(cd "$(dirname "$0")" && pwd)

# shellcheck source=cluster.sh
source "$here/cluster.sh"
require_cluster_tools "$root"  # exits 77 (skipped) when not root or without Slurm outside CI
work=$(mktemp -d /tmp/tracevol-serve-slurm.XXXXXX)
server_pid=
stop_server() {  # SIGNAL (default TERM)
    [[ -n $server_pid ]] || return 0
    kill "-${1:-TERM}" "$server_pid" 2>/dev/null
    wait "$server_pid" 2>/dev/null
    server_pid=
}
trap 'stop_server; stop_cluster "$work/cluster"; rm -rf "$work"' EXIT
start_cluster "$work/cluster" || { echo "FAIL: the cluster did not start"; exit 1; }

failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
pass() { echo "ok: $*"; }
py() { /usr/bin/python3 "$@"; }

data="$work/data dir"  # a space in the server's folder: every path the chain quotes
token=alice-token-0123456789abcdef
printf 'alice %s\n' "$token" >"$work/tokens"
chmod 600 "$work/tokens"
start_server() {
    rm -f "$work/port"
    "$bin" serve --executor slurm --data-dir "$data" --port 0 --port-file "$work/port" \
        --token-file "$work/tokens" --slurm-tasks 2 --slurm-poll 0.2 "${extra[@]}" \
        >/dev/null 2>>"$work/server.log" &
    server_pid=$!
    local i
    for i in $(seq 100); do
        [[ -s $work/port ]] && { port=$(cat "$work/port"); return 0; }
        sleep 0.1
    done
    echo "server did not start:"; tail -5 "$work/server.log"
    return 1
}
api() {  # METHOD PATH [curl args...]: the body on stdout
    local m=$1 p=$2
    shift 2
    curl -sS -X "$m" -H "Authorization: Bearer $token" "$@" "http://127.0.0.1:$port$p"
}
field_of() { py -c 'import json,sys; print(json.load(sys.stdin).get(sys.argv[1]) or "")' "$1"; }
wait_state() {  # ID STATE [SECONDS]
    local i s
    for i in $(seq $((${3:-60} * 5))); do
        s=$(api GET "/v1/jobs/$1" | field_of state)
        [[ $s == "$2" ]] && return 0
        case $s in succeeded | failed | cancelled) break ;; esac
        sleep 0.2
    done
    echo "  job $1 is '$s', expected $2: $(api GET "/v1/jobs/$1")"
    return 1
}
slurm_of() {  # ID: the job store's slurm_json
    py - "$data/jobs.sqlite" "$1" <<'PY'
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
print(db.execute("SELECT slurm_json FROM jobs WHERE id = ?", (sys.argv[2],)).fetchone()[0])
PY
}
wait_ids_stored() {  # ID
    local i
    for i in $(seq 300); do
        slurm_of "$1" 2>/dev/null | grep -q '"finalize"' && return 0
        sleep 0.1
    done
    return 1
}
chain_of() { echo "tv-${1:0:8}"; }
chain_names() { local c; c=$(chain_of "$1"); echo "tracevol-$c-prepare,tracevol-$c-frames,tracevol-$c-finalize"; }
chain_active() { [[ -n $(squeue -h -t pending,running,completing -n "$(chain_names "$1")" 2>/dev/null) ]]; }
# Takes every CPU of the node, so that a chain submitted now waits in the queue.
block_node() { sbatch --parsable --job-name=blocker -c "$(nproc)" --output=/dev/null --wrap 'sleep 120'; }
wait_running() {  # SLURM_ID
    local i
    for i in $(seq 100); do
        [[ $(squeue -h -j "$1" -o %T 2>/dev/null) == RUNNING ]] && return 0
        sleep 0.1
    done
    return 1
}
submit_job() { api POST /v1/jobs -H 'Content-Type: application/json' --data-binary @"$work/spec.json" | field_of id; }
same_frames() {  # ID: every frame, downloaded, byte-equal to the local render's
    local n i name
    n=$(api GET "/v1/jobs/$1/frames" | py -c 'import json,sys; print(len(json.load(sys.stdin)["frames"]))')
    [[ $n -eq 6 ]] || { echo "  $n frames listed, expected 6"; return 1; }
    for i in $(seq 0 5); do
        name=$(printf 'frame_%04d.png' "$i")
        api GET "/v1/jobs/$1/frames/$i" -o "$work/got.png"
        cmp -s "$work/got.png" "$work/local/frames/$name" || { echo "  differs: $name"; return 1; }
    done
}

py - "$root/docs/examples/animation_l_offset_orbit.json" "$work/spec.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["output"]["width"], j["output"]["height"] = 64, 48
j["animation"]["frames"] = 6
j["volumes"] = {"coherence": 16, "trace": 24}
j["field"] = "builtin:tornado:16"
json.dump(j, open(sys.argv[2], "w"), indent=2)
PY
"$bin" render "$work/spec.json" --quiet --no-cache --out "$work/local" || fail "local render"

# ---- 0. no sbatch: refused at start ------------------------------------------------------------
PATH=/nonexistent "$bin" serve --executor slurm --data-dir "$work/nosbatch" --port 0 \
    >"$work/nosbatch.txt" 2>&1
rc=$?
[[ $rc -ne 0 ]] && grep -q "sbatch is not on PATH" "$work/nosbatch.txt" \
    && pass "without sbatch: refused at start ($rc), saying so" \
    || { fail "without sbatch: exit $rc"; cat "$work/nosbatch.txt"; }
"$bin" serve --slurm-tasks 2 --data-dir "$work/nosbatch" --port 0 >"$work/local-flag.txt" 2>&1
grep -q "only with --executor slurm" "$work/local-flag.txt" && pass "a --slurm-* flag without --executor slurm is refused" \
    || { fail "--slurm-tasks with the local executor"; cat "$work/local-flag.txt"; }

# A server whose --sbatch-arg sbatch refuses: the job fails with the refusal.
extra=(--sbatch-arg=--no-such-sbatch-option)
start_server || { fail "server start"; exit 1; }
id0=$(submit_job)
wait_state "$id0" failed 30 && api GET "/v1/jobs/$id0" | grep -q '"slurm_refused"' \
    && pass "an sbatch refusal fails the job (slurm_refused)" || fail "sbatch refusal"
api GET "/v1/jobs/$id0" | grep -q "$data" && fail "the error shows a server path: $(api GET "/v1/jobs/$id0")"
stop_server
extra=()
start_server || { fail "server start"; exit 1; }

# ---- 1. round trip ---------------------------------------------------------------------------
t0=$(date +%s.%N)
id1=$(submit_job)
[[ -n $id1 ]] || fail "submission: no id"
if wait_state "$id1" succeeded 90; then
    pass "round trip: succeeded ($(echo "$(date +%s.%N) - $t0" | bc) s)"
else
    fail "round trip"
    tail -20 "$work/server.log"; tail -5 "$data/jobs/$id1/out/.tracevol/logs/"* 2>/dev/null
fi
same_frames "$id1" && pass "frames over HTTP byte-equal to a local render" || fail "frames differ"
api GET "/v1/jobs/$id1/artifacts/report.json" | py -c '
import json, sys
r = json.load(sys.stdin)
assert r["status"] == "ok" and r["cluster"]["scheduler"] == "slurm", r.get("status")
assert len(r["cluster"]["tasks"]) == 2, r["cluster"]["tasks"]
' && pass "report.json served, merging 2 tasks" || fail "report.json"
api GET "/v1/jobs/$id1" | grep -q "$data" && fail "job status shows a server path"
slurm_of "$id1" | py -c '
import json, sys
s = json.load(sys.stdin)
assert s["chain"] == "tv-" + sys.argv[1][:8] and all(s["jobs"][k].isdigit() for k in ("prepare", "frames", "finalize")), s
' "$id1" && pass "the store holds the chain's Slurm ids" || fail "store: $(slurm_of "$id1")"
comment=$(squeue -h -t all -n "tracevol-$(chain_of "$id1")-prepare" -o '%k')
[[ $comment == "tracevol:$(chain_of "$id1") job=$id1 user=alice" ]] \
    && pass "the Slurm jobs' comment names the job and the user" || fail "comment: '$comment'"

# ---- 2. DELETE cancels the whole chain -----------------------------------------------------------
blocker=$(block_node)
wait_running "$blocker" || fail "blocker did not start"
id2=$(submit_job)
wait_ids_stored "$id2" || fail "cancel: the chain's ids were not stored"
chain_active "$id2" || fail "cancel: the chain is not in the queue"
code=$(api DELETE "/v1/jobs/$id2" -o /dev/null -w '%{http_code}')
[[ $code == 202 ]] && pass "DELETE of a job in Slurm: 202" || fail "DELETE: $code"
wait_state "$id2" cancelled 20 && pass "cancelled" || fail "not cancelled"
sleep 0.5
chain_active "$id2" && fail "jobs of the cancelled chain left: $(squeue -h -n "$(chain_names "$id2")")" \
    || pass "no job of the cancelled chain left in the queue"

# ---- 3. SIGTERM while the chain waits: the next server follows it ----------------------------------
id3=$(submit_job)
wait_ids_stored "$id3" || fail "restart: ids not stored"
ids3=$(slurm_of "$id3")
stop_server TERM
chain_active "$id3" && pass "the chain outlives the server" || fail "the server's stop ended the chain"
start_server || fail "restart"
scancel "$blocker"
wait_state "$id3" succeeded 90 && pass "after a restart: followed to succeeded" || fail "restart: not succeeded"
[[ $(slurm_of "$id3") == "$ids3" ]] && pass "no second chain submitted" || fail "ids changed: $ids3 -> $(slurm_of "$id3")"
same_frames "$id3" && pass "restart: frames byte-equal" || fail "restart: frames differ"

# ---- 4. a crash right after sbatch; Slurm finishes while no server runs ---------------------------
blocker=$(block_node)
wait_running "$blocker" || fail "blocker 2 did not start"
id4=$(submit_job)
wait_ids_stored "$id4" || fail "crash: ids not stored"
stop_server KILL
# As a crash between sbatch's answer and the store's write leaves it: the chain id, no job ids.
py - "$data/jobs.sqlite" "$id4" "$data/jobs/$id4/out/.tracevol/chain.json" <<'PY'
import json, sqlite3, sys
db = sqlite3.connect(sys.argv[1])
s = json.loads(db.execute("SELECT slurm_json FROM jobs WHERE id = ?", (sys.argv[2],)).fetchone()[0])
del s["jobs"]
db.execute("UPDATE jobs SET slurm_json = ? WHERE id = ?", (json.dumps(s), sys.argv[2]))
db.commit()
c = json.load(open(sys.argv[3]))
c["submissions"][0]["jobs"] = {}
json.dump(c, open(sys.argv[3], "w"))
PY
scancel "$blocker"
for i in $(seq 300); do chain_active "$id4" || break; sleep 0.2; done
chain_active "$id4" && fail "crash: the chain did not end"
start_server || fail "restart after kill -9"
wait_state "$id4" succeeded 30 && pass "finished while the server was down: succeeded at the next start" \
    || { fail "crash: not succeeded"; tail -5 "$work/server.log"; }
n=$(squeue -h -t all -n "tracevol-$(chain_of "$id4")-prepare" | wc -l)
[[ $n -eq 1 ]] && pass "found by the jobs' names: one chain, not submitted again" || fail "$n prepare jobs"
same_frames "$id4" && pass "crash: outputs served, byte-equal" || fail "crash: frames differ"

# ---- 5. a field that fails in the chain: the local executor's error ---------------------------
# The upload reads at submission (as on any server), then is cut short in the job's folder
# while the chain waits: prepare fails reading it on the compute node. The job's error must be
# the one a server gives for those bytes (a local run gives it, and so does the submission
# check, both through the same reader): bad_field, the client's file name and the byte, no path.
vtk=$root/tests/data/vtk/legacy_binary_v42.vtk
head -c 600 "$vtk" >"$work/cut.vtk"
expected=$(api POST /v1/jobs -F "spec=@$work/spec.json;type=application/json" \
    -F "field=@$work/cut.vtk;filename=flow.vtk")
blocker=$(block_node)
wait_running "$blocker" || fail "blocker 3 did not start"
id5=$(api POST /v1/jobs -F "spec=@$work/spec.json;type=application/json" \
    -F "field=@$vtk;filename=flow.vtk" | field_of id)
wait_ids_stored "$id5" || fail "bad field: ids not stored"
upload=$(ls "$data/jobs/$id5"/field.* 2>/dev/null | head -1)
[[ -f $upload ]] && cp "$work/cut.vtk" "$upload" || fail "bad field: no upload in the job's folder"
scancel "$blocker"
wait_state "$id5" failed 60 || fail "bad field: the job did not fail"
got=$(api GET "/v1/jobs/$id5")
py - "$expected" "$got" <<'PY' && pass "a field failing in the chain: the error a local run gives" \
    || fail "bad field in the chain: $got (expected the error of $expected)"
import json, sys
want, job = json.loads(sys.argv[1]), json.loads(sys.argv[2])
assert want["error"] == "bad_field" and want["detail"].startswith("flow.vtk:byte 600: "), want
assert job["state"] == "failed", job
assert job["error"] == want, (job["error"], want)
PY
grep -q "$data" <<<"$got" && fail "bad field: the job shows a server path: $got"
stop_server

echo "serve --executor slurm tests: $failures failure(s)"
[[ $failures -eq 0 ]]
