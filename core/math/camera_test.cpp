#include "core/math/camera.h"

#include <gtest/gtest.h>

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
