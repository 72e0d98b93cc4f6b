#include "core/coherence/voxel_grid.h"

#include <cmath>
#include <string>

#include "core/util/error.h"

namespace tracevol {

void validate_voxel_grid(const VoxelGrid& grid, const char* context) {
    if (grid.dims.x < 1 || grid.dims.y < 1 || grid.dims.z < 1) {
        throw Error(ErrorKind::InvalidArgument, context,
                    "grid dimensions must be positive, got " + std::to_string(grid.dims.x) + " x " +
                        std::to_string(grid.dims.y) + " x " + std::to_string(grid.dims.z));
    }
    for (int a = 0; a < 3; ++a) {
        if (!(grid.spacing[a] > 0) || !std::isfinite(grid.spacing[a]) ||
            !std::isfinite(grid.origin[a])) {
            throw Error(ErrorKind::InvalidArgument, context,
                        "grid spacing must be positive and finite and origin finite");
        }
    }
}

}  // namespace tracevol
