// NRRD (teem) reader for 3D vector fields: a 4-D array with one axis of 3 (or 2) vector
// components, the first (sizes: 3 X Y Z) unless "kinds" or "space directions" name another,
// read through core/field/readers/nrrd_array.h (attached and detached headers; raw, gzip and ascii;
// any teem scalar type, integers converted to float). Geometry comes from axis-aligned "space
// directions" + "space origin", or from the older "spacings" + "axis mins". Format reference:
// http://teem.sourceforge.net/nrrd/format.html
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/nrrd_array.h"
#include "core/field/readers/rectilinear_resample.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

constexpr int kDimension = 4;  // vector components + 3 spatial axes

}  // namespace

VectorField read_nrrd(const std::string& path, const ReadOptions& options) {
    const NrrdHeader h = read_nrrd_header(path, options.memory_limit, options.allow_external_files);
    const std::uint64_t limit = options.memory_limit;

    // dimension and sizes: the vector axis (first unless "kinds" or "space directions" say
    // otherwise) and x, y, z in order.
    const int dimension = nrrd_dimension(h);
    if (dimension != kDimension) {
        throw Error(ErrorKind::Unsupported, h.where(h.require("dimension")),
                    "dimension " + std::to_string(dimension) +
                        ": a vector field needs dimension 4, an axis of 3 (or 2) components and "
                        "3 spatial axes (sizes: 3 X Y Z; a 2-D slice as 3 X Y 1)");
    }
    const std::vector<std::int64_t> sizes = nrrd_sizes(h, kDimension);
    const std::string sizes_at = h.where(h.require("sizes"));
    const std::optional<int> found = nrrd_component_axis(h, kDimension);
    const int vaxis = found.value_or(0);
    const std::int64_t components = sizes[vaxis];
    if (components != 3 && components != 2) {
        std::string hint = found ? ""
                                 : " (without 'kinds' the first axis is taken; 'kinds: space "
                                   "space space vector' says the vector axis is last)";
        if (components == 4) {
            hint +=
                "; 4 components may be a colour or a vector with a magnitude: keep the "
                "first three (unu slice/crop) and save that";
        }
        throw Error(ErrorKind::Unsupported, sizes_at,
                    "axis " + std::to_string(vaxis) +
                        " holds the vector components and must have size 3 (or 2, read as "
                        "(u, v, 0)), found " +
                        std::to_string(components) + hint);
    }
    int spatial[3];
    for (int a = 0, n = 0; a < kDimension; ++a) {
        if (a != vaxis) spatial[n++] = a;
    }
    for (int a : spatial) {
        if (sizes[a] > std::numeric_limits<int>::max()) {
            throw Error(ErrorKind::LimitExceeded, sizes_at,
                        "axis " + std::to_string(a) + " size " + std::to_string(sizes[a]) +
                            " exceeds the largest supported grid dimension");
        }
    }
    const Dims dims{int(sizes[spatial[0]]), int(sizes[spatial[1]]), int(sizes[spatial[2]])};
    // The result alone must fit the limit; refuse before touching the data. Reordering or
    // widening to 3 components holds the file's samples and the result at once.
    checked_product(
        sizes_at, limit,
        {std::uint64_t(dims.x), std::uint64_t(dims.y), std::uint64_t(dims.z), 3, sizeof(float)});
    const std::uint64_t values = std::uint64_t(components) * dims.count();
    const bool reorder = vaxis != 0 || components != 3;
    if (reorder) {
        check_memory_limit(sizes_at, (values + 3 * dims.count()) * sizeof(float), limit);
    }

    const NrrdLayout layout = nrrd_layout(h);
    const NrrdGeometry geometry = nrrd_geometry(h, kDimension, vaxis, /*allow_oriented=*/true);
    if (geometry.axes) {
        check_field_dims(path, dims);  // resample_oriented checks the box it makes
    } else {
        check_field_grid(path, dims, geometry.origin, geometry.spacing);
    }
    std::vector<float> data = read_nrrd_samples(h, layout, values, limit);
    std::vector<std::string> notes;
    if (reorder) {
        // File order is axis 0 fastest; the field wants (x, y, z) per point, x fastest.
        std::uint64_t stride[kDimension];
        stride[0] = 1;
        for (int a = 1; a < kDimension; ++a) stride[a] = stride[a - 1] * sizes[a - 1];
        std::vector<float> out(3 * dims.count(), 0.0f);
        std::size_t p = 0;
        for (int k = 0; k < dims.z; ++k)
            for (int j = 0; j < dims.y; ++j)
                for (int i = 0; i < dims.x; ++i, ++p) {
                    const std::uint64_t base =
                        i * stride[spatial[0]] + j * stride[spatial[1]] + k * stride[spatial[2]];
                    for (int c = 0; c < components; ++c) {
                        out[3 * p + c] = data[base + c * stride[vaxis]];
                    }
                }
        data = std::move(out);
        if (vaxis != 0) {
            notes.push_back("the vector components are on axis " + std::to_string(vaxis) +
                            " (from " + (h.find("kinds") ? "'kinds'" : "'space directions'") + ")");
        }
        if (components == 2) notes.push_back("2 components, read as (u, v, 0)");
    }
    if (geometry.axes) {
        VectorField field =
            resample_oriented(dims, geometry.origin, *geometry.axes, std::move(data), limit,
                              h.where(h.require("space directions")), options.resample);
        for (std::string& n : notes) field.add_note(std::move(n));
        return field;
    }
    VectorField field(dims, geometry.origin, geometry.spacing, std::move(data));
    for (std::string& n : notes) field.add_note(std::move(n));
    return field;
}

}  // namespace tracevol
