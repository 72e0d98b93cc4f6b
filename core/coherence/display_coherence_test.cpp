// Tests of display_coherence: the box filter puts a boundary between two lines' coherence where
// it is (no voxel stairs), it is the exact coherence away from boundaries, its bytes do not
// depend on the thread count, and resample_trilinear.
#include "core/coherence/display_coherence.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/testing/straight_line.h"

namespace tracevol {
namespace {

using test_support::straight;

// v = (1, 0, 0) on the unit box, n^3 samples.
VectorField uniform_x(int n) {
    std::vector<float> data;
    for (int i = 0; i < n * n * n; ++i) data.insert(data.end(), {1, 0, 0});
    const double h = 1.0 / (n - 1);
    return VectorField({n, n, n}, {0, 0, 0}, {h, h, h}, std::move(data));
}

// Line A along x at y = 0.25, z = 0.5 (c = 1 where it is nearest) and line B along z at
// x = 0.7, y = 0.75 (c = 0). In the slice z = 0.5 they are equally near on y = (x - 0.7)^2 +
// 0.5. Per column of that slice, how far (in voxels) the c = 0.5 crossing along y lies from it:
// the worst and the root mean square over the columns.
struct BoundaryError {
    double worst = 0, rms = 0;
};
BoundaryError boundary_error(const std::vector<float>& c, const VoxelGrid& grid) {
    const int k = grid.dims.z / 2;
    const double h = grid.spacing.y;
    double worst = 0, sum2 = 0;
    int n = 0;
    for (int i = 0; i < grid.dims.x; ++i) {
        const double x = grid.position(i, 0, k).x;
        const double boundary = (x - 0.7) * (x - 0.7) + 0.5;
        for (int j = 0; j + 1 < grid.dims.y; ++j) {
            const double a = c[grid.index(i, j, k)] - 0.5, b = c[grid.index(i, j + 1, k)] - 0.5;
            if ((a >= 0) == (b >= 0)) continue;
            const double y = (j + a / (a - b)) * h;
            worst = std::max(worst, std::abs(y - boundary) / h);
            sum2 += (y - boundary) * (y - boundary) / (h * h);
            ++n;
        }
    }
    return {worst, n > 0 ? std::sqrt(sum2 / n) : 1e9};
}

TEST(DisplayCoherence, ABoundaryBetweenTwoLinesLiesWhereItIsNotOnVoxelStairs) {
    const VectorField field = uniform_x(33);
    const VoxelGrid grid = VoxelGrid::of(field);
    const std::vector<Streamline> lines = {straight({0, 0.25, 0.5}, {1, 0.25, 0.5}),
                                           straight({0.7, 0.75, 0}, {0.7, 0.75, 1})};
    NearestLineField nearest(grid);
    CoherenceVolume exact(field, grid);
    exact.update(nearest, nearest.add_lines(lines));
    const std::vector<float> shown = display_coherence(field, nearest, exact, {});
    // The voxels' own values jump from 1 to 0 between two voxels: the crossing sits half-way,
    // up to half a voxel from the boundary, in steps (stairs on a coherence slice).
    const BoundaryError stairs = boundary_error(exact.coherence(), grid);
    const BoundaryError filtered = boundary_error(shown, grid);
    // Measured: worst 0.50 and rms 0.29 voxels exact, 0.19 and 0.10 filtered.
    EXPECT_GT(stairs.rms, 0.2);
    EXPECT_LT(filtered.rms, 0.12) << "exact " << stairs.rms;
    EXPECT_LT(filtered.worst, 0.25) << "exact " << stairs.worst;
    // Away from the boundary the filter changes nothing: both sides are constant.
    for (const std::size_t v : {grid.index(16, 4, 16), grid.index(22, 30, 16)})
        EXPECT_EQ(shown[v], exact.coherence()[v]);
}

TEST(DisplayCoherence, TheSameBytesForAnyThreadCount) {
    const VectorField field = uniform_x(20);
    const VoxelGrid grid = VoxelGrid::spanning(field.bounds(), {17, 19, 21});
    const std::vector<Streamline> lines = {straight({0, 0.2, 0.5}, {1, 0.3, 0.4}),
                                           straight({0.6, 0.7, 0}, {0.7, 0.8, 1})};
    NearestLineField nearest(grid);
    CoherenceVolume exact(field, grid);
    exact.update(nearest, nearest.add_lines(lines));
    CoherenceOptions one, four;
    one.threads = 1;
    four.threads = 4;
    const std::vector<float> a = display_coherence(field, nearest, exact, one);
    EXPECT_EQ(a, display_coherence(field, nearest, exact, four));
    EXPECT_NE(a, exact.coherence());  // the boundary's voxels were filtered
}

TEST(DisplayCoherence, ResampleTrilinearIsExactOnALinearFunctionAndMarksWhatLiesOutside) {
    const VoxelGrid from = VoxelGrid::spanning({{0, 0, 0}, {1, 1, 1}}, {5, 6, 7});
    std::vector<float> values(from.count());
    for (int k = 0; k < 7; ++k)
        for (int j = 0; j < 6; ++j)
            for (int i = 0; i < 5; ++i) {
                const Vec3 p = from.position(i, j, k);
                values[from.index(i, j, k)] = float(1 + 2 * p.x - 3 * p.y + 0.5 * p.z);
            }
    // A finer grid reaching 0.1 past the box on every side.
    const VoxelGrid to = VoxelGrid::spanning({{-0.1, -0.1, -0.1}, {1.1, 1.1, 1.1}}, {13, 13, 13});
    const std::vector<float> out = resample_trilinear(values, from, to, -7);
    for (int k = 0; k < 13; ++k)
        for (int j = 0; j < 13; ++j)
            for (int i = 0; i < 13; ++i) {
                const Vec3 p = to.position(i, j, k);
                const bool inside = p.x >= -1e-9 && p.x <= 1 + 1e-9 && p.y >= -1e-9 &&
                                    p.y <= 1 + 1e-9 && p.z >= -1e-9 && p.z <= 1 + 1e-9;
                const float got = out[to.index(i, j, k)];
                if (inside)
                    EXPECT_NEAR(got, 1 + 2 * p.x - 3 * p.y + 0.5 * p.z, 1e-5) << i << j << k;
                else
                    EXPECT_EQ(got, -7) << i << j << k;
            }
}

}  // namespace
}  // namespace tracevol
