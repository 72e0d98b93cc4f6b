// Coherence for display: per voxel the mean of the coherence over 3 x 3 x 3 sub-points of the
// voxel's cell (a box filter before sampling) where the nearest line changes nearby, the voxel's
// own coherence elsewhere. c jumps where the nearest line changes (a Voronoi boundary between
// lines); sampled at voxel centres and filtered trilinearly, that boundary is drawn as
// voxel-sized stairs on a coherence slice and a brick lattice in a coherence volume. Averaged
// over the sub-points, a voxel the boundary crosses holds each side's share, and the filtered
// boundary follows the true one to a fraction of a voxel. Away from boundaries c is smooth and
// the filter would change little, so only voxels with a voxel of another line among their 26
// neighbours whose coherence differs by more than 0.02 are filtered (a fifth of the grid on
// the tornado with 20 lines; 0.4 s at 64^3 on 2 cores). The seeding loop keeps the exact
// values; only the views use these. Depends on coherence_volume.h.
#pragma once

#include <vector>

#include "core/coherence/coherence_volume.h"
#include "core/coherence/voxel_grid.h"
#include "core/field/field_sampler.h"
#include "core/util/stage_control.h"

namespace tracevol {

// The coherence of `coherence` (built from `nearest`, on the same grid) filtered as above, per
// voxel x fastest; 1 where no sub-point has a defined coherence. The distance needs no filter
// (it is continuous): take nearest.distance(). The same bytes for any thread count. Throws
// Error(Cancelled) soon after options.control's flag is set.
std::vector<float> display_coherence(const FieldSampler& field, const NearestLineField& nearest,
                                     const CoherenceVolume& coherence,
                                     const CoherenceOptions& options);

// `values` (one per voxel of `from`) trilinearly interpolated at the voxels of `to`; voxels of
// `to` outside from's bounds (by more than a millionth of a spacing) get `outside`. For a blend
// view, which draws coherence from the trace volume's grid. Looks at control's flag every layer.
std::vector<float> resample_trilinear(const std::vector<float>& values, const VoxelGrid& from,
                                      const VoxelGrid& to, float outside,
                                      const StageControl& control = {});

}  // namespace tracevol
