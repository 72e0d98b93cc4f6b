// The OSU .vec format: three int32 dims (nx, ny, nz), then nx*ny*nz float32 (vx, vy, vz)
// triplets, x fastest; no origin or spacing. Written little-endian on x86; a byte-swapped file
// is recognised by its dims, which must account for the file size exactly.
#include <cstdint>
#include <optional>
#include <string>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/sample_decode.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

constexpr std::uint64_t kHeaderBytes = 12;

// 12 + 12 * nx * ny * nz, or nothing if a dim is not positive or the product overflows.
std::optional<std::uint64_t> expected_size(const std::int32_t dims[3]) {
    constexpr std::uint64_t kMaxSamples = (UINT64_MAX - kHeaderBytes) / 12;
    std::uint64_t n = 1;
    for (int a = 0; a < 3; ++a) {
        if (dims[a] < 1 || n > kMaxSamples / std::uint64_t(dims[a])) return std::nullopt;
        n *= std::uint64_t(dims[a]);
    }
    return kHeaderBytes + 12 * n;
}

std::string dims_text(const std::int32_t d[3]) {
    return std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " + std::to_string(d[2]);
}

}  // namespace

VectorField read_osu_vec(const std::string& path, const ReadOptions& options) {
    const std::uint64_t size = file_size(path);
    if (size < kHeaderBytes) {
        throw Error(ErrorKind::Format, at_byte(path, size),
                    "file is " + std::to_string(size) +
                        " bytes, too short for the 12-byte .vec header (three int32 dims)");
    }
    const std::vector<std::uint8_t> head = read_file_range(path, 0, kHeaderBytes, kHeaderBytes);
    std::int32_t le[3], be[3];
    for (int a = 0; a < 3; ++a) {
        le[a] = load_scalar<std::int32_t>(head.data() + 4 * a, false);
        be[a] = load_scalar<std::int32_t>(head.data() + 4 * a, true);
    }
    const std::optional<std::uint64_t> le_size = expected_size(le);
    const std::optional<std::uint64_t> be_size = expected_size(be);
    bool big_endian = false;
    if (le_size && *le_size == size) {
        big_endian = false;
    } else if (be_size && *be_size == size) {
        big_endian = true;  // written on a big-endian machine
    } else if (le_size) {
        throw Error(ErrorKind::Format, path,
                    "file is " + std::to_string(size) + " bytes, but dims " + dims_text(le) +
                        " need 12 + 12 * " + dims_text(le) + " = " + std::to_string(*le_size));
    } else {
        throw Error(ErrorKind::Format, at_byte(path, 0),
                    "dims " + dims_text(le) + " (little-endian; " + dims_text(be) +
                        " byte-swapped) do not describe a grid of " + std::to_string(size) +
                        " bytes: expected 12 + 12 * nx * ny * nz bytes with positive dims");
    }
    const std::int32_t* d = big_endian ? be : le;
    const Dims dims{d[0], d[1], d[2]};
    check_field_grid(path, dims, {0, 0, 0}, {1, 1, 1});
    std::vector<float> data = read_samples(path, kHeaderBytes, 3 * dims.count(),
                                           SampleType::Float32, big_endian, options.memory_limit);
    return VectorField(dims, {0, 0, 0}, {1, 1, 1}, std::move(data));
}

}  // namespace tracevol
