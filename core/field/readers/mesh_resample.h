// Curvilinear and unstructured meshes (VTK StructuredGrid, UnstructuredGrid and their legacy
// forms) onto the uniform grid a VectorField holds, as ParaView's Resample To Image does: each
// sample is located in a cell through a uniform bin grid of the cells' bounding boxes, then
// interpolated with that cell's linear shape functions (barycentric coordinates for tetrahedra
// and triangles, Newton inversion of the trilinear map for hexahedra, wedges, pyramids, quads).
// Samples in no cell are NaN (invalid). Written by hand rather than with VTK: see the README's
// Fields section. Depends on vector_field.h, field_reader.h (ResampleOptions), parallel.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/vector_field.h"

namespace tracevol {

// VTK's cell type numbers (vtkCellType.h) that resample_mesh knows.
enum VtkCell : std::uint8_t {
    kVtkEmptyCell = 0,
    kVtkVertex = 1,
    kVtkPolyVertex = 2,
    kVtkLine = 3,
    kVtkPolyLine = 4,
    kVtkTriangle = 5,
    kVtkTriangleStrip = 6,
    kVtkPolygon = 7,
    kVtkPixel = 8,
    kVtkQuad = 9,
    kVtkTetra = 10,
    kVtkVoxel = 11,
    kVtkHexahedron = 12,
    kVtkWedge = 13,
    kVtkPyramid = 14,
};

// "VTK_HEXAHEDRON (12)", or "cell type 200" for a number VTK does not define.
std::string vtk_cell_name(int type);

struct Mesh {
    std::vector<double> points;            // x y z per point
    std::vector<std::int64_t> offsets{0};  // cell c: connectivity[offsets[c], offsets[c + 1])
    std::vector<std::int64_t> connectivity;
    std::vector<std::uint8_t> types;  // VTK cell type per cell; kVtkEmptyCell is skipped
    std::uint64_t num_points() const { return points.size() / 3; }
    std::uint64_t num_cells() const { return types.size(); }
    std::uint64_t bytes() const {
        return points.size() * 8 + offsets.size() * 8 + connectivity.size() * 8 + types.size();
    }
};

// The cells of a structured grid of `dims` points (x fastest, `points` 3 doubles each):
// hexahedra, or quads when one axis has a single point. The caller has checked the size.
Mesh structured_mesh(Dims dims, std::vector<double> points);

// A dataset before resampling: its points and cells, the vectors on its points (cell data
// averaged onto them, masked points NaN), and what the reader did.
struct MeshField {
    Mesh mesh;
    std::vector<float> values;  // 3 per point
    std::vector<std::string> notes;
    // For merging pieces: the cell vectors before averaging (3 per cell) when the vectors are
    // cell data, and which cells count (0: hidden or a duplicate of another piece's cell, from
    // vtkGhostType; empty = all).
    std::vector<float> cell_values;
    std::vector<std::uint8_t> cell_valid;
};

// Any VTK XML dataset (.vti, .vtr, .vts, .vtu; images and rectilinear grids as hexahedra) as a
// MeshField, for merging the pieces of a parallel or multiblock file (vti_reader.cpp).
MeshField read_vtk_xml_mesh(const std::string& path, const ReadOptions& options);

// Throws Error naming `context`, the cell and what to do instead, for: a cell type other than
// the linear ones above (polyhedra, quadratic and higher-order cells: Unsupported), a wrong
// vertex count, a point id out of range, offsets that decrease, or a point that is not finite.
void check_mesh(const Mesh& mesh, const std::string& context);

// Per-point vectors from per-cell vectors (3 floats each), as vtkCellDataToPointData: each
// point gets the mean of the cells that use it, leaving out empty cells and those whose
// `cell_valid` entry is 0 (empty = all valid); a point of no such cell is NaN.
std::vector<float> mesh_cell_to_point(const Mesh& mesh, const std::vector<float>& cells,
                                      const std::vector<std::uint8_t>& cell_valid);

// The field of `values` (3 floats per mesh point) on a uniform grid over the mesh's bounds:
// `options.dims` points per axis, or automatically the bounds at the median cell size (capped
// by options.max_points and `memory_limit`, keeping the aspect). A flat axis (all points at one
// coordinate) gives a 2-D field of the mesh's 2-D cells (triangle strips split, convex polygons
// fanned into triangles; a non-convex polygon throws Unsupported, as do 2-D cells in a tilted
// plane); otherwise the 3-D cells are used and lower-dimensional ones skipped. A note says what was
// resampled onto what, and in how long. `what` names the source ("unstructured grid"); errors name
// `context`.
VectorField resample_mesh(const Mesh& mesh, const std::vector<float>& values,
                          const std::string& what, const ResampleOptions& options,
                          std::uint64_t memory_limit, const std::string& context);

}  // namespace tracevol
