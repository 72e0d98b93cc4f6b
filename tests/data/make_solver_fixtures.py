#!/usr/bin/env python3
"""Writes tests/data/solver/: one Burgers-like vortex as solver output stores it.

Debian's python3 has no VTK, so the files are written by hand after the VTK file formats
(https://docs.vtk.org/en/latest/design_documents/VTKFileFormats.html) and teem's NRRD format,
in the layouts ParaView's writers use. The same flow on the same points is written once as
plain point ImageData (burgers_points.vti), the reference the readers' tests compare against:

  burgers_points.vti       ImageData, point data (the reference), 13 x 13 x 5 points
  burgers_cells.vti        the flow at the 12 x 12 x 4 cell centres as CellData (a finite-volume
                           solver's output), plus a point scalar that must not be taken as vectors
  burgers_cells.vtk        the same cells as legacy BINARY STRUCTURED_POINTS CELL_DATA
  resampled_mask.vti       ResampleToImage output: zero velocity and vtkValidPointMask 0 outside
                           r = 0.9 (the mesh's extent)
  ghost_points.vtk         legacy ASCII, point vtkGhostType: i == 0 hidden (2), i == 12 duplicate (1)
  ghost_cells.vti          CellData vtkGhostType: cells with ci == 0 hidden (32)
  slice_2d.vti             a 13 x 13 x 1 slice at z = 0.5 with a 2-component (u, v) array
  vector_last.nrrd         the reference as NRRD with the vector axis last (kinds ... vector)
  burgers_rect.vtr         RectilinearGrid (stretched x and y, clustered at the core), point data
  burgers_rect.vtk         the same as legacy BINARY RECTILINEAR_GRID
  burgers_rotated.vti      ImageData turned 30 degrees about z (Direction), the flow sampled at
                           its rotated points (vectors in the world frame)
  burgers_grid.vts         StructuredGrid on the reference's own points (appended raw, UInt64
                           headers): resampled onto 13 x 13 x 5 it must equal the reference
  burgers_grid.vtk         the same as legacy BINARY STRUCTURED_GRID
  burgers_ogrid.vts        StructuredGrid O-grid around the core: r in [0.2, 1] (stretched),
                           24 angles and the seam point repeated, zlib compressed appended data;
                           the hole r < 0.2 and the box's corners r > 1 are outside the mesh
  burgers_ogrid.vtk        the same O-grid as legacy BINARY STRUCTURED_GRID
  burgers_tets.vtu         UnstructuredGrid: the reference's cells split into 6 tetrahedra each
                           (inline base64), point data
  burgers_tets.vtk         the same as legacy ASCII UNSTRUCTURED_GRID (5.1 OFFSETS/CONNECTIVITY)
  burgers_tets42.vtk       the same as legacy BINARY UNSTRUCTURED_GRID in the 4.2 CELLS layout
  linear_mixed.vtu         a linear field v = (x + 2y, 3z - x, 0.5 + y) on hexahedra, voxels,
                           wedges, pyramids and tetrahedra, interior points moved off the grid:
                           every linear cell reproduces it exactly
  burgers_cells.vtu        the reference's cells as hexahedra with the cell data of
                           burgers_cells.vti, a point vtkValidPointMask 0 at i == 0
  slice_2d.vts             the 13 x 13 x 1 slice of slice_2d.vti as a StructuredGrid (quads)
  burgers_split.pvtu       the reference's hexahedra in two pieces (z below and above 0.5),
                           burgers_split_0.vtu and burgers_split_1.vtu, sharing the z = 0.5 points
  burgers_blocks.vtm       a multiblock of burgers_split_0.vtu and, in a nested block, the upper
                           half as a StructuredGrid (burgers_split_1.vts)
  burgers_pieces.vtm       a multiblock of the two .vtu pieces of burgers_split.pvtu
  burgers_split.pvti       the reference as two ImageData pieces split at x = 0
                           (burgers_split_0.vti, burgers_split_1.vti)

Run from anywhere: python3 tests/data/make_solver_fixtures.py
"""
import base64
import math
import os
import struct
import zlib

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "solver")

ALPHA, GAMMA, RC = 0.5, 1.0, 0.6  # axial strain, circulation, core radius
NX, NY, NZ = 13, 13, 5
ORIGIN = (-1.0, -1.0, 0.0)
SPACING = (2.0 / 12, 2.0 / 12, 0.25)


def flow(x, y, z):
    """Burgers vortex: v_r = -alpha r / 2, v_z = alpha z, v_theta = Gamma/(2 pi r)(1 - e^(-r^2/rc^2))."""
    r2 = x * x + y * y
    # v_theta / r, with its limit on the axis
    w = GAMMA / (2 * math.pi * RC * RC) if r2 < 1e-12 else \
        GAMMA / (2 * math.pi * r2) * (1 - math.exp(-r2 / (RC * RC)))
    return (-ALPHA * x / 2 - w * y, -ALPHA * y / 2 + w * x, ALPHA * z)


def point(i, j, k):
    return tuple(ORIGIN[a] + (i, j, k)[a] * SPACING[a] for a in range(3))


def points_grid():
    return [flow(*point(i, j, k)) for k in range(NZ) for j in range(NY) for i in range(NX)]


def cells_grid():
    out = []
    for k in range(NZ - 1):
        for j in range(NY - 1):
            for i in range(NX - 1):
                c = [ORIGIN[a] + ((i, j, k)[a] + 0.5) * SPACING[a] for a in range(3)]
                out.append(flow(*c))
    return out


def fmt(values):
    return " ".join("%.9g" % v for v in values)


def flat(tuples):
    return [v for t in tuples for v in t]


def write(name, data):
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


def data_array(name, type_, comps, values):
    return ('        <DataArray type="%s" Name="%s" NumberOfComponents="%d" format="ascii">\n'
            '          %s\n        </DataArray>\n' % (type_, name, comps, fmt(values)))


def image(dims, origin, spacing, point_data="", cell_data="", point_attrs="", cell_attrs="",
          direction="1 0 0 0 1 0 0 0 1"):
    ext = "0 %d 0 %d 0 %d" % (dims[0] - 1, dims[1] - 1, dims[2] - 1)
    return ('<?xml version="1.0"?>\n'
            '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" '
            'header_type="UInt64">\n'
            '  <ImageData WholeExtent="%s" Origin="%s" Spacing="%s" '
            'Direction="%s">\n'
            '    <Piece Extent="%s">\n'
            '      <PointData%s>\n%s      </PointData>\n'
            '      <CellData%s>\n%s      </CellData>\n'
            '    </Piece>\n  </ImageData>\n</VTKFile>\n'
            % (ext, fmt(origin), fmt(spacing), direction, ext, point_attrs, point_data,
               cell_attrs, cell_data))


def legacy_header(title, binary, dims):
    return ("# vtk DataFile Version 5.1\n%s\n%s\nDATASET STRUCTURED_POINTS\n"
            "DIMENSIONS %d %d %d\nORIGIN %s\nSPACING %s\n"
            % (title, "BINARY" if binary else "ASCII", dims[0], dims[1], dims[2], fmt(ORIGIN),
               fmt(SPACING)))


def be_floats(values):
    return struct.pack(">%df" % len(values), *values)


def stretched(n, lo, hi):
    """n coordinates on [lo, hi], finest in the middle (a solver's mesh around the core)."""
    out = []
    for i in range(n):
        s = -1 + 2.0 * i / (n - 1)
        t = 0.6 * s + 0.4 * s ** 3
        out.append(lo + (hi - lo) * (t + 1) / 2)
    return out


def main():
    os.makedirs(OUT, exist_ok=True)
    rotated()
    solver_meshes()
    collections()
    dims = (NX, NY, NZ)
    pts = points_grid()
    cells = cells_grid()

    write("burgers_points.vti",
          image(dims, ORIGIN, SPACING, data_array("velocity", "Float32", 3, flat(pts)),
                point_attrs=' Vectors="velocity"'))

    pressure = [x * x + y * y for (x, y, _) in (point(i, j, k) for k in range(NZ)
                                               for j in range(NY) for i in range(NX))]
    write("burgers_cells.vti",
          image(dims, ORIGIN, SPACING, data_array("p", "Float32", 1, pressure),
                data_array("velocity", "Float32", 3, flat(cells)), cell_attrs=' Vectors="velocity"'))

    ncells = (NX - 1) * (NY - 1) * (NZ - 1)
    write("burgers_cells.vtk",
          (legacy_header("burgers vortex, cell data", True, dims) +
           "CELL_DATA %d\nVECTORS velocity float\n" % ncells).encode() + be_floats(flat(cells)) +
          b"\n")

    # ResampleToImage: points outside the source mesh get zero and mask 0.
    masked, mask = [], []
    for k in range(NZ):
        for j in range(NY):
            for i in range(NX):
                x, y, z = point(i, j, k)
                inside = x * x + y * y <= 0.81
                masked.append(flow(x, y, z) if inside else (0.0, 0.0, 0.0))
                mask.append(1 if inside else 0)
    write("resampled_mask.vti",
          image(dims, ORIGIN, SPACING,
                data_array("velocity", "Float32", 3, flat(masked)) +
                data_array("vtkValidPointMask", "Int8", 1, mask)))
    print("resampled_mask.vti: %d of %d points masked" % (mask.count(0), len(mask)))

    ghosts = [2 if i == 0 else (1 if i == NX - 1 else 0)
              for k in range(NZ) for j in range(NY) for i in range(NX)]
    write("ghost_points.vtk",
          legacy_header("burgers vortex, ghost points", False, dims) +
          "POINT_DATA %d\nVECTORS velocity float\n%s\n" % (NX * NY * NZ, fmt(flat(pts))) +
          "SCALARS vtkGhostType unsigned_char 1\nLOOKUP_TABLE default\n%s\n" % fmt(ghosts))

    cell_ghosts = [32 if i == 0 else 0
                   for k in range(NZ - 1) for j in range(NY - 1) for i in range(NX - 1)]
    write("ghost_cells.vti",
          image(dims, ORIGIN, SPACING, data_array("velocity", "Float32", 3, flat(pts)),
                data_array("vtkGhostType", "UInt8", 1, cell_ghosts)))

    slice_uv = []
    for j in range(NY):
        for i in range(NX):
            u, v, _ = flow(*point(i, j, 2))
            slice_uv += [u, v]
    write("slice_2d.vti",
          image((NX, NY, 1), (ORIGIN[0], ORIGIN[1], 0.5), SPACING,
                data_array("velocity", "Float32", 2, slice_uv)))

    # NRRD, x fastest, the 3 components on the last axis: all x-components first.
    comp_major = [p[c] for c in range(3) for p in pts]
    write("vector_last.nrrd",
          ("NRRD0005\n# the reference with its vector axis last\ntype: float\ndimension: 4\n"
           "space: right-anterior-superior\nsizes: %d %d %d 3\n"
           "space directions: (%s,0,0) (0,%s,0) (0,0,%s) none\n"
           "kinds: space space space vector\nendian: little\nencoding: raw\n"
           "space origin: (%s)\n\n"
           % (NX, NY, NZ, "%.17g" % SPACING[0], "%.17g" % SPACING[1], "%.17g" % SPACING[2],
              ",".join("%.17g" % o for o in ORIGIN))).encode() +
          struct.pack("<%df" % len(comp_major), *comp_major))

    # Rectilinear: the reference's bounds, stretched x and y.
    xs = stretched(17, -1.0, 1.0)
    ys = stretched(15, -1.0, 1.0)
    zs = [0.0, 0.25, 0.5, 0.75, 1.0]
    rect = [flow(x, y, z) for z in zs for y in ys for x in xs]
    ext = "0 %d 0 %d 0 %d" % (len(xs) - 1, len(ys) - 1, len(zs) - 1)
    coords = "".join(data_array(n, "Float64", 1, c).replace("          ", "          ")
                     for n, c in (("x", xs), ("y", ys), ("z", zs)))
    write("burgers_rect.vtr",
          '<?xml version="1.0"?>\n'
          '<VTKFile type="RectilinearGrid" version="1.0" byte_order="LittleEndian" '
          'header_type="UInt64">\n'
          '  <RectilinearGrid WholeExtent="%s">\n    <Piece Extent="%s">\n'
          '      <PointData Vectors="velocity">\n%s      </PointData>\n'
          '      <CellData>\n      </CellData>\n'
          '      <Coordinates>\n%s      </Coordinates>\n'
          '    </Piece>\n  </RectilinearGrid>\n</VTKFile>\n'
          % (ext, ext, data_array("velocity", "Float32", 3, flat(rect)), coords))
    write("burgers_rect.vtk",
          ("# vtk DataFile Version 5.1\nburgers vortex, rectilinear\nBINARY\n"
           "DATASET RECTILINEAR_GRID\nDIMENSIONS %d %d %d\n" % (len(xs), len(ys), len(zs))).encode() +
          b"".join(("%s_COORDINATES %d double\n" % (n, len(c))).encode() +
                   struct.pack(">%dd" % len(c), *c) + b"\n"
                   for n, c in (("X", xs), ("Y", ys), ("Z", zs))) +
          ("POINT_DATA %d\nVECTORS velocity float\n" % len(rect)).encode() +
          be_floats(flat(rect)) + b"\n")


def le_u64(n):
    return struct.pack("<Q", n)


class Appended:
    """An <AppendedData> section: arrays added one after another, raw or zlib compressed."""

    def __init__(self, compress=False):
        self.blob = b""
        self.compress = compress

    def add(self, name, type_, comps, values, fmt_char):
        data = struct.pack("<%d%s" % (len(values), fmt_char), *values)
        offset = len(self.blob)
        if self.compress:
            c = zlib.compress(data)
            self.blob += le_u64(1) + le_u64(len(data)) + le_u64(len(data)) + le_u64(len(c)) + c
        else:
            self.blob += le_u64(len(data)) + data
        return ('        <DataArray type="%s" Name="%s" NumberOfComponents="%d" format="appended" '
                'offset="%d"/>\n' % (type_, name, comps, offset))

    def section(self):
        return b'  <AppendedData encoding="raw">\n   _' + self.blob + b"\n  </AppendedData>\n"


def inline_b64(name, type_, comps, values, fmt_char):
    data = struct.pack("<%d%s" % (len(values), fmt_char), *values)
    text = base64.b64encode(le_u64(len(data)) + data).decode()
    return ('        <DataArray type="%s" Name="%s" NumberOfComponents="%d" format="binary">\n'
            '          %s\n        </DataArray>\n' % (type_, name, comps, text))


def structured_file(dims, body, appended=None):
    ext = "0 %d 0 %d 0 %d" % (dims[0] - 1, dims[1] - 1, dims[2] - 1)
    head = ('<?xml version="1.0"?>\n'
            '<VTKFile type="StructuredGrid" version="1.0" byte_order="LittleEndian" '
            'header_type="UInt64"%s>\n'
            '  <StructuredGrid WholeExtent="%s">\n    <Piece Extent="%s">\n%s'
            '    </Piece>\n  </StructuredGrid>\n'
            % (' compressor="vtkZLibDataCompressor"' if appended and appended.compress else "",
               ext, ext, body)).encode()
    return head + (appended.section() if appended else b"") + b"</VTKFile>\n"


def unstructured_file(npoints, ncells, body, compressor=""):
    return ('<?xml version="1.0"?>\n'
            '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
            'header_type="UInt64"%s>\n'
            '  <UnstructuredGrid>\n    <Piece NumberOfPoints="%d" NumberOfCells="%d">\n%s'
            '    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n'
            % (compressor, npoints, ncells, body))


# The 6 tetrahedra of a cube around its 0-6 diagonal (Kuhn), in hexahedron vertex numbers.
KUHN = [(0, 1, 2, 6), (0, 2, 3, 6), (0, 3, 7, 6), (0, 7, 4, 6), (0, 4, 5, 6), (0, 5, 1, 6)]
HEX_CORNERS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]


def grid_points(dims, at):
    return [at(i, j, k) for k in range(dims[2]) for j in range(dims[1]) for i in range(dims[0])]


def hex_ids(dims, i, j, k):
    return [((k + c[2]) * dims[1] + (j + c[1])) * dims[0] + (i + c[0]) for c in HEX_CORNERS]


def solver_meshes():
    dims = (NX, NY, NZ)
    pts = grid_points(dims, point)
    vel = [flow(*p) for p in pts]

    # The reference's points as a StructuredGrid.
    app = Appended()
    body = ('      <PointData Vectors="velocity">\n%s      </PointData>\n'
            '      <Points>\n%s      </Points>\n'
            % (app.add("velocity", "Float32", 3, flat(vel), "f"),
               app.add("Points", "Float64", 3, flat(pts), "d")))
    write("burgers_grid.vts", structured_file(dims, body, app))
    write("burgers_grid.vtk",
          ("# vtk DataFile Version 5.1\nburgers vortex, structured grid\nBINARY\n"
           "DATASET STRUCTURED_GRID\nDIMENSIONS %d %d %d\nPOINTS %d float\n"
           % (NX, NY, NZ, len(pts))).encode() +
          be_floats(flat(pts)) + ("\nPOINT_DATA %d\nVECTORS velocity float\n" % len(pts)).encode() +
          be_floats(flat(vel)) + b"\n")

    # O-grid: i around (24 cells, the seam point repeated), j outwards, k up.
    na, nr, nz = 25, 9, 5
    radii = [0.2 + 0.8 * (t / (nr - 1)) ** 1.3 for t in range(nr)]
    def ogrid_point(i, j, k):
        th = 2 * math.pi * (i % (na - 1)) / (na - 1)
        return (radii[j] * math.cos(th), radii[j] * math.sin(th), 0.25 * k)
    odims = (na, nr, nz)
    opts = grid_points(odims, ogrid_point)
    ovel = [flow(*p) for p in opts]
    app = Appended(compress=True)
    body = ('      <PointData>\n%s      </PointData>\n      <Points>\n%s      </Points>\n'
            % (app.add("velocity", "Float64", 3, flat(ovel), "d"),
               app.add("Points", "Float32", 3, flat(opts), "f")))
    write("burgers_ogrid.vts", structured_file(odims, body, app))
    write("burgers_ogrid.vtk",
          ("# vtk DataFile Version 5.1\nburgers vortex, O-grid\nBINARY\nDATASET STRUCTURED_GRID\n"
           "DIMENSIONS %d %d %d\nPOINTS %d float\n" % (na, nr, nz, len(opts))).encode() +
          be_floats(flat(opts)) + ("\nPOINT_DATA %d\nVECTORS velocity double\n" % len(opts)).encode() +
          struct.pack(">%dd" % (3 * len(ovel)), *flat(ovel)) + b"\n")

    # The reference's cells as 6 tetrahedra each.
    conn, offsets = [], []
    for k in range(NZ - 1):
        for j in range(NY - 1):
            for i in range(NX - 1):
                h = hex_ids(dims, i, j, k)
                for tet in KUHN:
                    conn += [h[v] for v in tet]
                    offsets.append(len(conn))
    ntets = len(offsets)
    body = ('      <PointData Vectors="velocity">\n%s      </PointData>\n'
            '      <Points>\n%s      </Points>\n      <Cells>\n%s%s%s      </Cells>\n'
            % (inline_b64("velocity", "Float32", 3, flat(vel), "f"),
               inline_b64("Points", "Float32", 3, flat(pts), "f"),
               inline_b64("connectivity", "Int32", 1, conn, "i"),
               inline_b64("offsets", "Int32", 1, offsets, "i"),
               inline_b64("types", "UInt8", 1, [10] * ntets, "B")))
    write("burgers_tets.vtu", unstructured_file(len(pts), ntets, body))
    write("burgers_tets.vtk",
          "# vtk DataFile Version 5.1\nburgers vortex, tetrahedra\nASCII\n"
          "DATASET UNSTRUCTURED_GRID\nPOINTS %d float\n%s\n"
          "CELLS %d %d\nOFFSETS vtktypeint64\n%s\nCONNECTIVITY vtktypeint64\n%s\n"
          "CELL_TYPES %d\n%s\nPOINT_DATA %d\nVECTORS velocity float\n%s\n"
          % (len(pts), fmt(flat(pts)), ntets + 1, len(conn), fmt([0] + offsets), fmt(conn),
             ntets, fmt([10] * ntets), len(pts), fmt(flat(vel))))
    cells42 = []
    for c in range(ntets):
        cells42 += [4] + conn[4 * c:4 * c + 4]
    write("burgers_tets42.vtk",
          ("# vtk DataFile Version 4.2\nburgers vortex, tetrahedra\nBINARY\n"
           "DATASET UNSTRUCTURED_GRID\nPOINTS %d float\n" % len(pts)).encode() +
          be_floats(flat(pts)) + ("\nCELLS %d %d\n" % (ntets, len(cells42))).encode() +
          struct.pack(">%di" % len(cells42), *cells42) +
          ("\nCELL_TYPES %d\n" % ntets).encode() + struct.pack(">%di" % ntets, *([10] * ntets)) +
          ("\nPOINT_DATA %d\nVECTORS velocity float\n" % len(pts)).encode() +
          be_floats(flat(vel)) + b"\n")

    # Mixed linear cells of a linear field on a 6 x 6 x 4-cell box, interior points moved.
    def linear(x, y, z):
        return (x + 2 * y, 3 * z - x, 0.5 + y)
    mdims = (7, 7, 5)
    def mixed_point(i, j, k):
        x, y, z = -1 + i / 3.0, -1 + j / 3.0, k / 4.0
        if 0 < i < 6 and 0 < j < 6 and 0 < k < 4:
            x += 0.05 * math.sin(3 * y + k)
            y += 0.05 * math.cos(2 * x + i)
            z += 0.03 * math.sin(x + y)
        return (x, y, z)
    mpts = grid_points(mdims, mixed_point)
    conn, offsets, types = [], [], []
    def cell(ids, t):
        conn.extend(ids)
        offsets.append(len(conn))
        types.append(t)
    for k in range(4):
        for j in range(6):
            for i in range(6):
                h = hex_ids(mdims, i, j, k)
                kind = (i + 2 * j + k) % 5
                boundary = not (0 < i < 5 and 0 < j < 5 and 0 < k < 3)
                if kind == 0 or (kind == 1 and not boundary):
                    cell(h, 12)  # hexahedron
                elif kind == 1:
                    # voxel (x fastest): only where the cell is still axis-aligned
                    cell([h[0], h[1], h[3], h[2], h[4], h[5], h[7], h[6]], 11)
                elif kind == 2:
                    cell([h[0], h[1], h[3], h[4], h[5], h[7]], 13)  # two wedges
                    cell([h[1], h[2], h[3], h[5], h[6], h[7]], 13)
                elif kind == 3:
                    # six pyramids to a centre point
                    c = len(mpts)
                    mpts.append(tuple(sum(mpts[v][a] for v in h) / 8 for a in range(3)))
                    for face in ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5),
                                 (2, 3, 7, 6), (3, 0, 4, 7)):
                        cell([h[v] for v in face] + [c], 14)
                else:
                    for tet in KUHN:
                        cell([h[v] for v in tet], 10)
    # a vertex and a face of lower dimension, which the resampling skips
    cell([0], 1)
    cell([0, 1, 8, 7], 9)
    mvel = [linear(*p) for p in mpts]
    body = ('      <PointData>\n%s      </PointData>\n'
            '      <Points>\n%s      </Points>\n      <Cells>\n%s%s%s      </Cells>\n'
            % (data_array("velocity", "Float64", 3, flat(mvel)),
               data_array("Points", "Float64", 3, flat(mpts)),
               data_array("connectivity", "Int32", 1, conn),
               data_array("offsets", "Int32", 1, offsets),
               data_array("types", "UInt8", 1, types)))
    write("linear_mixed.vtu", unstructured_file(len(mpts), len(types), body))
    print("linear_mixed.vtu: %d cells, types %s" % (len(types), sorted(set(types))))

    # The cells of burgers_cells.vti as hexahedra, plus a mask at i == 0.
    conn, offsets = [], []
    for k in range(NZ - 1):
        for j in range(NY - 1):
            for i in range(NX - 1):
                conn += hex_ids(dims, i, j, k)
                offsets.append(len(conn))
    nhex = len(offsets)
    mask = [0 if i == 0 else 1 for k in range(NZ) for j in range(NY) for i in range(NX)]
    app = Appended(compress=True)
    body = ('      <PointData>\n%s      </PointData>\n      <CellData Vectors="velocity">\n%s'
            '      </CellData>\n      <Points>\n%s      </Points>\n      <Cells>\n%s%s%s'
            '      </Cells>\n'
            % (app.add("vtkValidPointMask", "UInt8", 1, mask, "B"),
               app.add("velocity", "Float32", 3, flat(cells_grid()), "f"),
               app.add("Points", "Float32", 3, flat(pts), "f"),
               app.add("connectivity", "Int64", 1, conn, "q"),
               app.add("offsets", "Int64", 1, offsets, "q"),
               app.add("types", "UInt8", 1, [12] * nhex, "B")))
    write("burgers_cells.vtu",
          unstructured_file(len(pts), nhex, body,
                            ' compressor="vtkZLibDataCompressor"').replace(
              "  </UnstructuredGrid>\n</VTKFile>\n", "  </UnstructuredGrid>\n").encode() +
          app.section() + b"</VTKFile>\n")

    # The 2-D slice as a StructuredGrid of quads.
    sdims = (NX, NY, 1)
    spts = grid_points(sdims, lambda i, j, k: (point(i, j, 2)[0], point(i, j, 2)[1], 0.5))
    suv = []
    for j in range(NY):
        for i in range(NX):
            u, v, _ = flow(*point(i, j, 2))
            suv += [u, v]
    body = ('      <PointData>\n%s      </PointData>\n      <Points>\n%s      </Points>\n'
            % (data_array("velocity", "Float32", 2, suv),
               data_array("Points", "Float32", 3, flat(spts))))
    write("slice_2d.vts", structured_file(sdims, body))


def hex_piece(k0, k1):
    """The reference's points with k0 <= k <= k1 and their hexahedra, as a .vtu."""
    dims = (NX, NY, k1 - k0 + 1)
    pts = grid_points(dims, lambda i, j, k: point(i, j, k + k0))
    conn, offsets = [], []
    for k in range(dims[2] - 1):
        for j in range(NY - 1):
            for i in range(NX - 1):
                conn += hex_ids(dims, i, j, k)
                offsets.append(len(conn))
    body = ('      <PointData Vectors="velocity">\n%s      </PointData>\n'
            '      <Points>\n%s      </Points>\n      <Cells>\n%s%s%s      </Cells>\n'
            % (data_array("velocity", "Float32", 3, flat([flow(*p) for p in pts])),
               data_array("Points", "Float32", 3, flat(pts)),
               data_array("connectivity", "Int32", 1, conn),
               data_array("offsets", "Int32", 1, offsets),
               data_array("types", "UInt8", 1, [12] * len(offsets))))
    return unstructured_file(len(pts), len(offsets), body)


def collections():
    write("burgers_split_0.vtu", hex_piece(0, 2))
    write("burgers_split_1.vtu", hex_piece(2, 4))
    array_decl = ('    <PPointData Vectors="velocity">\n      <PDataArray type="Float32" '
                  'Name="velocity" NumberOfComponents="3"/>\n    </PPointData>\n')
    write("burgers_split.pvtu",
          '<?xml version="1.0"?>\n<VTKFile type="PUnstructuredGrid" version="1.0" '
          'byte_order="LittleEndian" header_type="UInt64">\n  <PUnstructuredGrid GhostLevel="0">\n'
          + array_decl +
          '    <PPoints>\n      <PDataArray type="Float32" Name="Points" NumberOfComponents="3"/>\n'
          '    </PPoints>\n    <Piece Source="burgers_split_0.vtu"/>\n'
          '    <Piece Source="burgers_split_1.vtu"/>\n  </PUnstructuredGrid>\n</VTKFile>\n')
    dims = (NX, NY, 3)
    pts = grid_points(dims, lambda i, j, k: point(i, j, k + 2))
    body = ('      <PointData>\n%s      </PointData>\n      <Points>\n%s      </Points>\n'
            % (data_array("velocity", "Float32", 3, flat([flow(*p) for p in pts])),
               data_array("Points", "Float32", 3, flat(pts))))
    write("burgers_split_1.vts", structured_file(dims, body))
    write("burgers_blocks.vtm",
          '<?xml version="1.0"?>\n<VTKFile type="vtkMultiBlockDataSet" version="1.0">\n'
          '  <vtkMultiBlockDataSet>\n    <DataSet index="0" name="lower" '
          'file="burgers_split_0.vtu"/>\n    <Block index="1" name="upper">\n'
          '      <DataSet index="0" file="burgers_split_1.vts"/>\n      <DataSet index="1" '
          'file=""/>\n    </Block>\n  </vtkMultiBlockDataSet>\n</VTKFile>\n')
    write("burgers_pieces.vtm",
          '<?xml version="1.0"?>\n<VTKFile type="vtkMultiBlockDataSet" version="1.0">\n'
          '  <vtkMultiBlockDataSet>\n    <DataSet index="0" name="lower" '
          'file="burgers_split_0.vtu"/>\n    <DataSet index="1" name="upper" '
          'file="burgers_split_1.vtu"/>\n  </vtkMultiBlockDataSet>\n</VTKFile>\n')
    half = NX // 2  # points 0..6 and 6..12 along x
    for n, (i0, i1) in enumerate(((0, half), (half, NX - 1))):
        pd = [flow(*point(i, j, k)) for k in range(NZ) for j in range(NY) for i in range(i0, i1 + 1)]
        ext = "%d %d 0 %d 0 %d" % (i0, i1, NY - 1, NZ - 1)
        write("burgers_split_%d.vti" % n,
              '<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" '
              'byte_order="LittleEndian" header_type="UInt64">\n'
              '  <ImageData WholeExtent="%s" Origin="%s" Spacing="%s">\n'
              '    <Piece Extent="%s">\n      <PointData>\n%s      </PointData>\n'
              '    </Piece>\n  </ImageData>\n</VTKFile>\n'
              % (ext, fmt(ORIGIN), fmt(SPACING), ext, data_array("velocity", "Float32", 3, flat(pd))))
    write("burgers_split.pvti",
          '<?xml version="1.0"?>\n<VTKFile type="PImageData" version="1.0">\n'
          '  <PImageData WholeExtent="0 %d 0 %d 0 %d" GhostLevel="0" Origin="%s" Spacing="%s">\n'
          % (NX - 1, NY - 1, NZ - 1, fmt(ORIGIN), fmt(SPACING)) + array_decl +
          '    <Piece Extent="0 %d 0 %d 0 %d" Source="burgers_split_0.vti"/>\n'
          '    <Piece Extent="%d %d 0 %d 0 %d" Source="burgers_split_1.vti"/>\n'
          '  </PImageData>\n</VTKFile>\n'
          % (half, NY - 1, NZ - 1, half, NX - 1, NY - 1, NZ - 1))


def rotated():
    """The reference's grid turned 30 degrees about z around the box's centre."""
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    rot = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    half = [SPACING[a] * ((NX, NY, NZ)[a] - 1) / 2 for a in range(3)]
    centre = (0.0, 0.0, 0.5)
    origin = [centre[a] - sum(rot[a][b] * half[b] for b in range(3)) for a in range(3)]
    vel = []
    for k in range(NZ):
        for j in range(NY):
            for i in range(NX):
                local = (i * SPACING[0], j * SPACING[1], k * SPACING[2])
                w = [origin[a] + sum(rot[a][b] * local[b] for b in range(3)) for a in range(3)]
                vel.append(flow(*w))
    write("burgers_rotated.vti",
          image((NX, NY, NZ), origin, SPACING, data_array("velocity", "Float32", 3, flat(vel)),
                direction=fmt([rot[a][b] for a in range(3) for b in range(3)])))


if __name__ == "__main__":
    main()
