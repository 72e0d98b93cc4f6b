// Headerless raw vector fields: vx vy vz per sample, x fastest, with the layout given by the
// caller. The file size must match the layout exactly, since nothing in the file can confirm it.
#include <cmath>
#include <string>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/sample_decode.h"
#include "core/util/error.h"

namespace tracevol {

VectorField read_raw(const std::string& path, const RawLayout& layout, const ReadOptions& options) {
    const Dims& d = layout.dims;
    if (d.x < 1 || d.y < 1 || d.z < 1) {
        throw Error(ErrorKind::InvalidArgument, path,
                    "raw layout dims must be positive, got " + std::to_string(d.x) + " x " +
                        std::to_string(d.y) + " x " + std::to_string(d.z));
    }
    if (const std::string problem = grid_geometry_problem(d, layout.origin, layout.spacing);
        !problem.empty()) {
        throw Error(ErrorKind::InvalidArgument, path, "raw layout, " + problem);
    }
    const SampleType type = to_sample_type(layout.type);
    const std::uint64_t values = checked_product(
        path, UINT64_MAX, {std::uint64_t(d.x), std::uint64_t(d.y), std::uint64_t(d.z), 3});
    const std::uint64_t data_bytes = checked_product(path, UINT64_MAX, {values, sample_size(type)});
    const std::uint64_t expected = layout.header_bytes + data_bytes;
    const std::uint64_t actual = file_size(path);
    if (expected < data_bytes /* overflow */ || actual != expected) {
        throw Error(ErrorKind::Format, path,
                    "file is " + std::to_string(actual) + " bytes, the raw layout (" +
                        std::to_string(d.x) + " x " + std::to_string(d.y) + " x " +
                        std::to_string(d.z) + " x 3 " + to_string(type) + ", " +
                        std::to_string(layout.header_bytes) + " header bytes) needs " +
                        std::to_string(expected));
    }
    check_field_dims(path, d);  // the geometry was checked above, as the layout's
    std::vector<float> data = read_samples(path, layout.header_bytes, values, type,
                                           layout.big_endian, options.memory_limit);
    return VectorField(d, layout.origin, layout.spacing, std::move(data));
}

}  // namespace tracevol
