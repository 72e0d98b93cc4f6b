#include "core/trace/drawable_hull.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace tracevol {
namespace {

// d on an uneven grid (blocks cut short at the far faces), away from the origin and not cubic.
VoxelGrid uneven_grid() {
    VoxelGrid g;
    g.dims = {11, 7, 9};
    g.origin = {350000.0, -20.0, 4.5};
    g.spacing = {2.0, 3.0, 0.5};
    return g;
}

// The distance to the nearest of a few random points, as a trace volume's d would be.
std::vector<float> random_d(const VoxelGrid& g, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    const Box box = g.bounds();
    std::vector<Vec3> points(3);
    for (Vec3& p : points)
        for (int a = 0; a < 3; ++a) p[a] = box.lo[a] + (box.hi[a] - box.lo[a]) * u(rng);
    std::vector<float> d(g.count());
    for (int k = 0; k < g.dims.z; ++k)
        for (int j = 0; j < g.dims.y; ++j)
            for (int i = 0; i < g.dims.x; ++i) {
                double m = 1e300;
                for (const Vec3& p : points) m = std::min(m, length(g.position(i, j, k) - p));
                d[g.index(i, j, k)] = float(m);
            }
    return d;
}

// The trilinear value at p, as a sampler of the voxel-centred volume takes it.
double filtered(const std::vector<float>& d, const VoxelGrid& g, const Vec3& p) {
    int c[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
        const double u = (p[a] - g.origin[a]) / g.spacing[a];
        c[a] = std::clamp(int(std::floor(u)), 0, g.dims[a] - 2);
        f[a] = u - c[a];
    }
    double s = 0;
    for (int corner = 0; corner < 8; ++corner) {
        const int di = corner & 1, dj = (corner >> 1) & 1, dk = corner >> 2;
        const double w = (di ? f[0] : 1 - f[0]) * (dj ? f[1] : 1 - f[1]) * (dk ? f[2] : 1 - f[2]);
        s += w * d[g.index(c[0] + di, c[1] + dj, c[2] + dk)];
    }
    return s;
}

TEST(DrawableHull, EachBlockHoldsTheLeastOfTheVoxelsItsCellsInterpolate) {
    const VoxelGrid g = uneven_grid();
    const std::vector<float> d = random_d(g, 7);
    for (int factor : {1, 3, 4}) {
        const DistanceBlocks b = distance_blocks(d.data(), g, factor, 2);
        ASSERT_EQ(b.dims.x, (g.dims.x - 1 + factor - 1) / factor) << factor;
        ASSERT_EQ(b.dims.y, (g.dims.y - 1 + factor - 1) / factor) << factor;
        ASSERT_EQ(b.dims.z, (g.dims.z - 1 + factor - 1) / factor) << factor;
        for (int bk = 0; bk < b.dims.z; ++bk)
            for (int bj = 0; bj < b.dims.y; ++bj)
                for (int bi = 0; bi < b.dims.x; ++bi) {
                    float m = 1e30f;
                    for (int k = bk * factor; k <= std::min(bk * factor + factor, g.dims.z - 1);
                         ++k)
                        for (int j = bj * factor; j <= std::min(bj * factor + factor, g.dims.y - 1);
                             ++j)
                            for (int i = bi * factor;
                                 i <= std::min(bi * factor + factor, g.dims.x - 1); ++i)
                                m = std::min(m, d[g.index(i, j, k)]);
                    EXPECT_EQ(b.least[b.dims.x * (b.dims.y * bk + bj) + bi], m)
                        << factor << " " << bi << " " << bj << " " << bk;
                }
        // The thread count changes nothing.
        EXPECT_EQ(distance_blocks(d.data(), g, factor, 1).least, b.least);
    }
}

// A ray from outside crosses a closed surface an even number of times; counted here with
// the faces as axis-aligned rectangles, for rays in general position.
int crossings(const std::vector<float>& tris, const Vec3& o, const Vec3& dir) {
    int n = 0;
    for (std::size_t f = 0; f < tris.size(); f += 18) {
        Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
        for (int v = 0; v < 6; ++v)
            for (int a = 0; a < 3; ++a) {
                lo[a] = std::min(lo[a], double(tris[f + 3 * v + a]));
                hi[a] = std::max(hi[a], double(tris[f + 3 * v + a]));
            }
        int axis = 0;
        for (int a = 1; a < 3; ++a)
            if (hi[a] - lo[a] < hi[axis] - lo[axis]) axis = a;
        const double t = (lo[axis] - o[axis]) / dir[axis];
        if (!(t > 0)) continue;
        const Vec3 p = o + dir * t;
        bool in = true;
        for (int a = 0; a < 3; ++a)
            if (a != axis && !(p[a] >= lo[a] && p[a] <= hi[a])) in = false;
        n += in;
    }
    return n;
}

TEST(DrawableHull, TheFacesCloseAroundTheBlocksBelowTheThresholdAndLeaveOutTheShared) {
    VoxelGrid g;
    g.dims = {9, 9, 9};
    g.spacing = {0.125, 0.125, 0.125};
    std::vector<float> d(g.count(), 5.0f);
    // One voxel low: the (up to) 8 blocks of 4 cells around it are below 1.
    d[g.index(4, 4, 4)] = 0.5f;
    DistanceBlocks b = distance_blocks(d.data(), g, 4, 1);
    ASSERT_EQ(b.dims, (Dims{2, 2, 2}));
    auto hull = drawable_hull(b, 1.0, 0.0);
    ASSERT_TRUE(hull);
    // Eight blocks of a 2x2x2 cube: its 6 sides, 4 faces each.
    EXPECT_EQ(hull->size(), 24u * 18);
    // One voxel low in a corner: one block, 6 faces.
    std::fill(d.begin(), d.end(), 5.0f);
    d[g.index(0, 0, 0)] = 0.5f;
    b = distance_blocks(d.data(), g, 4, 1);
    hull = drawable_hull(b, 1.0, 0.0);
    ASSERT_TRUE(hull);
    EXPECT_EQ(hull->size(), 6u * 18);
    EXPECT_FALSE(drawable_hull(b, 1.0, 0.0, {0, 0, 0}, 1, 5));  // past max_faces
    EXPECT_TRUE(drawable_hull(b, 0.5, 0.0)->empty());           // none below: nothing drawn
    // The frame: (p - origin) / unit.
    const auto framed = drawable_hull(b, 1.0, 0.0, {0.25, 0, 0}, 0.5);
    for (std::size_t i = 0; i < hull->size(); i += 3)
        EXPECT_FLOAT_EQ((*framed)[i], ((*hull)[i] - 0.25f) / 0.5f);

    // Random blocks: every ray from outside crosses the faces an even number of times (grown,
    // the faces of neighbours overlap: an enclosure, no longer a surface to count on).
    const VoxelGrid u = uneven_grid();
    const std::vector<float> r = random_d(u, 11);
    b = distance_blocks(r.data(), u, 1, 1);
    hull = drawable_hull(b, 4.0, 0.0);
    ASSERT_TRUE(hull);
    ASSERT_FALSE(hull->empty());
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> w(-1, 1);
    const Box box = u.bounds();
    const Vec3 centre = (box.lo + box.hi) * 0.5;
    for (int i = 0; i < 200; ++i) {
        const Vec3 dir = normalize(Vec3{w(rng), w(rng), w(rng)});
        EXPECT_EQ(crossings(*hull, centre - dir * 1000.0, dir) % 2, 0) << i;
    }
}

TEST(DrawableHull, EverySampleThatCanBeDrawnLiesInsideAGrownBlock) {
    const VoxelGrid g = uneven_grid();
    const std::vector<float> d = random_d(g, 5);
    const double threshold = 3.0, grow = 0.01;
    const DistanceBlocks b = distance_blocks(d.data(), g, 3, 2);
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> w(0, 1);
    const Box box = g.bounds();
    int drawn = 0, outside = 0;
    for (int i = 0; i < 20000; ++i) {
        Vec3 p;
        for (int a = 0; a < 3; ++a) p[a] = box.lo[a] + (box.hi[a] - box.lo[a]) * w(rng);
        const bool in = in_drawable_hull(b, threshold, grow, p);
        if (filtered(d, g, p) < threshold) {
            ++drawn;
            EXPECT_TRUE(in) << p.x << " " << p.y << " " << p.z;
        }
        outside += !in;
    }
    EXPECT_GT(drawn, 100);
    EXPECT_GT(outside, 100);  // and the hull is not the whole box
    // grow reaches past the box.
    EXPECT_FALSE(in_drawable_hull(b, threshold, grow, box.lo - Vec3{1, 1, 1}));
    EXPECT_FALSE(in_drawable_hull(b, 0.0, grow, (box.lo + box.hi) * 0.5));
}

}  // namespace
}  // namespace tracevol
