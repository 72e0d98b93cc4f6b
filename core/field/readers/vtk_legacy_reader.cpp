// VTK legacy (.vtk) STRUCTURED_POINTS, RECTILINEAR_GRID (resampled onto a uniform grid by
// rectilinear_resample.h), STRUCTURED_GRID and UNSTRUCTURED_GRID (resampled by mesh_resample.h;
// CELLS in both the 5.x OFFSETS/CONNECTIVITY and the older layout) reader, file versions 2.0 to
// 5.1, ASCII and BINARY
// (big-endian). The file is scanned once for array headers (skipping their data and VTK 9
// METADATA blocks); the chosen array, and the vtkValidPointMask / vtkGhostType markers, are
// then read from their recorded positions. The vectors are the point (then cell) array named
// by ReadOptions::array_name, else the first point VECTORS, then cell VECTORS, else the first
// 3-component (then 2-component) array of floats, then of integers (by value), points before
// cells. Cell data is averaged onto the points (solver_arrays.h).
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
#include <type_traits>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/mesh_resample.h"
#include "core/field/readers/rectilinear_resample.h"
#include "core/field/readers/sample_decode.h"
#include "core/field/readers/solver_arrays.h"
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
    bool in_cell_data = false;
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
        std::string type;
        binary_ = vtk_legacy::read_preamble(
            s_, path_, "structured_points",
            "only STRUCTURED_POINTS, RECTILINEAR_GRID, STRUCTURED_GRID and UNSTRUCTURED_GRID are "
            "read; resample other data onto an image in ParaView (Filters > Resample To Image) "
            "and save that as .vti",
            "rectilinear_grid structured_grid unstructured_grid", &type);
        rectilinear_ = type == "rectilinear_grid";
        structured_ = type == "structured_grid";
        unstructured_ = type == "unstructured_grid";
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
            } else if (rectilinear_ && (key == "x_coordinates" || key == "y_coordinates" ||
                                        key == "z_coordinates")) {
                if (!have_dims) fail(ErrorKind::Format, t + " before DIMENSIONS");
                read_coordinates(key[0] - 'x');
            } else if ((structured_ || unstructured_) && key == "points") {
                if (structured_ && !have_dims) fail(ErrorKind::Format, t + " before DIMENSIONS");
                read_points();
                if (unstructured_) have_dims = true;
            } else if (unstructured_ && key == "cells") {
                if (!have_dims) fail(ErrorKind::Format, t + " before POINTS");
                read_cells();
            } else if (unstructured_ && key == "cell_types") {
                read_cell_types();
            } else if (key == "field") {
                read_field(false);  // dataset field data (TIME, ...): not per point
            } else if (key == "point_data" || key == "cell_data") {
                if (!have_dims) {
                    fail(ErrorKind::Format,
                         t + (unstructured_ ? " before POINTS" : " before DIMENSIONS"));
                }
                if (unstructured_ && mesh_.types.size() + 1 != mesh_.offsets.size()) {
                    fail(ErrorKind::Format, t + ": CELLS without CELL_TYPES (or the reverse)");
                }
                if (const std::string problem = grid_geometry_problem(
                        unstructured_ ? Dims{1, 1, 1} : dims_, origin_, spacing_);
                    !problem.empty()) {
                    fail(ErrorKind::Format, "DIMENSIONS, SPACING and ORIGIN: " + problem);
                }
                begin_section(key);
                return;
            } else {
                fail(ErrorKind::Format,
                     "unexpected keyword '" + t + "' in the " + dataset_name() + " header");
            }
        }
    }

    // "X_COORDINATES n type" and its n values: the grid's points along one axis.
    void read_coordinates(int axis) {
        const std::string here = where();
        const auto n =
            integer<std::uint64_t>("coordinate count", 0, std::numeric_limits<std::int64_t>::max());
        if (n != std::uint64_t(dims_[axis])) {
            throw Error(ErrorKind::Format, here,
                        std::string(1, "XYZ"[axis]) + "_COORDINATES has " + std::to_string(n) +
                            " values, DIMENSIONS has " + std::to_string(dims_[axis]) +
                            " points along " + "xyz"[axis]);
        }
        ArrayInfo a;
        a.where = here;
        a.name = std::string(1, "xyz"[axis]) + " coordinates";
        a.keyword = "COORDINATES";
        a.type = token("data type");
        a.components = 1;
        a.tuples = n;
        const auto type = type_info(a.type);
        if (!type || !type->sample) {
            throw Error(ErrorKind::Unsupported, here,
                        "coordinates of type " + a.type + "; expected float or double");
        }
        end_header_line();
        a.data_offset = s_.offset();
        a.data_line = s_.line();
        const std::vector<float> v = read_raw_values<float>(a, n);
        if (binary_) {
            s_.seek(a.data_offset + n * type->size, s_.line());
            lines_valid_ = false;
        }
        coords_[axis].assign(v.begin(), v.end());
    }

    std::string dataset_name() const {
        return rectilinear_    ? "RECTILINEAR_GRID"
               : structured_   ? "STRUCTURED_GRID"
               : unstructured_ ? "UNSTRUCTURED_GRID"
                               : "STRUCTURED_POINTS";
    }

    // `n` numbers of `type` after the header line just read, as doubles; the scanner is left
    // after them. `what` names them in errors.
    std::vector<double> read_numbers(const std::string& here, const std::string& what,
                                     const std::string& type_name, std::uint64_t n) {
        ArrayInfo a;
        a.where = here;
        a.name = what;
        a.type = type_name;
        a.components = 1;
        a.tuples = n;
        const auto type = type_info(a.type);
        if (!type || !type->sample) {
            throw Error(ErrorKind::Unsupported, here,
                        what + " of type " + a.type + "; expected a number type");
        }
        check_memory_limit(
            here, held_ + checked_product(here, options_.memory_limit, {n, sizeof(double)}),
            options_.memory_limit);
        end_header_line();
        a.data_offset = s_.offset();
        a.data_line = s_.line();
        std::vector<double> v = read_raw_values<double>(a, n);
        if (binary_) {
            s_.seek(a.data_offset + n * type->size, s_.line());
            lines_valid_ = false;
        }
        held_ += v.size() * sizeof(double);
        return v;
    }

    // Whole numbers in [0, hi) (or [0, hi] with `inclusive`), as read by read_numbers.
    std::vector<std::int64_t> ids(const std::string& here, const std::string& what,
                                  const std::vector<double>& v, double hi, bool inclusive) {
        std::vector<std::int64_t> out(v.size());
        for (std::size_t i = 0; i < v.size(); ++i) {
            if (!(v[i] >= 0) || v[i] != std::floor(v[i]) || (inclusive ? v[i] > hi : v[i] >= hi)) {
                throw Error(ErrorKind::Format, here,
                            what + " entry " + std::to_string(i) + " is " + std::to_string(v[i]) +
                                "; expected a whole number in [0, " + std::to_string(hi) +
                                (inclusive ? "]" : ")"));
            }
            out[i] = std::int64_t(v[i]);
        }
        return out;
    }

    // "POINTS n type" and its 3n coordinates.
    void read_points() {
        const std::string here = where();
        const auto n =
            integer<std::uint64_t>("point count", 0, std::numeric_limits<std::int64_t>::max());
        if (structured_ && n != dims_.count()) {
            throw Error(ErrorKind::Format, here,
                        "POINTS " + std::to_string(n) + " does not match DIMENSIONS " +
                            std::to_string(dims_.x) + " x " + std::to_string(dims_.y) + " x " +
                            std::to_string(dims_.z) + " = " + std::to_string(dims_.count()));
        }
        // The points as doubles, then 3 floats per point for the vectors.
        checked_product(here, options_.memory_limit, {n, 36});
        const std::string type = token("data type");
        mesh_.points =
            read_numbers(here, "POINTS", type, checked_product(here, UINT64_MAX, {n, 3}));
        npoints_ = n;
    }

    // "CELLS n size": 5.x files follow with OFFSETS and CONNECTIVITY arrays (n offsets, size
    // ids); older ones with n lines "count id id ...", size numbers in all.
    void read_cells() {
        const std::string here = where();
        const auto n =
            integer<std::uint64_t>("cell count", 0, std::numeric_limits<std::int64_t>::max());
        const auto size =
            integer<std::uint64_t>("cell list size", 0, std::numeric_limits<std::int64_t>::max());
        checked_product(here, options_.memory_limit, {size, 16});
        // The 5.x layout's next word is OFFSETS; peeked from the file, as in the older layout
        // binary ids follow.
        const std::uint64_t at = s_.offset();
        const std::vector<std::uint8_t> peek =
            read_file_range(path_, at, std::min<std::uint64_t>(64, s_.size() - at), 64);
        std::string head(peek.begin(), peek.end());
        head = lower(head.substr(std::min(head.find_first_not_of(" \t\r\n"), head.size())));
        if (head.starts_with("offsets")) {
            token("OFFSETS");
            if (n < 1)
                throw Error(ErrorKind::Format, here, "CELLS with OFFSETS needs at least 1 offset");
            const std::string offsets_at = where();
            const std::vector<double> off =
                read_numbers(offsets_at, "OFFSETS", token("data type"), n);
            const std::string conn_at = where();
            if (lower(token("CONNECTIVITY")) != "connectivity") {
                throw Error(ErrorKind::Format, where(), "expected CONNECTIVITY after the OFFSETS");
            }
            const std::vector<double> conn =
                read_numbers(conn_at, "CONNECTIVITY", token("data type"), size);
            mesh_.offsets = ids(offsets_at, "OFFSETS", off, double(size), true);
            mesh_.connectivity = ids(conn_at, "CONNECTIVITY", conn, double(npoints_), false);
            if (mesh_.offsets.front() != 0 || mesh_.offsets.back() != std::int64_t(size)) {
                throw Error(
                    ErrorKind::Format, offsets_at,
                    "OFFSETS must run from 0 to the CONNECTIVITY's size " + std::to_string(size));
            }
            held_ -= (off.size() + conn.size()) * sizeof(double);
            return;
        }
        const std::vector<double> list = read_numbers(here, "CELLS", "int", size);
        held_ -= list.size() * sizeof(double);
        mesh_.offsets.assign(1, 0);
        mesh_.connectivity.clear();
        std::uint64_t i = 0;
        for (std::uint64_t c = 0; c < n; ++c) {
            if (i >= list.size() || !(list[i] >= 0) || list[i] != std::floor(list[i]) ||
                list[i] > double(list.size() - i - 1)) {
                throw Error(ErrorKind::Format, here,
                            "CELLS: cell " + std::to_string(c) + "'s point count at entry " +
                                std::to_string(i) + " does not fit the list of " +
                                std::to_string(size) + " numbers");
            }
            const std::uint64_t k = std::uint64_t(list[i++]);
            for (std::uint64_t q = 0; q < k; ++q, ++i) {
                const double id = list[i];
                if (!(id >= 0 && id < double(npoints_)) || id != std::floor(id)) {
                    throw Error(ErrorKind::Format, here,
                                "CELLS: cell " + std::to_string(c) + " uses point " +
                                    std::to_string(id) + "; there are " + std::to_string(npoints_) +
                                    " points");
                }
                mesh_.connectivity.push_back(std::int64_t(id));
            }
            mesh_.offsets.push_back(std::int64_t(mesh_.connectivity.size()));
        }
        if (i != list.size()) {
            throw Error(ErrorKind::Format, here,
                        "CELLS: " + std::to_string(n) + " cells take " + std::to_string(i) +
                            " of the " + std::to_string(size) + " numbers declared");
        }
    }

    void read_cell_types() {
        const std::string here = where();
        const auto n =
            integer<std::uint64_t>("cell count", 0, std::numeric_limits<std::int64_t>::max());
        if (n + 1 != mesh_.offsets.size()) {
            throw Error(ErrorKind::Format, here,
                        "CELL_TYPES " + std::to_string(n) + " does not match the " +
                            std::to_string(mesh_.offsets.size() - 1) + " CELLS");
        }
        const std::vector<double> t = read_numbers(here, "CELL_TYPES", "int", n);
        held_ -= t.size() * sizeof(double);
        const std::vector<std::int64_t> v = ids(here, "CELL_TYPES", t, 255, true);
        mesh_.types.assign(v.begin(), v.end());
        ncells_ = n;
    }

    void begin_section(const std::string& key) {
        const std::string here = where();
        const auto count =
            integer<std::uint64_t>("count", 0, std::numeric_limits<std::int64_t>::max());
        in_point_data_ = key == "point_data";
        seen_section_ = true;
        section_count_ = count;
        const std::uint64_t cells = tuples_of(true);
        if (unstructured_ && count != tuples_of(!in_point_data_)) {
            throw Error(ErrorKind::Format, here,
                        std::string(in_point_data_ ? "POINT_DATA " : "CELL_DATA ") +
                            std::to_string(count) + " does not match the " +
                            std::to_string(tuples_of(!in_point_data_)) +
                            (in_point_data_ ? " POINTS" : " CELLS"));
        }
        if (unstructured_) return;
        if (!in_point_data_ && count != cells) {
            throw Error(ErrorKind::Format, here,
                        "CELL_DATA " + std::to_string(count) + " does not match DIMENSIONS " +
                            std::to_string(dims_.x) + " x " + std::to_string(dims_.y) + " x " +
                            std::to_string(dims_.z) + ", which have " + std::to_string(cells) +
                            " cells");
        }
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
        while (s_.next_token(&t)) {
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
        // Dataset FIELD data (TIME, ...) before the sections is neither.
        a.in_cell_data =
            !in_point_data_ && candidate && section_count_ == a.tuples && seen_section_;
        last_components_ = a.components;
        if (a.in_point_data || a.in_cell_data) seen_.push_back(a);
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

    std::string arrays_seen(bool cell) const {
        std::string out;
        for (const ArrayInfo& a : seen_) {
            if (a.in_cell_data != cell) continue;
            if (!out.empty()) out += ", ";
            out += "'" + a.name + "' (" + a.keyword + ", " + std::to_string(a.components) +
                   (a.components == 1 ? " component, " : " components, ") + a.type + ")";
        }
        return out.empty() ? "none" : out;
    }

    // "point arrays: ...", and the cell arrays when there are any.
    std::string arrays_seen() const {
        const bool cells = std::any_of(seen_.begin(), seen_.end(),
                                       [](const ArrayInfo& a) { return a.in_cell_data; });
        return "point arrays: " + arrays_seen(false) +
               (cells ? "; cell arrays: " + arrays_seen(true) : "");
    }

    // Where the scan stopped: the end of the file.
    std::string scan_end() const {
        return lines_valid_ ? at_line(path_, s_.line()) : at_byte(path_, s_.offset());
    }

    std::uint64_t tuples_of(bool cell) const {
        if (unstructured_) return cell ? ncells_ : npoints_;
        return cell ? cell_dims(dims_).count() : dims_.count();
    }

    std::optional<std::size_t> find(const std::string& name, bool cell) const {
        for (std::size_t i = 0; i < seen_.size(); ++i) {
            if (seen_[i].in_cell_data == cell && seen_[i].name == name) return i;
        }
        return std::nullopt;
    }

    static bool is_marker(const ArrayInfo& a) {
        return a.name == kValidPointMaskName || a.name == kGhostArrayName;
    }

    // The array named; else the first point VECTORS, the first cell VECTORS; else the first
    // 3-component number array of the points, then of the cells (float or double before
    // integers), then the same for 2 components.
    std::optional<std::size_t> choose() const {
        if (!options_.array_name.empty()) {
            if (auto i = find(options_.array_name, false)) return i;
            if (auto i = find(options_.array_name, true)) return i;
            throw Error(
                ErrorKind::InvalidArgument, scan_end(),
                "no point or cell array named '" + options_.array_name + "'; " + arrays_seen());
        }
        for (bool cell : {false, true}) {
            for (std::size_t i = 0; i < seen_.size(); ++i) {
                const ArrayInfo& a = seen_[i];
                if (a.in_cell_data == cell && lower(a.keyword) == "vectors" && !is_marker(a)) {
                    return i;
                }
            }
        }
        for (std::uint64_t components : {3, 2}) {
            for (bool cell : {false, true}) {
                std::optional<std::size_t> integer;
                for (std::size_t i = 0; i < seen_.size(); ++i) {
                    const ArrayInfo& a = seen_[i];
                    const auto type = type_info(a.type);
                    if (a.in_cell_data != cell || a.components != components ||
                        a.tuples != tuples_of(cell) || !type || !type->sample || is_marker(a) ||
                        (components == 2 && lower(a.keyword) == "texture_coordinates")) {
                        continue;
                    }
                    if (*type->sample == SampleType::Float32 ||
                        *type->sample == SampleType::Float64) {
                        return i;
                    }
                    if (!integer) integer = i;
                }
                if (integer) return integer;
            }
        }
        return std::nullopt;
    }

    // The values of a number array with the tuple count of its section.
    std::vector<float> read_values(const ArrayInfo& a) {
        const auto type = type_info(a.type);
        const char* what = a.in_cell_data ? " cells" : " points";
        if (!type || !type->sample) {
            throw Error(ErrorKind::Unsupported, a.where,
                        "array '" + a.name + "' has type " + a.type +
                            "; it must hold numbers (float, double or an integer type)");
        }
        if (a.tuples != tuples_of(a.in_cell_data)) {
            throw Error(ErrorKind::Format, a.where,
                        "array '" + a.name + "' has " + std::to_string(a.tuples) +
                            " tuples, the grid has " + std::to_string(tuples_of(a.in_cell_data)) +
                            what);
        }
        const std::uint64_t values = checked_product(a.where, UINT64_MAX, {a.tuples, a.components});
        check_memory_limit(
            a.where,
            held_ + checked_product(a.where, options_.memory_limit, {values, sizeof(float)}),
            options_.memory_limit);
        s_.seek(a.data_offset, a.data_line);
        return read_raw_values<float>(a, values);
    }

    // `values` numbers of `a` from the scanner's position (its data offset).
    template <typename Out>
    std::vector<Out> read_raw_values(const ArrayInfo& a, std::uint64_t values) {
        const auto type = type_info(a.type);
        std::vector<Out> data;
        if (binary_) {
            require_bytes(a, values * type->size);
            try {
                if constexpr (std::is_same_v<Out, double>) {
                    data = read_samples_double(path_, a.data_offset, values, *type->sample,
                                               /*big_endian=*/true, options_.memory_limit - held_);
                } else {
                    data = read_samples(path_, a.data_offset, values, *type->sample,
                                        /*big_endian=*/true, options_.memory_limit - held_);
                }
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
                if constexpr (std::is_same_v<Out, double>) {
                    data[i] = v;
                } else {
                    data[i] = to_float(v);
                }
            }
        }
        return data;
    }

    // A 1-component marker array (mask, ghosts) of the points or cells, if the file has one.
    std::optional<std::vector<float>> read_marker(const char* name, bool cell) {
        const auto i = find(name, cell);
        if (!i) return std::nullopt;
        const ArrayInfo a = seen_[*i];
        if (a.components != 1) {
            throw Error(ErrorKind::Format, a.where,
                        std::string(cell ? "cell" : "point") + " array '" + name + "' has " +
                            std::to_string(a.components) + " components; VTK writes it with 1");
        }
        return read_values(a);
    }

    VectorField load_chosen() {
        if (rectilinear_ || structured_) {
            check_field_dims(path_, dims_);  // the resampling checks the box
        } else if (unstructured_) {
            if (mesh_.points.empty()) throw Error(ErrorKind::Format, scan_end(), "no POINTS");
        } else {
            check_field_grid(path_, dims_, origin_, spacing_);
        }
        const std::optional<std::size_t> chosen = choose();
        if (!chosen) {
            throw Error(ErrorKind::Format, scan_end(),
                        "no VECTORS and no other 3- or 2-component number array in POINT_DATA "
                        "or CELL_DATA; " +
                            arrays_seen() + " (--array NAME picks one by name)");
        }
        const ArrayInfo a = seen_[*chosen];
        const char* section = a.in_cell_data ? "cell" : "point";
        if (a.components != 3 && a.components != 2) {
            std::string hint = "; a vector field needs 3 components (or 2, read as (u, v, 0))";
            if (a.components == 1) hint += ": this is a scalar array";
            if (a.components == 4) {
                hint +=
                    ": 4 components may be a colour or a vector with a magnitude; make a "
                    "3-component array (ParaView: Calculator, or Extract Component) and "
                    "save it";
            }
            throw Error(ErrorKind::Format, a.where,
                        "array '" + a.name + "' has " + std::to_string(a.components) +
                            (a.components == 1 ? " component" : " components") + hint + " (" +
                            section + " data; --array NAME picks another)");
        }
        const auto type = type_info(a.type);
        if (!type || !type->sample) {
            throw Error(ErrorKind::Unsupported, a.where,
                        "array '" + a.name + "' has type " + a.type +
                            "; vectors must be numbers (float, double or an integer type)");
        }
        const std::uint64_t points = tuples_of(false);
        // The result is 3 floats per point, whatever the array holds.
        checked_product(a.where, options_.memory_limit, {points, 3, sizeof(float)});
        std::vector<std::string> notes;
        std::vector<float> data = read_values(a);
        if (a.components == 2) {
            check_memory_limit(a.where, data.size() * sizeof(float) * 5 / 2, options_.memory_limit);
            data = to_three_components(std::move(data), 2);
            notes.push_back("array '" + a.name + "' has 2 components, read as (u, v, 0)");
        }
        held_ = data.size() * sizeof(float) + mesh_.bytes();
        std::vector<std::uint8_t> cell_valid;
        if (auto ghosts = read_marker(kGhostArrayName, true)) {
            cell_valid = valid_from_ghosts(*ghosts, kHiddenCell);
            held_ += cell_valid.size();
        }
        if (structured_ || unstructured_) {
            return load_mesh(a, std::move(data), cell_valid, std::move(notes));
        }
        if (a.in_cell_data) {
            check_memory_limit(a.where, held_ + points * 3 * sizeof(float), options_.memory_limit);
            data = cell_to_point(data, dims_, cell_valid);
            held_ = data.size() * sizeof(float);
            notes.push_back("cell array '" + a.name +
                            "' averaged onto the points (as ParaView's CellDatatoPointData)" +
                            (cell_valid.empty() ? "" : ", leaving out hidden cells"));
        } else if (!cell_valid.empty()) {
            const std::uint64_t n = mask_points(&data, points_of_valid_cells(cell_valid, dims_));
            notes.push_back(masked_note("cell array vtkGhostType (hidden cells)", n, points));
        }
        mask_marked_points(
            &data, points, [&](const char* name) { return read_marker(name, false); }, &notes);
        if (rectilinear_) {
            for (int a = 0; a < 3; ++a) {
                if (coords_[a].empty()) {
                    throw Error(
                        ErrorKind::Format, scan_end(),
                        std::string("RECTILINEAR_GRID without ") + "XYZ"[a] + "_COORDINATES");
                }
            }
            VectorField field =
                resample_rectilinear(coords_, std::move(data), options_.memory_limit,
                                     at_line(path_, 4), options_.resample);
            for (std::string& n : notes) field.add_note(std::move(n));
            return field;
        }
        VectorField field(dims_, origin_, spacing_, std::move(data));
        for (std::string& n : notes) field.add_note(std::move(n));
        return field;
    }

    // STRUCTURED_GRID, UNSTRUCTURED_GRID: the vectors on the points (cell data averaged onto
    // them, hidden cells left out), masked points NaN, resampled onto a uniform grid.
    VectorField load_mesh(const ArrayInfo& a, std::vector<float> data,
                          const std::vector<std::uint8_t>& cell_valid,
                          std::vector<std::string> notes) {
        const std::string here = at_line(path_, 4);
        Mesh m = structured_ ? structured_mesh(dims_, std::move(mesh_.points)) : std::move(mesh_);
        check_mesh(m, here);
        for (std::size_t c = 0; c < cell_valid.size() && c < m.types.size(); ++c) {
            if (!cell_valid[c]) m.types[c] = kVtkEmptyCell;
        }
        const std::uint64_t points = m.num_points();
        if (a.in_cell_data) {
            check_memory_limit(a.where, held_ + m.bytes() + points * 3 * 12, options_.memory_limit);
            data = mesh_cell_to_point(m, data, {});
            notes.push_back("cell array '" + a.name +
                            "' averaged onto the points (as ParaView's CellDatatoPointData)" +
                            (cell_valid.empty() ? "" : ", leaving out hidden cells"));
        }
        mask_marked_points(
            &data, points, [&](const char* name) { return read_marker(name, false); }, &notes);
        VectorField field =
            resample_mesh(m, data, structured_ ? "structured grid" : "unstructured grid",
                          options_.resample, options_.memory_limit, here);
        for (std::string& n : notes) field.add_note(std::move(n));
        return field;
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
    bool seen_section_ = false;  // a POINT_DATA or CELL_DATA line was read
    bool rectilinear_ = false;   // DATASET RECTILINEAR_GRID
    bool structured_ = false;    // DATASET STRUCTURED_GRID
    bool unstructured_ = false;  // DATASET UNSTRUCTURED_GRID
    Mesh mesh_;                  // their POINTS (and CELLS, CELL_TYPES)
    std::uint64_t npoints_ = 0, ncells_ = 0;
    AxisCoordinates coords_;  // its X_, Y_, Z_COORDINATES
    std::uint64_t section_count_ = 0;
    std::uint64_t last_components_ = 0;  // of the last array, for a METADATA block after it
    std::vector<ArrayInfo> seen_;        // point arrays, in file order
    std::uint64_t held_ = 0;             // bytes of arrays already read, while markers are read
};

}  // namespace

VectorField read_vtk_legacy(const std::string& path, const ReadOptions& options) {
    return LegacyReader(path, options).read();
}

}  // namespace tracevol
