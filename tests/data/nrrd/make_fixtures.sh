#!/bin/sh
# Regenerates the NRRD fixtures read by core/field/readers/nrrd_reader_test.cpp. Needs teem's
# `unu` (Debian: apt-get install teem-apps, which names it teem-unu) and python3.
# The field: sizes 3 x 5 x 4 x 3 (components first), v(i,j,k) = (i + 10j + 100k, -i, 0.5k),
# spacing (0.5, 0.25, 2), origin (-1, 2, 0.5) except where a fixture says otherwise.
set -eu
cd "$(dirname "$0")"
UNU=${UNU:-$(command -v unu || command -v teem-unu)}

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Raw float32 little-endian samples, x fastest.
python3 - "$tmp/field.f32" <<'PY'
import struct, sys
with open(sys.argv[1], "wb") as f:
    for k in range(3):
        for j in range(4):
            for i in range(5):
                f.write(struct.pack("<3f", i + 10 * j + 100 * k, -i, 0.5 * k))
PY

# Runs a command, showing teem's stderr chatter only when the command fails.
quiet() {
    err=$(mktemp -p "$tmp")
    "$@" 2> "$err" || { cat "$err" >&2; exit 1; }
}

geom() {
    # unu make arguments shared by every spatially placed fixture.
    quiet "$UNU" make -i "$tmp/field.f32" -t float -s 3 5 4 3 -e raw -en little \
        -k 3-vector space space space -spc 3D-right-handed \
        -dirs "none (0.5,0,0) (0,0.25,0) (0,0,2)" -orig "(-1,2,0.5)" "$@"
}

geom -o raw_le.nrrd
geom | quiet "$UNU" save -f nrrd -e raw -en big -o raw_be.nrrd
geom | quiet "$UNU" save -f nrrd -e gzip -o gzip.nrrd
geom | quiet "$UNU" save -f nrrd -e raw -o detached.nhdr              # writes detached.raw
geom | quiet "$UNU" save -f nrrd -e gzip -o detached_gz.nhdr          # writes detached_gz.raw.gz
geom | quiet "$UNU" convert -t double | quiet "$UNU" save -f nrrd -e raw -en big -o double_be.nrrd
geom | quiet "$UNU" save -f nrrd -e ascii -o ascii.nrrd

# The older per-axis form: spacings only, so the origin is (0,0,0).
quiet "$UNU" make -i "$tmp/field.f32" -t float -s 3 5 4 3 -e raw -en little \
    -sp nan 0.5 0.25 2 -k 3-vector domain domain domain -o spacings.nrrd

# Hand-written NRRD0004 header: a comment, a key/value pair, "space directions" and "space
# origin" spelled with spaces, and a line skip plus a byte skip in front of the data.
{
    printf 'NRRD0004\n'
    printf '# hand-written: every optional piece the reader must step over\n'
    printf 'type: float\n'
    printf 'dimension: 4\n'
    printf 'space: right-anterior-superior\n'
    printf 'sizes: 3 5 4 3\n'
    printf 'space directions: none ( 0.5, 0, 0 ) (0,0.25,0) (0, 0, 2)\n'
    printf 'kinds: covariant-vector domain domain domain\n'
    printf 'centers: ??? node node node\n'
    printf 'endian: little\n'
    printf 'encoding: raw\n'
    printf 'space origin: (-1, 2, 0.5)\n'
    printf 'line skip: 1\n'
    printf 'byte skip: 4\n'
    printf 'made by:=make_fixtures.sh\n'
    printf '\n'
    printf 'a line to skip\n'
    printf 'JUNK'
    cat "$tmp/field.f32"
} > handwritten.nrrd

# Detached header with "byte skip: -1": the data is the last bytes of a file that starts with
# an unknown binary header (here 37 bytes of 0xAB).
python3 -c 'import sys; sys.stdout.buffer.write(b"\xab" * 37)' > tail_data.bin
cat "$tmp/field.f32" >> tail_data.bin
cat > byteskip_tail.nhdr <<'NHDR'
NRRD0005
type: float
dimension: 4
sizes: 3 5 4 3
spacings: NaN 0.5 0.25 2
axis mins: NaN -1 2 0.5
endian: little
encoding: raw
byte skip: -1
data file: tail_data.bin
NHDR

for f in *.nrrd *.nhdr; do
    "$UNU" head "$f" > /dev/null 2>&1 || { echo "unu cannot read $f" >&2; exit 1; }
done
# Each fixture must hold exactly the generated values (teem reads it, converts to float32).
for f in raw_le.nrrd raw_be.nrrd gzip.nrrd detached.nhdr detached_gz.nhdr double_be.nrrd \
         ascii.nrrd spacings.nrrd handwritten.nrrd byteskip_tail.nhdr; do
    rm -f "$tmp/check.raw"
    quiet "$UNU" convert -t float -i "$f" -o "$tmp/check.nrrd"
    quiet "$UNU" save -f nrrd -e raw -en little -i "$tmp/check.nrrd" -o "$tmp/check.nhdr"
    cmp -s "$tmp/check.raw" "$tmp/field.f32" || { echo "$f: values differ" >&2; exit 1; }
done
echo "fixtures written: $(du -cb *.nrrd *.nhdr *.raw *.raw.gz *.bin | tail -1 | cut -f1) bytes"
