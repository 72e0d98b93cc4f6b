// Automatic seeding that carries its lines from one time of a time-varying field to the next,
// so that lines persist from frame to frame instead of flickering: the previous time's seeds
// are retraced in the new field, the lines that no longer earn their place are dropped, and the
// coherence seeding loop (§3.2) adds lines until its target is met again. Depends on
// coherence_seeder.h.
#pragma once

#include <vector>

#include "core/seeding/coherence_seeder.h"

namespace tracevol {

struct TemporalSeedingResult {
    // lines: the kept ones first, in their previous order, then those the loop added.
    SeedingResult seeding;
    int kept = 0, added = 0, dropped = 0;
    // Why lines were dropped: the line died (no points, or shorter than min_length_voxels: its
    // seed now lies in a dead or critical region), merged into a line kept before it (more than
    // half of it within min_spacing_voxels of that line: two lines the flow drew together), or
    // max_lines was reached by the lines kept before it.
    int died = 0, merged = 0, over_budget = 0;
};

// The seeding at a new time of `field`: `previous_seeds` (the previous time's lines' seeds, in
// their order) retraced with options.integration, the ones that died, merged or pass max_lines
// dropped, the rest the initial set of seed_by_coherence (options.initial and seeds are
// ignored), which adds lines until its target. Deterministic: the same lines for any thread
// count. With no previous seeds it is seed_by_coherence with options as given.
TemporalSeedingResult seed_from_previous(const FieldSampler& field, const VoxelGrid& grid,
                                         const SeedingOptions& options,
                                         const std::vector<Vec3>& previous_seeds);

}  // namespace tracevol
