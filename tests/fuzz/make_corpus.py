#!/usr/bin/env python3
"""Writes the seed corpora of tests/fuzz/corpus/NAME/: the reader fixtures of tests/data and the
example specs of docs/examples, plus small hand-made inputs for what those lack (tiny grids,
detached NRRD data, textures, seed lists). Overwrites only the seed_* files it writes; the
regression inputs of findings (other names) stay. Usage: tests/fuzz/make_corpus.py"""
import gzip
import pathlib
import shutil
import struct

here = pathlib.Path(__file__).resolve().parent
root = here.parent.parent
corpus = here / "corpus"


def put(target, name, data):
    d = corpus / target
    d.mkdir(parents=True, exist_ok=True)
    (d / ("seed_" + name)).write_bytes(data if isinstance(data, bytes) else data.encode())


def copy(target, files):
    for f in files:
        put(target, f.name, f.read_bytes())


vtk = root / "tests/data/vtk"
nrrd = root / "tests/data/nrrd"

# VTK legacy STRUCTURED_POINTS: every fixture, and a 1x1x1 grid.
copy("vtk_legacy", sorted(vtk.glob("legacy_*.vtk")))
put("vtk_legacy", "tiny_ascii.vtk",
    "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 1 1 1\n"
    "SPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 1\nVECTORS v float\n1 2 3\n")
put("vtk_legacy", "tiny_unstructured.vtk",
    "# vtk DataFile Version 5.1\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 float\n"
    "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\nCELLS 3 8\nOFFSETS vtktypeint64\n0 4 8\n"
    "CONNECTIVITY vtktypeint64\n0 1 2 3 1 2 3 4\nCELL_TYPES 2\n10 10\n"
    "CELL_DATA 2\nVECTORS v float\n1 0 0 0 1 0\n")
put("vtk_legacy", "tiny_structured.vtk",
    b"# vtk DataFile Version 4.2\nt\nBINARY\nDATASET STRUCTURED_GRID\nDIMENSIONS 2 2 1\n"
    b"POINTS 4 float\n" + struct.pack(">12f", 0, 0, 0, 1, 0, 0, 0, 1, 0, 1.2, 1, 0) +
    b"\nPOINT_DATA 4\nVECTORS v float\n" + struct.pack(">12f", *range(12)) + b"\n")
put("vtk_legacy", "tiny_binary.vtk",
    b"# vtk DataFile Version 4.2\nt\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 1 1\n"
    b"SPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 2\nVECTORS v double\n" +
    struct.pack(">6d", 1, 0, 0, float("nan"), 1, 0) + b"\n")

# VTK XML ImageData: the fixtures (every encoding, compression and header type).
copy("vti", sorted(vtk.glob("vti_*.vti")))
# StructuredGrid and UnstructuredGrid (read_vti reads them too): ascii, inline base64 and
# zlib-compressed appended data, cell data and a mask, a flat slice of quads.
solver = vtk.parent / "solver"
copy("vti", [solver / n for n in ("slice_2d.vts", "burgers_ogrid.vts", "burgers_cells.vtu")])
# Multiblock and parallel summaries: the fixtures (their pieces are absent beside the input, so
# the reader stops at the first; the escapes are refused before), and one naming itself.
copy("vtk_collection", [solver / n for n in ("burgers_split.pvtu", "burgers_blocks.vtm",
                                             "burgers_split.pvti")])
put("vtk_collection", "escape.vtm",
    '<?xml version="1.0"?>\n<VTKFile type="vtkMultiBlockDataSet"><vtkMultiBlockDataSet>'
    '<DataSet file="../x.vtu"/><Block><DataSet file="/etc/passwd"/></Block>'
    '</vtkMultiBlockDataSet></VTKFile>\n')
put("vtk_collection", "self.pvtu",
    '<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid"><PUnstructuredGrid>'
    '<Piece Source="input.vtm"/></PUnstructuredGrid></VTKFile>\n')
put("vti", "tiny_tet.vtu",
    '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0">\n'
    '<UnstructuredGrid><Piece NumberOfPoints="4" NumberOfCells="1">\n'
    '<PointData><DataArray type="Float32" Name="v" NumberOfComponents="3" format="ascii">'
    '0 0 0 1 0 0 0 1 0 0 0 1</DataArray></PointData>\n'
    '<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">'
    '0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>\n<Cells>'
    '<DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3</DataArray>'
    '<DataArray type="Int32" Name="offsets" format="ascii">4</DataArray>'
    '<DataArray type="UInt8" Name="types" format="ascii">10</DataArray></Cells>\n'
    '</Piece></UnstructuredGrid></VTKFile>\n')

# A flat mesh of a convex polygon and a triangle strip (split into triangles), and a rotated
# 2-D slice (read as a flat mesh of quads).
put("vti", "flat_polygons.vtu",
    '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0">\n'
    '<UnstructuredGrid><Piece NumberOfPoints="10" NumberOfCells="2">\n'
    '<PointData><DataArray type="Float32" Name="v" NumberOfComponents="2" format="ascii">'
    '0 0 1 0 2 0 2 1 1 1 0 1 3 0 4 0 3 1 4 1</DataArray></PointData>\n'
    '<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">'
    '0 0 0 1 0 0 2 0 0 2 1 0 1 1 0 0 1 0 3 0 0 4 0 0 3 1 0 4 1 0</DataArray></Points>\n<Cells>'
    '<DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3 4 5 2 3 6 8 7 9'
    '</DataArray><DataArray type="Int32" Name="offsets" format="ascii">6 12</DataArray>'
    '<DataArray type="UInt8" Name="types" format="ascii">7 6</DataArray></Cells>\n'
    '</Piece></UnstructuredGrid></VTKFile>\n')
put("vti", "rotated_slice.vti",
    '<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0">\n'
    '<ImageData WholeExtent="0 2 0 1 0 0" Origin="0 0 0.5" Spacing="1 1 1" '
    'Direction="0.8 -0.6 0 0.6 0.8 0 0 0 1"><Piece Extent="0 2 0 1 0 0">\n'
    '<PointData><DataArray type="Float32" Name="v" NumberOfComponents="3" format="ascii">'
    '1 0 0 1 1 0 0 1 0 -1 0 0 0 -1 0 1 1 1</DataArray></PointData>\n'
    '</Piece></ImageData></VTKFile>\n')

# NRRD fields: the attached fixtures; the detached ones rewritten to name themselves as their
# data file (the fuzz target's input is always input.nrrd), with the data after the header.
copy("nrrd", [f for f in sorted(nrrd.glob("*.nrrd"))])
for header, data in [("detached.nhdr", "detached.raw"), ("detached_gz.nhdr", "detached_gz.raw.gz")]:
    text = (nrrd / header).read_text()
    lines = text.splitlines()
    # The header's lines, one more for "line skip", and the blank line that ends the header.
    text = "\n".join(l if not l.startswith("data file:") else
                     "line skip: %d\ndata file: input.nrrd" % (len(lines) + 2) for l in lines)
    put("nrrd", header.replace(".nhdr", "_self.nrrd"),
        text.encode() + b"\n\n" + (nrrd / data).read_bytes())
put("nrrd", "byteskip_tail_self.nrrd",
    (nrrd / "byteskip_tail.nhdr").read_text().replace("data file: tail_data.bin",
                                                      "data file: input.nrrd").encode() +
    b"\n" + (nrrd / "tail_data.bin").read_bytes())

# OSU .vec: 3 x int32 dimensions, then float32 triplets.
put("osu_vec", "2x2x2.vec", struct.pack("<3i", 2, 2, 2) + struct.pack("<24f", *range(24)))
put("osu_vec", "1x1x1.vec", struct.pack("<3i", 1, 1, 1) + struct.pack("<3f", 0, 0, 1))
put("osu_vec", "big_endian.vec", struct.pack(">3i", 1, 2, 1) + struct.pack(">6f", *range(6)))

# Raw: 8 layout bytes (tests/fuzz/fuzz_raw.cpp), then the file.
put("raw", "f32_2x1x1", bytes([1, 0, 0, 0, 0, 0, 0, 16]) + struct.pack("<6f", *range(6)))
put("raw", "f64_be_1x2x1_header", bytes([0, 1, 0, 3, 4, 255, 2, 8]) + b"HDR!" +
    struct.pack(">6d", *range(6)))

# POLYDATA lines: the fixtures and the example lines file, cut to its first lines.
copy("vtk_polydata", sorted(vtk.glob("polydata_*.vtk")))
put("vtk_polydata", "one_line.vtk",
    "# vtk DataFile Version 4.2\nlines\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n"
    "0 0 0 1 0 0 1 1 0\nLINES 1 4\n3 0 1 2\nPOINT_DATA 3\nFIELD FieldData 1\n"
    "arc_length 1 3 float\n0 1 2\n")

# NRRD appearance textures: RGBA, RGB and gray, uchar and float, raw, gzip and ascii.
def texture(sizes, type_, encoding, payload, extra=""):
    head = "NRRD0004\ntype: %s\ndimension: %d\nsizes: %s\nencoding: %s\n%s" % (
        type_, len(sizes), " ".join(map(str, sizes)), encoding, extra)
    return head.encode() + b"\n" + payload


put("appearance_nrrd", "rgba_uchar.nrrd", texture([4, 2, 2, 2], "uchar", "raw", bytes(range(32))))
put("appearance_nrrd", "rgb_uchar_gzip.nrrd",
    texture([3, 2, 1, 2], "uchar", "gzip", gzip.compress(bytes(range(12)), mtime=0)))
put("appearance_nrrd", "gray_float.nrrd",
    texture([2, 2, 1], "float", "raw", struct.pack("<4f", 0, 0.25, 0.5, 1), "endian: little\n"))
put("appearance_nrrd", "gray4d_ascii.nrrd",
    texture([1, 2, 1, 1], "double", "ascii", b"0.5 1\n"))

# Render specs: the documented examples.
copy("render_spec", sorted((root / "docs/examples").glob("*.json")))

# Seed files.
put("seed_file", "points.txt", "# x y z\n0.5 0.5 0.1\n0.3,0.5,0.5\n\n1e-3\t2 3  # comment\n")
put("seed_file", "crlf.txt", "1 2 3\r\n4 5 6\r\n")
