#!/usr/bin/python3
"""Writes the VTK reader fixtures in this folder with real VTK (Debian: apt-get install
python3-vtk9, VTK 9.1; run with the system python: /usr/bin/python3 make_fixtures.py).

Every file holds the same 5 x 4 x 3 image, origin (0.5, -1, 2), spacing (0.25, 0.5, 1.5), with
    velocity(i, j, k) = (i + 10 j + 100 k, -i, 0.5 k)      (the vector array to load)
    swirl(i, j, k)    = (k, j, i)                            (a second 3-component array)
    pressure(i, j, k) = i * j * k                            (a scalar array to skip)
where (i, j, k) are zero-based point indices, x fastest. The hand-written files (version 2.0
and 3.0, FIELD data, SCALARS with 3 components) cover layouts VTK 9 no longer writes.
The core tests read these committed files; VTK is not needed at test time.
"""
import os
import struct

import vtk

HERE = os.path.dirname(os.path.abspath(__file__))
DIMS = (5, 4, 3)
ORIGIN = (0.5, -1.0, 2.0)
SPACING = (0.25, 0.5, 1.5)


def points():
    for k in range(DIMS[2]):
        for j in range(DIMS[1]):
            for i in range(DIMS[0]):
                yield i, j, k


def velocity(i, j, k):
    return (i + 10 * j + 100 * k, -i, 0.5 * k)


def swirl(i, j, k):
    return (k, j, i)


def make_image(vector_type=vtk.vtkFloatArray, with_swirl=False, with_labels=False,
               active_vectors=True, vectors_as_scalars=False, component_names=False):
    img = vtk.vtkImageData()
    img.SetDimensions(*DIMS)
    img.SetOrigin(*ORIGIN)
    img.SetSpacing(*SPACING)
    vel = vector_type()
    vel.SetName("velocity")
    vel.SetNumberOfComponents(3)
    if component_names:
        for c, n in enumerate(("vx", "vy", "vz")):
            vel.SetComponentName(c, n)
    sw = vtk.vtkFloatArray()
    sw.SetName("swirl")
    sw.SetNumberOfComponents(3)
    pr = vtk.vtkFloatArray()
    pr.SetName("pressure")
    labels = vtk.vtkStringArray()
    labels.SetName("labels")
    ids = vtk.vtkIntArray()
    ids.SetName("ids")
    for n, (i, j, k) in enumerate(points()):
        vel.InsertNextTuple3(*velocity(i, j, k))
        sw.InsertNextTuple3(*swirl(i, j, k))
        pr.InsertNextValue(i * j * k)
        # One long label exercises the 2-byte length prefix of binary string arrays.
        labels.InsertNextValue("long label " + "x" * 60 if n == 7 else "p %d" % n)
        ids.InsertNextValue(n)
    pd = img.GetPointData()
    if with_labels:
        pd.AddArray(labels)
        pd.AddArray(ids)
    if vectors_as_scalars:
        pd.SetScalars(vel)
        pd.AddArray(pr)
    elif active_vectors:
        pd.SetScalars(pr)
        if with_swirl:
            pd.AddArray(sw)
        pd.SetVectors(vel)
    else:
        pd.AddArray(pr)
        pd.AddArray(vel)
    return img


def write_legacy(name, img, binary, version=None):
    w = vtk.vtkStructuredPointsWriter()
    w.SetInputData(img)
    w.SetFileName(os.path.join(HERE, name))
    if binary:
        w.SetFileTypeToBinary()
    else:
        w.SetFileTypeToASCII()
    if version is not None:
        w.SetFileVersion(version)  # 42 or 51 (vtkDataWriter::VTK_LEGACY_READER_VERSION_*)
    assert w.Write() == 1, name


def write_xml(name, img, mode, zlib, header, big_endian=False, encode=True, block_size=256,
              pieces=1):
    w = vtk.vtkXMLImageDataWriter()
    if pieces > 1:
        # A static vtkImageData cannot be split into pieces; the XML reader can stream any
        # extent, so route the image through a temporary file and a reader.
        tmp = os.path.join(HERE, "_pieces_tmp.vti")
        write_xml("_pieces_tmp.vti", img, "Binary", False, "UInt32")
        reader = vtk.vtkXMLImageDataReader()
        reader.SetFileName(tmp)
        w.SetInputConnection(reader.GetOutputPort())
        w.SetNumberOfPieces(pieces)
    else:
        w.SetInputData(img)
    w.SetFileName(os.path.join(HERE, name))
    getattr(w, "SetDataModeTo" + mode)()
    if zlib:
        w.SetCompressorTypeToZLib()
    else:
        w.SetCompressorTypeToNone()
    getattr(w, "SetHeaderTypeTo" + header)()
    if big_endian:
        w.SetByteOrderToBigEndian()
    else:
        w.SetByteOrderToLittleEndian()
    w.SetEncodeAppendedData(encode)
    # Small blocks so that the velocity array (720 bytes) spans several zlib blocks with a
    # partial last block.
    w.SetBlockSize(block_size)
    assert w.Write() == 1, name
    if pieces > 1:
        os.remove(tmp)


def fmt(x):
    return ("%.9g" % x)


def write_handwritten_v20():
    # Version 2.0, ASCII: ASPECT_RATIO (the old SPACING), keywords in an unusual order and
    # case, CELL_DATA before POINT_DATA, SCALARS with its lookup table, and a LOOKUP_TABLE.
    cells = (DIMS[0] - 1) * (DIMS[1] - 1) * (DIMS[2] - 1)
    out = ["# vtk DataFile Version 2.0", "hand-written version 2.0 file", "ASCII",
           "DATASET STRUCTURED_POINTS",
           "ORIGIN %s %s %s" % tuple(map(fmt, ORIGIN)),
           "dimensions %d %d %d" % DIMS,
           "ASPECT_RATIO %s %s %s" % tuple(map(fmt, SPACING)),
           "", "CELL_DATA %d" % cells, "SCALARS cell_id int 1", "LOOKUP_TABLE default"]
    out.append(" ".join(str(c) for c in range(cells)))
    out += ["POINT_DATA %d" % (DIMS[0] * DIMS[1] * DIMS[2]),
            "SCALARS pressure float", "LOOKUP_TABLE my_table"]
    out.append("\n".join(fmt(i * j * k) for i, j, k in points()))
    out += ["LOOKUP_TABLE my_table 2", "0 0 0 1", "1 1 1 1"]
    out.append("VECTORS velocity float")
    for i, j, k in points():
        out.append("  ".join(fmt(c) for c in velocity(i, j, k)))
    with open(os.path.join(HERE, "legacy_v20_handwritten.vtk"), "w") as f:
        f.write("\n".join(out) + "\n")


def write_handwritten_v30():
    # Version 3.0, BINARY (big-endian): a 3-component SCALARS array *before* the VECTORS (the
    # reader must still prefer VECTORS), COLOR_SCALARS and LOOKUP_TABLE (unsigned char in
    # binary), then CELL_DATA with NORMALS after the point data, and DOS line ends in the header.
    n = DIMS[0] * DIMS[1] * DIMS[2]
    cells = (DIMS[0] - 1) * (DIMS[1] - 1) * (DIMS[2] - 1)
    b = bytearray()
    b += b"# vtk DataFile Version 3.0\r\nhand-written version 3.0 file\r\nBINARY\r\n"
    b += b"DATASET STRUCTURED_POINTS\nDIMENSIONS %d %d %d\n" % DIMS
    b += ("SPACING %s %s %s\nORIGIN %s %s %s\n" % tuple(map(fmt, SPACING + ORIGIN))).encode()
    b += b"POINT_DATA %d\n" % n
    b += b"SCALARS swirl float 3\nLOOKUP_TABLE default\n"
    for p in points():
        b += struct.pack(">3f", *swirl(*p))
    b += b"\nCOLOR_SCALARS rgba 4\n"
    for n_, p in enumerate(points()):
        b += bytes([n_ % 256, 1, 2, 255])
    b += b"\nLOOKUP_TABLE table2 2\n" + bytes([0, 0, 0, 255, 255, 255, 255, 255])
    b += b"\nVECTORS velocity float\n"
    for p in points():
        b += struct.pack(">3f", *velocity(*p))
    b += b"\nCELL_DATA %d\nNORMALS cell_normals float\n" % cells
    for c in range(cells):
        b += struct.pack(">3f", 0.0, 0.0, 1.0)
    b += b"\n"
    with open(os.path.join(HERE, "legacy_v30_handwritten.vtk"), "wb") as f:
        f.write(b)


def main():
    # Legacy, written by vtkStructuredPointsWriter.
    plain = make_image()
    write_legacy("legacy_ascii_v42.vtk", plain, False, 42)
    write_legacy("legacy_binary_v42.vtk", plain, True, 42)
    named = make_image(with_swirl=True, with_labels=True, component_names=True)
    write_legacy("legacy_ascii_v51.vtk", named, False, 51)
    write_legacy("legacy_binary_v51.vtk", named, True, 51)
    write_legacy("legacy_double_binary.vtk", make_image(vtk.vtkDoubleArray), True)
    # No active attributes: every array goes into a FIELD block (strings and ints first).
    field = make_image(with_labels=True, active_vectors=False)
    write_legacy("legacy_field_ascii.vtk", field, False)
    write_legacy("legacy_field_binary.vtk", field, True)
    write_legacy("legacy_scalars3_binary.vtk", make_image(vectors_as_scalars=True), True)
    write_handwritten_v20()
    write_handwritten_v30()

    # XML image data, written by vtkXMLImageDataWriter in every mode.
    # swirl only where a test selects it by name, to keep the fixtures small.
    write_xml("vti_ascii.vti", make_image(with_swirl=True), "Ascii", False, "UInt32")
    img = make_image()
    write_xml("vti_binary_u32.vti", img, "Binary", False, "UInt32")
    write_xml("vti_binary_u64.vti", img, "Binary", False, "UInt64")
    write_xml("vti_binary_zlib_u32.vti", img, "Binary", True, "UInt32")
    write_xml("vti_binary_zlib_u64.vti", img, "Binary", True, "UInt64")
    write_xml("vti_appended_raw_u32.vti", img, "Appended", False, "UInt32", encode=False)
    write_xml("vti_appended_raw_zlib_u64.vti", make_image(with_swirl=True), "Appended", True,
              "UInt64", encode=False)
    write_xml("vti_appended_b64_u64.vti", img, "Appended", False, "UInt64")
    write_xml("vti_appended_b64_zlib_u32.vti", img, "Appended", True, "UInt32")
    write_xml("vti_bigendian_binary_u32.vti", img, "Binary", False, "UInt32", big_endian=True)
    write_xml("vti_bigendian_raw_zlib_u64.vti", img, "Appended", True, "UInt64",
              big_endian=True, encode=False)
    write_xml("vti_double_appended_raw.vti", make_image(vtk.vtkDoubleArray), "Appended", True,
              "UInt32", encode=False)
    # Three pieces, and a whole extent that does not start at 0: extent (2..6, -1..2, 0..2)
    # with origin (0, -0.5, 2) puts the first point at (0.5, -1, 2) like the other files.
    shifted = make_image()
    shifted.SetExtent(2, 6, -1, 2, 0, 2)
    shifted.SetOrigin(0.0, -0.5, 2.0)
    write_xml("vti_pieces_appended_raw.vti", shifted, "Appended", False, "UInt32",
              encode=False, pieces=3)


if __name__ == "__main__":
    main()
