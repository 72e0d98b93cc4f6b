// Solver output: cell data, masks and ghosts, 2-component arrays, the NRRD vector axis, against
// the same Burgers vortex written as plain point ImageData (tests/data/make_solver_fixtures.py).
#include "core/field/readers/solver_arrays.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/rectilinear_resample.h"
#include "core/streamline/tracer.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

const std::string kDir = std::string(TRACEVOL_TEST_DATA_DIR) + "/solver/";

VectorField reference() { return read_field_file(kDir + "burgers_points.vti"); }

bool has_note(const VectorField& f, const std::string& needle) {
    for (const std::string& n : f.notes()) {
        if (n.find(needle) != std::string::npos) return true;
    }
    return false;
}

double gap(Vec3 a, Vec3 b) {
    const Vec3 d{a.x - b.x, a.y - b.y, a.z - b.z};
    return std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
}

TEST(CellToPoint, ALinearFieldIsExactAtInteriorPointsAndEveryPointIsAMean) {
    // v = (x, 2y, 3z) at the cell centres of a 4 x 3 x 2 point grid (unit spacing): the mean of
    // the 8 cells around an interior point is exact for a linear field.
    const Dims points{4, 3, 3};
    const Dims cells = cell_dims(points);
    ASSERT_EQ(cells, (Dims{3, 2, 2}));
    std::vector<float> c;
    for (int k = 0; k < cells.z; ++k)
        for (int j = 0; j < cells.y; ++j)
            for (int i = 0; i < cells.x; ++i) {
                c.insert(c.end(), {i + 0.5f, 2 * (j + 0.5f), 3 * (k + 0.5f)});
            }
    const std::vector<float> p = cell_to_point(c, points, {});
    ASSERT_EQ(p.size(), 3 * points.count());
    const std::size_t mid = (1 * 3 + 1) * 4 + 1;  // (1, 1, 1)
    EXPECT_FLOAT_EQ(p[3 * mid], 1);
    EXPECT_FLOAT_EQ(p[3 * mid + 1], 2);
    EXPECT_FLOAT_EQ(p[3 * mid + 2], 3);
    // A corner has one cell: its value.
    EXPECT_FLOAT_EQ(p[0], 0.5f);
    EXPECT_FLOAT_EQ(p[1], 1);
    EXPECT_FLOAT_EQ(p[2], 1.5f);
    // Hidden cells are left out; a point with only hidden cells is NaN.
    std::vector<std::uint8_t> valid(cells.count(), 1);
    valid[0] = 0;
    const std::vector<float> q = cell_to_point(c, points, valid);
    EXPECT_TRUE(std::isnan(q[0]));
    EXPECT_FLOAT_EQ(q[3 * 1], 1.5f);  // point (1, 0, 0): only cell (1, 0, 0) is left
}

TEST(CellToPoint, AFlatAxisHasOneLayerOfCells) {
    const Dims points{3, 2, 1};
    ASSERT_EQ(cell_dims(points), (Dims{2, 1, 1}));
    const std::vector<float> p = cell_to_point({1, 0, 0, 3, 0, 0}, points, {});
    EXPECT_FLOAT_EQ(p[0], 1);
    EXPECT_FLOAT_EQ(p[3], 2);
    EXPECT_FLOAT_EQ(p[6], 3);
    EXPECT_FLOAT_EQ(p[9], 1);  // (0, 1, 0)
}

TEST(SolverFixtures, CellDataIsAveragedOntoThePointsInVtiAndLegacy) {
    const VectorField ref = reference();
    for (const char* name : {"burgers_cells.vti", "burgers_cells.vtk"}) {
        SCOPED_TRACE(name);
        const VectorField f = read_field_file(kDir + name);
        ASSERT_EQ(f.dims(), ref.dims());
        EXPECT_EQ(f.origin(), ref.origin());
        EXPECT_TRUE(has_note(f, "cell array 'velocity' averaged onto the points")) << name;
        EXPECT_EQ(f.stats().invalid_count, 0u);
        // The mean of the cell centres around a point is the point's value up to the second
        // derivatives: (h^2 / 8) |d2v/dx2| per axis in the interior, about 2e-3 of the vortex's
        // ~0.5 peak speed here (h = 1/6). Boundary points average one-sided cells: first order,
        // h / 4 |dv/dx|, up to about 0.06.
        double interior = 0, boundary = 0;
        for (int k = 0; k < ref.dims().z; ++k)
            for (int j = 0; j < ref.dims().y; ++j)
                for (int i = 0; i < ref.dims().x; ++i) {
                    const double d = gap(f.at(i, j, k), ref.at(i, j, k));
                    const bool edge = i == 0 || j == 0 || k == 0 || i == ref.dims().x - 1 ||
                                      j == ref.dims().y - 1 || k == ref.dims().z - 1;
                    (edge ? boundary : interior) = std::max(edge ? boundary : interior, d);
                }
        EXPECT_LT(interior, 0.01) << name;
        EXPECT_LT(boundary, 0.08) << name;
    }
    // The two files hold the same cells (ascii with 9 digits, binary float32: within an ulp).
    const VectorField a = read_field_file(kDir + "burgers_cells.vti");
    const VectorField b = read_field_file(kDir + "burgers_cells.vtk");
    ASSERT_EQ(a.data().size(), b.data().size());
    for (std::size_t i = 0; i < a.data().size(); ++i) {
        ASSERT_NEAR(a.data()[i], b.data()[i], 1e-6) << i;
    }
}

TEST(SolverFixtures, ArrayNameFindsACellArray) {
    ReadOptions options;
    options.array_name = "velocity";
    EXPECT_TRUE(has_note(read_field_file(kDir + "burgers_cells.vti", options), "averaged"));
    EXPECT_TRUE(has_note(read_field_file(kDir + "burgers_cells.vtk", options), "averaged"));
    options.array_name = "p";
    try {
        read_field_file(kDir + "burgers_cells.vti", options);
        FAIL() << "a scalar was read as vectors";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("has 1 component; a vector field needs 3"),
                  std::string::npos)
            << e.what();
        EXPECT_NE(std::string(e.what()).find("scalar"), std::string::npos) << e.what();
    }
}

TEST(SolverFixtures, ValidPointMaskMakesPointsInvalidAndLinesEndThereAsInvalidValue) {
    const VectorField f = read_field_file(kDir + "resampled_mask.vti");
    // make_solver_fixtures.py: 360 of the 845 points lie outside r = 0.9.
    EXPECT_EQ(f.stats().invalid_count, 360u);
    EXPECT_TRUE(has_note(f, "vtkValidPointMask marks 360 of 845 points invalid"));
    Vec3 v;
    EXPECT_EQ(f.sample({0.95, 0.95, 0.5}, &v), SampleStatus::Invalid);
    EXPECT_EQ(f.sample({0, 0, 0.5}, &v), SampleStatus::Ok);
    // Backwards the vortex spirals outwards into the masked ring: invalid_value, not the
    // critical_point the zeros there would give.
    IntegrationOptions options;
    const Streamline line = trace_streamline(f, {0.3, 0, 0.5}, options);
    EXPECT_EQ(line.begin_reason, Termination::InvalidValue);
}

TEST(SolverFixtures, HiddenGhostPointsAndCellsAreInvalid) {
    const VectorField ref = reference();
    const VectorField points = read_field_file(kDir + "ghost_points.vtk");
    // i == 0 hidden (13 x 5 points); i == 12 only duplicated, which is valid data.
    EXPECT_EQ(points.stats().invalid_count, 65u);
    EXPECT_FALSE(points.valid(0, 3, 2));
    EXPECT_TRUE(points.valid(12, 3, 2));
    EXPECT_EQ(points.at(12, 3, 2), ref.at(12, 3, 2));
    EXPECT_TRUE(has_note(points, "hidden points"));

    // Cells with ci == 0 hidden: the points of i == 0 have no other cell.
    const VectorField cells = read_field_file(kDir + "ghost_cells.vti");
    EXPECT_EQ(cells.stats().invalid_count, 65u);
    EXPECT_FALSE(cells.valid(0, 6, 1));
    EXPECT_TRUE(cells.valid(1, 6, 1));
    EXPECT_TRUE(has_note(cells, "hidden cells"));
}

TEST(SolverFixtures, TwoComponentsAreUV0OnAFlatSlice) {
    const VectorField ref = reference();
    const VectorField f = read_field_file(kDir + "slice_2d.vti");
    ASSERT_EQ(f.dims(), (Dims{13, 13, 1}));
    EXPECT_EQ(f.flat_axis(), 2);
    EXPECT_TRUE(has_note(f, "2 components, read as (u, v, 0)"));
    for (int j = 0; j < 13; ++j)
        for (int i = 0; i < 13; ++i) {
            const Vec3 a = f.at(i, j, 0), b = ref.at(i, j, 2);
            ASSERT_EQ(a.x, b.x);
            ASSERT_EQ(a.y, b.y);
            ASSERT_EQ(a.z, 0);
        }
}

TEST(SolverFixtures, NrrdWithTheVectorAxisLastEqualsTheReference) {
    const VectorField ref = reference();
    const VectorField f = read_field_file(kDir + "vector_last.nrrd");
    ASSERT_EQ(f.dims(), ref.dims());
    EXPECT_TRUE(has_note(f, "axis 3 (from 'kinds')"));
    for (std::size_t i = 0; i < f.data().size(); ++i) {
        ASSERT_NEAR(f.data()[i], ref.data()[i], 1e-6) << i;  // binary vs 9-digit ascii
    }
}

TEST(RectilinearResample, ALinearFieldIsExactAndEvenCoordinatesAreKept) {
    // v = (x + 2y, 3z, -x) on stretched coordinates: trilinear interpolation reproduces it.
    const AxisCoordinates c{std::vector<double>{0, 0.1, 0.3, 1.0}, {0, 0.5, 2.0}, {-1, 1}};
    std::vector<float> v;
    for (double z : c[2])
        for (double y : c[1])
            for (double x : c[0]) v.insert(v.end(), {float(x + 2 * y), float(3 * z), float(-x)});
    const VectorField f = resample_rectilinear(c, v, 1 << 20, "test");
    // The finest spacing, 0.1, on every axis: 11 x 21 x 21 points over the same box.
    ASSERT_EQ(f.dims(), (Dims{11, 21, 21}));
    EXPECT_EQ(f.bounds().lo, (Vec3{0, 0, -1}));
    EXPECT_NEAR(f.bounds().hi.x, 1.0, 1e-12);
    for (int k = 0; k < 21; ++k)
        for (int j = 0; j < 21; ++j)
            for (int i = 0; i < 11; ++i) {
                const Vec3 p = f.position(i, j, k), got = f.at(i, j, k);
                ASSERT_NEAR(got.x, p.x + 2 * p.y, 1e-5);
                ASSERT_NEAR(got.y, 3 * p.z, 1e-5);
                ASSERT_NEAR(got.z, -p.x, 1e-5);
            }
    ASSERT_EQ(f.notes().size(), 1u);
    EXPECT_NE(f.notes()[0].find("resampled onto a uniform 11 x 21 x 21 grid"), std::string::npos)
        << f.notes()[0];

    // A tight memory limit gives a coarser grid, and says so; one too small for anything fails.
    const VectorField coarse = resample_rectilinear(c, v, 4000, "test");
    EXPECT_LT(coarse.dims().count(), f.dims().count());
    EXPECT_NE(coarse.notes()[0].find("to fit --max-memory"), std::string::npos);
    EXPECT_THROW(resample_rectilinear(c, v, 100, "test"), Error);
    // field.resample.max_points caps the grid the same way.
    ResampleOptions cap;
    cap.max_points = 500;
    const VectorField capped = resample_rectilinear(c, v, 1 << 20, "test", cap);
    EXPECT_LE(capped.dims().count(), 500u);
    EXPECT_GT(capped.dims().count(), 100u);
    EXPECT_NE(capped.notes()[0].find("field.resample.max_points"), std::string::npos);

    // Evenly spaced coordinates are image data already.
    const AxisCoordinates even{std::vector<double>{0, 1, 2, 3}, {0, 0.5, 1.0}, {-1, 1}};
    const VectorField same = resample_rectilinear(even, v, 1 << 20, "test");
    EXPECT_EQ(same.dims(), (Dims{4, 3, 2}));
    EXPECT_EQ(same.spacing(), (Vec3{1, 0.5, 2}));
    EXPECT_EQ(same.data(), v);
}

TEST(RectilinearResample, CoordinatesMustIncrease) {
    const AxisCoordinates c{std::vector<double>{0, 1, 1}, {0, 1}, {0, 1}};
    try {
        resample_rectilinear(c, std::vector<float>(3 * 12), 1 << 20, "f.vtr");
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Unsupported);
        EXPECT_NE(std::string(e.what()).find("x coordinates must increase: value 2"),
                  std::string::npos)
            << e.what();
    }
}

TEST(SolverFixtures, RectilinearGridsMatchTheReferenceWithinTheirInterpolationError) {
    const VectorField ref = reference();
    const VectorField vtr = read_field_file(kDir + "burgers_rect.vtr");
    const VectorField vtk = read_field_file(kDir + "burgers_rect.vtk");
    ASSERT_EQ(vtr.dims(), vtk.dims());
    for (std::size_t i = 0; i < vtr.data().size(); ++i) {
        ASSERT_NEAR(vtr.data()[i], vtk.data()[i], 1e-6) << i;  // ascii vs binary
    }
    EXPECT_TRUE(has_note(vtr, "rectilinear grid of 17 x 15 x 5 points"));
    EXPECT_EQ(vtr.bounds().lo, ref.bounds().lo);
    EXPECT_NEAR(vtr.bounds().hi.x, ref.bounds().hi.x, 1e-6);
    // At the reference's points, both are the vortex up to trilinear interpolation error:
    // (h^2 / 8) |d2v/dx2| with the rectilinear cells' h up to 0.25 at the edges (0.076 in the
    // core, where the curvature is) gives a few 1e-3 of the ~0.6 peak speed. The flow is
    // linear in z, so the 0.25 z-cells add nothing.
    double worst = 0;
    for (int k = 0; k < ref.dims().z; ++k)
        for (int j = 0; j < ref.dims().y; ++j)
            for (int i = 0; i < ref.dims().x; ++i) {
                // The two files' float32 bounds differ in the last bit: clamp onto the grid.
                Vec3 p = ref.position(i, j, k), v;
                for (int a = 0; a < 3; ++a) {
                    p[a] = std::clamp(p[a], vtr.bounds().lo[a], vtr.bounds().hi[a]);
                }
                ASSERT_EQ(vtr.sample(p, &v), SampleStatus::Ok);
                worst = std::max(worst, gap(v, ref.at(i, j, k)));
            }
    EXPECT_LT(worst, 0.01);
}

TEST(SolverFixtures, FieldResampleDimsFixTheRectilinearAndRotatedGridsToo) {
    ReadOptions o;
    o.resample.dims = {9, 8, 3};
    for (const char* name :
         {"burgers_rect.vtr", "burgers_rect.vtk", "burgers_rotated.vti", "burgers_points.vti"}) {
        SCOPED_TRACE(name);
        const VectorField f = read_field_file(kDir + name, o);
        // A uniform image is read as it is: there is nothing to resample.
        const bool image = std::string(name) == "burgers_points.vti";
        EXPECT_EQ(f.dims(), image ? (Dims{13, 13, 5}) : (Dims{9, 8, 3}));
        EXPECT_EQ(has_note(f, "as field.resample.dims asks"), !image);
    }
}

TEST(SolverFixtures, ARotatedImageIsResampledOntoItsBoundingBox) {
    const VectorField ref = reference();
    const VectorField f = read_field_file(kDir + "burgers_rotated.vti");
    EXPECT_TRUE(has_note(f, "rotated image of 13 x 13 x 5 points"));
    // Turned 30 degrees about z: the box grows to (cos 30 + sin 30) = 1.366 of the square; the
    // corners of the box outside the turned square are invalid.
    EXPECT_NEAR(f.bounds().hi.x, 1.3660254, 1e-5);
    EXPECT_NEAR(f.bounds().lo.y, -1.3660254, 1e-5);
    EXPECT_GT(f.stats().invalid_count, 0u);
    Vec3 v;
    EXPECT_EQ(f.sample({1.3, 1.3, 0.5}, &v), SampleStatus::Invalid);
    // Inside, the flow up to two trilinear interpolations (the rotated cells, then the
    // resampled ones), both with h = 1/6: a few 1e-3 of the ~0.6 peak speed, as for the
    // rectilinear grid.
    double worst = 0;
    int compared = 0;
    for (int k = 0; k < ref.dims().z; ++k)
        for (int j = 0; j < ref.dims().y; ++j)
            for (int i = 0; i < ref.dims().x; ++i) {
                if (f.sample(ref.position(i, j, k), &v) != SampleStatus::Ok) continue;
                worst = std::max(worst, gap(v, ref.at(i, j, k)));
                ++compared;
            }
    EXPECT_GT(compared, 400);
    EXPECT_LT(worst, 0.02);
}

TEST(RectilinearResample, AnOrientedGridOfALinearFieldIsExactInside) {
    // Axes (1, 1, 0), (-1, 1, 0), (0, 0, 2) from (0, 0, 0), v = (x, y, z) at its points.
    const std::array<Vec3, 3> axes{Vec3{1, 1, 0}, Vec3{-1, 1, 0}, Vec3{0, 0, 2}};
    const Dims d{3, 3, 2};
    std::vector<float> v;
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const Vec3 p = axes[0] * i + axes[1] * j + axes[2] * k;
                v.insert(v.end(), {float(p.x), float(p.y), float(p.z)});
            }
    const VectorField f = resample_oriented(d, {0, 0, 0}, axes, v, 1 << 20, "test");
    EXPECT_EQ(f.bounds().lo, (Vec3{-2, 0, 0}));
    EXPECT_EQ(f.bounds().hi, (Vec3{2, 4, 2}));
    Vec3 s;
    ASSERT_EQ(f.sample({0, 2, 1}, &s), SampleStatus::Ok);
    EXPECT_NEAR(s.x, 0, 1e-5);
    EXPECT_NEAR(s.y, 2, 1e-5);
    EXPECT_NEAR(s.z, 1, 1e-5);
    EXPECT_EQ(f.sample({-1.9, 0.1, 1}, &s), SampleStatus::Invalid);  // outside the diamond
    // field.resample.max_points caps the axis-aligned grid (4 x 4 x 2 at the finest step).
    EXPECT_EQ(f.dims(), (Dims{4, 4, 2}));
    ResampleOptions cap;
    cap.max_points = 16;
    const VectorField capped = resample_oriented(d, {0, 0, 0}, axes, v, 1 << 20, "test", cap);
    EXPECT_LE(capped.dims().count(), 16u);
    EXPECT_GE(capped.dims().count(), 8u);
    EXPECT_NE(capped.notes()[0].find("field.resample.max_points"), std::string::npos);
}

TEST(RectilinearResample, ARotatedSliceInAnAxisPlaneIsA2DFieldAndATiltedOneIsRefused) {
    // The slice z = 0.5 turned 45 degrees about z: v = (x + 2y, -x, 0) at its points.
    const std::array<Vec3, 3> turned{Vec3{0.5, 0.5, 0}, Vec3{-0.5, 0.5, 0}, Vec3{0, 0, 1}};
    const Dims d{5, 5, 1};
    const auto values = [&](const std::array<Vec3, 3>& axes, Vec3 origin) {
        std::vector<float> v;
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const Vec3 p = origin + axes[0] * i + axes[1] * j;
                v.insert(v.end(), {float(p.x + 2 * p.y), float(-p.x), 0.0f});
            }
        return v;
    };
    const Vec3 origin{0, 0, 0.5};
    const VectorField f =
        resample_oriented(d, origin, turned, values(turned, origin), 1 << 20, "turned.vti");
    EXPECT_EQ(f.flat_axis(), 2);
    EXPECT_NEAR(f.bounds().lo.z, 0.5, 1e-12);
    Vec3 s;
    ASSERT_EQ(f.sample({0, 1, 0.5}, &s), SampleStatus::Ok);  // the square's centre
    EXPECT_NEAR(s.x, 2, 1e-5);
    EXPECT_NEAR(s.y, 0, 1e-5);
    EXPECT_EQ(f.sample({-0.9, 0.1, 0.5}, &s), SampleStatus::Invalid);  // outside the square

    // Tilted about x: the slice's plane is not one of constant x, y or z.
    const std::array<Vec3, 3> tilted{Vec3{0.5, 0, 0}, Vec3{0, 0.4, 0.3}, Vec3{0, -0.6, 0.8}};
    try {
        resample_oriented(d, origin, tilted, values(tilted, origin), 1 << 20, "tilted.vti:byte 9");
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Unsupported);
        const std::string m = e.what();
        EXPECT_NE(m.find("tilted.vti:byte 9"), std::string::npos) << m;
        EXPECT_NE(m.find("tilted plane"), std::string::npos) << m;
        EXPECT_NE(m.find("Filters > Transform"), std::string::npos) << m;
    }
}

}  // namespace
}  // namespace tracevol
