#include "core/streamline/line_refine.h"

#include <gtest/gtest.h>

#include <cmath>

namespace tracevol {
namespace {

// A helix of radius r and pitch 2 pi c about z, as an integrator with steps of `step` radians
// would leave it: exact positions, tangents, up vectors (towards the axis) and arc length.
Streamline helix(double r, double c, double step, int steps) {
    Streamline line;
    const double speed = std::sqrt(r * r + c * c);  // |dx/dphi|
    for (int i = 0; i <= steps; ++i) {
        const double phi = i * step;
        StreamlinePoint p;
        p.position = {r * std::cos(phi), r * std::sin(phi), c * phi};
        p.velocity = Vec3{-r * std::sin(phi), r * std::cos(phi), c} * (2 / speed);
        p.up = {-std::cos(phi), -std::sin(phi), 0};
        p.arc_length = speed * phi;
        p.l = double(i) / steps;
        line.points.push_back(p);
    }
    line.seed = line.points[steps / 2].position;
    line.seed_index = std::size_t(steps / 2);
    return line;
}

double turn_deg(const Vec3& a, const Vec3& b) {
    return std::acos(std::clamp(dot(normalize(a), normalize(b)), -1.0, 1.0)) * 180 / M_PI;
}

TEST(LineRefine, ALoopOfEightStepsIsDrawnRoundWithItsPointsAndSeedKept) {
    const double r = 0.03, c = 0.002;
    const Streamline line = helix(r, c, M_PI / 4, 24);  // three loops of 8 steps
    const Streamline drawn = refine_for_drawing(line, 5);
    ASSERT_GT(drawn.points.size(), 8 * line.points.size());
    std::size_t next = 0;  // the integrator's points, in order
    for (std::size_t i = 0; i < drawn.points.size(); ++i) {
        const StreamlinePoint& p = drawn.points[i];
        // On the helix: a chord of a 45 degree step lies 0.076 r inside it, the curve within
        // a thousandth of r.
        const double phi = p.position.z / c;
        const Vec3 on{r * std::cos(phi), r * std::sin(phi), p.position.z};
        EXPECT_LT(distance(p.position, on), 1e-3 * r) << i;
        EXPECT_NEAR(std::hypot(p.position.x, p.position.y), r, 1e-3 * r) << i;
        EXPECT_NEAR(dot(p.up, normalize(p.velocity)), 0, 1e-12) << i;
        if (i > 0) {
            EXPECT_GT(p.arc_length, drawn.points[i - 1].arc_length) << i;
            EXPECT_GE(p.l, drawn.points[i - 1].l) << i;
            // Pieces at equal steps of the curve's parameter turn by about 5 degrees each.
            EXPECT_LE(turn_deg(p.velocity, drawn.points[i - 1].velocity), 5.5) << i;
        }
        if (next < line.points.size() && p.position == line.points[next].position) ++next;
    }
    EXPECT_EQ(next, line.points.size());
    EXPECT_EQ(drawn.points[drawn.seed_index].position, line.points[line.seed_index].position);
    EXPECT_EQ(drawn.points.back().l, 1.0);
}

TEST(LineRefine, StraightStepsAndStepsWithoutATangentAreKept) {
    Streamline line;
    for (int i = 0; i < 5; ++i) {
        StreamlinePoint p;
        p.position = {0.1 * i, 0, 0};
        p.velocity = {1, 0, 0};
        p.up = {0, 0, 1};
        p.arc_length = 0.1 * i;
        line.points.push_back(p);
    }
    EXPECT_EQ(refine_for_drawing(line).points.size(), line.points.size());
    // A right angle at a critical point (zero velocity at the end) stays two straight steps.
    line.points[3].position = {0.3, 0, 0};
    line.points[4].position = {0.3, 0.1, 0};
    line.points[4].velocity = {0, 0, 0};
    EXPECT_EQ(refine_for_drawing(line).points.size(), line.points.size());
}

TEST(LineRefine, PathlineTimesAreInterpolatedWithThePoints) {
    Streamline line = helix(0.05, 0.01, M_PI / 2, 4);
    for (std::size_t i = 0; i < line.points.size(); ++i) line.times.push_back(2.0 * double(i));
    const Streamline drawn = refine_for_drawing(line, 10);
    ASSERT_EQ(drawn.times.size(), drawn.points.size());
    for (std::size_t i = 1; i < drawn.times.size(); ++i)
        EXPECT_GT(drawn.times[i], drawn.times[i - 1]) << i;
    EXPECT_EQ(drawn.times.back(), 8.0);
}

}  // namespace
}  // namespace tracevol
