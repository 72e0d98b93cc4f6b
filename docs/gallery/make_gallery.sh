#!/usr/bin/env bash
# Renders docs/gallery/: every builtin appearance on the same lines (the tornado, automatic
# seeding, trace volume 128^3) and the default camera that frames them, unlit with the defaults
# and lit, one spec per picture beside it, so what the gallery shows is what the spec gives.
# Usage:
#   docs/gallery/make_gallery.sh [path/to/tracevol]   (default build/tracevol)
# The lines are seeded once (the cache) and reused by every picture.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
tracevol=${1:-$here/../../build/tracevol}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for appearance in strips lines noise arrows bands particles solid; do
    for variant in default lit; do
        name=${appearance}_${variant}
        lighting=""
        [[ $variant == lit ]] && lighting=', "lighting": true'
        cat >"$here/$name.json" <<SPEC
{
  "version": 1,
  "field": "builtin:tornado",
  "volumes": {"trace": 128},
  "views": [{"appearance": "$appearance"$lighting}],
  "output": {"width": 320, "height": 240}
}
SPEC
        "$tracevol" render "$here/$name.json" --quiet --cache-dir "$work/cache" --out "$work/$name"
        cp "$work/$name/frames/frame_0000.png" "$here/$name.png"
    done
done
echo "make_gallery: wrote $(ls "$here"/*.png | wc -l) pictures to $here"
