// libFuzzer target: the multiblock / parallel summary reader (read_vtk_collection) on arbitrary
// bytes, under a 64 MiB memory limit. The input lies alone in a scratch folder, so a piece it
// names is the input itself or nothing (names that leave the folder are refused).
#include <cstddef>
#include <cstdint>

#include "core/util/error.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string path = tracevol::fuzz::write_input(data, size, "input.vtm");
    try {
        tracevol::fuzz::check_field(
            tracevol::read_vtk_collection(path, tracevol::fuzz::read_options()));
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    return 0;
}
