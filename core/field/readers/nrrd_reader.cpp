// NRRD (teem) reader for 3D vector fields: a 4-D array whose first axis holds the 3 vector
// components (sizes: 3 X Y Z), read through core/field/readers/nrrd_array.h (attached and
// detached headers; raw, gzip and ascii; any teem scalar type, integers converted to float).
// Geometry comes from axis-aligned "space directions" + "space origin", or from the older
// "spacings" + "axis mins". Format reference: http://teem.sourceforge.net/nrrd/format.html
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/nrrd_array.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

constexpr int kDimension = 4;  // vector components + 3 spatial axes

}  // namespace

VectorField read_nrrd(const std::string& path, const ReadOptions& options) {
    const NrrdHeader h = read_nrrd_header(path, options.memory_limit, options.allow_external_files);
    const std::uint64_t limit = options.memory_limit;

    // dimension and sizes: the vector axis first, then x, y, z.
    const int dimension = nrrd_dimension(h);
    if (dimension != kDimension) {
        throw Error(ErrorKind::Unsupported, h.where(h.require("dimension")),
                    "dimension " + std::to_string(dimension) +
                        ": a vector field needs dimension 4 with the 3 components on the first "
                        "axis (sizes: 3 X Y Z)");
    }
    const std::vector<std::int64_t> sizes = nrrd_sizes(h, kDimension);
    const std::string sizes_at = h.where(h.require("sizes"));
    if (sizes[0] != 3) {
        throw Error(ErrorKind::Unsupported, sizes_at,
                    "the first axis holds the vector components and must have size 3, found " +
                        std::to_string(sizes[0]));
    }
    // The result alone must fit the limit; refuse before touching the data.
    const std::uint64_t values =
        checked_product(sizes_at, limit,
                        {std::uint64_t(sizes[0]), std::uint64_t(sizes[1]), std::uint64_t(sizes[2]),
                         std::uint64_t(sizes[3]), sizeof(float)}) /
        sizeof(float);
    for (int a = 1; a < kDimension; ++a) {
        if (sizes[a] > std::numeric_limits<int>::max()) {
            throw Error(ErrorKind::LimitExceeded, sizes_at,
                        "axis " + std::to_string(a) + " size " + std::to_string(sizes[a]) +
                            " exceeds the largest supported grid dimension");
        }
    }
    const Dims dims{int(sizes[1]), int(sizes[2]), int(sizes[3])};

    const NrrdLayout layout = nrrd_layout(h);
    const NrrdGeometry geometry = nrrd_geometry(h, kDimension);
    check_field_grid(path, dims, geometry.origin, geometry.spacing);
    std::vector<float> data = read_nrrd_samples(h, layout, values, limit);
    return VectorField(dims, geometry.origin, geometry.spacing, std::move(data));
}

}  // namespace tracevol
