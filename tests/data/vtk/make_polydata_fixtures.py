#!/usr/bin/python3
"""Writes the POLYDATA (streamline) reader fixtures in this folder with real VTK (Debian:
apt-get install python3-vtk9, VTK 9.1; run with the system python:
/usr/bin/python3 make_polydata_fixtures.py). The core tests read the committed files; VTK is not
needed at test time.

polydata_{v51,v42}_{ascii,binary}.vtk hold 9 points, x = id / 4, y = 0.5 (id mod 3), z = 1
(exact in float), and 5 cells, numbered as VTK numbers them:
    cell 0  VERTICES  [4]
    cell 1  LINES     [5, 6, 7, 8]
    cell 2  LINES     [2, 1, 0]
    cell 3  LINES     [3]            (a single point)
    cell 4  POLYGONS  [0, 1, 4]
with the point arrays
    velocity   (y, -x, 0.25)    VECTORS, with component names (a METADATA block in VTK 9)
    up         (0, 0, 1)        NORMALS
    arc_length the chord length along the point's line from its first point (0 for points
               on no line, and for the single point), in double, stored as float; FIELD
    pressure, labels            a SCALARS and a string array, to be skipped
and the cell arrays
    termination_begin  [0, 1, 2, 3, 0]   FIELD, int
    termination_end    [0, 4, 5, 7, 0]   FIELD, int
    seed_id            [9, 10, 11, 12, 13]  SCALARS, int
The v51 files have double points (VTK 9.1's default layout: OFFSETS / CONNECTIVITY); the v42
files float points (legacy cell layout). polydata_lines_only.vtk (5.1, ASCII) has just POINTS
and the two LINES cells [0, 1, 2] and [3, 4]: the reader must derive tangents and chord lengths.
"""
import math
import os

import vtk

HERE = os.path.dirname(os.path.abspath(__file__))


def position(i):
    return (i / 4.0, 0.5 * (i % 3), 1.0)


LINES = [[5, 6, 7, 8], [2, 1, 0], [3]]


def arc_lengths():
    arc = [0.0] * 9
    for ids in LINES:
        for a, b in zip(ids, ids[1:]):
            arc[b] = arc[a] + math.dist(position(a), position(b))
    return arc


def cells(ids_list):
    ca = vtk.vtkCellArray()
    for ids in ids_list:
        ca.InsertNextCell(len(ids))
        for i in ids:
            ca.InsertCellPoint(i)
    return ca


def int_array(name, values):
    a = vtk.vtkIntArray()
    a.SetName(name)
    for v in values:
        a.InsertNextValue(v)
    return a


def full(point_type):
    pts = vtk.vtkPoints()
    pts.SetDataType(point_type)
    for i in range(9):
        pts.InsertNextPoint(*position(i))
    pd = vtk.vtkPolyData()
    pd.SetPoints(pts)
    pd.SetVerts(cells([[4]]))
    pd.SetLines(cells(LINES))
    pd.SetPolys(cells([[0, 1, 4]]))

    vel = vtk.vtkFloatArray()
    vel.SetName("velocity")
    vel.SetNumberOfComponents(3)
    for c, n in enumerate(("vx", "vy", "vz")):
        vel.SetComponentName(c, n)
    up = vtk.vtkFloatArray()
    up.SetName("up")
    up.SetNumberOfComponents(3)
    arc = vtk.vtkFloatArray()
    arc.SetName("arc_length")
    pressure = vtk.vtkDoubleArray()
    pressure.SetName("pressure")
    labels = vtk.vtkStringArray()
    labels.SetName("labels")
    for i in range(9):
        x, y, _ = position(i)
        vel.InsertNextTuple3(y, -x, 0.25)
        up.InsertNextTuple3(0, 0, 1)
        arc.InsertNextValue(arc_lengths()[i])
        pressure.InsertNextValue(100 + i)
        labels.InsertNextValue("point %d" % i)
    pt = pd.GetPointData()
    pt.SetScalars(pressure)
    pt.SetVectors(vel)
    pt.SetNormals(up)
    pt.AddArray(arc)
    pt.AddArray(labels)

    cd = pd.GetCellData()
    cd.SetScalars(int_array("seed_id", [9, 10, 11, 12, 13]))
    cd.AddArray(int_array("termination_begin", [0, 1, 2, 3, 0]))
    cd.AddArray(int_array("termination_end", [0, 4, 5, 7, 0]))
    return pd


def lines_only():
    pts = vtk.vtkPoints()
    pts.SetDataTypeToFloat()
    for p in ((0, 0, 0), (3, 4, 0), (3, 4, 12), (1, 1, 1), (1, 1, 3)):
        pts.InsertNextPoint(*p)
    pd = vtk.vtkPolyData()
    pd.SetPoints(pts)
    pd.SetLines(cells([[0, 1, 2], [3, 4]]))
    return pd


def write(pd, name, binary, version=None):
    w = vtk.vtkPolyDataWriter()
    w.SetFileName(os.path.join(HERE, name))
    w.SetInputData(pd)
    if version is not None:
        w.SetFileVersion(version)
    if binary:
        w.SetFileTypeToBinary()
    else:
        w.SetFileTypeToASCII()
    if not w.Write():
        raise RuntimeError("cannot write " + name)


def main():
    write(full(vtk.VTK_DOUBLE), "polydata_v51_ascii.vtk", binary=False)
    write(full(vtk.VTK_DOUBLE), "polydata_v51_binary.vtk", binary=True)
    write(full(vtk.VTK_FLOAT), "polydata_v42_ascii.vtk", binary=False, version=42)
    write(full(vtk.VTK_FLOAT), "polydata_v42_binary.vtk", binary=True, version=42)
    write(lines_only(), "polydata_lines_only.vtk", binary=False)


if __name__ == "__main__":
    main()
