// Pathlines against closed forms: the translating vortex (trochoids) and the rotating uniform
// flow (circles, where every streamline is straight); the time range's and the domain's ends;
// a steady field's pathline against its streamline; determinism; a series that holds part of
// its time range refused.
#include "core/streamline/pathline.h"

#include <gtest/gtest.h>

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

TEST(Pathline, ASamplerHoldingPartOfItsTimeRangeIsRefused) {
    // A series of three steps holds two at a time: its pathlines would stop at the second.
    auto series = [](std::vector<double> times) {
        return FieldSeries(
            find_series_steps({SeriesKind::Builtin, "builtin:tornado:8", {}, std::move(times)}), {},
            1);
    };
    const Vec3 seed{0.4, 0.45, 0.5};
    const PathlineOptions o = forward(1e-4);
    auto refusal = [&](const TimeSampler& f) {
        try {
            trace_pathlines(f, {seed}, o, 1);
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
            return std::string(e.what());
        }
        return std::string();
    };
    FieldSeries three = series({0, 1, 2});
    three.load(0);
    EXPECT_NE(refusal(three).find("pathlines need all of it"), std::string::npos);
    EXPECT_THROW(trace_pathline(three, seed, o), Error);
    std::vector<Streamline> lines;
    EXPECT_THROW(trace_pathlines(three, {seed}, o, 1, StageControl{}, &lines), Error);

    // Two steps are the whole range once loaded, and are traced to its end.
    FieldSeries two = series({0, 1});
    EXPECT_NE(refusal(two).find("pathlines need all of it"), std::string::npos);  // none held
    two.load(0);
    const Streamline l = trace_pathline(two, seed, o);
    ASSERT_GE(l.points.size(), 2u);
    EXPECT_EQ(l.end_reason, Termination::OutOfTime);
    EXPECT_EQ(l.times.back(), 1.0);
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
