// Curvilinear and unstructured grids resampled onto a uniform grid: against a linear field
// (which every linear cell reproduces exactly), the analytic Burgers vortex, and the same flow
// written as ImageData (tests/data/make_solver_fixtures.py).
#include "core/field/readers/mesh_resample.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/field/readers/field_reader.h"
#include "core/streamline/tracer.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

const std::string kDir = std::string(TRACEVOL_TEST_DATA_DIR) + "/solver/";

// The fixtures' flow (make_solver_fixtures.py: flow).
Vec3 burgers(const Vec3& p) {
    constexpr double kAlpha = 0.5, kGamma = 1.0, kRc = 0.6, kPi = 3.14159265358979323846;
    const double r2 = p.x * p.x + p.y * p.y;
    const double w = r2 < 1e-12 ? kGamma / (2 * kPi * kRc * kRc)
                                : kGamma / (2 * kPi * r2) * (1 - std::exp(-r2 / (kRc * kRc)));
    return {-kAlpha * p.x / 2 - w * p.y, -kAlpha * p.y / 2 + w * p.x, kAlpha * p.z};
}

Vec3 linear(const Vec3& p) { return {p.x + 2 * p.y, 3 * p.z - p.x, 0.5 + p.y}; }

double gap(Vec3 a, Vec3 b) { return length(Vec3{a.x - b.x, a.y - b.y, a.z - b.z}); }

bool has_note(const VectorField& f, const std::string& needle) {
    for (const std::string& n : f.notes()) {
        if (n.find(needle) != std::string::npos) return true;
    }
    return false;
}

std::string all_notes(const VectorField& f) {
    std::string s;
    for (const std::string& n : f.notes()) s += n + "\n";
    return s;
}

ReadOptions dims(int x, int y, int z) {
    ReadOptions o;
    o.resample.dims = {x, y, z};
    return o;
}

// The largest gap between the field's valid samples and `exact`, and how many were valid.
std::pair<double, std::size_t> worst_gap(const VectorField& f, Vec3 (*exact)(const Vec3&)) {
    double worst = 0;
    std::size_t valid = 0;
    for (int k = 0; k < f.dims().z; ++k)
        for (int j = 0; j < f.dims().y; ++j)
            for (int i = 0; i < f.dims().x; ++i) {
                if (!f.valid(i, j, k)) continue;
                ++valid;
                worst = std::max(worst, gap(f.at(i, j, k), exact(f.position(i, j, k))));
            }
    return {worst, valid};
}

std::string write_temp(const std::string& name, const std::string& text) {
    const std::string path =
        ::testing::TempDir() + "/mesh_" + std::to_string(::getpid()) + "_" + name;
    std::ofstream(path, std::ios::binary) << text;
    return path;
}

TEST(MeshResample, EveryLinearCellTypeReproducesALinearFieldExactly) {
    // Hexahedra, voxels, wedges, pyramids and tetrahedra, interior points moved off the grid
    // (so that the hexahedra are not parallelepipeds and Newton's method is needed): the
    // isoparametric interpolation of a linear field is the field, up to float32 storage
    // (values up to ~4, 1e-6 relative).
    const VectorField f = read_field_file(kDir + "linear_mixed.vtu", dims(25, 25, 9));
    EXPECT_EQ(f.dims(), (Dims{25, 25, 9}));
    const auto [worst, valid] = worst_gap(f, linear);
    // The mesh fills its box but for slivers between a hexahedron's curved (bilinear) face and
    // its neighbour's flat triangles, where the moved points make the faces differ: a few
    // samples there are in no cell (and invalid, as ParaView would leave them).
    EXPECT_GT(valid, f.num_samples() * 99 / 100) << all_notes(f);
    EXPECT_LT(worst, 2e-5);
    EXPECT_TRUE(has_note(f, "unstructured grid of")) << all_notes(f);
    EXPECT_TRUE(has_note(f, "TETRA")) << all_notes(f);
    EXPECT_TRUE(has_note(f, "PYRAMID")) << all_notes(f);
    EXPECT_TRUE(has_note(f, "2 cells of lower dimension")) << all_notes(f);
}

TEST(MeshResample, TheDefaultGridFollowsTheMedianCellSizeAndTheBoundsAspect) {
    // 6 x 6 x 4 cells of 1/3 x 1/3 x 1/4 over a 2 x 2 x 1 box: the median cell's shortest
    // side (0.25, less where points moved) gives about 9 x 9 x 5 points, the box's 2:2:1
    // aspect.
    const VectorField f = read_field_file(kDir + "linear_mixed.vtu");
    EXPECT_EQ(f.dims().x, f.dims().y);
    EXPECT_GE(f.dims().x, 8);
    EXPECT_LE(f.dims().x, 11);
    EXPECT_NEAR(double(f.dims().z - 1) / (f.dims().x - 1), 0.5, 0.15);
    EXPECT_TRUE(has_note(f, "the median cell size")) << all_notes(f);
    // A cap on the points coarsens it, keeping the aspect.
    ReadOptions capped;
    capped.resample.max_points = 60;
    const VectorField c = read_field_file(kDir + "linear_mixed.vtu", capped);
    EXPECT_LE(c.num_samples(), 60u);
    EXPECT_TRUE(has_note(c, "coarser than the median cell size")) << all_notes(c);
}

TEST(MeshResample, ResultsDoNotDependOnTheThreadCount) {
    ReadOptions one = dims(31, 29, 11), many = dims(31, 29, 11);
    one.resample.threads = 1;
    many.resample.threads = 4;
    for (const char* name : {"linear_mixed.vtu", "burgers_ogrid.vts"}) {
        SCOPED_TRACE(name);
        const VectorField a = read_field_file(kDir + name, one);
        const VectorField b = read_field_file(kDir + name, many);
        ASSERT_EQ(a.data().size(), b.data().size());
        EXPECT_EQ(0, std::memcmp(a.data().data(), b.data().data(), a.data().size() * 4));
    }
}

TEST(MeshResample, AStructuredGridOnTheReferencePointsIsTheReference) {
    // burgers_grid.vts holds the reference's own points: resampled onto the same 13 x 13 x 5
    // points every sample is a vertex, so the result is the reference (float32 rounding of the
    // interpolation weights, 1e-6).
    const VectorField ref = read_field_file(kDir + "burgers_points.vti");
    const VectorField f = read_field_file(kDir + "burgers_grid.vts", dims(13, 13, 5));
    ASSERT_EQ(f.dims(), ref.dims());
    EXPECT_EQ(f.bounds().lo, ref.bounds().lo);
    for (std::size_t i = 0; i < f.data().size(); ++i) {
        ASSERT_NEAR(f.data()[i], ref.data()[i], 1e-6) << i;
    }
    EXPECT_TRUE(has_note(f, "structured grid of 845 points and 576 cells (576 HEXAHEDRON)"))
        << all_notes(f);
}

TEST(MeshResample, AnOGridIsTheVortexInsideAndInvalidInTheHoleAndTheCorners) {
    const VectorField vts = read_field_file(kDir + "burgers_ogrid.vts", dims(41, 41, 5));
    const VectorField vtk = read_field_file(kDir + "burgers_ogrid.vtk", dims(41, 41, 5));
    ASSERT_EQ(vts.data().size(), vtk.data().size());
    for (std::size_t i = 0; i < vts.data().size(); ++i) {
        const float a = vts.data()[i], b = vtk.data()[i];
        ASSERT_TRUE((std::isnan(a) && std::isnan(b)) || std::abs(a - b) < 1e-6) << i;
    }
    // Inside the mesh, the vortex up to linear interpolation on cells of up to 0.26 (the
    // outer ring's arc) by 0.16 radially: (h^2 / 8) |d2v| is a few 1e-3 of the ~0.6 peak
    // speed; 0.02 leaves room for the chord error of the 24-sided polygon the ring is.
    const auto [worst, valid] = worst_gap(vts, burgers);
    EXPECT_LT(worst, 0.02);
    // Outside: the hole r < 0.2 (minus the polygon's chord) and the box's corners r > 1.
    std::size_t hole = 0, corners = 0;
    for (int k = 0; k < vts.dims().z; ++k)
        for (int j = 0; j < vts.dims().y; ++j)
            for (int i = 0; i < vts.dims().x; ++i) {
                const Vec3 p = vts.position(i, j, k);
                const double r = std::hypot(p.x, p.y);
                if (r < 0.18) {
                    EXPECT_FALSE(vts.valid(i, j, k)) << r;
                    ++hole;
                }
                if (r > 1.01) {
                    EXPECT_FALSE(vts.valid(i, j, k)) << r;
                    ++corners;
                }
                if (r > 0.22 && r < 0.98) {
                    EXPECT_TRUE(vts.valid(i, j, k)) << r;
                }
            }
    EXPECT_GT(hole, 0u);
    EXPECT_GT(corners, 0u);
    EXPECT_EQ(vts.stats().invalid_count, vts.num_samples() - valid);
    EXPECT_TRUE(has_note(vts, "points lie outside the mesh and are invalid")) << all_notes(vts);
}

TEST(MeshResample, LinesEndAtTheMeshsHoleWithInvalidValue) {
    // A seed just outside the hole, flowing inwards (v_r = -alpha r / 2): r reaches 0.2 at
    // t = 4 ln 1.5 = 1.6, before z = 0.25 e^(t / 2) leaves the top at t = 2.8. The line runs
    // into the hole, where samples are invalid, and stops there as at a masked point.
    const VectorField f = read_field_file(kDir + "burgers_ogrid.vts", dims(41, 41, 5));
    IntegrationOptions o;
    const Streamline line = trace_streamline(f, {0.3, 0.0, 0.25}, o);
    EXPECT_EQ(line.end_reason, Termination::InvalidValue);
}

TEST(MeshResample, TetrahedraAreTheVortexWithinTheirInterpolationError) {
    // The reference's cells split into 6 tetrahedra each: linear on h = 1/6 (x, y) by 0.25
    // (z, where the flow is linear): (h^2 / 8) |d2v| is about 4e-3 of the ~0.6 peak speed at
    // the core; the tetrahedra's longer diagonals double it.
    const VectorField vtu = read_field_file(kDir + "burgers_tets.vtu", dims(21, 21, 6));
    const auto [worst, valid] = worst_gap(vtu, burgers);
    EXPECT_EQ(valid, vtu.num_samples());
    EXPECT_LT(worst, 0.02);
    // The vertices themselves are exact: on the reference's own points the result is it.
    const VectorField ref = read_field_file(kDir + "burgers_points.vti");
    const VectorField same = read_field_file(kDir + "burgers_tets.vtu", dims(13, 13, 5));
    for (std::size_t i = 0; i < same.data().size(); ++i) {
        ASSERT_NEAR(same.data()[i], ref.data()[i], 1e-6) << i;
    }
    // Legacy ASCII 5.1 (OFFSETS / CONNECTIVITY) and BINARY 4.2 (CELLS count id ...) files
    // of the same mesh give the same bytes.
    for (const char* name : {"burgers_tets.vtk", "burgers_tets42.vtk"}) {
        SCOPED_TRACE(name);
        const VectorField vtk = read_field_file(kDir + name, dims(21, 21, 6));
        ASSERT_EQ(vtk.data().size(), vtu.data().size());
        for (std::size_t i = 0; i < vtk.data().size(); ++i) {
            ASSERT_NEAR(vtk.data()[i], vtu.data()[i], 1e-6) << i;
        }
    }
}

TEST(MeshResample, CellDataIsAveragedOntoThePointsAndMaskedPointsAreInvalid) {
    // burgers_cells.vtu: the hexahedra of burgers_cells.vti with its cell data, and a
    // vtkValidPointMask of 0 at i == 0. Onto the same points, it is burgers_cells.vti read as
    // image data (which averages the cells onto the points the same way), where the mask is 1;
    // samples of cells with a masked corner (x < -1 + 1/6) are invalid.
    const VectorField img = read_field_file(kDir + "burgers_cells.vti");
    const VectorField f = read_field_file(kDir + "burgers_cells.vtu", dims(13, 13, 5));
    ASSERT_EQ(f.dims(), img.dims());
    std::size_t invalid = 0;
    for (int k = 0; k < 5; ++k)
        for (int j = 0; j < 13; ++j)
            for (int i = 0; i < 13; ++i) {
                if (i == 0) {
                    EXPECT_FALSE(f.valid(i, j, k));
                    ++invalid;
                    continue;
                }
                // A point shared with a cell that has a masked corner may come from that
                // cell (first in file order): invalid too. Elsewhere it is the image's.
                if (!f.valid(i, j, k)) {
                    EXPECT_EQ(i, 1);
                    ++invalid;
                    continue;
                }
                EXPECT_LT(gap(f.at(i, j, k), img.at(i, j, k)), 1e-6) << i << " " << j << " " << k;
            }
    EXPECT_EQ(f.stats().invalid_count, invalid);
    EXPECT_TRUE(has_note(f, "cell array 'velocity' averaged onto the points")) << all_notes(f);
    EXPECT_TRUE(has_note(f, "vtkValidPointMask")) << all_notes(f);
}

TEST(MeshResample, AFlatStructuredGridIsA2DSlice) {
    // slice_2d.vts is slice_2d.vti as quads: a 13 x 13 x 1 field at z = 0.5.
    const VectorField img = read_field_file(kDir + "slice_2d.vti");
    const VectorField f = read_field_file(kDir + "slice_2d.vts", dims(13, 13, 1));
    ASSERT_EQ(f.dims(), (Dims{13, 13, 1}));
    EXPECT_EQ(f.flat_axis(), 2);
    EXPECT_DOUBLE_EQ(f.origin().z, 0.5);
    for (std::size_t i = 0; i < f.data().size(); ++i) {
        ASSERT_NEAR(f.data()[i], img.data()[i], 1e-6) << i;
    }
    // The default grid is flat too.
    EXPECT_EQ(read_field_file(kDir + "slice_2d.vts").dims().z, 1);
}

// A flat mesh in z = 0.25 (points as x y pairs), its cells, v = linear() at its points.
struct FlatMesh {
    Mesh mesh;
    std::vector<float> values;
};

FlatMesh flat_mesh(const std::vector<double>& xy,
                   const std::vector<std::vector<std::int64_t>>& cells,
                   const std::vector<std::uint8_t>& types) {
    FlatMesh f;
    for (std::size_t i = 0; i < xy.size(); i += 2) {
        f.mesh.points.insert(f.mesh.points.end(), {xy[i], xy[i + 1], 0.25});
        const Vec3 v = linear({xy[i], xy[i + 1], 0.25});
        f.values.insert(f.values.end(), {float(v.x), float(v.y), float(v.z)});
    }
    for (const auto& c : cells) {
        f.mesh.connectivity.insert(f.mesh.connectivity.end(), c.begin(), c.end());
        f.mesh.offsets.push_back(std::int64_t(f.mesh.connectivity.size()));
    }
    f.mesh.types = types;
    return f;
}

TEST(MeshResample, AFlatMeshOfPolygonsAndStripsIsSampledAsTriangles) {
    // A convex hexagon on [0, 2] x [0, 1] and a triangle strip on [2, 4] x [0, 1]; every point
    // of the two cells reproduces the linear field exactly.
    const FlatMesh f =
        flat_mesh({0, 0, 1, 0, 2, 0, 2, 1, 1, 1, 0, 1,  // hexagon, with collinear vertices
                   3, 0, 4, 0, 3, 1, 4, 1},             // strip: (2,0) (3,0) ... alternating
                  {{0, 1, 2, 3, 4, 5}, {2, 3, 6, 8, 7, 9}}, {kVtkPolygon, kVtkTriangleStrip});
    check_mesh(f.mesh, "flat.vtu");
    ResampleOptions o;
    o.dims = {9, 5, 1};
    const VectorField field =
        resample_mesh(f.mesh, f.values, "unstructured grid", o, 1 << 24, "flat.vtu");
    ASSERT_EQ(field.dims(), (Dims{9, 5, 1}));
    for (int j = 0; j < 5; ++j)
        for (int i = 0; i < 9; ++i) {
            const Vec3 p = field.position(i, j, 0);
            ASSERT_TRUE(field.valid(i, j, 0)) << p.x << " " << p.y;
            ASSERT_LT(gap(field.at(i, j, 0), linear(p)), 1e-5) << p.x << " " << p.y;
        }
    EXPECT_TRUE(has_note(field, "1 polygons and 1 triangle strips are sampled as 8 triangles"))
        << all_notes(field);
}

TEST(MeshResample, ANonConvexPolygonAndATiltedSliceAreRefused) {
    // An L-shaped hexagon: fanned from vertex 0 its triangles would cover the notch.
    const FlatMesh l =
        flat_mesh({0, 0, 2, 0, 2, 1, 1, 1, 1, 2, 0, 2}, {{0, 1, 2, 3, 4, 5}}, {kVtkPolygon});
    ResampleOptions o;
    try {
        resample_mesh(l.mesh, l.values, "unstructured grid", o, 1 << 24, "l.vtu:byte 120");
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Unsupported);
        const std::string m = e.what();
        EXPECT_NE(m.find("l.vtu:byte 120"), std::string::npos) << m;
        EXPECT_NE(m.find("cell 0 (VTK_POLYGON (7)) of the flat mesh is not convex"),
                  std::string::npos)
            << m;
        EXPECT_NE(m.find("Filters > Triangulate"), std::string::npos) << m;
    }
    // A star pentagon turns one way at every vertex but twice around.
    std::vector<double> star;
    for (int i = 0; i < 5; ++i) {
        const double a = 2 * 3.14159265358979 * (2 * i) / 5;
        star.insert(star.end(), {std::cos(a), std::sin(a)});
    }
    const FlatMesh s = flat_mesh(star, {{0, 1, 2, 3, 4}}, {kVtkPolygon});
    EXPECT_THROW(resample_mesh(s.mesh, s.values, "unstructured grid", o, 1 << 24, "s.vtu"), Error);
    // Quads in the plane z = x: a slice, but not in a plane of constant x, y or z.
    FlatMesh t = flat_mesh({0, 0, 1, 0, 1, 1, 0, 1}, {{0, 1, 2, 3}}, {kVtkQuad});
    for (std::size_t p = 0; p < 4; ++p) t.mesh.points[3 * p + 2] = t.mesh.points[3 * p];
    try {
        resample_mesh(t.mesh, t.values, "unstructured grid", o, 1 << 24, "t.vtu");
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Unsupported);
        EXPECT_NE(std::string(e.what()).find("2-D slice in a tilted plane"), std::string::npos)
            << e.what();
    }
}

std::string one_cell_vtu(int type, const std::string& ids, const std::string& offsets) {
    return "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\">\n"
           "<UnstructuredGrid><Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">\n"
           "<PointData><DataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\" "
           "format=\"ascii\">0 0 0 1 0 0 0 1 0 0 0 1</DataArray></PointData>\n"
           "<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">"
           "0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>\n<Cells>"
           "<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">" +
           ids + "</DataArray><DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">" +
           offsets + "</DataArray><DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">" +
           std::to_string(type) + "</DataArray></Cells>\n</Piece></UnstructuredGrid></VTKFile>\n";
}

std::string message_of(const std::string& path, const ReadOptions& o = {}) {
    try {
        read_field_file(path, o);
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

TEST(MeshResample, OneTetrahedronIsExactAndOutsideItIsInvalid) {
    const std::string path = write_temp("tet.vtu", one_cell_vtu(10, "0 1 2 3", "4"));
    const VectorField f = read_field_file(path, dims(5, 5, 5));
    Vec3 v;
    ASSERT_EQ(f.sample({0.2, 0.3, 0.1}, &v), SampleStatus::Ok);
    EXPECT_NEAR(v.x, 0.2, 1e-6);
    EXPECT_NEAR(v.y, 0.3, 1e-6);
    EXPECT_NEAR(v.z, 0.1, 1e-6);
    EXPECT_FALSE(f.valid(4, 4, 4));  // (1, 1, 1): beyond the slanted face
    EXPECT_TRUE(f.valid(0, 0, 0));
}

TEST(MeshResample, RefusalsNameTheCellAndTheFilterThatConvertsIt) {
    const std::string poly = write_temp("poly.vtu", one_cell_vtu(42, "0 1 2 3", "4"));
    const std::string m = message_of(poly);
    EXPECT_NE(m.find("VTK_POLYHEDRON (42)"), std::string::npos) << m;
    EXPECT_NE(m.find("Tetrahedralize"), std::string::npos) << m;
    EXPECT_NE(m.find(poly), std::string::npos) << m;
    const std::string quadratic = write_temp("quad.vtu", one_cell_vtu(24, "0 1 2 3", "4"));
    EXPECT_NE(message_of(quadratic).find("VTK_QUADRATIC_TETRA (24)"), std::string::npos);
    EXPECT_NE(message_of(quadratic).find("Tessellate"), std::string::npos);
    const std::string bad_id = write_temp("id.vtu", one_cell_vtu(10, "0 1 2 9", "4"));
    EXPECT_NE(message_of(bad_id).find("connectivity entry 3"), std::string::npos)
        << message_of(bad_id);
    const std::string short_cell = write_temp("short.vtu", one_cell_vtu(12, "0 1 2 3", "4"));
    EXPECT_NE(message_of(short_cell).find("has 4 points; it needs 8"), std::string::npos)
        << message_of(short_cell);
    const std::string offsets = write_temp("off.vtu", one_cell_vtu(10, "0 1 2 3", "7"));
    EXPECT_NE(message_of(offsets).find("connectivity"), std::string::npos) << message_of(offsets);
    // A fixed grid beyond the memory limit is refused before it is allocated.
    ReadOptions huge = dims(2000, 2000, 2000);
    huge.memory_limit = 64 << 20;
    const std::string tet = write_temp("tet2.vtu", one_cell_vtu(10, "0 1 2 3", "4"));
    EXPECT_NE(message_of(tet, huge).find("limit"), std::string::npos) << message_of(tet, huge);
}

TEST(MeshResample, StructuredMeshNumbersItsCellsAsVtk) {
    std::vector<double> pts;
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 3; ++i) pts.insert(pts.end(), {double(i), double(j), double(k)});
    const Mesh m = structured_mesh({3, 2, 2}, pts);
    ASSERT_EQ(m.num_cells(), 2u);
    const std::vector<std::int64_t> first(m.connectivity.begin(), m.connectivity.begin() + 8);
    EXPECT_EQ(first, (std::vector<std::int64_t>{0, 1, 4, 3, 6, 7, 10, 9}));
    const Mesh q = structured_mesh({3, 2, 1}, std::vector<double>(18));
    EXPECT_EQ(q.types[0], kVtkQuad);
    EXPECT_EQ(q.connectivity.size(), 8u);
}

TEST(VtkCollection, ParallelAndMultiblockPiecesAreMergedThenResampled) {
    // Each file holds the reference in two pieces (hexahedra, a structured grid, images) that
    // share their boundary points: merged and resampled onto the reference's points it is the
    // reference (every sample a vertex, 1e-6).
    const VectorField ref = read_field_file(kDir + "burgers_points.vti");
    for (const char* name : {"burgers_split.pvtu", "burgers_blocks.vtm", "burgers_split.pvti"}) {
        SCOPED_TRACE(name);
        const VectorField f = read_field_file(kDir + name, dims(13, 13, 5));
        ASSERT_EQ(f.dims(), ref.dims());
        EXPECT_EQ(f.stats().invalid_count, 0u) << all_notes(f);
        for (std::size_t i = 0; i < f.data().size(); ++i) {
            ASSERT_NEAR(f.data()[i], ref.data()[i], 1e-6) << i;
        }
        EXPECT_TRUE(has_note(f, "(2 pieces: burgers_split_0.")) << all_notes(f);
    }
}

// A .vtu of unit-square hexahedra stacked in z from z0, with cell vectors (vx[c], 0, 0) and,
// when `ghosts` is given, a vtkGhostType cell array.
std::string hex_column_vtu(int z0, const std::vector<float>& vx, const std::string& ghosts = "") {
    const int cells = int(vx.size());
    std::string pts, conn, offs, types, vel;
    for (int k = 0; k <= cells; ++k) {
        for (const char* xy : {"0 0 ", "1 0 ", "1 1 ", "0 1 "}) {
            pts += xy + std::to_string(z0 + k) + " ";
        }
    }
    for (int c = 0; c < cells; ++c) {
        for (int v = 0; v < 8; ++v) conn += std::to_string(4 * c + v) + " ";
        offs += std::to_string(8 * (c + 1)) + " ";
        types += "12 ";
        vel += std::to_string(vx[c]) + " 0 0 ";
    }
    const auto array = [](const std::string& type, const std::string& name, int comps,
                          const std::string& text) {
        return "<DataArray type=\"" + type + "\" Name=\"" + name + "\" NumberOfComponents=\"" +
               std::to_string(comps) + "\" format=\"ascii\">" + text + "</DataArray>\n";
    };
    return "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\">\n"
           "<UnstructuredGrid><Piece NumberOfPoints=\"" +
           std::to_string(4 * (cells + 1)) + "\" NumberOfCells=\"" + std::to_string(cells) +
           "\">\n<CellData>" + array("Float32", "velocity", 3, vel) +
           (ghosts.empty() ? "" : array("UInt8", "vtkGhostType", 1, ghosts)) +
           "</CellData>\n<Points>" + array("Float32", "Points", 3, pts) + "</Points>\n<Cells>" +
           array("Int32", "connectivity", 1, conn) + array("Int32", "offsets", 1, offs) +
           array("UInt8", "types", 1, types) + "</Cells>\n</Piece></UnstructuredGrid></VTKFile>\n";
}

TEST(VtkCollection, CellDataIsAveragedAcrossPiecesAndGhostCellsCountOnce) {
    // Piece 0: the cell z in [0, 1] with vx = 1. Piece 1: its ghost copy of that cell
    // (vtkGhostType 1, duplicate) and its own cell z in [1, 2] with vx = 3. Merged, the points
    // at z = 1 are the mean of the two real cells, 2; per piece they would be 1 or 3, and with
    // the ghost counted (1 + 1 + 3) / 3.
    const std::string dir = ::testing::TempDir() + "/merge_" + std::to_string(::getpid());
    std::filesystem::create_directories(dir);
    std::ofstream(dir + "/p0.vtu") << hex_column_vtu(0, {1});
    std::ofstream(dir + "/p1.vtu") << hex_column_vtu(0, {1, 3}, "1 0");
    std::ofstream(dir + "/case.vtm")
        << "<?xml version=\"1.0\"?>\n<VTKFile type=\"vtkMultiBlockDataSet\">"
           "<vtkMultiBlockDataSet><DataSet index=\"0\" file=\"p0.vtu\"/>"
           "<DataSet index=\"1\" file=\"p1.vtu\"/></vtkMultiBlockDataSet></VTKFile>\n";
    const VectorField f = read_field_file(dir + "/case.vtm", dims(2, 2, 3));
    ASSERT_EQ(f.dims(), (Dims{2, 2, 3}));
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 2; ++i) {
            EXPECT_NEAR(f.at(i, j, 0).x, 1, 1e-6);
            EXPECT_NEAR(f.at(i, j, 1).x, 2, 1e-6) << all_notes(f);
            EXPECT_NEAR(f.at(i, j, 2).x, 3, 1e-6);
        }
    EXPECT_TRUE(has_note(f, "points merged into 12 where they coincide")) << all_notes(f);
    EXPECT_TRUE(has_note(f, "leaving out 1 ghost cells")) << all_notes(f);
    // The order of the pieces does not change the values.
    std::ofstream(dir + "/case.vtm")
        << "<?xml version=\"1.0\"?>\n<VTKFile type=\"vtkMultiBlockDataSet\">"
           "<vtkMultiBlockDataSet><DataSet index=\"0\" file=\"p1.vtu\"/>"
           "<DataSet index=\"1\" file=\"p0.vtu\"/></vtkMultiBlockDataSet></VTKFile>\n";
    const VectorField g = read_field_file(dir + "/case.vtm", dims(2, 2, 3));
    ASSERT_EQ(g.data().size(), f.data().size());
    for (std::size_t i = 0; i < f.data().size(); ++i) EXPECT_NEAR(g.data()[i], f.data()[i], 1e-6);
}

TEST(VtkCollection, PiecesOutsideTheFilesFolderAreRefusedBeforeAnyIsOpened) {
    const std::string dir = ::testing::TempDir() + "/coll_" + std::to_string(::getpid());
    std::filesystem::create_directories(dir + "/inner");
    std::filesystem::copy_file(kDir + "burgers_split_0.vtu", dir + "/piece.vtu",
                               std::filesystem::copy_options::overwrite_existing);
    const auto vtm = [&](const std::string& file) {
        const std::string path = dir + "/inner/case.vtm";
        std::ofstream(path) << "<?xml version=\"1.0\"?>\n<VTKFile type=\"vtkMultiBlockDataSet\">"
                               "<vtkMultiBlockDataSet><DataSet index=\"0\" file=\""
                            << file << "\"/></vtkMultiBlockDataSet></VTKFile>\n";
        return path;
    };
    const std::string up = message_of(vtm("../piece.vtu"));
    EXPECT_NE(up.find("piece '../piece.vtu' leaves the folder ('..')"), std::string::npos) << up;
    EXPECT_NE(up.find("case.vtm:byte "), std::string::npos) << up;
    const std::string abs = message_of(vtm(dir + "/piece.vtu"));
    EXPECT_NE(abs.find("is an absolute path"), std::string::npos) << abs;
    std::filesystem::remove(dir + "/inner/link.vtu");
    std::filesystem::create_symlink(dir + "/piece.vtu", dir + "/inner/link.vtu");
    const std::string link = message_of(vtm("link.vtu"));
    EXPECT_NE(link.find("leads outside the folder through a link"), std::string::npos) << link;
    const std::string missing = message_of(vtm("nothere.vtu"));
    EXPECT_NE(missing.find("does not exist beside case.vtm"), std::string::npos) << missing;
    // Inside the folder it reads; an upload (no external files) is refused outright.
    std::filesystem::copy_file(kDir + "burgers_split_0.vtu", dir + "/inner/piece.vtu",
                               std::filesystem::copy_options::overwrite_existing);
    EXPECT_NO_THROW(read_field_file(vtm("piece.vtu")));
    ReadOptions upload;
    upload.allow_external_files = false;
    EXPECT_NE(message_of(vtm("piece.vtu"), upload).find("names its pieces in other files"),
              std::string::npos);
}

}  // namespace
}  // namespace tracevol
