// Streamlines against closed-form answers: the spiral and Burgers vortex flow maps, and the
// ABC flow's twist (a Beltrami field, curl v = v, so the up vector turns exactly 0.5 rad per
// unit arc length relative to the rotation-minimising frame).
#include <gtest/gtest.h>

#include <cmath>

#include "core/field/builtin/analytic_field.h"
#include "core/field/vector_field.h"
#include "core/streamline/curve_error.h"
#include "core/streamline/tracer.h"
#include "core/streamline/up_vector.h"

namespace tracevol {
namespace {

std::unique_ptr<AnalyticField> field(const char* name) { return make_analytic_field(name, {}); }

IntegrationOptions tight(double tol) {
    IntegrationOptions o;
    o.abs_tolerance = tol;
    o.loop_visits = 1000;  // these tests measure accuracy over long lines
    return o;
}

TEST(ClosedForm, SpiralMatchesItsFlowMap) {
    const auto f = field("spiral");
    const double cell = min_component(f->cell_size());
    for (const Vec3 seed : {Vec3{0.5, 0.1, 0.2}, Vec3{-0.3, 0.6, -0.4}, Vec3{0.05, -0.7, 0.0}}) {
        const Streamline l = trace_streamline(*f, seed, tight(1e-6));
        ASSERT_GT(l.points.size(), 50u);
        const CurveError e = flow_curve_error(*f, l);
        // Local error per step <= 1e-6 cells; over the few hundred steps of a line the global
        // error stays below 1e-4 cells (measured: ~1e-7 cells).
        EXPECT_LT(e.max, 1e-4 * cell) << "seed " << seed.x << "," << seed.y << "," << seed.z;
        EXPECT_GT(l.length(), 1.0);
    }
}

TEST(ClosedForm, ErrorFollowsTheTolerance) {
    // Loosening the tolerance by 1e3 must grow the error by well over 10x (DP5(4) is fifth
    // order: the step grows about 4x, the error about 1000x).
    const auto f = field("spiral");
    const Vec3 seed{0.5, 0.1, 0.2};
    const double tight_err = flow_curve_error(*f, trace_streamline(*f, seed, tight(1e-7))).max;
    const double loose_err = flow_curve_error(*f, trace_streamline(*f, seed, tight(1e-3))).max;
    EXPECT_GT(loose_err, 10 * tight_err);
}

TEST(ClosedForm, BurgersVortexMatchesItsFlowMap) {
    const auto f = field("burgers");
    const double cell = min_component(f->cell_size());
    for (const Vec3 seed : {Vec3{0.3, 0.0, 0.05}, Vec3{-0.1, 0.2, -0.1}, Vec3{0.6, -0.5, 0.02}}) {
        const Streamline l = trace_streamline(*f, seed, tight(1e-6));
        ASSERT_GT(l.points.size(), 20u);
        EXPECT_LT(flow_curve_error(*f, l).max, 1e-4 * cell);
    }
}

TEST(ClosedForm, RungeKuttaVariantsConvergeOnTheSpiral) {
    const auto f = field("spiral");
    const double cell = min_component(f->cell_size());
    const Vec3 seed{0.5, 0.1, 0.2};
    IntegrationOptions o = tight(1e-6);
    o.integrator = Integrator::Rk4;
    o.fixed_step = 0.5;
    const double coarse = flow_curve_error(*f, trace_streamline(*f, seed, o)).max;
    o.fixed_step = 0.25;
    const double fine = flow_curve_error(*f, trace_streamline(*f, seed, o)).max;
    // Fourth order: halving the step divides the global error by about 16.
    EXPECT_GT(coarse / fine, 8);
    EXPECT_LT(coarse / fine, 32);
    EXPECT_LT(fine, 1e-3 * cell);
    o.integrator = Integrator::Rk4AngleAdaptive;
    EXPECT_LT(flow_curve_error(*f, trace_streamline(*f, seed, o)).max, 1e-2 * cell);
}

TEST(ClosedForm, AbcUpVectorTurnsHalfARadianPerUnitLength) {
    const auto f = field("abc");
    IntegrationOptions o = tight(1e-6);
    o.max_length = 8;
    o.direction = Direction::Both;
    const Streamline l = trace_streamline(*f, {2.0, 1.0, 3.0}, o);
    ASSERT_GT(l.length(), 4);  // both halves leave the [0, 2pi]^3 box
    auto bare = l.points;
    compute_up_vectors(*f, bare, l.seed_index, /*twist=*/false);
    for (std::size_t i = 0; i < l.points.size(); i += 7) {
        const Vec3 t = normalize(l.points[i].velocity);
        const Vec3 r = bare[i].up;
        const Vec3 u = l.points[i].up;
        // Signed angle from the rotation-minimising frame to the up vector, about t.
        const double angle = std::atan2(dot(cross(r, u), t), dot(r, u));
        const double s = l.points[i].arc_length - l.points[l.seed_index].arc_length;
        const double expected = std::remainder(0.5 * s, 2 * M_PI);
        EXPECT_NEAR(std::remainder(angle - expected, 2 * M_PI), 0, 1e-4) << "at s = " << s;
        EXPECT_NEAR(dot(u, t), 0, 1e-9);
        EXPECT_NEAR(length(u), 1, 1e-9);
    }
}

TEST(ClosedForm, AbcTwistOnTheSampledGrid) {
    // On the 64^3 grid the curl comes from central differences of trilinear samples; the twist
    // rate is still 0.5 rad per unit length to about 1%.
    const auto f = field("abc");
    const VectorField g = f->sample_grid({64, 64, 64});
    double sum = 0;
    int n = 0;
    for (const Vec3 p : {Vec3{2, 1, 3}, Vec3{1, 4, 2}, Vec3{3.3, 2.2, 5.1}, Vec3{0.7, 5.5, 1.9}}) {
        Vec3 v;
        ASSERT_EQ(g.sample(p, &v), SampleStatus::Ok);
        sum += twist_rate(g, p, v);
        ++n;
    }
    EXPECT_NEAR(sum / n, 0.5, 0.005);
}

TEST(ClosedForm, CellStepsAreMoreAccurateOnATrilinearGrid) {
    // The trilinear tornado's derivative jumps at cell faces; steps that end at faces keep
    // Dormand-Prince at high order (docs/accuracy.md measures about 40x on max error).
    const VectorField g = field("tornado")->sample_grid({32, 32, 32});
    IntegrationOptions o = tight(1e-3);
    o.direction = Direction::Forward;
    o.max_length = 1.0;
    o.compute_up = false;
    IntegrationOptions ref = o;
    ref.abs_tolerance = 1e-10;
    ref.min_step = 1e-9;
    ref.max_step = 0.01;
    IntegrationOptions cell = o;
    cell.cell_steps = true;
    double plain_err = 0, cell_err = 0;
    for (const Vec3 seed : {Vec3{0.3, 0.4, 0.3}, Vec3{0.6, 0.5, 0.7}, Vec3{0.45, 0.7, 0.5}}) {
        const Streamline r = trace_streamline(g, seed, ref);
        plain_err = std::max(plain_err, polyline_error(r, trace_streamline(g, seed, o)).max);
        cell_err = std::max(cell_err, polyline_error(r, trace_streamline(g, seed, cell)).max);
    }
    EXPECT_GT(plain_err, 0);
    EXPECT_LT(cell_err, 0.2 * plain_err) << "plain " << plain_err << " cell " << cell_err;
}

}  // namespace
}  // namespace tracevol
