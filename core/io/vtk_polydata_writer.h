// Streamlines as VTK legacy POLYDATA (file version 4.2, which ParaView, VisIt and VTK 5-9 all
// read): one polyline cell per seed; point arrays velocity (the active vectors) and, as FIELD
// data that every VTK reader loads, tangent, up, arc_length, l and, for pathlines, time; cell
// arrays seed_id and the two termination codes. Written atomically. Depends on streamline.h.
#pragma once

#include <string>
#include <vector>

#include "core/streamline/streamline.h"

namespace tracevol {

struct PolydataWriteOptions {
    bool binary = true;  // big-endian binary, as the legacy format specifies; false = ASCII
    bool up = true;      // write the up vectors (false when they were not computed)
};

void write_streamlines_vtk(const std::string& path, const std::vector<Streamline>& lines,
                           const PolydataWriteOptions& options = {});

}  // namespace tracevol
