// Streamlines from VTK legacy POLYDATA (.vtk, file versions 2.0 to 5.1, ASCII or big-endian
// BINARY): what write_streamlines_vtk writes, and polylines written by VTK or ParaView. Reads
// the file once, streaming; never allocates more than the memory limit allows. Depends on
// streamline.h, file_bytes.h (the default limit) and core/util/error.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/io/file_bytes.h"
#include "core/streamline/streamline.h"

namespace tracevol {

// One Streamline per polyline cell of LINES, in file order. A cell without points gives none,
// and neither did a seed that produced no points when tracevol wrote the file, so a round trip
// returns fewer lines than were written whenever some were empty. Each point takes
//   position    from POINTS (any number type; float or double in practice);
//   velocity    from the point array "velocity" (3 components), else the unit tangent by finite
//               differences of the positions (central inside, one-sided at the ends);
//   up          from the point array "up" (3 components), else zero vectors: the caller should
//               then run compute_up_vectors (it needs the field);
//   arc_length  from the point array "arc_length" (1 component), else the cumulative chord
//               length from the cell's first point;
//   l           arc_length / the cell's last arc_length (0 for a single point, and where that
//               last arc length is not positive).
// Each line takes begin_reason / end_reason from the cell arrays "termination_begin" /
// "termination_end" (integer codes 0..7, see Termination), else Termination::Seed. Cell arrays
// are indexed as VTK numbers cells: VERTICES, then LINES, POLYGONS, TRIANGLE_STRIPS.
// seed is the first point and seed_index 0: the file does not record where along the line the
// seed lay (tracevol's "seed_id" is the seed's index in the seed list, not in the line), which
// is exact only for lines traced forward from their seed. Step and evaluation counts are 0.
// Arrays may be SCALARS, VECTORS, NORMALS or FIELD arrays of any number type; all others, other
// cells (VERTICES, POLYGONS, TRIANGLE_STRIPS), dataset FIELD data and METADATA are skipped.
// Throws Error: Io; Format naming file:line (file:byte once binary data has been passed) for
// truncated data, non-numbers, non-finite values (and an arc length or l that overflows from
// finite ones), counts that do not match, point indices out of range and termination codes out
// of range; Unsupported for other dataset types;
// LimitExceeded when the declared counts need more than memory_limit bytes, before allocating.
std::vector<Streamline> read_streamlines_vtk(const std::string& path,
                                             std::uint64_t memory_limit = kDefaultMemoryLimit);

}  // namespace tracevol
