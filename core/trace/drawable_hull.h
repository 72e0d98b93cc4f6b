// The drawable hull of a trace volume: a closed surface of axis-aligned faces outside which no
// ray sample can be drawn, for a pass that rasterises it to bound each ray's search (the
// raycaster's "spans"). Built from the volume's own d values in blocks of voxels: a sample's
// filtered d is a weighted mean of the 8 voxels around it, so it is at least the least d of a
// block wherever the block's cells are. Depends on core/coherence/voxel_grid.h.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "core/coherence/voxel_grid.h"

namespace tracevol {

struct DistanceBlocks {
    VoxelGrid fine;  // the trace volume's grid (voxel centres span the box)
    int factor = 0;  // cells per block along each axis
    Dims dims;       // blocks per axis: ceil((fine.dims - 1) / factor)
    // Per block (x fastest): the least d of the (factor + 1)^3 voxels its cells interpolate.
    std::vector<float> least;
};

// From d of every voxel of `fine` (x fastest), in whatever units d is kept. The result does
// not depend on `threads` (0 = all hardware threads).
DistanceBlocks distance_blocks(const float* d, const VoxelGrid& fine, int factor = 4,
                               int threads = 0);

// The faces of the union of the blocks whose least d is below `threshold` (the most filtered d
// that draws, in d's units), each block's box grown by `grow` (world) on every side, leaving
// out faces between two such blocks: every sample that can be drawn lies inside and `grow`
// deep. Two triangles a face (x, y, z per vertex, 18 floats a face), in the frame
// q = (p - origin) / unit, computed in double; nullopt past `max_faces` faces.
std::optional<std::vector<float>> drawable_hull(const DistanceBlocks& b, double threshold,
                                                double grow, const Vec3& origin = {0, 0, 0},
                                                double unit = 1,
                                                std::size_t max_faces = std::size_t(1) << 22);

// Whether p (world) lies in one of drawable_hull's grown blocks.
bool in_drawable_hull(const DistanceBlocks& b, double threshold, double grow, const Vec3& p);

}  // namespace tracevol
