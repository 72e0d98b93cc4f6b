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

Run from anywhere: python3 tests/data/make_solver_fixtures.py
"""
import math
import os
import struct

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
