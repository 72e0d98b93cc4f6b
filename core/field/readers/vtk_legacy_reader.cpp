// VTK legacy (.vtk) STRUCTURED_POINTS reader, file versions 2.0 to 5.1, ASCII and BINARY
// (big-endian). The file is scanned once for array headers (skipping every array we do not
// want, and VTK 9 METADATA blocks); the chosen array is then read from its recorded position.
// The vectors are the point array named by ReadOptions::array_name, else the first point
// VECTORS, else the first 3-component point array of floats, then of integers (by value).
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/sample_decode.h"
#include "core/io/file_bytes.h"
#include "core/io/vtk_scanner.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

using vtk_legacy::decode_name;
using vtk_legacy::is_space;
using vtk_legacy::kMaxLineBytes;
using vtk_legacy::lower;
using vtk_legacy::parse_real;
using vtk_legacy::Scanner;

using vtk_legacy::ValueKind;

struct TypeInfo {
    ValueKind kind = ValueKind::Number;
    std::size_t size = 0;              // bytes per value in BINARY files (0 for bit and string)
    std::optional<SampleType> sample;  // set for every number type
};

TypeInfo number(SampleType t) { return {ValueKind::Number, sample_size(t), t}; }

// The legacy type names (vtkDataWriter) and their sizes in binary files. Integer arrays are
// converted by value, as VTK itself would when it resamples them to float.
std::optional<TypeInfo> type_info(const std::string& name) {
    const std::string t = lower(name);
    if (t == "float") return number(SampleType::Float32);
    if (t == "double") return number(SampleType::Float64);
    if (t == "bit") return TypeInfo{ValueKind::Bit, 0, std::nullopt};
    if (t == "string" || t == "utf8_string") return TypeInfo{ValueKind::String, 0, std::nullopt};
    // VTK's char is signed on every platform it writes legacy files from.
    if (t == "char" || t == "signed_char" || t == "vtktypeint8") return number(SampleType::Int8);
    if (t == "unsigned_char" || t == "vtktypeuint8") return number(SampleType::UInt8);
    if (t == "short" || t == "vtktypeint16") return number(SampleType::Int16);
    if (t == "unsigned_short" || t == "vtktypeuint16") return number(SampleType::UInt16);
    // vtkIdType is written as a 32-bit int by vtkDataWriter.
    if (t == "int" || t == "vtkidtype" || t == "vtktypeint32") return number(SampleType::Int32);
    if (t == "unsigned_int" || t == "vtktypeuint32") return number(SampleType::UInt32);
    // "long" is no longer written by VTK; old writers on LP64 systems wrote 8 bytes.
    if (t == "long" || t == "vtktypeint64") return number(SampleType::Int64);
    if (t == "unsigned_long" || t == "vtktypeuint64") return number(SampleType::UInt64);
    return std::nullopt;
}

struct ArrayInfo {
    std::string name;     // decoded
    std::string keyword;  // VECTORS, SCALARS, FIELD, ...
    std::string type;     // as written
    std::uint64_t components = 0, tuples = 0;
    std::uint64_t data_offset = 0, data_line = 0;
    std::string where;  // the header's line (or byte offset), for errors about the declaration
    bool in_point_data = false;
};

class LegacyReader {
public:
    LegacyReader(const std::string& path, const ReadOptions& options)
        : path_(path), options_(options), s_(path) {}

    VectorField read() {
        if (s_.size() == 0) {
            throw Error(ErrorKind::Format, at_line(path_, 1),
                        "empty file; expected a VTK legacy header '# vtk DataFile Version x.y'");
        }
        read_preamble();
        read_geometry();
        scan_attributes();
        return load_chosen();
    }

private:
    // Where the last token began: a line while lines are meaningful, else a byte offset.
    std::string where() const {
        return lines_valid_ ? at_line(path_, s_.token_line()) : at_byte(path_, s_.token_offset());
    }
    [[noreturn]] void fail(ErrorKind kind, const std::string& message) const {
        throw Error(kind, where(), message);
    }

    std::string token(const char* what) {
        std::string t;
        if (!s_.next_token(&t)) {
            throw Error(ErrorKind::Format,
                        lines_valid_ ? at_line(path_, s_.line()) : at_byte(path_, s_.size()),
                        std::string("file ends early: expected ") + what);
        }
        return t;
    }

    template <typename T>
    T integer(const char* what, T lo, T hi) {
        const std::string t = token(what);
        long long v = 0;
        const char* b = t.data();
        const char* e = t.data() + t.size();
        if (*b == '+') ++b;
        const auto [p, ec] = std::from_chars(b, e, v);
        const bool out_of_range =
            ec == std::errc::result_out_of_range ||
            (ec == std::errc() && p == e &&
             (v < static_cast<long long>(lo) ||
              (v > 0 && static_cast<unsigned long long>(v) > static_cast<unsigned long long>(hi))));
        if (out_of_range) {
            fail(ErrorKind::Format, std::string(what) + " " + t + " is out of range [" +
                                        std::to_string(lo) + ", " + std::to_string(hi) + "]");
        }
        if (ec != std::errc() || p != e) {
            fail(ErrorKind::Format,
                 std::string("expected ") + what + " (an integer), got '" + t + "'");
        }
        return static_cast<T>(v);
    }

    double real(const char* what) {
        const std::string t = token(what);
        double v = 0;
        if (!parse_real(t, &v)) {
            fail(ErrorKind::Format,
                 std::string("expected ") + what + " (a number), got '" + t + "'");
        }
        return v;
    }

    // Binary data starts after the newline that ends its header line.
    void end_header_line() {
        if (!binary_) return;
        std::string rest;
        s_.read_line(&rest);
        if (rest.find_first_not_of(" \t") != std::string::npos) {
            fail(ErrorKind::Format, "unexpected '" + rest + "' after an array header");
        }
    }

    void read_preamble() {
        binary_ = vtk_legacy::read_preamble(s_, path_, "structured_points",
                                            "only STRUCTURED_POINTS is supported");
    }

    void read_geometry() {
        bool have_dims = false;
        for (;;) {
            std::string t;
            if (!s_.next_token(&t)) {
                throw Error(ErrorKind::Format,
                            lines_valid_ ? at_line(path_, s_.line()) : at_byte(path_, s_.size()),
                            have_dims ? "file ends before POINT_DATA: no point arrays"
                                      : "file ends before DIMENSIONS");
            }
            const std::string key = lower(t);
            if (key == "dimensions") {
                const std::string here = where();
                int d[3];
                for (int& v : d) {
                    v = integer<int>("dimension", std::numeric_limits<int>::min(),
                                     std::numeric_limits<int>::max());
                }
                if (d[0] < 1 || d[1] < 1 || d[2] < 1) {
                    throw Error(ErrorKind::Format, here,
                                "DIMENSIONS must be positive, got " + std::to_string(d[0]) + " " +
                                    std::to_string(d[1]) + " " + std::to_string(d[2]));
                }
                dims_ = {d[0], d[1], d[2]};
                // The field we would allocate; refused here, before anything is read.
                checked_product(here, options_.memory_limit,
                                {std::uint64_t(d[0]), std::uint64_t(d[1]), std::uint64_t(d[2]), 3,
                                 sizeof(float)});
                have_dims = true;
            } else if (key == "spacing" || key == "aspect_ratio") {
                const std::string here = where();
                for (int a = 0; a < 3; ++a) spacing_[a] = real("spacing");
                for (int a = 0; a < 3; ++a) {
                    if (!std::isfinite(spacing_[a]) || spacing_[a] == 0) {
                        throw Error(ErrorKind::Format, here, "SPACING must be finite and non-zero");
                    }
                    if (spacing_[a] < 0) {
                        throw Error(ErrorKind::Unsupported, here,
                                    "negative SPACING (a mirrored grid) is not supported");
                    }
                }
            } else if (key == "origin") {
                const std::string here = where();
                for (int a = 0; a < 3; ++a) origin_[a] = real("origin");
                for (int a = 0; a < 3; ++a) {
                    if (!std::isfinite(origin_[a])) {
                        throw Error(ErrorKind::Format, here, "ORIGIN must be finite");
                    }
                }
            } else if (key == "field") {
                read_field(false);  // dataset field data (TIME, ...): not per point
            } else if (key == "point_data" || key == "cell_data") {
                if (!have_dims) fail(ErrorKind::Format, t + " before DIMENSIONS");
                begin_section(key);
                return;
            } else {
                fail(ErrorKind::Format,
                     "unexpected keyword '" + t + "' in the STRUCTURED_POINTS header");
            }
        }
    }

    void begin_section(const std::string& key) {
        const std::string here = where();
        const auto count =
            integer<std::uint64_t>("count", 0, std::numeric_limits<std::int64_t>::max());
        in_point_data_ = key == "point_data";
        section_count_ = count;
        if (in_point_data_ && count != dims_.count()) {
            throw Error(ErrorKind::Format, here,
                        "POINT_DATA " + std::to_string(count) + " does not match DIMENSIONS " +
                            std::to_string(dims_.x) + " x " + std::to_string(dims_.y) + " x " +
                            std::to_string(dims_.z) + " = " + std::to_string(dims_.count()) +
                            " points");
        }
    }

    void scan_attributes() {
        std::string t;
        while (!done_ && s_.next_token(&t)) {
            const std::string key = lower(t);
            if (key == "point_data" || key == "cell_data") {
                begin_section(key);
            } else if (key == "metadata") {
                skip_metadata(last_components_);
            } else if (key == "scalars") {
                ArrayInfo a = header(t, 0);
                const std::string next = token("LOOKUP_TABLE or a component count");
                if (lower(next) == "lookup_table") {
                    a.components = 1;
                } else {
                    // SCALARS name type numComp, then the LOOKUP_TABLE line
                    std::uint64_t n = 0;
                    const auto [p, ec] = std::from_chars(next.data(), next.data() + next.size(), n);
                    if (ec != std::errc() || p != next.data() + next.size() || n < 1 ||
                        n > (1u << 20)) {
                        fail(ErrorKind::Format,
                             "expected a component count or LOOKUP_TABLE, got '" + next + "'");
                    }
                    a.components = n;
                    if (lower(token("LOOKUP_TABLE")) != "lookup_table") {
                        fail(ErrorKind::Format, "expected LOOKUP_TABLE after SCALARS " + t);
                    }
                }
                token("lookup table name");
                array_data(a);
            } else if (key == "vectors" || key == "normals") {
                array_data(header(t, 3));
            } else if (key == "tensors") {
                array_data(header(t, 9));
            } else if (key == "tensors6") {
                array_data(header(t, 6));
            } else if (key == "global_ids" || key == "pedigree_ids" || key == "edge_flags") {
                array_data(header(t, 1));
            } else if (key == "texture_coordinates") {
                ArrayInfo a;
                a.where = where();
                a.keyword = t;
                a.name = decode_name(token("array name"));
                a.components = integer<std::uint64_t>("dimension", 1, 3);
                a.type = token("data type");
                a.tuples = section_count_;
                array_data(a);
            } else if (key == "color_scalars") {
                ArrayInfo a;
                a.where = where();
                a.keyword = t;
                a.name = decode_name(token("array name"));
                a.components = integer<std::uint64_t>("component count", 1, 1u << 20);
                // Floats in [0, 1] in ASCII files, unsigned chars in binary ones.
                a.type = binary_ ? "unsigned_char" : "float";
                a.tuples = section_count_;
                array_data(a, /*candidate=*/false);
            } else if (key == "lookup_table") {
                ArrayInfo a;
                a.where = where();
                a.keyword = t;
                a.name = decode_name(token("table name"));
                a.tuples = integer<std::uint64_t>("table size", 0,
                                                  std::numeric_limits<std::int64_t>::max());
                a.components = 4;
                a.type = binary_ ? "unsigned_char" : "float";
                array_data(a, /*candidate=*/false);
            } else if (key == "field") {
                read_field(true);
            } else {
                fail(ErrorKind::Format, "unexpected keyword '" + t + "' in " +
                                            (in_point_data_ ? "POINT_DATA" : "CELL_DATA"));
            }
        }
    }

    // "KEYWORD name type" with a fixed component count.
    ArrayInfo header(const std::string& keyword, std::uint64_t components) {
        ArrayInfo a;
        a.where = where();
        a.keyword = keyword;
        a.name = decode_name(token("array name"));
        a.type = token("data type");
        a.components = components;
        a.tuples = section_count_;
        return a;
    }

    // FIELD name numArrays, then per array "name numComponents numTuples type" and its data.
    void read_field(bool in_section) {
        token("field name");
        const auto arrays = integer<std::uint64_t>("array count", 0, 1u << 20);
        for (std::uint64_t i = 0; i < arrays; ++i) {
            const std::string name = token("field array name");
            if (name == "NULL_ARRAY") continue;  // vtkDataWriter's placeholder for a null array
            ArrayInfo a;
            a.where = where();
            a.keyword = "FIELD";
            a.name = decode_name(name);
            a.components = integer<std::uint64_t>("component count", 1, 1u << 20);
            a.tuples =
                integer<std::uint64_t>("tuple count", 0, std::numeric_limits<std::int64_t>::max());
            a.type = token("data type");
            array_data(a, in_section);
            if (done_) return;
            // VTK 9 may follow each field array with its METADATA block.
            const std::uint64_t at = s_.offset(), line = s_.line();
            std::string t;
            if (s_.next_token(&t) && lower(t) == "metadata") {
                skip_metadata(a.components);
            } else {
                s_.seek(at, line);
            }
        }
    }

    // METADATA (VTK 9), then COMPONENT_NAMES and INFORMATION blocks up to a blank line, as
    // vtkDataReader reads them. COMPONENT_NAMES is one line per component, and a component
    // without a name is an empty line, so those lines are counted rather than scanned.
    void skip_metadata(std::uint64_t components) {
        std::string line;
        s_.read_line(&line);  // the rest of the METADATA line
        while (s_.read_line(&line)) {
            const std::size_t first = line.find_first_not_of(" \t");
            if (first == std::string::npos) break;
            if (lower(line.substr(first)).starts_with("component_names")) {
                for (std::uint64_t i = 0; i < components; ++i) {
                    if (!s_.read_line(&line)) return;
                }
            }
            // INFORMATION n and its NAME/DATA lines, and anything vtkDataReader would ignore.
        }
    }

    // Records the array (when it is a point array) and skips its data.
    void array_data(ArrayInfo a, bool candidate = true) {
        if (a.where.empty()) a.where = where();
        const auto type = type_info(a.type);
        if (!type) {
            fail(ErrorKind::Unsupported,
                 "array '" + a.name + "' has unknown data type '" + a.type + "'");
        }
        end_header_line();
        a.data_offset = s_.offset();
        a.data_line = s_.line();
        a.in_point_data = in_point_data_ && candidate;
        last_components_ = a.components;
        if (a.in_point_data) {
            seen_.push_back(a);
            if (!options_.array_name.empty() ? a.name == options_.array_name
                                             : lower(a.keyword) == "vectors") {
                chosen_ = seen_.size() - 1;
                done_ = true;
                return;
            }
        }
        const std::uint64_t values = checked_product(
            a.where, std::numeric_limits<std::uint64_t>::max(), {a.tuples, a.components});
        const std::uint64_t bytes =
            type->kind == ValueKind::Bit
                ? values / 8 + (values % 8 != 0)
                : checked_product(a.where, std::numeric_limits<std::uint64_t>::max(),
                                  {values, type->size});
        vtk_legacy::skip_array_values(s_, path_, "array '" + a.name + "'", values, type->kind,
                                      bytes, binary_, &lines_valid_);
    }

    void require_bytes(const ArrayInfo& a, std::uint64_t bytes) const {
        vtk_legacy::require_bytes(s_, path_, "array '" + a.name + "'", bytes);
    }

    [[noreturn]] void not_a_number(const ArrayInfo& a, const std::string& t) const {
        vtk_legacy::not_a_number(s_, path_, "array '" + a.name + "'", t);
    }

    [[noreturn]] void ascii_ends(const ArrayInfo& a, std::uint64_t got, std::uint64_t want) const {
        vtk_legacy::ascii_ends(s_, path_, "array '" + a.name + "'", got, want);
    }

    std::string arrays_seen() const {
        if (seen_.empty()) return "none";
        std::string out;
        for (const ArrayInfo& a : seen_) {
            if (!out.empty()) out += ", ";
            out += "'" + a.name + "' (" + a.keyword + ", " + std::to_string(a.components) +
                   (a.components == 1 ? " component, " : " components, ") + a.type + ")";
        }
        return out;
    }

    // Where the scan stopped: the end of the file unless an array was chosen on the way.
    std::string scan_end() const {
        return lines_valid_ ? at_line(path_, s_.line()) : at_byte(path_, s_.offset());
    }

    // Without a name or a VECTORS array: the first 3-component point array that can be a
    // vector field (one value per point, numbers), float or double before integers.
    std::optional<std::size_t> fallback_array() const {
        std::optional<std::size_t> integer;
        for (std::size_t i = 0; i < seen_.size(); ++i) {
            const ArrayInfo& a = seen_[i];
            const auto type = type_info(a.type);
            if (a.components != 3 || a.tuples != dims_.count() || !type || !type->sample) continue;
            if (*type->sample == SampleType::Float32 || *type->sample == SampleType::Float64) {
                return i;
            }
            if (!integer) integer = i;
        }
        return integer;
    }

    VectorField load_chosen() {
        if (!chosen_) {
            if (!options_.array_name.empty()) {
                throw Error(ErrorKind::InvalidArgument, scan_end(),
                            "no point array named '" + options_.array_name +
                                "'; point arrays: " + arrays_seen());
            }
            chosen_ = fallback_array();
            if (!chosen_) {
                throw Error(ErrorKind::Format, scan_end(),
                            "no VECTORS and no other 3-component number array in POINT_DATA; "
                            "point arrays: " +
                                arrays_seen());
            }
        }
        const ArrayInfo& a = seen_[*chosen_];
        const auto type = type_info(a.type);
        if (a.components != 3) {
            throw Error(ErrorKind::Format, a.where,
                        "array '" + a.name + "' has " + std::to_string(a.components) +
                            (a.components == 1 ? " component" : " components") +
                            "; a vector field needs 3");
        }
        if (!type || !type->sample) {
            throw Error(ErrorKind::Unsupported, a.where,
                        "array '" + a.name + "' has type " + a.type +
                            "; vectors must be numbers (float, double or an integer type)");
        }
        if (a.tuples != dims_.count()) {
            throw Error(ErrorKind::Format, a.where,
                        "array '" + a.name + "' has " + std::to_string(a.tuples) +
                            " tuples, the grid has " + std::to_string(dims_.count()) + " points");
        }
        const std::uint64_t values = 3 * std::uint64_t(dims_.count());
        checked_product(a.where, options_.memory_limit, {values, sizeof(float)});
        s_.seek(a.data_offset, a.data_line);
        std::vector<float> data;
        if (binary_) {
            require_bytes(a, values * type->size);
            try {
                data = read_samples(path_, a.data_offset, values, *type->sample,
                                    /*big_endian=*/true, options_.memory_limit);
            } catch (const Error& e) {
                // read_samples names only the file; say which array asked for the memory.
                if (e.kind() != ErrorKind::LimitExceeded) throw;
                throw Error(e.kind(), a.where, e.message());
            }
        } else {
            // Every value takes at least one character and a separator.
            if (values > (s_.remaining() + 1) / 2) {
                throw Error(ErrorKind::Format, a.where,
                            "file ends early: array '" + a.name + "' declares " +
                                std::to_string(values) + " values, more than the " +
                                std::to_string(s_.remaining()) + " bytes left can hold");
            }
            data.resize(values);
            std::string t;
            for (std::uint64_t i = 0; i < values; ++i) {
                if (!s_.next_token(&t)) ascii_ends(a, i, values);
                double v = 0;
                if (!parse_real(t, &v)) not_a_number(a, t);
                data[i] = to_float(v);
            }
        }
        check_field_grid(path_, dims_, origin_, spacing_);
        return VectorField(dims_, origin_, spacing_, std::move(data));
    }

    // A double beyond the float range becomes +-inf (a plain cast would be undefined); the
    // field then marks that sample invalid.
    static float to_float(double v) {
        constexpr double kMax = std::numeric_limits<float>::max();
        if (v > kMax) return std::numeric_limits<float>::infinity();
        if (v < -kMax) return -std::numeric_limits<float>::infinity();
        return static_cast<float>(v);
    }

    std::string path_;
    const ReadOptions& options_;
    Scanner s_;
    bool binary_ = false;
    bool lines_valid_ = true;  // false once binary data has been passed
    Dims dims_;
    Vec3 origin_{0, 0, 0}, spacing_{1, 1, 1};
    bool in_point_data_ = false;
    std::uint64_t section_count_ = 0;
    std::uint64_t last_components_ = 0;  // of the last array, for a METADATA block after it
    std::vector<ArrayInfo> seen_;        // point arrays, in file order
    std::optional<std::size_t> chosen_;
    bool done_ = false;
};

}  // namespace

VectorField read_vtk_legacy(const std::string& path, const ReadOptions& options) {
    return LegacyReader(path, options).read();
}

}  // namespace tracevol
