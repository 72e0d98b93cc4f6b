// libFuzzer target: the NRRD field reader (read_nrrd) on arbitrary bytes, under a 64 MiB memory
// limit. The input is input.nrrd in a folder of its own; detached data is reached by a header
// naming itself ("data file: input.nrrd" with "line skip"), as the seeds in corpus/nrrd do.
#include <cstddef>
#include <cstdint>

#include "core/util/error.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string path = tracevol::fuzz::write_input(data, size, "input.nrrd");
    try {
        tracevol::fuzz::check_field(tracevol::read_nrrd(path, tracevol::fuzz::read_options()));
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    return 0;
}
