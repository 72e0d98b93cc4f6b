// Empty-space skipping for the raycaster: on a coarse grid over the trace volume's box, how far
// a ray may jump from a point near each node without passing any sample that could be drawn.
// Built from the exact nearest-line distance at the nodes (core/coherence). Depends on
// core/coherence/nearest_line_field.h.
#pragma once

#include <vector>

#include "core/coherence/voxel_grid.h"
#include "core/streamline/streamline.h"
#include "core/util/stage_control.h"

namespace tracevol {

struct EmptySpaceVolume {
    VoxelGrid grid;  // coarse nodes spanning the fine grid's box
    // Per node: D - h_coarse - h_fine, where D is the exact distance from the node to the
    // nearest line, h_coarse half the coarse cell's diagonal (the farthest a point can be from
    // its nearest node) and h_fine a fine voxel's diagonal (the reach of trilinear filtering).
    // If a point p's nearest node holds R, every point within R - T of p has a true distance
    // of at least T + h_fine, so its filtered d is at least T: nothing there is drawn.
    std::vector<float> radius;
};

// `factor` fine voxels per coarse cell along each axis. `control` as in NearestLineOptions: the
// build's nearest-line field is charged while it lives (not the result, which the caller owns).
EmptySpaceVolume build_empty_space(const std::vector<Streamline>& lines, const VoxelGrid& fine,
                                   int factor = 4, int threads = 0,
                                   const StageControl& control = {});

}  // namespace tracevol
