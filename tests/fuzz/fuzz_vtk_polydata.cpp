// libFuzzer target: the POLYDATA lines reader (read_streamlines_vtk, the lines source of a
// render spec) on arbitrary bytes, under a 64 MiB memory limit. Each line it returns must have
// points, and (non-finite values being errors) finite positions, arc lengths and l.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "core/io/vtk_polydata_reader.h"
#include "core/math/vec3.h"
#include "core/util/error.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string path = tracevol::fuzz::write_input(data, size, "lines.vtk");
    try {
        for (const tracevol::Streamline& s :
             tracevol::read_streamlines_vtk(path, tracevol::fuzz::kMemoryLimit)) {
            if (s.points.empty() || s.seed_index >= s.points.size()) std::abort();
            for (const tracevol::StreamlinePoint& p : s.points) {
                // One by one: a sum of finite values may overflow.
                if (!tracevol::is_finite(p.position) || !std::isfinite(p.arc_length) ||
                    !std::isfinite(p.l)) {
                    std::abort();
                }
            }
        }
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    return 0;
}
