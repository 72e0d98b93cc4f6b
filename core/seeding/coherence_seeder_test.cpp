#include "core/seeding/coherence_seeder.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>

#include "core/field/builtin/analytic_field.h"
#include "core/seeding/candidate_cache.h"
#include "core/streamline/tracer.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

VectorField tornado(int n) { return make_analytic_field("tornado", {})->sample_grid({n, n, n}); }

SeedingOptions fast_options() {
    SeedingOptions o;
    // Small grids need small batches; the paper's [1000, 3000] is for 128^3 and up.
    o.k_initial = o.k_min = 200;
    o.k_max = 600;
    return o;
}

double distance_to_line(const Vec3& p, const Streamline& l) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i + 1 < l.points.size(); ++i) {
        const Vec3 a = l.points[i].position, ab = l.points[i + 1].position - a;
        const double len2 = dot(ab, ab);
        const double t = len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
        best = std::min(best, distance(p, a + ab * t));
    }
    return best;
}

TEST(CoherenceSeeder, MinLinesSpreadsLinesWhereOneAlreadyMeetsTheTarget) {
    // A uniform stream: the centre line alone makes every voxel coherent (c = 1).
    const VectorField f = make_analytic_field("uniform", {})->sample_grid({16, 16, 16});
    const VoxelGrid grid = VoxelGrid::of(f);
    SeedingOptions o = fast_options();
    const SeedingResult one = seed_by_coherence(f, grid, o);
    EXPECT_EQ(one.stop, SeedingStop::Target);
    EXPECT_EQ(one.lines.size(), 1u);
    o.min_lines = 6;
    const SeedingResult r = seed_by_coherence(f, grid, o);
    EXPECT_EQ(r.stop, SeedingStop::Target);
    ASSERT_EQ(r.lines.size(), 6u);
    ASSERT_EQ(r.iterations.size(), 6u);
    EXPECT_FALSE(r.iterations[0].coverage);
    for (std::size_t i = 1; i < r.iterations.size(); ++i) EXPECT_TRUE(r.iterations[i].coverage);
    // Each coverage line goes through the voxel farthest from the lines before it: no two
    // seeds closer than a quarter of the box (16 voxels across; the farthest-point spacing of
    // 6 lines in a square of side 1 is about 0.4).
    const double side = f.bounds().size().x;
    for (std::size_t i = 0; i < r.lines.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
            EXPECT_GT(distance_to_line(r.lines[i].seed, r.lines[j]), 0.25 * side) << i << " " << j;
    // The same lines whatever the thread count.
    o.threads = 1;
    const SeedingResult r1 = seed_by_coherence(f, grid, o);
    ASSERT_EQ(r1.lines.size(), r.lines.size());
    for (std::size_t i = 0; i < r.lines.size(); ++i) EXPECT_EQ(r1.lines[i].seed, r.lines[i].seed);
}

TEST(CoherenceSeeder, TornadoReachesTheTargetAndRecordsEveryIteration) {
    const VectorField f = tornado(40);
    const VoxelGrid grid = VoxelGrid::of(f);
    const SeedingResult r = seed_by_coherence(f, grid, fast_options());
    EXPECT_EQ(r.stop, SeedingStop::Target);
    EXPECT_NEAR(r.target, std::cos(40 * M_PI / 180), 1e-12);
    ASSERT_GE(r.lines.size(), 2u);
    EXPECT_LE(r.lines.size(), 14u);
    ASSERT_EQ(r.iterations.size(), r.lines.size());  // the centre line, then one per iteration
    EXPECT_EQ(r.iterations[0].lines, 1);
    EXPECT_NEAR(r.lines[0].seed.x, 0.5, 1e-12);  // the paper's start: through the centre
    for (std::size_t i = 1; i < r.iterations.size(); ++i) {
        EXPECT_EQ(r.iterations[i].lines, int(i + 1));
        EXPECT_GE(r.iterations[i].seconds, r.iterations[i - 1].seconds);
        EXPECT_GE(r.iterations[i].k, 200);
        EXPECT_LE(r.iterations[i].k, 600);
    }
    EXPECT_GE(r.iterations.back().mean_coherence, r.target);
    EXPECT_LT(r.iterations[r.iterations.size() - 2].mean_coherence, r.target);
    EXPECT_GT(r.reused, 0u);  // later iterations take candidates from the cache
    // The returned volumes are the final state.
    EXPECT_NEAR(r.coherence->stats(r.target).mean, r.iterations.back().mean_coherence, 1e-12);
    EXPECT_EQ(r.nearest->line_count(), int(r.lines.size()));
    // No line is inserted twice: every seed keeps its distance from the lines before it.
    const double voxel = min_component(grid.spacing);
    for (std::size_t i = 1; i < r.lines.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
            EXPECT_GE(distance_to_line(r.lines[i].seed, r.lines[j]), 0.99 * voxel) << i << " " << j;
}

TEST(CoherenceSeeder, SameLinesForAnyThreadCount) {
    const VectorField f = tornado(32);
    SeedingOptions o = fast_options();
    o.max_lines = 6;
    o.threads = 1;
    const SeedingResult a = seed_by_coherence(f, VoxelGrid::of(f), o);
    o.threads = 3;
    const SeedingResult b = seed_by_coherence(f, VoxelGrid::of(f), o);
    ASSERT_EQ(a.lines.size(), b.lines.size());
    for (std::size_t i = 0; i < a.lines.size(); ++i) {
        ASSERT_EQ(a.lines[i].points.size(), b.lines[i].points.size());
        for (std::size_t p = 0; p < a.lines[i].points.size(); ++p)
            EXPECT_EQ(a.lines[i].points[p].position, b.lines[i].points[p].position);
    }
    EXPECT_EQ(a.coherence->coherence(), b.coherence->coherence());
}

TEST(CoherenceSeeder, LeavesOutCandidatesThatAnEarlierCandidatesLineCrosses) {
    const VectorField f = tornado(32);
    const VoxelGrid grid = VoxelGrid::of(f);
    SeedingOptions o = fast_options();
    const SeedingResult skip = seed_by_coherence(f, grid, o);
    o.skip_crossed = false;
    const SeedingResult every = seed_by_coherence(f, grid, o);
    for (const SeedingResult* r : {&skip, &every}) {
        EXPECT_EQ(r->stop, SeedingStop::Target);
        EXPECT_GE(r->iterations.back().mean_coherence, r->target);
        for (std::size_t i = 1; i < r->iterations.size(); ++i) {
            const SeedingIteration& it = r->iterations[i];
            EXPECT_LE(it.traced + it.reused + it.crossed, std::size_t(it.k)) << i;
        }
    }
    EXPECT_EQ(every.crossed, 0u);
    // Most of a batch's voxels lie on the lines of the voxels before them: the tornado's lines
    // spiral through the whole box.
    EXPECT_GT(skip.crossed, skip.traced);
    EXPECT_LT(skip.traced, every.traced);
    // Leaving them out costs no lines here (8 either way on the 64^3 tornado, docs/performance.md).
    EXPECT_LE(skip.lines.size(), every.lines.size() + 1);
}
TEST(CoherenceSeeder, BudgetsStopTheLoopAndSaySo) {
    const VectorField f = tornado(24);
    SeedingOptions o = fast_options();
    o.max_lines = 3;
    SeedingResult r = seed_by_coherence(f, VoxelGrid::of(f), o);
    EXPECT_EQ(r.stop, SeedingStop::LineBudget);
    EXPECT_EQ(r.lines.size(), 3u);
    o.max_lines = 0;
    o.max_iterations = 2;
    r = seed_by_coherence(f, VoxelGrid::of(f), o);
    EXPECT_EQ(r.stop, SeedingStop::Iterations);
    EXPECT_EQ(r.iterations.size(), 3u);
    o.max_iterations = 1000;
    o.max_seconds = 1e-9;
    r = seed_by_coherence(f, VoxelGrid::of(f), o);
    EXPECT_EQ(r.stop, SeedingStop::WallTime);
    EXPECT_EQ(r.lines.size(), 1u);
}

TEST(CoherenceSeeder, ChargesItsVolumesAndLinesAndReleasesItsCandidates) {
    const VectorField f = tornado(24);
    const VoxelGrid grid = VoxelGrid::of(f);
    MemoryBudget budget(std::uint64_t(1) << 30);
    SeedingOptions o = fast_options();
    o.max_lines = 4;
    o.control.budget = &budget;
    SeedingResult r = seed_by_coherence(f, grid, o);
    ASSERT_EQ(r.lines.size(), 4u);
    // What the result holds, no more: the candidates, their cache and scratch are released.
    std::uint64_t points = 0, segments = 0;
    for (const Streamline& l : r.lines) {
        points += line_bytes(l);
        segments += SegmentTable::segments_of(l);
    }
    const std::uint64_t volumes =
        grid.count() * (NearestLineField::kBytesPerVoxel + CoherenceVolume::kBytesPerVoxel);
    EXPECT_EQ(budget.used(), volumes + segments * SegmentTable::kBytesPerSegment + points);
    EXPECT_GT(budget.peak(), budget.used());  // the candidates, while they were cached
    // The volumes give their charge back when they go.
    r.nearest.reset();
    r.coherence.reset();
    EXPECT_EQ(budget.used(), points);
}

TEST(CoherenceSeeder, StopsWithLimitExceededAtItsBudgetAndCancelledAtTheFlag) {
    const VectorField f = tornado(24);
    const VoxelGrid grid = VoxelGrid::of(f);
    SeedingOptions o = fast_options();
    // The run's peak is its candidates, while they are cached; a budget halfway between what
    // the result holds (the volumes and lines) and that peak runs out on the way.
    std::uint64_t held = 0, peak = 0;
    {
        MemoryBudget free_run(std::uint64_t(1) << 40);
        o.control.budget = &free_run;
        const SeedingResult r = seed_by_coherence(f, grid, o);
        held = free_run.used();
        peak = free_run.peak();
    }
    ASSERT_GT(peak, held + (std::uint64_t(64) << 10));
    MemoryBudget budget((held + peak) / 2);
    o.control.budget = &budget;
    try {
        seed_by_coherence(f, grid, o);
        FAIL() << "not stopped";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded);
        EXPECT_EQ(e.context(), "seeding");
        EXPECT_NE(e.message().find("over the job's memory limit of"), std::string::npos)
            << e.what();
    }
    std::atomic<bool> cancel{true};
    o.control = {};
    o.control.cancel = &cancel;
    try {
        seed_by_coherence(f, grid, o);
        FAIL() << "not cancelled";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
    }
}

TEST(CoherenceSeeder, UniformFieldNeedsOneLineAndZeroFieldNone) {
    const VectorField u = make_analytic_field("uniform", {})->sample_grid({16, 16, 16});
    SeedingResult r = seed_by_coherence(u, VoxelGrid::of(u), fast_options());
    EXPECT_EQ(r.stop, SeedingStop::Target);
    EXPECT_EQ(r.lines.size(), 1u);
    EXPECT_NEAR(r.iterations.back().mean_coherence, 1.0, 1e-6);

    const VectorField z = make_analytic_field("zero", {})->sample_grid({16, 16, 16});
    r = seed_by_coherence(z, VoxelGrid::of(z), fast_options());
    EXPECT_EQ(r.stop, SeedingStop::Exhausted);
    EXPECT_TRUE(r.lines.empty());
}

TEST(CoherenceSeeder, StartsFromGivenSeedsOrFromNothing) {
    const VectorField f = tornado(24);
    SeedingOptions o = fast_options();
    o.initial = InitialLines::Seeds;
    o.seeds = {{0.2, 0.2, 0.2}, {0.8, 0.7, 0.6}, {-1, -1, -1}};  // the last is outside
    o.max_lines = 4;
    SeedingResult r = seed_by_coherence(f, VoxelGrid::of(f), o);
    ASSERT_EQ(r.lines.size(), 4u);
    EXPECT_EQ(r.iterations[0].lines, 2);
    EXPECT_EQ(r.lines[0].seed, (Vec3{0.2, 0.2, 0.2}));
    o.initial = InitialLines::None;
    o.max_lines = 2;
    r = seed_by_coherence(f, VoxelGrid::of(f), o);
    EXPECT_EQ(r.iterations[0].lines, 0);
    EXPECT_EQ(r.lines.size(), 2u);
}

TEST(CoherenceSeeder, BeatsRandomAndGridBaselinesAtEveryLineCount) {
    // The acceptance test runs at 128^3 in `tracevol bench seeding`; this is the same
    // comparison on a 40^3 grid.
    const VectorField f = tornado(40);
    const VoxelGrid grid = VoxelGrid::of(f);
    const SeedingResult r = seed_by_coherence(f, grid, fast_options());
    ASSERT_GE(r.lines.size(), 6u);  // so the comparison covers counts 4 to 6 at least
    const IntegrationOptions trace = SeedingOptions{}.integration;
    for (std::size_t n = 4; n <= r.lines.size(); ++n) {
        const double ours = r.iterations[n - 1].mean_coherence;
        double random = 0;
        for (std::uint64_t s = 1; s <= 5; ++s)
            random += mean_coherence_of(
                          f, grid,
                          trace_streamlines(f, random_seeds(f.bounds(), int(n), s), trace, 0), 0) /
                      5;
        const double regular = mean_coherence_of(
            f, grid, trace_streamlines(f, grid_seeds(f.bounds(), int(n)), trace, 0), 0);
        EXPECT_GT(ours, random) << n << " lines";
        EXPECT_GT(ours, regular) << n << " lines";
    }
}

TEST(CoherenceSeeder, RejectsBadOptions) {
    const VectorField f = tornado(8);
    SeedingOptions o;
    o.theta_deg = 95;
    EXPECT_THROW(seed_by_coherence(f, VoxelGrid::of(f), o), Error);
    o = SeedingOptions{};
    o.k_min = 10;
    o.k_max = 5;
    EXPECT_THROW(seed_by_coherence(f, VoxelGrid::of(f), o), Error);
}

TEST(BaselineSeeds, RandomIsReproducibleAndInsideTheBox) {
    const Box b{{-1, 0, 2}, {1, 4, 3}};
    const auto a = random_seeds(b, 50, 7), again = random_seeds(b, 50, 7),
               other = random_seeds(b, 50, 8);
    ASSERT_EQ(a.size(), 50u);
    EXPECT_EQ(a, again);
    EXPECT_NE(a, other);
    for (const Vec3& p : a)
        for (int k = 0; k < 3; ++k) {
            EXPECT_GE(p[k], b.lo[k]);
            EXPECT_LE(p[k], b.hi[k]);
        }
}

TEST(BaselineSeeds, GridIsTheMostBalancedFactorisation) {
    const Box b{{0, 0, 0}, {1, 2, 1}};
    auto g = grid_seeds(b, 12);  // 3 x 2 x 2, the 3 along y (the longest side)
    ASSERT_EQ(g.size(), 12u);
    EXPECT_EQ(g[0], (Vec3{0.25, 2.0 / 6, 0.25}));
    EXPECT_EQ(g.back(), (Vec3{0.75, 2 * 5.0 / 6, 0.75}));
    g = grid_seeds(b, 7);  // prime: a row along y through the centre
    ASSERT_EQ(g.size(), 7u);
    for (const Vec3& p : g) {
        EXPECT_EQ(p.x, 0.5);
        EXPECT_EQ(p.z, 0.5);
    }
    EXPECT_EQ(grid_seeds(b, 8)[7], (Vec3{0.75, 1.5, 0.75}));
    EXPECT_TRUE(grid_seeds(b, 0).empty());
}

TEST(CandidateCache, FindsTheNearestWithinTheRadiusAndForgetsRemoved) {
    CandidateCache cache(0.5);
    EXPECT_EQ(cache.find({0, 0, 0}), -1);
    Streamline a, b;
    a.seed = {0, 0, 0};
    b.seed = {0.3, 0, 0};
    a.points.resize(3);
    for (int i = 0; i < 3; ++i) {
        a.points[i].position = {0.1 * i, 0.2, 0.3};
        a.points[i].arc_length = 0.1 * i;
    }
    const long ia = cache.add(CandidatePath::of(a)), ib = cache.add(CandidatePath::of(b));
    EXPECT_EQ(cache.size(), 2u);
    EXPECT_EQ(cache.find({0.1, 0, 0}), ia);
    EXPECT_EQ(cache.find({0.25, 0, 0}), ib);
    EXPECT_EQ(cache.find({0.15, 0, 0}), ia);  // equally near: the lower id
    EXPECT_EQ(cache.find({2, 0, 0}), -1);
    // What scoring reads of a line, and no more: 32 bytes a point.
    const CandidatePath& pa = cache.line(ia);
    EXPECT_EQ(pa.seed, a.seed);
    ASSERT_EQ(pa.size(), 3u);
    EXPECT_EQ(pa.positions[2], a.points[2].position);
    EXPECT_EQ(pa.length(), a.length());
    EXPECT_EQ(pa.bytes(), 3u * 32);
    cache.remove(ia);
    EXPECT_EQ(cache.find({0.1, 0, 0}), ib);
    cache.remove(ib);
    EXPECT_EQ(cache.find({0.1, 0, 0}), -1);
    EXPECT_EQ(cache.size(), 0u);
}

}  // namespace
}  // namespace tracevol
