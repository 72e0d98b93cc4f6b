// libFuzzer target: the seed file reader (read_seed_file: "x y z" per line, '#' comments) on
// arbitrary bytes. Every seed it returns must be finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "core/io/seed_file.h"
#include "core/util/error.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string path = tracevol::fuzz::write_input(data, size, "seeds.txt");
    try {
        for (const tracevol::Vec3& s : tracevol::read_seed_file(path, 100'000)) {
            if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.z)) std::abort();
        }
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    return 0;
}
