// libFuzzer target: the OSU .vec reader (read_osu_vec) on arbitrary bytes, under a 64 MiB memory
// limit.
#include <cstddef>
#include <cstdint>

#include "core/util/error.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string path = tracevol::fuzz::write_input(data, size, "input.vec");
    try {
        tracevol::fuzz::check_field(tracevol::read_osu_vec(path, tracevol::fuzz::read_options()));
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    return 0;
}
