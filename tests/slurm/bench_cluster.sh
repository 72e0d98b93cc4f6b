#!/usr/bin/env bash
# The chain's cost on a one-node Slurm cluster (cluster.sh), as root: a 48-frame animation
# (docs/examples/animation_l_offset_orbit.json at WIDTHxHEIGHT) rendered once locally and
# submitted with 1, 2 and 4 tasks; wall time, overhead against the local render, prepare's
# time. Prints a table and writes bench_cluster.csv in the current folder.
# Usage: bench_cluster.sh TRACEVOL REPO_ROOT [WIDTH HEIGHT]
set -uo pipefail
bin=$(realpath "${1:?usage: bench_cluster.sh TRACEVOL REPO_ROOT [WIDTH HEIGHT]}")
root=$(realpath "${2:?}")
w=${3:-320} h=${4:-240}
here=$(cd "$(dirname "$0")" && pwd)
[[ $(id -u) -eq 0 ]] || { echo "bench_cluster: needs root (it starts slurmctld and slurmd)"; exit 2; }
source "$here/cluster.sh"
work=$(mktemp -d /tmp/tracevol-bench.XXXXXX)
trap 'stop_cluster "$work/cluster"; rm -rf "$work"' EXIT
start_cluster "$work/cluster" || exit 1
/usr/bin/python3 - "$root/docs/examples/animation_l_offset_orbit.json" "$work/spec.json" "$w" "$h" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
j["output"]["width"], j["output"]["height"] = int(sys.argv[3]), int(sys.argv[4])
j["animation"]["frames"] = 48
json.dump(j, open(sys.argv[2], "w"), indent=2)
PY
now() { date +%s.%N; }
t0=$(now); "$bin" render "$work/spec.json" --quiet --no-cache --out "$work/local" 2>/dev/null || exit 1
local_s=$(echo "$(now) - $t0" | bc)
echo "machine: $(nproc) cores, $(awk '/model name/ {$1=$2=$3=""; print; exit}' /proc/cpuinfo | sed 's/^ *//'), $(awk '/MemTotal/ {print int($2/1048576)}' /proc/meminfo) GiB; GL: $(/usr/bin/python3 -c 'import json,sys; g=json.load(open(sys.argv[1]))["gl"]; print(g["backend"], g["renderer"])' "$work/local/report.json")"
echo "input: animation_l_offset_orbit.json, 48 frames at ${w}x${h}, one-node Slurm (slurm-wlm $(sinfo -V | awk '{print $2}'))"
echo "local render (no cache): $local_s s"
echo "tasks,chain_wall_s,overhead_s,prepare_s,frames_task_s_sum,finalize_s" >bench_cluster.csv
printf '%-6s %12s %12s %10s %16s %11s\n' tasks "chain wall s" "overhead s" "prepare s" "frames tasks s" "finalize s"
for n in 1 2 4; do
    t0=$(now)
    "$bin" submit "$work/spec.json" --to slurm --out "$work/out$n" --tasks "$n" --wait 2>/dev/null >/dev/null || { echo "chain $n failed"; exit 1; }
    wall=$(echo "$(now) - $t0" | bc)
    for f in "$work"/local/frames/*.png; do cmp -s "$f" "$work/out$n/frames/$(basename "$f")" || { echo "frames differ"; exit 1; }; done
    read -r prep fsum fin < <(/usr/bin/python3 -c '
import json, sys
c = json.load(open(sys.argv[1]))["cluster"]
print("%.2f %.2f %.2f" % (c["prepare"]["seconds"], sum(t["seconds"] for t in c["tasks"]), c["finalize"]["seconds"]))' "$work/out$n/report.json")
    over=$(echo "$wall - $local_s" | bc)
    printf '%-6s %12.2f %12.2f %10s %16s %11s\n' "$n" "$wall" "$over" "$prep" "$fsum" "$fin"
    echo "$n,$wall,$over,$prep,$fsum,$fin" >>bench_cluster.csv
done
