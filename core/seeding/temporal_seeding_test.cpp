// Temporal seeding: lines carried from one time to the next. In the same field every line is
// kept and none added; in a field that moved a little most are kept and the target is met
// again; the line set is the same for any thread count; lines that died or merged are dropped
// and counted.
#include "core/seeding/temporal_seeding.h"

#include <gtest/gtest.h>

#include "core/field/builtin/analytic_field.h"

namespace tracevol {
namespace {

VectorField tornado_at(double t, int n) {
    return make_analytic_field("tornado", {{"t", t}})->sample_grid({n, n, n}, 1);
}

SeedingOptions fast_options() {
    SeedingOptions o;
    o.k_initial = o.k_min = 200;  // small grids need small batches (coherence_seeder_test.cpp)
    o.k_max = 600;
    o.min_lines = 8;
    return o;
}

std::vector<Vec3> seeds_of(const std::vector<Streamline>& lines) {
    std::vector<Vec3> s;
    for (const Streamline& l : lines) s.push_back(l.seed);
    return s;
}

TEST(TemporalSeeding, InTheSameFieldEveryLineIsKeptAndNoneAdded) {
    const VectorField f = tornado_at(0, 24);
    const VoxelGrid grid = VoxelGrid::of(f);
    const SeedingResult first = seed_by_coherence(f, grid, fast_options());
    ASSERT_GE(first.lines.size(), 8u);
    const TemporalSeedingResult next =
        seed_from_previous(f, grid, fast_options(), seeds_of(first.lines));
    EXPECT_EQ(next.kept, int(first.lines.size()));
    EXPECT_EQ(next.dropped, 0);
    EXPECT_EQ(next.added, 0);
    ASSERT_EQ(next.seeding.lines.size(), first.lines.size());
    for (std::size_t i = 0; i < first.lines.size(); ++i) {
        EXPECT_EQ(next.seeding.lines[i].seed, first.lines[i].seed) << i;
        EXPECT_EQ(next.seeding.lines[i].points.size(), first.lines[i].points.size()) << i;
    }
    // The same lines give the same coherence.
    EXPECT_EQ(next.seeding.iterations.back().mean_coherence,
              first.iterations.back().mean_coherence);
}

TEST(TemporalSeeding, AFieldThatMovedKeepsMostLinesAndMeetsTheTargetAgain) {
    // The tornado's centre drifts with t (0.04 t in the phase of its x offset, 0.03 t in y).
    const VectorField a = tornado_at(0, 24), b = tornado_at(8, 24);
    const VoxelGrid grid = VoxelGrid::of(a);
    const SeedingResult first = seed_by_coherence(a, grid, fast_options());
    const TemporalSeedingResult next =
        seed_from_previous(b, grid, fast_options(), seeds_of(first.lines));
    EXPECT_EQ(next.kept + next.dropped, int(first.lines.size()));
    EXPECT_EQ(next.dropped, next.died + next.merged + next.over_budget);
    EXPECT_GT(next.kept, int(first.lines.size()) / 2);
    EXPECT_EQ(int(next.seeding.lines.size()), next.kept + next.added);
    // The kept lines come first, through the previous seeds in their order.
    const std::vector<Vec3> prev = seeds_of(first.lines);
    std::size_t at = 0;
    for (int i = 0; i < next.kept; ++i) {
        while (at < prev.size() && !(prev[at] == next.seeding.lines[i].seed)) ++at;
        EXPECT_LT(at, prev.size()) << "line " << i << " is not a previous seed, in order";
    }
    EXPECT_EQ(next.seeding.stop, SeedingStop::Target);
    EXPECT_GE(next.seeding.iterations.back().mean_coherence, next.seeding.target);

    // Any thread count, the same lines.
    SeedingOptions one = fast_options(), many = fast_options();
    one.threads = 1;
    many.threads = 3;
    const TemporalSeedingResult r1 = seed_from_previous(b, grid, one, prev);
    const TemporalSeedingResult r3 = seed_from_previous(b, grid, many, prev);
    ASSERT_EQ(r1.seeding.lines.size(), r3.seeding.lines.size());
    for (std::size_t i = 0; i < r1.seeding.lines.size(); ++i) {
        ASSERT_EQ(r1.seeding.lines[i].points.size(), r3.seeding.lines[i].points.size());
        EXPECT_EQ(r1.seeding.lines[i].points.back().position,
                  r3.seeding.lines[i].points.back().position);
    }
    EXPECT_EQ(r1.kept, r3.kept);
}

TEST(TemporalSeeding, LinesThatDiedOrMergedAreDropped) {
    const VectorField f = tornado_at(0, 24);
    const VoxelGrid grid = VoxelGrid::of(f);
    const SeedingResult first = seed_by_coherence(f, grid, fast_options());
    std::vector<Vec3> seeds = seeds_of(first.lines);
    // A seed outside the box gives no line; a seed a hair from the first line's seed draws the
    // same line again.
    seeds.push_back({5, 5, 5});
    seeds.push_back(seeds.front() + Vec3{1e-4, 0, 0});
    const TemporalSeedingResult next = seed_from_previous(f, grid, fast_options(), seeds);
    EXPECT_EQ(next.died, 1);
    EXPECT_EQ(next.merged, 1);
    EXPECT_EQ(next.kept, int(first.lines.size()));

    SeedingOptions capped = fast_options();
    capped.max_lines = 3;
    const TemporalSeedingResult few = seed_from_previous(f, grid, capped, seeds_of(first.lines));
    EXPECT_EQ(few.kept, 3);
    EXPECT_EQ(few.over_budget, int(first.lines.size()) - 3);
    EXPECT_EQ(few.added, 0);
    EXPECT_EQ(few.seeding.stop, SeedingStop::LineBudget);
}

}  // namespace
}  // namespace tracevol
