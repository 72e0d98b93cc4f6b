// Pathlines against closed forms: the translating vortex (trochoids) and the rotating uniform
// flow (circles, where every streamline is straight); the time range's and the domain's ends;
// a steady field's pathline against its streamline; determinism; a series traced interval by
// interval, two steps held (its error against the spacing of its steps, both directions,
// cancellation between intervals), steps ending on a field's time knots.
#include "core/streamline/pathline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>

#include "core/field/builtin/analytic_field.h"
#include "core/field/builtin/analytic_time_field.h"
#include "core/field/field_series.h"
#include "core/field/time_adapters.h"
#include "core/streamline/curve_error.h"
#include "core/streamline/tracer.h"
#include "core/streamline/up_vector.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

std::unique_ptr<AnalyticTimeField> time_field(const char* name,
                                              const std::map<std::string, double>& p = {}) {
    return make_analytic_time_field(name, p);
}

PathlineOptions forward(double tol, double t0 = 0) {
    PathlineOptions o;
    o.integration.abs_tolerance = tol;
    o.integration.direction = Direction::Forward;
    o.release_time = t0;
    return o;
}

// v = f(x, t) on [-1, 1]^3 over [0, 1], cells of 0.05.
class FunctionTimeField final : public TimeSampler {
public:
    FunctionTimeField(std::function<Vec3(const Vec3&, double)> f, double max_speed)
        : f_(std::move(f)), max_speed_(max_speed) {}
    TimeSampleStatus sample(const Vec3& p, double t, Vec3* v) const override {
        if (!time_range().contains(t)) return TimeSampleStatus::OutOfTime;
        if (!bounds().contains(p)) return TimeSampleStatus::OutOfDomain;
        *v = f_(p, t);
        return is_finite(*v) ? TimeSampleStatus::Ok : TimeSampleStatus::Invalid;
    }
    TimeRange time_range() const override { return {0, 1}; }
    Box bounds() const override { return {{-1, -1, -1}, {1, 1, 1}}; }
    Vec3 cell_size() const override { return {0.05, 0.05, 0.05}; }
    double max_speed() const override { return max_speed_; }

private:
    std::function<Vec3(const Vec3&, double)> f_;
    double max_speed_;
};

TEST(Pathline, TranslatingVortexMatchesItsClosedForm) {
    const auto f = time_field("translating_vortex");
    const double cell = min_component(f->cell_size());
    for (const Vec3 seed : {Vec3{-0.5, 0.3, 0.0}, Vec3{-0.2, -0.4, 0.3}, Vec3{0.1, 0.2, -0.5}}) {
        const Streamline l = trace_pathline(*f, seed, forward(1e-6));
        ASSERT_GT(l.points.size(), 20u);
        EXPECT_TRUE(l.is_pathline());
        ASSERT_EQ(l.times.size(), l.points.size());
        // Local error per step <= 1e-6 cells; over the line's steps the global error stays
        // below 1e-4 cells.
        EXPECT_LT(pathline_error(*f, l).max, 1e-4 * cell)
            << "seed " << seed.x << "," << seed.y << "," << seed.z;
        for (std::size_t i = 1; i < l.points.size(); ++i) ASSERT_GT(l.times[i], l.times[i - 1]);
        EXPECT_TRUE(l.end_reason == Termination::OutOfTime ||
                    l.end_reason == Termination::OutOfDomain)
            << to_string(l.end_reason);
    }
}

TEST(Pathline, RotatingUniformFlowGivesCirclesWhereStreamlinesAreStraight) {
    const auto f = time_field("rotating_uniform");
    const double cell = min_component(f->cell_size());
    const Vec3 seed{0.0, -0.2, 0.1};
    const Streamline l = trace_pathline(*f, seed, forward(1e-6));
    ASSERT_GT(l.points.size(), 10u);
    EXPECT_LT(pathline_error(*f, l).max, 1e-4 * cell);
    // The circle's centre is seed + (0, speed / omega) = (0, 0.3, 0.1), its radius 0.5.
    for (const StreamlinePoint& p : l.points)
        EXPECT_NEAR(distance(p.position, {0.0, 0.3, 0.1}), 0.5, 1e-4 * cell);
    // The streamline of the snapshot at the release time is the straight line along +x.
    const auto snapshot = make_analytic_field("rotating_uniform", {});
    IntegrationOptions so;
    so.direction = Direction::Forward;
    const Streamline s = trace_streamline(*snapshot, seed, so);
    for (const StreamlinePoint& p : s.points) {
        EXPECT_NEAR(p.position.y, seed.y, 1e-9);
        EXPECT_NEAR(p.position.z, seed.z, 1e-9);
    }
    double farthest = 0;  // of the pathline from that line
    for (const StreamlinePoint& p : l.points)
        farthest = std::max(farthest, std::hypot(p.position.y - seed.y, p.position.z - seed.z));
    EXPECT_GT(farthest, 0.9);  // the circle's far side, 2 r from the seed
}

TEST(Pathline, ErrorFollowsTheToleranceAndTheStep) {
    // At the default 2-cell step limit the vortex's errors are near round-off whatever the
    // tolerance; with the limit lifted the controller's tolerance sets the step.
    const auto f = time_field("translating_vortex");
    const Vec3 seed{-0.5, 0.3, 0.0};
    auto wide = [](double tol) {
        PathlineOptions o = forward(tol);
        o.integration.max_step = 100;
        return o;
    };
    const double tight = pathline_error(*f, trace_pathline(*f, seed, wide(1e-7))).max;
    const double loose = pathline_error(*f, trace_pathline(*f, seed, wide(1e-3))).max;
    // Fifth order: 1e4 in the tolerance is about 1e4 in the error; well over 30x.
    EXPECT_GT(loose, 30 * tight) << "loose " << loose << " tight " << tight;
    PathlineOptions o = wide(1e-6);
    o.integration.integrator = Integrator::Rk4;
    o.integration.fixed_step = 8;
    const double coarse = pathline_error(*f, trace_pathline(*f, seed, o)).max;
    o.integration.fixed_step = 4;
    const double fine = pathline_error(*f, trace_pathline(*f, seed, o)).max;
    // Fourth order in time: halving the step divides the error by about 16.
    EXPECT_GT(coarse / fine, 8);
    EXPECT_LT(coarse / fine, 32);
    o = forward(1e-6);
    o.integration.integrator = Integrator::Rk4AngleAdaptive;
    EXPECT_LT(pathline_error(*f, trace_pathline(*f, seed, o)).max,
              1e-2 * min_component(f->cell_size()));
}

TEST(Pathline, LeavingTheTimeRangeEndsWithItsOwnReason) {
    const auto f = time_field("rotating_uniform");  // t in [0, 6]
    const Vec3 seed{0.0, -0.2, 0.1};
    Streamline l = trace_pathline(*f, seed, forward(1e-6, 1.0));
    ASSERT_FALSE(l.points.empty());
    EXPECT_EQ(l.end_reason, Termination::OutOfTime);
    EXPECT_EQ(l.times.back(), 6.0);
    EXPECT_EQ(l.times.front(), 1.0);
    EXPECT_LT(distance(l.points.back().position, f->path_map(seed, 1.0, 6.0)), 1e-5);

    // A duration that ends inside the range: max_time there.
    PathlineOptions o = forward(1e-6, 1.0);
    o.duration = 2.5;
    l = trace_pathline(*f, seed, o);
    EXPECT_EQ(l.end_reason, Termination::MaxTime);
    EXPECT_EQ(l.times.back(), 3.5);

    // Backward from t = 3 to the range's start; both ways stitched at the seed. Released at
    // t = 3 the particle at `up` circles (-0.07, -0.2, 0.1), inside the box.
    o = forward(1e-6, 3.0);
    o.integration.direction = Direction::Both;
    const Vec3 up{0.0, 0.3, 0.1};
    l = trace_pathline(*f, up, o);
    EXPECT_EQ(l.begin_reason, Termination::OutOfTime);
    EXPECT_EQ(l.end_reason, Termination::OutOfTime);
    EXPECT_EQ(l.times.front(), 0.0);
    EXPECT_EQ(l.times.back(), 6.0);
    EXPECT_EQ(l.times[l.seed_index], 3.0);
    EXPECT_EQ(l.points[l.seed_index].position, up);
    EXPECT_LT(pathline_error(*f, l).max, 1e-5);
    for (std::size_t i = 1; i < l.points.size(); ++i) {
        ASSERT_GT(l.times[i], l.times[i - 1]);
        ASSERT_GT(l.points[i].arc_length, l.points[i - 1].arc_length);
    }

    // Released outside the range: no points.
    l = trace_pathline(*f, seed, forward(1e-6, 7.0));
    EXPECT_TRUE(l.points.empty());
    EXPECT_EQ(l.end_reason, Termination::OutOfTime);
}

TEST(Pathline, LeavingTheDomainEndsOutOfDomainOnTheBoundary) {
    const auto f = time_field("rotating_uniform");
    // Centre (0.8, 0.5): the circle of radius 0.5 crosses x = 1.
    const Vec3 seed{0.8, 0.0, 0.0};
    const Streamline l = trace_pathline(*f, seed, forward(1e-6));
    ASSERT_GT(l.points.size(), 2u);
    EXPECT_EQ(l.end_reason, Termination::OutOfDomain);
    const StreamlinePoint& last = l.points.back();
    EXPECT_NEAR(last.position.x, 1.0, 1e-12);
    // On the circle, at the time the particle gets there (to within a minimum step).
    EXPECT_NEAR(distance(last.position, {0.8, 0.5, 0.0}), 0.5, 1e-5);
    EXPECT_LT(distance(last.position, f->path_map(seed, 0, l.times.back())), 1e-4);
}

TEST(Pathline, InvalidValuesEndTheLineAtTheLastValidPoint) {
    // Uniform +x, NaN beyond x = 0.5 once t > 0.2.
    const FunctionTimeField f(
        [](const Vec3& p, double t) {
            return p.x > 0.5 && t > 0.2 ? Vec3{NAN, 0, 0} : Vec3{1, 0, 0};
        },
        1);
    const Streamline l = trace_pathline(f, {0.0, 0.0, 0.0}, forward(1e-6));
    ASSERT_GT(l.points.size(), 1u);
    EXPECT_EQ(l.end_reason, Termination::InvalidValue);
    EXPECT_LE(l.points.back().position.x, 0.5);
    EXPECT_GT(l.points.back().position.x, 0.5 - 1e-3);
    // Released into the NaN region: nothing.
    const Streamline none = trace_pathline(f, {0.7, 0.0, 0.0}, forward(1e-6, 0.5));
    EXPECT_TRUE(none.points.empty());
    EXPECT_EQ(none.end_reason, Termination::InvalidValue);
}

TEST(Pathline, AFlowStartedFromRestCarriesTheParticleOn) {
    // v = (t, 0, 0): at rest at t = 0, x(t) = x0 + t^2 / 2.
    const FunctionTimeField f([](const Vec3&, double t) { return Vec3{t, 0, 0}; }, 1);
    const Streamline l = trace_pathline(f, {-0.5, 0.0, 0.0}, forward(1e-6));
    EXPECT_EQ(l.end_reason, Termination::OutOfTime);
    ASSERT_FALSE(l.points.empty());
    EXPECT_NEAR(l.points.back().position.x, 0.0, 1e-9);
    EXPECT_NEAR(l.points.back().arc_length, 0.5, 1e-9);
    // A steady field at rest is a critical point, as for streamlines.
    const FunctionTimeField rest([](const Vec3&, double) { return Vec3{}; }, 1);
    const auto zero = make_analytic_field("zero", {});
    const Streamline s = trace_pathline(SteadyTimeField(*zero), {0.5, 0.5, 0.5}, forward(1e-6));
    ASSERT_EQ(s.points.size(), 1u);
    EXPECT_EQ(s.end_reason, Termination::CriticalPoint);
}

TEST(Pathline, ASteadyFieldsPathlineIsItsStreamline) {
    const auto f = make_analytic_field("spiral", {});
    const SteadyTimeField steady(*f);
    const double cell = min_component(f->cell_size());
    const Vec3 seed{0.5, 0.1, 0.2};
    PathlineOptions po = forward(1e-6, 2.0);
    po.integration.loop_visits = 1000;
    const Streamline p = trace_pathline(steady, seed, po);
    // The same steps as a streamline traced in time.
    IntegrationOptions so = po.integration;
    so.normalize = false;
    const Streamline s = trace_streamline(*f, seed, so);
    ASSERT_GT(p.points.size(), 50u);
    ASSERT_EQ(p.points.size(), s.points.size());
    EXPECT_EQ(p.end_reason, s.end_reason);
    for (std::size_t i = 0; i < p.points.size(); ++i) {
        ASSERT_EQ(p.points[i].position, s.points[i].position) << i;
        // Integrated arc length against chords, which fall short by h^3 curvature^2 / 24 a
        // step (1e-4 of a 2-cell step on the spiral).
        EXPECT_GE(p.points[i].arc_length, s.points[i].arc_length);
        EXPECT_NEAR(p.points[i].arc_length, s.points[i].arc_length,
                    2e-4 * s.points[i].arc_length + 1e-12);
        EXPECT_NEAR(dot(p.points[i].up, s.points[i].up), 1, 1e-6);
        // On the flow map, at the point's time since the release.
        EXPECT_LT(distance(p.points[i].position, f->flow_map(seed, p.times[i] - 2.0)), 1e-4 * cell);
    }
    // As long as the streamline traced in arc length (the default), both ending where the
    // line leaves the box.
    const Streamline a = trace_streamline(*f, seed, po.integration);
    EXPECT_EQ(a.end_reason, Termination::OutOfDomain);
    EXPECT_EQ(p.end_reason, Termination::OutOfDomain);
    EXPECT_NEAR(p.length(), a.length(), 1e-4 * cell);
}

TEST(Pathline, ArcLengthLAndUpVector) {
    const auto f = time_field("rotating_uniform", {{"vz", 0.1}});
    const Streamline l = trace_pathline(*f, {0.0, -0.2, -0.5}, forward(1e-6));
    ASSERT_GT(l.points.size(), 10u);
    const double speed = std::hypot(0.5, 0.1);
    auto bare = l.points;  // the curl is zero: the up vector is the rotation-minimising frame
    compute_up_vectors(*make_analytic_field("zero", {}), bare, l.seed_index, false);
    for (std::size_t i = 0; i < l.points.size(); ++i) {
        const StreamlinePoint& p = l.points[i];
        EXPECT_NEAR(p.arc_length, speed * l.times[i], 1e-9);
        EXPECT_NEAR(p.l, p.arc_length / l.length(), 1e-12);
        EXPECT_NEAR(length(p.up), 1, 1e-9);
        EXPECT_NEAR(dot(p.up, normalize(p.velocity)), 0, 1e-9);
        EXPECT_NEAR(dot(p.up, bare[i].up), 1, 1e-9);
    }
    // The translating vortex twists: 0.5 (curl v . v) / |v|^2 = omega uz / |v|^2, from the
    // curl at the point's time.
    const auto vortex = time_field("translating_vortex");
    const Vec3 x{0.2, -0.1, 0.3};
    for (double t : {0.0, 1.5, 4.0}) {
        Vec3 v;
        ASSERT_EQ(vortex->sample(x, t, &v), TimeSampleStatus::Ok);
        EXPECT_NEAR(twist_rate(FieldAtTime(*vortex, t), x, v), 1.5 * 0.05 / dot(v, v), 1e-9);
    }
}

TEST(Pathline, LengthAndStepLimits) {
    const auto f = time_field("rotating_uniform");
    PathlineOptions o = forward(1e-6);
    o.integration.max_length = 0.3;
    Streamline l = trace_pathline(*f, {0.0, 0.0, 0.0}, o);
    EXPECT_EQ(l.end_reason, Termination::MaxLength);
    EXPECT_NEAR(l.length(), 0.3, 1e-4 * 2.0 / 63);
    o = forward(1e-6);
    o.integration.max_steps = 5;
    l = trace_pathline(*f, {0.0, 0.0, 0.0}, o);
    EXPECT_EQ(l.end_reason, Termination::MaxSteps);
    EXPECT_EQ(l.steps_forward, 5);
    EXPECT_EQ(l.points.size(), 6u);
    // No step moves a particle more than max_step cells.
    const double cell = min_component(f->cell_size());
    for (std::size_t i = 1; i < l.points.size(); ++i)
        EXPECT_LE(distance(l.points[i].position, l.points[i - 1].position),
                  o.integration.max_step * cell * (1 + 1e-9));
}

TEST(Pathline, SameLinesForAnyThreadCount) {
    const auto f = time_field("translating_vortex");
    std::vector<Vec3> seeds;
    for (int i = 0; i < 24; ++i) seeds.push_back({-0.8 + 0.07 * i, 0.5 - 0.04 * i, 0.03 * i});
    const PathlineOptions o = forward(1e-4);
    const auto one = trace_pathlines(*f, seeds, o, 1);
    const auto four = trace_pathlines(*f, seeds, o, 4);
    ASSERT_EQ(one.size(), four.size());
    for (std::size_t i = 0; i < one.size(); ++i) {
        ASSERT_EQ(one[i].points.size(), four[i].points.size());
        for (std::size_t k = 0; k < one[i].points.size(); ++k) {
            ASSERT_EQ(one[i].points[k].position, four[i].points[k].position);
            ASSERT_EQ(one[i].times[k], four[i].times[k]);
            ASSERT_EQ(one[i].points[k].up, four[i].points[k].up);
        }
    }
    // Under a control: the same lines, and a cancel stops the batch.
    std::atomic<bool> cancel{false};
    MemoryBudget budget(1ull << 30);
    const StageControl control{&cancel, &budget};
    std::vector<Streamline> controlled;
    EXPECT_EQ(trace_pathlines(*f, seeds, o, 2, control, &controlled), StageStatus::Done);
    ASSERT_EQ(controlled.size(), one.size());
    for (std::size_t i = 0; i < one.size(); ++i)
        EXPECT_EQ(controlled[i].points.size(), one[i].points.size());
    cancel = true;
    EXPECT_EQ(trace_pathlines(*f, seeds, o, 2, control, &controlled), StageStatus::Cancelled);
}

// A builtin series: `name` sampled on a 16^3 grid at `n` times evenly over [0, t_end].
FieldSeries builtin_series(const char* name, int n, double t_end) {
    std::vector<double> times;
    for (int i = 0; i < n; ++i) times.push_back(t_end * i / (n - 1));
    return FieldSeries(
        find_series_steps({SeriesKind::Builtin, std::string("builtin:") + name + ":16", {}, times}),
        {}, 1);
}

// Seeds whose circles (radius 0.5 about seed + (0, 0.5, 0)) stay inside the box.
const std::vector<Vec3> kCircleSeeds{{0.0, -0.2, 0.0}, {-0.2, -0.3, 0.2}, {0.1, -0.1, -0.3}};

TEST(Pathline, ASeriesIsTracedThroughEveryStepTwoAtATime) {
    // The rotating uniform flow at 9 times over [0, 6]: uniform in space, so the grid holds it
    // exactly; between steps the series is linear in time, the flow is not.
    const auto exact = time_field("rotating_uniform");
    FieldSeries series = builtin_series("rotating_uniform", 9, 6);
    ASSERT_EQ(series.reads(), 9u);  // the scan, which leaves steps 7 and 8 held
    const std::vector<Streamline> lines = trace_pathlines(series, kCircleSeeds, forward(1e-6), 2);
    // Interval 0 reads steps 0 and 1, each later one its upper step: each step once more.
    EXPECT_EQ(series.reads(), 18u);
    EXPECT_EQ(series.loaded_range().begin, 5.25);  // the last interval stays held
    ASSERT_EQ(lines.size(), kCircleSeeds.size());
    for (const Streamline& l : lines) {
        EXPECT_EQ(l.end_reason, Termination::OutOfTime);
        EXPECT_EQ(l.times.front(), 0.0);
        EXPECT_EQ(l.times.back(), 6.0);
        // Every step ends on the knots: each step time is a point's time.
        for (const SeriesStep& st : series.steps())
            EXPECT_TRUE(std::find(l.times.begin(), l.times.end(), st.time) != l.times.end())
                << st.time;
        for (std::size_t i = 1; i < l.times.size(); ++i) ASSERT_GT(l.times[i], l.times[i - 1]);
        for (const StreamlinePoint& p : l.points) EXPECT_NEAR(length(p.up), 1, 1e-9);
        // The chord of the turning vector between steps is shorter than the arc: the particle
        // lags the exact one by O(dt^2) (0.75 here: about 1e-2).
        const double err = pathline_error(*exact, l).max;
        EXPECT_LT(err, 0.05);
        EXPECT_GT(err, 1e-4);
    }
}

TEST(Pathline, ASeriesErrorShrinksWithItsTimeSpacing) {
    const auto exact = time_field("rotating_uniform");
    auto worst = [&](int steps) {
        FieldSeries series = builtin_series("rotating_uniform", steps, 6);
        double e = 0;
        for (const Streamline& l : trace_pathlines(series, kCircleSeeds, forward(1e-6), 1))
            e = std::max(e, pathline_error(*exact, l).max);
        return e;
    };
    const double e5 = worst(5), e17 = worst(17);
    // Linear in time between steps: second order, 4x the steps about 16x less error.
    EXPECT_GT(e5 / e17, 8) << "5 steps " << e5 << ", 17 steps " << e17;
    EXPECT_LT(e5 / e17, 32) << "5 steps " << e5 << ", 17 steps " << e17;

    // The translating vortex is linear in x and in t: the grid and the steps' linear
    // interpolation hold it exactly, and its pathlines are exact to the float32 samples, at
    // any spacing.
    const auto vortex = time_field("translating_vortex");
    const std::vector<Vec3> seeds{{-0.5, 0.3, 0.0}, {-0.2, -0.4, 0.3}};
    for (int steps : {5, 17}) {
        FieldSeries series = builtin_series("translating_vortex", steps, 4);
        for (const Streamline& l : trace_pathlines(series, seeds, forward(1e-7), 1)) {
            ASSERT_GT(l.points.size(), 20u);
            EXPECT_LT(pathline_error(*vortex, l).max, 1e-5) << steps << " steps";
        }
    }
}

TEST(Pathline, ASeriesWalksBackwardAndBothWaysTheSameForAnyThreadCount) {
    FieldSeries series = builtin_series("rotating_uniform", 9, 6);
    PathlineOptions o = forward(1e-6, 3.0);
    o.integration.direction = Direction::Both;
    // Released at 3 these circle about seed + (-0.07, -0.49, 0), inside the box; the last
    // leaves it.
    std::vector<Vec3> seeds;
    for (int i = 0; i < 12; ++i) seeds.push_back({-0.1 + 0.05 * i, 0.3 - 0.02 * i, 0.03 * i});
    seeds.push_back({0.8, 0.3, 0.0});
    const auto one = trace_pathlines(series, seeds, o, 1);
    const auto two = trace_pathlines(series, seeds, o, 2);
    ASSERT_EQ(one.size(), two.size());
    for (std::size_t i = 0; i < one.size(); ++i) {
        ASSERT_EQ(one[i].points.size(), two[i].points.size());
        EXPECT_EQ(one[i].begin_reason, two[i].begin_reason);
        EXPECT_EQ(one[i].end_reason, two[i].end_reason);
        for (std::size_t k = 0; k < one[i].points.size(); ++k) {
            ASSERT_EQ(one[i].points[k].position, two[i].points[k].position);
            ASSERT_EQ(one[i].points[k].up, two[i].points[k].up);
            ASSERT_EQ(one[i].times[k], two[i].times[k]);
        }
    }
    EXPECT_TRUE(one.back().begin_reason == Termination::OutOfDomain ||
                one.back().end_reason == Termination::OutOfDomain);
    // Released at 3, back to the range's start and on to its end, through the seed.
    const Streamline& l = one[0];
    EXPECT_EQ(l.begin_reason, Termination::OutOfTime);
    EXPECT_EQ(l.end_reason, Termination::OutOfTime);
    EXPECT_EQ(l.times.front(), 0.0);
    EXPECT_EQ(l.times.back(), 6.0);
    EXPECT_EQ(l.times[l.seed_index], 3.0);
    EXPECT_EQ(l.points[l.seed_index].position, seeds[0]);
    for (std::size_t i = 1; i < l.points.size(); ++i) {
        ASSERT_GT(l.times[i], l.times[i - 1]);
        ASSERT_GT(l.points[i].arc_length, l.points[i - 1].arc_length);
    }
    // The backward half alone is the reverse of the stitched line's first part.
    o.integration.direction = Direction::Backward;
    const Streamline back = trace_pathline(series, seeds[0], o);
    ASSERT_EQ(back.points.size(), l.seed_index + 1);
    for (std::size_t k = 0; k < back.points.size(); ++k)
        ASSERT_EQ(back.points[k].position, l.points[k].position);
}

TEST(Pathline, ASeriesReleasedOnAStepOrAtItsEndsTakesItsOwnFirstPoint) {
    FieldSeries series = builtin_series("rotating_uniform", 9, 6);  // steps 0.75 apart
    const Vec3 seed{0.0, -0.2, 0.0};
    // On step 4's time for no time at all: the seed's point alone, max_time.
    PathlineOptions o = forward(1e-6, 3.0);
    o.duration = 0;
    Streamline l = trace_pathline(series, seed, o);
    ASSERT_EQ(l.points.size(), 1u);
    EXPECT_EQ(l.end_reason, Termination::MaxTime);
    EXPECT_EQ(l.times[0], 3.0);
    // To a stop on a step's time: it ends there, the interval above is not read.
    o.duration = 1.5;
    const std::size_t reads = series.reads();
    l = trace_pathline(series, seed, o);
    EXPECT_EQ(l.end_reason, Termination::MaxTime);
    EXPECT_EQ(l.times.back(), 4.5);
    EXPECT_LE(series.reads(), reads + 3);  // steps 3 to 6 at most, 4.5 being step 6
    EXPECT_EQ(series.loaded_range().end, 4.5);
    // Forward from the last time and backward from the first: one point, out_of_time.
    l = trace_pathline(series, seed, forward(1e-6, 6.0));
    ASSERT_EQ(l.points.size(), 1u);
    EXPECT_EQ(l.end_reason, Termination::OutOfTime);
    o = forward(1e-6, 0.0);
    o.integration.direction = Direction::Backward;
    l = trace_pathline(series, seed, o);
    ASSERT_EQ(l.points.size(), 1u);
    EXPECT_EQ(l.begin_reason, Termination::OutOfTime);
    // Released outside the steps' times: no points, and nothing read.
    const std::size_t before = series.reads();
    l = trace_pathline(series, seed, forward(1e-6, 7.0));
    EXPECT_TRUE(l.points.empty());
    EXPECT_EQ(l.end_reason, Termination::OutOfTime);
    EXPECT_EQ(series.reads(), before);
}

TEST(Pathline, ACancelBetweenIntervalsStopsBeforeTheNextStepIsRead) {
    FieldSeries series = builtin_series("rotating_uniform", 9, 6);
    std::atomic<bool> cancel{false};
    MemoryBudget budget(1ull << 30);
    const StageControl control{&cancel, &budget};
    std::vector<double> seen;
    std::vector<Streamline> lines;
    const std::size_t before = series.reads();
    const StageStatus st =
        trace_pathlines(series, kCircleSeeds, forward(1e-6), 2, control, &lines, [&](double f) {
            seen.push_back(f);
            cancel = true;  // after the first interval
        });
    EXPECT_EQ(st, StageStatus::Cancelled);
    EXPECT_EQ(seen, (std::vector<double>{1.0 / 8}));
    EXPECT_EQ(series.reads(), before + 2);  // interval 0's steps only
    EXPECT_EQ(budget.used(), 0u);           // the unfinished lines' points released
    // Uncancelled, the progress runs through all 8 intervals to 1, and the budget holds the
    // lines.
    cancel = false;
    seen.clear();
    EXPECT_EQ(trace_pathlines(series, kCircleSeeds, forward(1e-6), 2, control, &lines,
                              [&](double f) { seen.push_back(f); }),
              StageStatus::Done);
    ASSERT_EQ(seen.size(), 8u);
    EXPECT_EQ(seen.back(), 1.0);
    EXPECT_GT(budget.used(), 0u);
    // A budget too small for the points stops the batch over budget.
    MemoryBudget tiny(4096);
    EXPECT_EQ(trace_pathlines(series, kCircleSeeds, forward(1e-6), 2, {nullptr, &tiny}, &lines),
              StageStatus::OverBudget);
}

TEST(Pathline, BetweenIntervalsTheBudgetHoldsThePointsNotTheStepsChargedAhead) {
    // 400 lines wait between intervals at once. Each charges 1024 steps ahead while it runs
    // (as a streamline does), about 72 KiB: 29 MiB if they all kept it; their points are under
    // 2 MiB.
    FieldSeries series = builtin_series("rotating_uniform", 9, 6);
    std::vector<Vec3> seeds;
    for (int i = 0; i < 400; ++i) seeds.push_back({0.001 * (i % 20), -0.2 + 0.001 * (i / 20), 0});
    MemoryBudget budget(4u << 20);
    std::vector<Streamline> lines;
    ASSERT_EQ(trace_pathlines(series, seeds, forward(1e-6), 2, {nullptr, &budget}, &lines),
              StageStatus::Done)
        << budget.overrun_message();
    ASSERT_EQ(lines.size(), seeds.size());
    std::uint64_t points = 0;
    for (const Streamline& l : lines) points += l.points.size();
    EXPECT_GT(points, 400u * 15);
    // What stays charged is the lines themselves (their points and times).
    EXPECT_EQ(budget.used(), points * (sizeof(StreamlinePoint) + sizeof(double)));
}

TEST(Pathline, ASeriesSeenConstMustHoldTheTimesTheLinesNeed) {
    FieldSeries series = builtin_series("rotating_uniform", 3, 6);  // holds [3, 6] after the scan
    series.load(4);
    const FieldSeries& held = series;
    const Vec3 seed{0.0, -0.2, 0.0};
    try {
        trace_pathline(held, seed, forward(1e-6));
        ADD_FAILURE() << "traced a field it could not load";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        EXPECT_NE(std::string(e.what()).find("non-const"), std::string::npos) << e.what();
    }
    // Released inside what it holds, and no longer than it: traced, to the end of its range.
    PathlineOptions o = forward(1e-6, 3.5);
    const Streamline l = trace_pathline(held, seed, o);
    EXPECT_EQ(l.end_reason, Termination::OutOfTime);
    EXPECT_EQ(l.times.back(), 6.0);
    o.release_time = 1;
    o.duration = 1.5;
    EXPECT_THROW(trace_pathline(held, seed, o), Error);
}

TEST(Pathline, StepsEndOnTheFieldsTimeKnots) {
    // Uniform +x at speed a(t), piecewise linear with a kink at t = 0.5: a(t) = 2 min(t, 1 - t);
    // x(t) = x0 + t^2 before the kink, x0 + 0.5 - (1 - t)^2 after.
    auto a = [](double t) { return 2 * std::min(t, 1 - t); };
    auto x_at = [](double t) { return -0.5 + (t <= 0.5 ? t * t : 0.5 - (1 - t) * (1 - t)); };
    class Kinked final : public TimeSampler {
    public:
        Kinked(std::function<double(double)> a, std::vector<double> knots)
            : a_(std::move(a)), knots_(std::move(knots)) {}
        TimeSampleStatus sample(const Vec3& p, double t, Vec3* v) const override {
            if (!time_range().contains(t)) return TimeSampleStatus::OutOfTime;
            if (!bounds().contains(p)) return TimeSampleStatus::OutOfDomain;
            *v = {a_(t), 0, 0};
            return TimeSampleStatus::Ok;
        }
        TimeRange time_range() const override { return {0, 1}; }
        Box bounds() const override { return {{-1, -1, -1}, {1, 1, 1}}; }
        Vec3 cell_size() const override { return {0.05, 0.05, 0.05}; }
        double max_speed() const override { return 1; }
        std::vector<double> time_knots() const override { return knots_; }

    private:
        std::function<double(double)> a_;
        std::vector<double> knots_;
    };
    PathlineOptions o = forward(1e-6);
    o.integration.max_step = 100;  // the tolerance sets the step
    auto error_of = [&](const Streamline& l) {
        double e = 0;
        for (std::size_t i = 0; i < l.points.size(); ++i)
            e = std::max(e, std::abs(l.points[i].position.x - x_at(l.times[i])));
        return e;
    };
    Kinked knotted(a, {0, 0.5, 1}), smooth(a, {});
    const Streamline k = trace_pathline(knotted, {-0.5, 0, 0}, o);
    const Streamline s = trace_pathline(smooth, {-0.5, 0, 0}, o);
    // Ending a step on the kink, each step integrates a polynomial exactly: round-off, and no
    // step rejected; stepping across it costs rejected steps and error near the tolerance.
    EXPECT_TRUE(std::find(k.times.begin(), k.times.end(), 0.5) != k.times.end());
    EXPECT_LT(error_of(k), 1e-13);
    EXPECT_EQ(k.rejected_steps, 0);
    EXPECT_GT(s.rejected_steps, 0);
    EXPECT_GT(error_of(s), 100 * error_of(k));
}

// A frame at time t of a time animation: the line swept from the release to t. Checked on the
// rotating uniform flow's circles released at 3, both ways: no point past t, the end on t
// exactly (on the whole line's polyline, its l and up between the points around t), a line
// that ended earlier kept whole, the backward half for a t before the release, nothing for a
// forward-only line there.
TEST(Pathline, ACutAtATimeEndsOnItAndHoldsNoPointPastIt) {
    const auto f = time_field("rotating_uniform");
    PathlineOptions o = forward(1e-6, 3.0);
    o.integration.direction = Direction::Both;
    const Vec3 seed_point{-0.1, 0.3, 0.0};  // its circle lies inside the box
    const Streamline l = trace_pathline(*f, seed_point, o);
    ASSERT_EQ(l.begin_reason, Termination::OutOfTime);
    ASSERT_EQ(l.end_reason, Termination::OutOfTime);
    ASSERT_GT(l.points.size(), 20u);
    const double t0 = 3.0;
    for (double t : {3.3, 4.0, 4.71, 5.999}) {
        const Streamline c = cut_pathline(l, t0, t);
        ASSERT_GE(c.points.size(), 2u) << t;
        ASSERT_EQ(c.points.size(), c.times.size());
        EXPECT_EQ(c.seed_index, 0u);
        EXPECT_EQ(c.times.front(), t0);
        EXPECT_EQ(c.points.front().position, l.points[l.seed_index].position);
        EXPECT_EQ(c.times.back(), t) << "the end is at the frame's time";
        EXPECT_EQ(c.end_reason, Termination::MaxTime);
        EXPECT_EQ(c.begin_reason, Termination::Seed);
        for (double ti : c.times) ASSERT_LE(ti, t);
        // The sampled points are the whole line's; the last one lies between its two around t.
        const std::size_t k = l.seed_index + c.points.size() - 2;  // the last sample kept
        for (std::size_t i = 0; i + 1 < c.points.size(); ++i)
            ASSERT_EQ(c.points[i].position, l.points[l.seed_index + i].position);
        ASSERT_LT(l.times[k], t);
        ASSERT_GT(l.times[k + 1], t);
        const double w = (t - l.times[k]) / (l.times[k + 1] - l.times[k]);
        const StreamlinePoint& a = l.points[k];
        const StreamlinePoint& b = l.points[k + 1];
        const StreamlinePoint& e = c.points.back();
        EXPECT_LT(distance(e.position, a.position + (b.position - a.position) * w), 1e-12);
        EXPECT_NEAR(e.l, a.l + (b.l - a.l) * w, 1e-12);
        EXPECT_NEAR(length(e.up), 1.0, 1e-12);
        EXPECT_GT(dot(e.up, a.up), 0.99);
        // Where the particle is at t (the closed form), to within the sagitta of the chord
        // between the two samples (radius 0.5).
        const double chord = distance(a.position, b.position);
        EXPECT_LT(distance(e.position, f->path_map(seed_point, t0, t)), chord * chord / 4 + 1e-5);
        // Arc length from the cut's first point.
        EXPECT_EQ(c.points.front().arc_length, 0.0);
        EXPECT_NEAR(
            c.points.back().arc_length,
            a.arc_length + (b.arc_length - a.arc_length) * w - l.points[l.seed_index].arc_length,
            1e-12);
    }
    // Past the line's own end: its forward half whole, with its reason.
    const Streamline all = cut_pathline(l, t0, 9.0);
    EXPECT_EQ(all.points.size(), l.points.size() - l.seed_index);
    EXPECT_EQ(all.times.back(), l.times.back());
    EXPECT_EQ(all.end_reason, Termination::OutOfTime);
    // Before the release: the backward half from t to the seed.
    const Streamline back = cut_pathline(l, t0, 1.5);
    EXPECT_EQ(back.times.front(), 1.5);
    EXPECT_EQ(back.times.back(), t0);
    EXPECT_EQ(back.seed_index, back.points.size() - 1);
    EXPECT_EQ(back.points.back().position, l.points[l.seed_index].position);
    EXPECT_EQ(back.begin_reason, Termination::MaxTime);
    EXPECT_EQ(back.end_reason, Termination::Seed);
    for (double ti : back.times) ASSERT_GE(ti, 1.5);
    // At the release: the seed alone.
    const Streamline at_release = cut_pathline(l, t0, t0);
    ASSERT_EQ(at_release.points.size(), 1u);
    EXPECT_EQ(at_release.times[0], t0);
    // A forward-only line before its release has no points: the particle is not there yet.
    const Streamline fwd = trace_pathline(*f, seed_point, forward(1e-6, 3.0));
    EXPECT_TRUE(cut_pathline(fwd, t0, 2.0).points.empty());
    EXPECT_EQ(cut_pathline(fwd, t0, 4.0).times.back(), 4.0);
}

TEST(AnalyticTimeField, BuiltinNamesParametersAndSnapshots) {
    const BuiltinSpec b = parse_builtin_spec("builtin:translating_vortex:32:omega=2:t=1.5");
    EXPECT_TRUE(is_time_dependent_builtin(b.name));
    EXPECT_FALSE(is_time_dependent_builtin("tornado"));
    const auto f = make_analytic_time_field(b);
    EXPECT_NEAR(f->cell_size().x, 2.0 / 31, 1e-15);
    const auto snap = make_analytic_field(b.name, b.params);
    const Vec3 x{0.3, -0.2, 0.1};
    EXPECT_EQ(snap->evaluate(x), f->evaluate(x, 1.5));
    // The snapshot's streamlines and the time field's pathlines differ: the flow map of the
    // snapshot is not the path map.
    EXPECT_EQ(f->time_range().begin, 0);
    EXPECT_EQ(f->time_range().end, 4);
    EXPECT_THROW(make_analytic_time_field("tornado", {}), Error);
    EXPECT_THROW(make_analytic_time_field("rotating_uniform", {{"t_begin", 2}, {"t_end", 1}}),
                 Error);
    EXPECT_THROW(parse_builtin_spec("builtin:rotating_uniform:omega=0"), Error);
    // Max speed over the box and the whole range: rotating uniform is speed everywhere.
    EXPECT_NEAR(time_field("rotating_uniform", {{"speed", 0.7}})->max_speed(), 0.7, 1e-12);
    // Sampling: outside the range, the box, and in the local frame.
    auto g = time_field("rotating_uniform");
    Vec3 v;
    EXPECT_EQ(g->sample({0, 0, 0}, 6.5, &v), TimeSampleStatus::OutOfTime);
    EXPECT_EQ(g->sample({1.5, 0, 0}, 1, &v), TimeSampleStatus::OutOfDomain);
    const Vec3 corner = g->move_to_local_frame();
    EXPECT_EQ(corner, (Vec3{-1, -1, -1}));
    EXPECT_EQ(g->bounds().lo, (Vec3{0, 0, 0}));
    EXPECT_EQ(g->sample({1.5, 0, 0}, 1, &v), TimeSampleStatus::Ok);
}

}  // namespace
}  // namespace tracevol
