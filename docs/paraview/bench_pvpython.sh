#!/usr/bin/env bash
# Times one picture of the tornado both ways, whole processes (issue 12): tracevol running
# tornado64_job.json (builtin:tornado:64, automatic seeding to cos 40 degrees, trace volume
# 128^3, one lit 640x480 PNG; `render --no-cache --quiet`) against pvpython running
# streamtracer_bench.py (the same 64^3 field read from a legacy VTK file, StreamTracer from 100
# seeds of its own, 16-sided tubes, one lit 640x480 PNG through the same camera). One untimed
# run of each first (page cache, Mesa's shader caches), then N runs of each, alternating; prints
# min and median wall seconds per side and their ratio tracevol / ParaView, with the machine,
# load average before and after, ParaView's and Mesa's versions.
# Usage:
#   docs/paraview/bench_pvpython.sh [-n N] [--keep DIR] [path/to/tracevol]
#     -n N        timed runs per side (default 5)
#     --keep DIR  copy the last run's two PNGs, the field file and the logs to DIR
#     tracevol    default build/tracevol
# ParaView: Debian's `paraview python3-paraview` (pvpython), and `xvfb` without a display.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
runs=5 keep='' tracevol=$here/../../build/tracevol
while (($#)); do
    case $1 in
        -n) runs=${2:?-n needs a count}; shift 2 ;;
        --keep) keep=${2:?--keep needs a folder}; shift 2 ;;
        -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
        -*) echo "bench_pvpython: unknown option $1" >&2; exit 2 ;;
        *) tracevol=$1; shift ;;
    esac
done
[[ $runs =~ ^[1-9][0-9]*$ ]] || { echo "bench_pvpython: -n: '$runs' is not a positive count" >&2; exit 2; }
[[ -x $tracevol ]] || { echo "bench_pvpython: $tracevol is not an executable" >&2; exit 2; }
pvpython=$(command -v pvpython || true)
[[ -n $pvpython ]] || { echo "bench_pvpython: pvpython not found (apt-get install paraview python3-paraview)" >&2; exit 2; }
spec=$here/tornado64_job.json
work=$(mktemp -d)
trap '[[ -n ${xvfb_pid:-} ]] && kill "$xvfb_pid" 2>/dev/null; rm -rf "$work"' EXIT

# The resolved spec: the field, and the view as streamtracer_bench.py needs it.
"$tracevol" validate "$spec" >"$work/resolved.json" 2>/dev/null
field=$(python3 - "$work/resolved.json" "$work/view.json" <<'PY'
import json, sys
spec = json.load(open(sys.argv[1]))
view = spec["views"][0]
out = {k: view[k] for k in ("camera", "thickness", "background")}
out["size"] = [spec["output"]["width"], spec["output"]["height"]]
json.dump(out, open(sys.argv[2], "w"))
print(spec["field"]["source"])
PY
)

# The field as a file ParaView reads: tracevol samples it at every grid point (`trace` from
# one seed per point with a length budget of ~0, so each line is its seed and its velocity),
# written as legacy STRUCTURED_POINTS with the grid of `info`; `info` of that file must give
# the built-in field's speed range.
"$tracevol" info "$field" --json >"$work/info.json"
python3 - "$work/info.json" "$work/seeds.txt" <<'PY'
import json, sys
info = json.load(open(sys.argv[1]))
(nx, ny, nz), o, h = info["dims"], info["origin"], info["spacing"]
with open(sys.argv[2], "w") as f:
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                f.write(f"{o[0] + i * h[0]!r} {o[1] + j * h[1]!r} {o[2] + k * h[2]!r}\n")
PY
"$tracevol" trace --field "$field" --seeds "$work/seeds.txt" --direction forward --max-steps 1 \
    --max-length 1e-12 --no-up --ascii --out "$work/samples.vtk" >"$work/trace.log" 2>&1 ||
    { cat "$work/trace.log" >&2; exit 1; }
python3 - "$work/info.json" "$work/seeds.txt" "$work/samples.vtk" "$work/field.vtk" <<'PY'
import array, json, sys
info = json.load(open(sys.argv[1]))
dims, o, h = info["dims"], info["origin"], info["spacing"]
n = dims[0] * dims[1] * dims[2]
seeds = [float(t) for t in open(sys.argv[2]).read().split()]
lines = open(sys.argv[3]).read().split("\n")

def floats_after(header):
    start = next(i for i, line in enumerate(lines) if line.startswith(header)) + 1
    values = []
    for line in lines[start:]:
        if len(values) >= 3 * n:
            break
        values.extend(float(t) for t in line.split())
    return values

if next(line for line in lines if line.startswith("POINTS")).split()[1] != str(n):
    sys.exit(f"bench_pvpython: {sys.argv[3]}: not one point per grid point")
points = floats_after("POINTS")
if max(abs(p - s) for p, s in zip(points, seeds)) > 1e-6:
    sys.exit(f"bench_pvpython: {sys.argv[3]}: points are not the grid points in order")
velocity = array.array("f", floats_after("VECTORS velocity"))
if len(velocity) != 3 * n:
    sys.exit(f"bench_pvpython: {sys.argv[3]}: {len(velocity)} velocity values, not {3 * n}")
if sys.byteorder == "little":
    velocity.byteswap()  # legacy VTK binary is big-endian
with open(sys.argv[4], "wb") as f:
    f.write(b"# vtk DataFile Version 3.0\n"
            + f"{info['field']} sampled by tracevol\nBINARY\nDATASET STRUCTURED_POINTS\n"
              f"DIMENSIONS {dims[0]} {dims[1]} {dims[2]}\nORIGIN {o[0]!r} {o[1]!r} {o[2]!r}\n"
              f"SPACING {h[0]!r} {h[1]!r} {h[2]!r}\nPOINT_DATA {n}\n"
              "VECTORS velocity float\n".encode())
    f.write(velocity.tobytes())
    f.write(b"\n")
PY
speed() { python3 -c 'import json,sys; s=json.load(sys.stdin)["speed"]; print(s["min"], s["max"])'; }
want=$(speed <"$work/info.json")
got=$("$tracevol" info "$work/field.vtk" --json | speed)
[[ $want == "$got" ]] || { echo "bench_pvpython: field.vtk speed $got, $field $want" >&2; exit 1; }

# pvpython offscreen first (needs a ParaView built with EGL or OSMesa; Debian's is not).
pv=("$pvpython" --force-offscreen-rendering)
pv_run() { "${pv[@]}" "$here/streamtracer_bench.py" "$work/field.vtk" "$work/view.json" "$work/paraview.png" "$@"; }
tv_run() { rm -rf "$work/tv"; "$tracevol" render "$spec" --out "$work/tv" --no-cache --quiet; }
# Debian's ParaView renders through X only: without a display, one Xvfb (display number
# chosen by Xvfb itself, so no race with other X servers) for all the runs, so that no timed
# run pays for an X server's start as a run under `xvfb-run` would.
xvfb_pid='' xvfb=''
start_xvfb() {
    command -v Xvfb >/dev/null || return 1
    Xvfb -displayfd 3 -screen 0 1280x1024x24 -nolisten tcp 3>"$work/display" 2>"$work/xvfb.log" &
    xvfb_pid=$!
    for ((i = 0; i < 100; i++)); do [[ -s $work/display ]] && break; sleep 0.1; done
    [[ -s $work/display ]] || return 1
    DISPLAY=:$(head -1 "$work/display")
    export DISPLAY
    xvfb=", on one Xvfb ($DISPLAY) for all runs"
}
if ! pv_run --report >"$work/pv_report.log" 2>&1; then
    if [[ -n ${DISPLAY:-} ]] || ! start_xvfb; then
        cat "$work/pv_report.log" >&2
        echo "bench_pvpython: pvpython failed (without a display it needs Xvfb: apt-get install xvfb)" >&2
        exit 1
    fi
    echo "bench_pvpython: pvpython --force-offscreen-rendering failed without a display;" \
        "using Xvfb $DISPLAY" >&2
    pv_run --report >"$work/pv_report.log" 2>&1 || { cat "$work/pv_report.log" >&2; exit 1; }
fi
tv_run

load() { cut -d' ' -f1-3 /proc/loadavg; }
load_before=$(load)
: >"$work/times"
for ((r = 1; r <= runs; r++)); do
    t0=$EPOCHREALTIME; tv_run; t1=$EPOCHREALTIME
    pv_run >>"$work/pv.log" 2>&1; t2=$EPOCHREALTIME
    echo "$t0 $t1 $t2" >>"$work/times"
done
load_after=$(load)

mesa=
if command -v eglinfo >/dev/null; then
    mesa=$(eglinfo 2>/dev/null | grep -m1 -o 'Mesa [0-9][0-9.]*' || true)
elif command -v glxinfo >/dev/null && [[ -n ${DISPLAY:-} ]]; then
    mesa=$(glxinfo -B 2>/dev/null | grep -m1 -o 'Mesa [0-9][0-9.]*' || true)
fi
[[ -n $mesa ]] || mesa="$(grep -m1 -o 'Mesa [0-9][0-9.]*' "$work/pv_report.log" || echo unknown) (pvpython's GL version string)"
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')
paraview=$("$pvpython" --version 2>&1 | head -1)
MACHINE="$(nproc) CPUs, $cpu" LOADS="before $load_before, after $load_after" \
VERSIONS="$paraview; $mesa" PV="${pv[*]##*/}$xvfb" \
python3 - "$work/times" "$work/tv/report.json" "$work/pv_report.log" <<'PY'
import json, os, statistics, sys
rows = [[float(t) for t in line.split()] for line in open(sys.argv[1])]
tv = [b - a for a, b, _ in rows]
pv = [c - b for _, b, c in rows]
report = json.load(open(sys.argv[2]))
pv_lines = next((l.split(": ", 1)[1].strip() for l in open(sys.argv[3])
                 if l.startswith("paraview lines")), "?")
stages = ", ".join(f"{s['name']} {s['seconds']:.2f}" for s in report["stages"]
                   if s["seconds"] >= 0.005)
print(f"machine   {os.environ['MACHINE']}")
print(f"load avg  {os.environ['LOADS']}")
print(f"versions  {os.environ['VERSIONS']}; tracevol GL: {report['gl']['renderer']}, "
      f"{report['gl']['version']} ({report['gl']['device']})")
print(f"runs      {len(rows)} per side, alternating, after one untimed run each; "
      f"ParaView as {os.environ['PV']}")
print(f"tracevol  {report['integration']['lines']} lines (automatic seeding), trace volume, "
      f"1 frame; last run's stages {stages}")
print(f"paraview  {pv_lines} from 100 seeds, 16-sided tubes, 1 frame")
print()
print(f"{'side':<10} {'min s':>7} {'median s':>9}   all runs")
for name, t in (("tracevol", tv), ("paraview", pv)):
    print(f"{name:<10} {min(t):7.3f} {statistics.median(t):9.3f}   "
          + " ".join(f"{x:.3f}" for x in t))
print(f"{'ratio':<10} {min(tv) / min(pv):6.2f}x {statistics.median(tv) / statistics.median(pv):8.2f}x"
      "   tracevol / ParaView")
PY
if [[ -n $keep ]]; then
    mkdir -p "$keep"
    cp "$work/tv/frames/frame_0000.png" "$keep/tracevol.png"
    cp "$work/paraview.png" "$work/field.vtk" "$work/pv_report.log" "$work/tv/report.json" "$keep/"
    echo "bench_pvpython: kept tracevol.png, paraview.png, field.vtk, pv_report.log, report.json in $keep"
fi
