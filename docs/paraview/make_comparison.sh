#!/usr/bin/env bash
# Renders docs/paraview/: the same tornado lines and camera drawn by tracevol from 128^3 and
# 256^3 trace volumes (lit solid tubes) and, where ParaView is installed, by ParaView as lit
# 16-sided tubes of the same radius (tubes.py, run by pvpython; under xvfb-run when there is no
# display). What the page shows is what these specs give.
# Usage:
#   docs/paraview/make_comparison.sh [path/to/tracevol]   (default build/tracevol)
# ParaView: Debian's `paraview python3-paraview` (and `xvfb` without a display).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tracevol=${1:-$here/../../build/tracevol}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# One camera for every picture: a close look at the tornado's core and the lines around it.
camera='{"eye": [1.35, -0.75, 0.95], "target": [0.5, 0.5, 0.45], "up": [0, 0, 1], "fov_deg": 32}'
for n in 128 256; do
    cat >"$here/tracevol_$n.json" <<SPEC
{
  "version": 1,
  "field": "builtin:tornado",
  "volumes": {"trace": $n},
  "views": [{"appearance": "solid", "lighting": true, "thickness": 0.01, "halo": false,
             "camera": $camera}],
  "output": {"width": 640, "height": 480, "lines_vtk": true}
}
SPEC
    "$tracevol" render "$here/tracevol_$n.json" --quiet --cache-dir "$work/cache" --out "$work/$n"
    cp "$work/$n/frames/frame_0000.png" "$here/tracevol_$n.png"
done

pvpython=$(command -v pvpython || true)
if [[ -z $pvpython ]]; then
    echo "make_comparison: pvpython not found (apt-get install paraview python3-paraview):" \
        "kept the ParaView picture as it is"
    exit 0
fi
# The view as tubes.py needs it: the resolved spec's camera, thickness and light, and the
# solid appearance's colour (core/appearance/appearance_texture.cpp).
python3 - "$work/128/report.json" "$work/view.json" <<'PY'
import json, sys
report = json.load(open(sys.argv[1]))
view = report["spec"]["views"][0]
out = {k: view[k] for k in ("camera", "thickness", "lighting", "background")}
out["size"] = [report["spec"]["output"]["width"], report["spec"]["output"]["height"]]
out["color"] = [0.45, 0.58, 0.78]
json.dump(out, open(sys.argv[2], "w"))
PY
run=("$pvpython" --force-offscreen-rendering)
[[ -z ${DISPLAY:-} ]] && command -v xvfb-run >/dev/null && run=(xvfb-run -a "$pvpython")
"${run[@]}" "$here/tubes.py" "$work/128/lines.vtk" "$work/view.json" "$here/paraview.png"
echo "make_comparison: wrote tracevol_128.png, tracevol_256.png and paraview.png to $here"
