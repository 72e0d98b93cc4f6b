// Automatic streamline seeding by vector coherence (paper §3.2): lines are inserted where the
// coherence volume is worst until its mean reaches cos(theta) or a budget runs out, and two
// baselines (uniform random, regular grid) that place the same number of lines. Depends on
// core/coherence, core/streamline, core/util/stage_control.h and candidate_cache.h.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "core/coherence/coherence_volume.h"
#include "core/coherence/nearest_line_field.h"
#include "core/coherence/voxel_grid.h"
#include "core/field/field_sampler.h"
#include "core/streamline/streamline.h"
#include "core/util/stage_control.h"

namespace tracevol {

enum class InitialLines {
    Centre,  // one line through the centre of the domain (the paper's start)
    Seeds,   // the lines through SeedingOptions::seeds
    None,    // start empty: the first line is the longest of the first batch
};

// How a candidate line is scored against the current coherence volume, from its points one
// voxel apart. Mean is eq. (2) as NOTES.md repairs it: the mean of (c + 1) / 2, lowest
// inserted. Accumulated inserts the line with the largest sum of incoherence (1 - c) / 2, the
// "accumulated coherence errors along the streamlines" of the paper's §5: the mean prefers
// short lines that leave the box after a few voxels (on the 128^3 tornado it needs 14 lines for cos
// 40 degrees and trails a regular grid at 8 lines), the sum prefers lines that repair the most (10
// lines).
enum class LineScore { Accumulated, Mean };
std::string_view to_string(LineScore score);

enum class SeedingStop {
    Target,      // mean coherence reached cos(theta)
    LineBudget,  // max_lines inserted
    Iterations,  // max_iterations done
    WallTime,    // max_seconds spent
    Exhausted,   // no voxel below cos(theta) could seed an acceptable line
};
std::string_view to_string(SeedingStop stop);

struct SeedingOptions {
    double theta_deg = 40;  // target: mean coherence >= cos(theta)
    InitialLines initial = InitialLines::Centre;
    std::vector<Vec3> seeds;  // for InitialLines::Seeds
    // For InitialLines::Seeds: the lines through `seeds` already traced with `integration`
    // (temporal_seeding.h), moved in instead of traced again; they stay charged as traced.
    std::vector<Streamline>* initial_lines = nullptr;

    // Candidates per iteration: the K lowest-coherence unmarked voxels below cos(theta). K
    // grows by k_factor when an iteration raised the mean coherence by less than
    // k_improvement, and shrinks by it otherwise, within [k_min, k_max] (paper: 1000-3000).
    int k_initial = 1000;
    int k_min = 1000;
    int k_max = 3000;
    double k_factor = 1.5;
    double k_improvement = 0.01;
    int insert_per_iteration = 1;
    // A candidate voxel that an earlier candidate's line (of this iteration) passes through is
    // not traced: its line would be nearly that one. Off traces all K (the paper's loop).
    bool skip_crossed = true;  // m, the best-scoring candidates inserted each time
    LineScore score = LineScore::Accumulated;

    // Budgets; 0 means none (max_lines 0 still stops at the target).
    int max_lines = 0;
    // Coverage: the target does not stop the loop before this many lines. Once it is met,
    // each further line is seeded at the unmarked voxel farthest from every line (the K
    // farthest are traced, the farthest long enough is inserted), so that a simple flow one
    // line already represents still shows its extent. 0 turns it off (the paper's loop).
    int min_lines = 0;
    int max_iterations = 1000;
    double max_seconds = 0;

    // A candidate must be at least this long (voxels of arc length) and its seed at least
    // this far from every inserted line (voxels), so no line is inserted twice.
    double min_length_voxels = 4;
    double min_spacing_voxels = 1;

    IntegrationOptions integration;  // compute_up is honoured for the inserted lines only
    int threads = 0;
    std::uint64_t memory_limit = kDefaultMemoryLimit;
    std::uint64_t rng_seed = 1;  // for the random baseline
    // Looked at every iteration, every candidate line and within the volume updates: a set
    // flag throws Error(Cancelled, "seeding"), a refused charge Error(LimitExceeded,
    // "seeding"). The budget is charged for the volumes, the inserted lines and the candidates
    // while they are cached (at most k_max of them at once).
    StageControl control;
};

struct SeedingIteration {
    int lines = 0;  // inserted so far
    int k = 0;      // candidates asked for this iteration
    double mean_coherence = 0;
    double fraction_below = 0;  // valid voxels with c < cos(theta)
    double seconds = 0;         // since the start
    std::size_t traced = 0;     // candidate lines traced this iteration
    std::size_t reused = 0;     // candidates taken from the cache
    std::size_t crossed = 0;    // candidates left out: an earlier candidate's line crosses them
    std::size_t changed_voxels = 0;
    // Adding the inserted lines to the nearest-line and coherence volumes.
    double update_seconds = 0;
    // Tracing this iteration's candidates (and the inserted lines again, whole).
    double trace_seconds = 0;
    bool coverage = false;  // seeded for coverage (min_lines), the target being met
};

struct SeedingResult {
    std::vector<Streamline> lines;             // in insertion order
    std::vector<SeedingIteration> iterations;  // [0] is the initial set
    SeedingStop stop = SeedingStop::Exhausted;
    double target = 0;  // cos(theta)
    std::size_t traced = 0, reused = 0, crossed = 0;
    // The final nearest-line and coherence volumes (for coherence.vti).
    std::unique_ptr<NearestLineField> nearest;
    std::unique_ptr<CoherenceVolume> coherence;
};

// The coherence seeding loop on `grid` (use VoxelGrid::of(field) for the field's own grid).
// Deterministic: the same lines for any thread count.
SeedingResult seed_by_coherence(const FieldSampler& field, const VoxelGrid& grid,
                                const SeedingOptions& options);

// Baselines with the same tracing options: `count` seeds uniformly at random in the domain
// (from `rng_seed`), or on a regular a x b x c grid of cell centres with a * b * c = count as
// balanced as count allows (a prime count gives a row), the most seeds along the longest side.
std::vector<Vec3> random_seeds(const Box& box, int count, std::uint64_t rng_seed);
std::vector<Vec3> grid_seeds(const Box& box, int count);

enum class BaselineSeeding { Random, Grid };

// A baseline with the coherence seeder's interface: `count` lines from random_seeds (with
// options.rng_seed) or grid_seeds, traced with options.integration, and the coherence they
// reach as the one iteration record. Stops at Target if that reaches cos(theta), else
// LineBudget.
SeedingResult seed_baseline(const FieldSampler& field, const VoxelGrid& grid,
                            const SeedingOptions& options, BaselineSeeding method, int count);

// Mean coherence (over valid voxels) of a set of lines.
double mean_coherence_of(const FieldSampler& field, const VoxelGrid& grid,
                         const std::vector<Streamline>& lines, int threads);

}  // namespace tracevol
