// libFuzzer target: the headerless raw reader (read_raw) under a 64 MiB memory limit. The first
// 8 bytes of the input choose the layout the caller (--raw-dims ...) would give: dims x, y, z
// (1 + byte each), type and byte order (bits of byte 3), header bytes (byte 4) and origin and
// spacing (bytes 5-7, small signed values; 0 spacing must be refused); the rest is the file.
#include <cstddef>
#include <cstdint>

#include "core/util/error.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 8) return 0;
    tracevol::RawLayout layout;
    layout.dims = {1 + data[0], 1 + data[1], 1 + data[2]};
    layout.type = (data[3] & 1) ? tracevol::ScalarType::Float64 : tracevol::ScalarType::Float32;
    layout.big_endian = (data[3] & 2) != 0;
    layout.header_bytes = data[4];
    layout.origin = {double(std::int8_t(data[5])), 0, double(std::int8_t(data[6]))};
    layout.spacing = {1, double(std::int8_t(data[7])) / 16, 1};
    const std::string path = tracevol::fuzz::write_input(data + 8, size - 8, "input.raw");
    try {
        tracevol::fuzz::check_field(
            tracevol::read_raw(path, layout, tracevol::fuzz::read_options()));
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    return 0;
}
