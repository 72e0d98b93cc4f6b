#include "core/trace/empty_space.h"

#include <algorithm>
#include <cmath>

#include "core/coherence/nearest_line_field.h"
#include "core/util/error.h"

namespace tracevol {

EmptySpaceVolume build_empty_space(const std::vector<Streamline>& lines, const VoxelGrid& fine,
                                   int factor, int threads, const StageControl& control) {
    if (factor < 1) throw Error(ErrorKind::InvalidArgument, "empty space", "factor must be >= 1");
    auto nodes = [&](int n) { return std::max(2, (n - 2) / factor + 2); };
    const Dims coarse{nodes(fine.dims.x), nodes(fine.dims.y), nodes(fine.dims.z)};
    EmptySpaceVolume e;
    e.grid = VoxelGrid::spanning(fine.bounds(), coarse);
    NearestLineOptions o;
    o.threads = threads;
    o.control = control;
    NearestLineField nearest(e.grid, o);
    nearest.add_lines(lines);
    const double h_coarse = 0.5 * length(e.grid.spacing);
    const double h_fine = length(fine.spacing);
    e.radius.resize(e.grid.count());
    for (std::size_t i = 0; i < e.radius.size(); ++i) {
        const double d = nearest.distance()[i];
        e.radius[i] = d >= NearestLineField::kNoDistance ? 1e30f : float(d - h_coarse - h_fine);
    }
    return e;
}

}  // namespace tracevol
