// Integration and termination on small fields defined here, so each expectation can be derived
// by hand: straight lines, circles, a sink, zeros, a NaN half-domain.
#include "core/streamline/tracer.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <thread>

#include "core/field/vector_field.h"
#include "core/streamline/integrator.h"
#include "core/streamline/runge_kutta.h"

namespace tracevol {
namespace {

class FunctionField final : public FieldSampler {
public:
    FunctionField(std::function<Vec3(const Vec3&)> f, Box box, double cell, double max_speed)
        : f_(std::move(f)), box_(box), cell_(cell), max_speed_(max_speed) {}
    SampleStatus sample(const Vec3& p, Vec3* v) const override {
        if (!box_.contains(p)) return SampleStatus::OutOfDomain;
        *v = f_(p);
        return is_finite(*v) ? SampleStatus::Ok : SampleStatus::Invalid;
    }
    Box bounds() const override { return box_; }
    Vec3 cell_size() const override { return {cell_, cell_, cell_}; }
    double max_speed() const override { return max_speed_; }

private:
    std::function<Vec3(const Vec3&)> f_;
    Box box_;
    double cell_, max_speed_;
};

const Box kCube{{-1, -1, -1}, {1, 1, 1}};

VectorField grid_of(const std::function<Vec3(const Vec3&)>& f, int n, Box box) {
    std::vector<float> data;
    const Vec3 h = box.size() / double(n - 1);
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const Vec3 v = f(box.lo + Vec3{i * h.x, j * h.y, k * h.z});
                data.insert(data.end(), {float(v.x), float(v.y), float(v.z)});
            }
    return VectorField({n, n, n}, box.lo, h, std::move(data));
}

TEST(Tracer, UniformFieldGivesAStraightLineClippedToTheBoundary) {
    const FunctionField f([](const Vec3&) { return Vec3{1, 0, 0}; }, kCube, 0.05, 1);
    for (Integrator integ :
         {Integrator::DormandPrince54, Integrator::Rk4, Integrator::Rk4AngleAdaptive}) {
        IntegrationOptions o;
        o.integrator = integ;
        const Streamline l = trace_streamline(f, {0.1, 0.2, 0.3}, o);
        SCOPED_TRACE(std::string(to_string(integ)));
        EXPECT_EQ(l.begin_reason, Termination::OutOfDomain);
        EXPECT_EQ(l.end_reason, Termination::OutOfDomain);
        EXPECT_NEAR(l.points.front().position.x, -1, 1e-9);
        EXPECT_NEAR(l.points.back().position.x, 1, 1e-9);
        EXPECT_NEAR(l.length(), 2, 1e-9);
        EXPECT_NEAR(l.points[l.seed_index].l, 1.1 / 2, 1e-9);
        EXPECT_DOUBLE_EQ(l.points.front().l, 0);
        EXPECT_DOUBLE_EQ(l.points.back().l, 1);
        for (const auto& p : l.points) {
            EXPECT_NEAR(p.position.y, 0.2, 1e-12);
            // A straight line in a curl-free field: the up vector never turns from world z.
            EXPECT_NEAR(p.up.z, 1, 1e-12);
        }
    }
}

TEST(Tracer, CircleFieldStaysOnItsCircleAndEndsInALoop) {
    // v = (-y, x, 0): circles about z. DP5 with a tight tolerance keeps the radius; the line
    // revisits its voxels and the loop test stops it.
    const FunctionField f([](const Vec3& p) { return Vec3{-p.y, p.x, 0}; }, kCube, 0.05, 1.5);
    IntegrationOptions o;
    o.abs_tolerance = 1e-6;
    const Streamline l = trace_streamline(f, {0.5, 0, 0}, o);
    EXPECT_EQ(l.end_reason, Termination::Loop);
    EXPECT_EQ(l.begin_reason, Termination::Loop);
    double worst = 0;
    for (const auto& p : l.points)
        worst = std::max(worst, std::abs(std::hypot(p.position.x, p.position.y) - 0.5));
    // Local error per step <= 1e-6 cells = 5e-8; a few hundred steps stay well under 1e-5.
    EXPECT_LT(worst, 1e-5);
    // Each half goes round about loop_visits times (the seed's voxel counts as the first
    // visit), so the stitched line is about 2 * loop_visits circumferences long.
    const double circumference = 2 * M_PI * 0.5;
    EXPECT_GT(l.length(), 2 * (o.loop_visits - 1) * circumference);
    EXPECT_LT(l.length(), 2 * (o.loop_visits + 1) * circumference);
}

TEST(Tracer, PointSinkEndsAtACriticalPoint) {
    const FunctionField f([](const Vec3& p) { return -p; }, kCube, 2.0 / 63, std::sqrt(3.0));
    for (Integrator integ :
         {Integrator::DormandPrince54, Integrator::Rk4, Integrator::Rk4AngleAdaptive}) {
        SCOPED_TRACE(std::string(to_string(integ)));
        const IntegrationOptions o = [&] {
            IntegrationOptions x;
            x.integrator = integ;
            return x;
        }();
        const Streamline l = trace_streamline(f, {0.4, -0.3, 0.2}, o);
        EXPECT_EQ(l.end_reason, Termination::CriticalPoint);
        EXPECT_EQ(l.begin_reason, Termination::OutOfDomain);
        // Within one fixed step of the sink, and in a bounded number of steps.
        EXPECT_LT(length(l.points.back().position), o.fixed_step * 2.0 / 63);
        EXPECT_LT(l.steps_forward, 2000);
    }
}

TEST(Tracer, ZeroFieldGivesOnePointAtACriticalPoint) {
    const FunctionField f([](const Vec3&) { return Vec3{}; }, kCube, 0.1, 0);
    const Streamline l = trace_streamline(f, {0, 0, 0}, {});
    ASSERT_EQ(l.points.size(), 1u);
    EXPECT_EQ(l.begin_reason, Termination::CriticalPoint);
    EXPECT_EQ(l.end_reason, Termination::CriticalPoint);
    const VectorField zeros({4, 4, 4}, {0, 0, 0}, {1, 1, 1}, std::vector<float>(3 * 64, 0.0f));
    const Streamline g = trace_streamline(zeros, {1.5, 1.5, 1.5}, {});
    EXPECT_EQ(g.points.size(), 1u);
    EXPECT_EQ(g.end_reason, Termination::CriticalPoint);
}

TEST(Tracer, NanHalfDomainEndsWithInvalidValue) {
    // +x flow on [0,1]^3 with every sample at x > 0.5 NaN.
    const VectorField f = grid_of(
        [](const Vec3& p) {
            return p.x > 0.5 ? Vec3{NAN, NAN, NAN} : Vec3{1, 0, 0};
        },
        21, {{0, 0, 0}, {1, 1, 1}});
    const Streamline l = trace_streamline(f, {0.1, 0.5, 0.5}, {});
    EXPECT_EQ(l.end_reason, Termination::InvalidValue);
    EXPECT_EQ(l.begin_reason, Termination::OutOfDomain);
    // The last valid cell ends at x = 0.5 (the cell [0.5, 0.55] has NaN corners).
    EXPECT_LE(l.points.back().position.x, 0.5 + 1e-9);
    EXPECT_GT(l.points.back().position.x, 0.5 - 0.05 * 1e-3);
    for (const auto& p : l.points) EXPECT_TRUE(is_finite(p.position) && is_finite(p.up));
}

TEST(Tracer, SeedOutsideOrInvalidGivesNoPoints) {
    const FunctionField f(
        [](const Vec3& p) {
            return p.x > 0.5 ? Vec3{NAN, 0, 0} : Vec3{1, 0, 0};
        },
        kCube, 0.1, 1);
    const Streamline out = trace_streamline(f, {2, 0, 0}, {});
    EXPECT_TRUE(out.points.empty());
    EXPECT_EQ(out.end_reason, Termination::OutOfDomain);
    const Streamline bad = trace_streamline(f, {0.7, 0, 0}, {});
    EXPECT_TRUE(bad.points.empty());
    EXPECT_EQ(bad.end_reason, Termination::InvalidValue);
}

TEST(Tracer, MaxStepsAndMaxLength) {
    const FunctionField f([](const Vec3& p) { return Vec3{-p.y, p.x, 0.1}; }, kCube, 0.05, 1.5);
    IntegrationOptions o;
    o.max_steps = 10;
    o.direction = Direction::Forward;
    Streamline l = trace_streamline(f, {0.5, 0, 0}, o);
    EXPECT_EQ(l.end_reason, Termination::MaxSteps);
    EXPECT_EQ(l.begin_reason, Termination::Seed);
    EXPECT_EQ(l.steps_forward, 10);
    EXPECT_EQ(l.points.size(), 11u);
    o.max_steps = 100000;
    o.max_length = 0.3;
    l = trace_streamline(f, {0.5, 0, 0}, o);
    EXPECT_EQ(l.end_reason, Termination::MaxLength);
    EXPECT_NEAR(l.length(), 0.3, 1e-4);
}

TEST(Tracer, BackwardOnlyRunsAgainstTheFlow) {
    const FunctionField f([](const Vec3&) { return Vec3{0, 1, 0}; }, kCube, 0.05, 1);
    IntegrationOptions o;
    o.direction = Direction::Backward;
    const Streamline l = trace_streamline(f, {0, 0.5, 0}, o);
    EXPECT_EQ(l.begin_reason, Termination::OutOfDomain);
    EXPECT_EQ(l.end_reason, Termination::Seed);
    EXPECT_EQ(l.seed_index, l.points.size() - 1);
    EXPECT_NEAR(l.points.front().position.y, -1, 1e-9);
}

TEST(Tracer, StepUnderflowWhenTheToleranceCannotBeMet) {
    // A tight circle with a minimum step far too large for the tolerance.
    const FunctionField f([](const Vec3& p) { return Vec3{-p.y, p.x, 0}; }, kCube, 0.05, 1.5);
    IntegrationOptions o;
    o.abs_tolerance = 1e-12;
    o.min_step = 1;
    o.max_step = 2;
    const Streamline l = trace_streamline(f, {0.2, 0, 0}, o);
    EXPECT_EQ(l.end_reason, Termination::StepUnderflow);
    EXPECT_EQ(l.points.size(), 1u + l.steps_backward);
}

TEST(Tracer, SameLinesForAnyThreadCount) {
    const VectorField f = grid_of(
        [](const Vec3& p) {
            return Vec3{-p.y + 0.1 * p.z, p.x, 0.3 * std::sin(3 * p.x)};
        },
        17, kCube);
    std::vector<Vec3> seeds;
    for (int i = 0; i < 40; ++i)
        seeds.push_back({-0.9 + 0.045 * i, 0.3 * std::cos(i), 0.5 * std::sin(i)});
    const auto a = trace_streamlines(f, seeds, {}, 1);
    const auto b = trace_streamlines(f, seeds, {}, 2);
    const auto c = trace_streamlines(f, seeds, {}, 7);
    ASSERT_EQ(a.size(), seeds.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        for (const auto* other : {&b[i], &c[i]}) {
            ASSERT_EQ(a[i].points.size(), other->points.size());
            EXPECT_EQ(0, std::memcmp(a[i].points.data(), other->points.data(),
                                     a[i].points.size() * sizeof(StreamlinePoint)));
            EXPECT_EQ(a[i].end_reason, other->end_reason);
        }
    }
}

std::vector<Vec3> swirl_seeds(int n) {
    std::vector<Vec3> seeds;
    for (int i = 0; i < n; ++i)
        seeds.push_back({-0.9 + 1.8 * i / n, 0.3 * std::cos(i), 0.5 * std::sin(i)});
    return seeds;
}

VectorField swirl_field() {
    return grid_of(
        [](const Vec3& p) {
            return Vec3{-p.y + 0.1 * p.z, p.x, 0.3 * std::sin(3 * p.x)};
        },
        17, kCube);
}

TEST(Tracer, AControlledBatchGivesTheSameLinesAndChargesExactlyTheirPoints) {
    const VectorField f = swirl_field();
    const std::vector<Vec3> seeds = swirl_seeds(40);
    const auto plain = trace_streamlines(f, seeds, {}, 2);
    MemoryBudget budget(std::uint64_t(1) << 30);
    StageControl control;
    control.budget = &budget;
    std::vector<Streamline> lines;
    ASSERT_EQ(trace_streamlines(f, seeds, {}, 2, control, &lines), StageStatus::Done);
    ASSERT_EQ(lines.size(), plain.size());
    std::uint64_t bytes = 0;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        ASSERT_EQ(lines[i].points.size(), plain[i].points.size());
        EXPECT_EQ(0, std::memcmp(lines[i].points.data(), plain[i].points.data(),
                                 lines[i].points.size() * sizeof(StreamlinePoint)));
        bytes += line_bytes(lines[i]);
    }
    // The half-lines' scratch is released; the lines' points stay charged.
    EXPECT_EQ(budget.used(), bytes);
    EXPECT_GT(budget.peak(), bytes);
}

TEST(Tracer, ABatchStopsAtItsMemoryBudget) {
    // Circles that never end before max_steps: 10^6 steps a direction would be 176 MB a line.
    const FunctionField f([](const Vec3& p) { return Vec3{-p.y, p.x, 0}; }, kCube, 0.05, 1.5);
    IntegrationOptions o;
    o.max_steps = 1000000;
    o.max_length = 1e9;
    o.loop_visits = 1000000;
    MemoryBudget budget(std::uint64_t(8) << 20);
    StageControl control;
    control.budget = &budget;
    std::vector<Streamline> lines;
    EXPECT_EQ(trace_streamlines(f, {{0.5, 0, 0}, {0.3, 0, 0.1}}, o, 2, control, &lines),
              StageStatus::OverBudget);
    // It stopped at the limit, within one chunk of scratch per thread, and released the
    // scratch of the lines it gave up.
    EXPECT_LE(budget.peak(), budget.limit());
    EXPECT_EQ(budget.used(), 0u);
    for (const Streamline& l : lines) EXPECT_TRUE(l.points.empty());
}

TEST(Tracer, ABatchStopsSoonAfterACancel) {
    // The same endless circles, cancelled from another thread: each line looks at the flag
    // every kControlSteps steps, so the batch ends within milliseconds of it.
    const FunctionField f([](const Vec3& p) { return Vec3{-p.y, p.x, 0}; }, kCube, 0.05, 1.5);
    IntegrationOptions o;
    o.max_steps = 100000000;
    o.max_length = 1e12;
    o.loop_visits = 1000000;
    o.compute_up = false;
    std::atomic<bool> cancel{false};
    MemoryBudget budget(std::uint64_t(512) << 20);  // were the flag not seen: OverBudget
    StageControl control;
    control.cancel = &cancel;
    control.budget = &budget;
    std::vector<Streamline> lines;
    std::thread stopper([&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        cancel = true;
    });
    const auto t0 = std::chrono::steady_clock::now();
    const StageStatus s =
        trace_streamlines(f, std::vector<Vec3>(8, Vec3{0.5, 0, 0}), o, 2, control, &lines);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    stopper.join();
    EXPECT_EQ(s, StageStatus::Cancelled);
    // Uncancelled, one line of 2 x 10^8 steps takes minutes (and 28 GB); the bound is
    // generous for a loaded machine (it takes about a millisecond).
    EXPECT_LT(seconds, 2.0);
}

TEST(Tracer, GeometryIsUnchangedWhenTheFieldIsScaled) {
    auto swirl = [](double s) {
        return [s](const Vec3& p) {
            return Vec3{-p.y + 0.2 * p.x, p.x + 0.1 * p.z, 0.4 - 0.2 * p.z} * s;
        };
    };
    const VectorField base = grid_of(swirl(1), 17, kCube);
    const Vec3 seed{0.3, -0.2, 0.1};
    const Streamline ref = trace_streamline(base, seed, {});
    for (double s : {1e-6, 1e6}) {
        const Streamline l = trace_streamline(grid_of(swirl(s), 17, kCube), seed, {});
        SCOPED_TRACE(s);
        EXPECT_EQ(l.end_reason, ref.end_reason);
        EXPECT_EQ(l.begin_reason, ref.begin_reason);
        ASSERT_EQ(l.points.size(), ref.points.size());
        double worst = 0;
        for (std::size_t i = 0; i < l.points.size(); ++i)
            worst = std::max(worst, distance(l.points[i].position, ref.points[i].position));
        // float32 storage of the scaled samples perturbs directions by ~1e-7.
        EXPECT_LT(worst, 1e-5);
    }
}

TEST(Integrator, VisitCountsSurviveTheirTablesGrowth) {
    // A walk through 60 000 voxels (the table doubles many times), then the same walk again:
    // every voxel counts twice, and a third voxel row once.
    const Box box{{0, 0, 0}, {400, 400, 4}};
    rk::VisitCounter visits(box, {1, 1, 1});
    auto row = [](int y, int z) {
        return std::pair{Vec3{0.5, y + 0.5, z + 0.5}, Vec3{399.5, y + 0.5, z + 0.5}};
    };
    int worst = 0;
    for (int pass = 0; pass < 2; ++pass) {
        for (int r = 0; r < 150; ++r) {
            const auto [a, b] = row(r % 150, r / 150);
            visits.start(a);
            worst = std::max(worst, visits.walk(a, b));
        }
        EXPECT_EQ(worst, pass + 1);
    }
    const auto [a, b] = row(200, 1);
    visits.start(a);
    EXPECT_EQ(visits.walk(a, b), 1);
}

TEST(Integrator, RayExitDistance) {
    EXPECT_DOUBLE_EQ(ray_exit_distance(kCube, {0, 0, 0}, {1, 0, 0}), 1);
    EXPECT_DOUBLE_EQ(ray_exit_distance(kCube, {0.5, 0, 0}, {-1, 0, 0}), 1.5);
    EXPECT_NEAR(ray_exit_distance(kCube, {0, 0, 0}, normalize({1, 1, 0})), std::sqrt(2.0), 1e-12);
}

}  // namespace
}  // namespace tracevol
