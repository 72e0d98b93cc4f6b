#include "core/math/camera.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/util/error.h"

namespace tracevol {
namespace {

TEST(Camera, InverseUndoesTheMatrix) {
    const Mat4 m = view_projection(Camera{}, 4.0 / 3, {{0, 0, 0}, {1, 1, 1}});
    const Mat4 id = multiply(inverse(m), m);
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) EXPECT_NEAR(id[c * 4 + r], r == c ? 1 : 0, 1e-9);
    Mat4 singular{};
    EXPECT_THROW(inverse(singular), Error);
}

TEST(Camera, TargetProjectsToTheCentreAndTheBoxFitsTheDepthRange) {
    const Box box{{0, 0, 0}, {1, 1, 1}};
    const Camera c = default_camera(box);
    const Mat4 m = view_projection(c, 1.5, box);
    const Vec3 t = transform_point(m, c.target);
    EXPECT_NEAR(t.x, 0, 1e-12);
    EXPECT_NEAR(t.y, 0, 1e-12);
    for (int i = 0; i < 8; ++i) {
        const Vec3 p{double(i & 1), double((i >> 1) & 1), double((i >> 2) & 1)};
        const Vec3 q = transform_point(m, p);
        EXPECT_GE(q.z, -1 - 1e-9);
        EXPECT_LE(q.z, 1 + 1e-9);
    }
    // A point above the target (+z up) lands in the upper half of the image.
    EXPECT_GT(transform_point(m, c.target + Vec3{0, 0, 0.1}).y, 0);
}

// The corners of `box` in normalised device coordinates of camera c at `aspect`.
std::vector<Vec3> projected_corners(const Camera& c, double aspect, const Box& box) {
    const Mat4 m = view_projection(c, aspect, box);
    std::vector<Vec3> out;
    for (int i = 0; i < 8; ++i) {
        out.push_back(transform_point(m, {i & 1 ? box.hi.x : box.lo.x, i & 2 ? box.hi.y : box.lo.y,
                                          i & 4 ? box.hi.z : box.lo.z}));
    }
    return out;
}

TEST(Camera, DefaultCameraFramesEveryCornerWithEqualMargins) {
    const Box boxes[] = {{{0, 0, 0}, {1, 1, 1}},
                         {{0, 0, 0}, {7, 7, 255}},  // tall and thin
                         {{4.5e6, 5.2e6, 0}, {4.5e6 + 31e3, 5.2e6 + 31e3, 31e3}},
                         {{0, 0, 0}, {4, 1, 0.5}},          // wide and flat
                         {{-1, -1, -0.01}, {1, 1, 0.01}}};  // a 2-D field's slab
    for (const Box& box : boxes) {
        for (double aspect : {4.0 / 3, 16.0 / 9, 0.5, 1.0}) {
            SCOPED_TRACE(testing::Message() << "box size " << box.size().x << " x " << box.size().y
                                            << " x " << box.size().z << ", aspect " << aspect);
            Framing f;
            f.aspect = aspect;
            const Camera c = default_camera(box, f);
            double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
            for (const Vec3& q : projected_corners(c, aspect, box)) {
                for (int a = 0; a < 2; ++a) {
                    lo[a] = std::min(lo[a], q[a]);
                    hi[a] = std::max(hi[a], q[a]);
                }
            }
            // Inside the frame, opposite margins equal, and the tighter axis at 1 - margin.
            for (int a = 0; a < 2; ++a) {
                EXPECT_LE(hi[a], 1 - f.margin + 1e-9);
                EXPECT_GE(lo[a], -1 + f.margin - 1e-9);
                EXPECT_NEAR(hi[a] + lo[a], 0, 0.1 * (hi[a] - lo[a]));
            }
            EXPECT_NEAR(std::max(hi[0], hi[1]), 1 - f.margin, 1e-9);
        }
    }
}

TEST(Camera, DefaultCameraOfAnOrbitFramesEveryFrame) {
    const Box box{{0, 0, 0}, {3, 1, 1}};
    Framing f;
    f.orbit_frames = 12;
    f.orbit_step_deg = 30;
    const Camera c = default_camera(box, f);
    EXPECT_EQ(c.target, box.center());  // the orbit turns about the box's centre
    double widest = 0;
    for (int k = 0; k < f.orbit_frames; ++k) {
        for (const Vec3& q :
             projected_corners(orbit(c, k * f.orbit_step_deg, f.orbit_axis), f.aspect, box)) {
            EXPECT_LE(std::abs(q.x), 1 - f.margin + 1e-9) << "frame " << k;
            EXPECT_LE(std::abs(q.y), 1 - f.margin + 1e-9) << "frame " << k;
            widest = std::max({widest, std::abs(q.x), std::abs(q.y)});
        }
    }
    EXPECT_GT(widest, 0.8);  // and not from far away
}

TEST(Camera, OrbitKeepsTheDistanceAndComesBack) {
    const Camera c{{2, 0, 0.5}, {0, 0, 0.5}, {0, 0, 1}, 30};
    const Camera q = orbit(c, 90, {0, 0, 1});
    EXPECT_NEAR(q.eye.x, 0, 1e-12);
    EXPECT_NEAR(q.eye.y, 2, 1e-12);
    EXPECT_NEAR(q.eye.z, 0.5, 1e-12);
    const Camera full = orbit(orbit(q, 200, {0, 0, 1}), 70, {0, 0, 1});
    EXPECT_NEAR(distance(full.eye, c.eye), 0, 1e-9);
}

TEST(Camera, DegenerateCamerasAreRefused) {
    const Box box{{0, 0, 0}, {1, 1, 1}};
    EXPECT_THROW(view_projection(Camera{{0, 0, 0}, {0, 0, 0}, {0, 0, 1}, 40}, 1, box), Error);
    EXPECT_THROW(view_projection(Camera{{0, 0, 2}, {0, 0, 0}, {0, 0, 1}, 40}, 1, box), Error);
    EXPECT_THROW(view_projection(Camera{{0, -2, 0}, {0, 0, 0}, {0, 0, 1}, 180}, 1, box), Error);
}

}  // namespace
}  // namespace tracevol
