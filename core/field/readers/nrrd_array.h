// NRRD (teem) arrays of any dimension: the header of an attached (.nrrd) or detached (.nhdr)
// file with its fields and their lines, the checked values of the fields every reader needs,
// and the samples (raw, gzip or ascii; either endianness; any teem scalar type) as floats. The
// vector-field reader (read_nrrd) and the appearance textures (core/appearance) both read
// through it. Format reference: http://teem.sourceforge.net/nrrd/format.html
// Depends on core/io (file bytes, zlib) and sample_decode.h.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/field/readers/sample_decode.h"
#include "core/math/vec3.h"

namespace tracevol {

struct NrrdField {
    std::string value;
    int line = 0;
};

// The header as written: fields by teem's canonical name ("axis mins" also for "axismins"),
// each with its line; `key:=value` pairs and comments are skipped.
struct NrrdHeader {
    std::string path;
    std::map<std::string, NrrdField> fields;
    std::optional<std::uint64_t> data_offset;  // byte after the blank line, if there is one
    int last_line = 0;

    const NrrdField* find(const std::string& name) const;
    const NrrdField& require(const std::string& name) const;  // Error(Format) when missing
    std::string where(const NrrdField& f) const;              // "path:line N"
};

// Reads and parses the header: the magic (NRRD0001..5), then "field: value" lines up to the
// blank line (attached data) or the end of the file (detached). Checks names, not values.
// Errors name the file and line. With allow_external_files false, a "data file" field in any
// form (one name, LIST, a numbered pattern; absolute or relative) is Error(Unsupported) at its
// line, raised while parsing, so that no file but `path` is ever opened.
NrrdHeader read_nrrd_header(const std::string& path, std::uint64_t memory_limit,
                            bool allow_external_files);

// "dimension": a positive integer.
int nrrd_dimension(const NrrdHeader& h);
// "sizes": `dimension` positive integers, the first axis fastest in the data.
std::vector<std::int64_t> nrrd_sizes(const NrrdHeader& h, int dimension);

enum class NrrdEncoding { Raw, Gzip, Ascii };

// How the samples are stored: "type", "encoding" and "endian" (required for multi-byte types
// unless the encoding is ascii).
struct NrrdLayout {
    SampleType type = SampleType::Float32;
    NrrdEncoding encoding = NrrdEncoding::Raw;
    bool big_endian = false;
};
NrrdLayout nrrd_layout(const NrrdHeader& h);

// The grid of the last three axes (the spatial ones; any axes before them hold components and
// must have the direction "none"): axis-aligned "space directions" + "space origin", or
// "spacings" + "axis mins"; spacing 1 and origin 0 where the header says nothing.
struct NrrdGeometry {
    Vec3 origin{0, 0, 0};
    Vec3 spacing{1, 1, 1};
    // With allow_oriented: the space directions of a rotated (or sheared) grid, one per
    // spatial axis in order; spacing is then unused.
    std::optional<std::array<Vec3, 3>> axes;
};
NrrdGeometry nrrd_geometry(const NrrdHeader& h, int dimension);
// The same with the components on `component_axis` (any axis) and the other three spatial.
// With allow_oriented, space directions that are not diagonal fill `axes` instead of being
// refused.
NrrdGeometry nrrd_geometry(const NrrdHeader& h, int dimension, int component_axis,
                           bool allow_oriented = false);

// The axis that holds the vector components: the one axis whose "kinds" entry is not a
// spatial kind (space, domain), else the one axis whose "space directions" entry is "none";
// nullopt when the header says neither.
std::optional<int> nrrd_component_axis(const NrrdHeader& h, int dimension);

// The `count` samples (the product of the sizes) as floats, the first axis fastest, from the
// attached data or the "data file" (resolved beside the header when relative; only present
// when read_nrrd_header allowed it), after "line skip" and "byte skip". The result and the
// decoding buffers are checked against `limit` before they are allocated; short or malformed
// data is Error(Format) naming the file and byte.
std::vector<float> read_nrrd_samples(const NrrdHeader& h, const NrrdLayout& layout,
                                     std::uint64_t count, std::uint64_t limit);

}  // namespace tracevol
