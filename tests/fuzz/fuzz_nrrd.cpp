// libFuzzer target: the NRRD field reader (read_nrrd) on arbitrary bytes, under a 64 MiB memory
// limit. The input is input.nrrd in a folder of its own; detached data is reached by a header
// naming itself ("data file: input.nrrd" with "line skip"), as the seeds in corpus/nrrd do; an
// input with a '/' in it runs with external files off (fuzz_support.h says why).
#include <cstddef>
#include <cstdint>

#include "core/util/error.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string path = tracevol::fuzz::write_input(data, size, "input.nrrd");
    tracevol::ReadOptions options = tracevol::fuzz::read_options();
    options.allow_external_files = tracevol::fuzz::external_files_stay_inside(data, size);
    try {
        tracevol::fuzz::check_field(tracevol::read_nrrd(path, options));
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    return 0;
}
