// libFuzzer target: the VTK XML ImageData reader (read_vti, and the TimeValue alone:
// read_vtk_xml_time_value) on arbitrary bytes, under a 64 MiB memory limit.
#include <cstddef>
#include <cstdint>

#include "core/util/error.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string path = tracevol::fuzz::write_input(data, size, "input.vti");
    try {
        tracevol::fuzz::check_field(tracevol::read_vti(path, tracevol::fuzz::read_options()));
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    try {
        (void)tracevol::read_vtk_xml_time_value(path, tracevol::fuzz::read_options());
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    return 0;
}
