// VoxelGrid: the regular grid (dimensions, origin, spacing) on which the distance, coherence and
// trace volumes are computed: by default the field's own grid, but any resolution or placement
// is allowed. Voxels are grid points, x fastest, at the same positions VectorField uses.
// Depends on core/math and core/field/vector_field.h (for Dims).
#pragma once

#include <cstddef>

#include "core/field/vector_field.h"
#include "core/math/vec3.h"

namespace tracevol {

struct VoxelGrid {
    Dims dims;
    Vec3 origin{0, 0, 0};
    Vec3 spacing{1, 1, 1};

    static VoxelGrid of(const VectorField& field) {
        return {field.dims(), field.origin(), field.spacing()};
    }
    // dims points per axis spanning `box` corner to corner (a single point sits at box.lo).
    static VoxelGrid spanning(const Box& box, Dims dims) {
        VoxelGrid g{dims, box.lo, {1, 1, 1}};
        for (int a = 0; a < 3; ++a) {
            if (dims[a] > 1) g.spacing[a] = (box.hi[a] - box.lo[a]) / (dims[a] - 1);
        }
        return g;
    }

    std::size_t count() const { return dims.count(); }
    std::size_t index(int i, int j, int k) const {
        return (static_cast<std::size_t>(k) * dims.y + j) * dims.x + i;
    }
    // Same expression as VectorField::position, so that a voxel of the field's own grid sits
    // exactly on its sample.
    Vec3 position(int i, int j, int k) const {
        return {origin.x + i * spacing.x, origin.y + j * spacing.y, origin.z + k * spacing.z};
    }
    Box bounds() const { return {origin, position(dims.x - 1, dims.y - 1, dims.z - 1)}; }
    bool operator==(const VoxelGrid&) const = default;
};

// Throws Error(InvalidArgument, context) unless dims >= 1 and spacing is positive and finite.
void validate_voxel_grid(const VoxelGrid& grid, const char* context);

}  // namespace tracevol
