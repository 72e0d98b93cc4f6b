// VTK legacy POLYDATA reader for streamlines. One pass over the file: POINTS and LINES are
// kept, the few point and cell arrays tracevol writes are loaded, everything else (other cells,
// other arrays, METADATA) is skipped; the Streamlines are assembled at the end. Cells come in
// two layouts: "LINES n size" followed by n runs of "count i0 i1 ..." (versions 2.0 to 4.2),
// and "LINES n_offsets n_conn" followed by OFFSETS and CONNECTIVITY arrays (5.x); which one is
// decided by whether the OFFSETS keyword follows, not by the version line.
#include "core/io/vtk_polydata_reader.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/io/vtk_scanner.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

// Binary arrays are decoded through a staging buffer of this size.
constexpr std::size_t kStagingBytes = 1 << 16;
constexpr std::uint64_t kMaxCount = std::numeric_limits<std::int64_t>::max();

using vtk_legacy::decode_name;
using vtk_legacy::is_space;
using vtk_legacy::kMaxLineBytes;
using vtk_legacy::lower;
using vtk_legacy::parse_real;
using vtk_legacy::Scanner;

using vtk_legacy::ValueKind;
enum class NumType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Float32, Float64 };

struct TypeInfo {
    ValueKind kind = ValueKind::Number;
    std::size_t size = 0;  // bytes per value in BINARY files (0 for bit and string)
    NumType num = NumType::Float32;
};

// The legacy type names (vtkDataWriter) and their sizes in binary files.
std::optional<TypeInfo> type_info(const std::string& name) {
    const auto n = [](NumType t, std::size_t size) { return TypeInfo{ValueKind::Number, size, t}; };
    const std::string t = lower(name);
    if (t == "float") return n(NumType::Float32, 4);
    if (t == "double") return n(NumType::Float64, 8);
    if (t == "bit") return TypeInfo{ValueKind::Bit, 0, {}};
    if (t == "string" || t == "utf8_string") return TypeInfo{ValueKind::String, 0, {}};
    if (t == "char" || t == "signed_char" || t == "vtktypeint8") return n(NumType::Int8, 1);
    if (t == "unsigned_char" || t == "vtktypeuint8") return n(NumType::UInt8, 1);
    if (t == "short" || t == "vtktypeint16") return n(NumType::Int16, 2);
    if (t == "unsigned_short" || t == "vtktypeuint16") return n(NumType::UInt16, 2);
    // vtkIdType is written as a 32-bit int by vtkDataWriter.
    if (t == "int" || t == "vtkidtype" || t == "vtktypeint32") return n(NumType::Int32, 4);
    if (t == "unsigned_int" || t == "vtktypeuint32") return n(NumType::UInt32, 4);
    if (t == "long" || t == "vtktypeint64") return n(NumType::Int64, 8);
    if (t == "unsigned_long" || t == "vtktypeuint64") return n(NumType::UInt64, 8);
    return std::nullopt;
}

// A value as read: every number as a double, and exactly when it is an integer that fits
// int64 (point indices above 2^53 must not go through a double).
struct Number {
    double real = 0;
    std::int64_t integer = 0;
    bool is_integer = false;
};

Number from_integer(std::int64_t v) { return {static_cast<double>(v), v, true}; }

Number from_unsigned(std::uint64_t v) {
    if (v <= kMaxCount) return from_integer(static_cast<std::int64_t>(v));
    return {static_cast<double>(v), 0, false};
}

Number from_real(double v) {
    Number n{v, 0, false};
    // [-2^63, 2^63): both bounds are exact doubles, so the cast below is defined.
    if (std::isfinite(v) && v == std::floor(v) && v >= -9223372036854775808.0 &&
        v < 9223372036854775808.0) {
        n.integer = static_cast<std::int64_t>(v);
        n.is_integer = true;
    }
    return n;
}

Number decode(const std::uint8_t* p, NumType t) {
    switch (t) {
        case NumType::Int8:
            return from_integer(static_cast<std::int8_t>(p[0]));
        case NumType::UInt8:
            return from_integer(p[0]);
        case NumType::Int16:
            return from_integer(load_scalar<std::int16_t>(p, true));
        case NumType::UInt16:
            return from_integer(load_scalar<std::uint16_t>(p, true));
        case NumType::Int32:
            return from_integer(load_scalar<std::int32_t>(p, true));
        case NumType::UInt32:
            return from_integer(load_scalar<std::uint32_t>(p, true));
        case NumType::Int64:
            return from_integer(load_scalar<std::int64_t>(p, true));
        case NumType::UInt64:
            return from_unsigned(load_scalar<std::uint64_t>(p, true));
        case NumType::Float32:
            return from_real(load_scalar<float>(p, true));
        case NumType::Float64:
            return from_real(load_scalar<double>(p, true));
    }
    return {};
}

bool parse_number(const std::string& t, Number* n) {
    const char* b = t.data();
    const char* e = t.data() + t.size();
    if (b != e && *b == '+') ++b;
    long long v = 0;
    const auto [p, ec] = std::from_chars(b, e, v);
    if (ec == std::errc() && p == e && (b == t.data() || *b != '-')) {
        *n = from_integer(v);
        return true;
    }
    double d = 0;
    if (!parse_real(t, &d)) return false;
    *n = from_real(d);
    return true;
}

std::string show(const Number& v) {
    if (v.is_integer) return std::to_string(v.integer);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v.real);
    return buf;
}

struct ArrayInfo {
    std::string name;     // decoded
    std::string keyword;  // VECTORS, SCALARS, FIELD, OFFSETS, ...
    std::string type;     // as written
    std::uint64_t components = 0, tuples = 0;
    std::string where;  // the header's line (or byte offset), for errors about the declaration
};

// The four cell sections, in the order VTK numbers cells for CELL_DATA.
enum CellSection { kVertices = 0, kLines = 1, kPolygons = 2, kStrips = 3 };
constexpr const char* kCellKeywords[4] = {"VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS"};

enum class Section { Geometry, PointData, CellData };

class PolydataReader {
public:
    PolydataReader(const std::string& path, std::uint64_t memory_limit)
        : path_(path), limit_(memory_limit), s_(path) {}

    std::vector<Streamline> read() {
        if (s_.size() == 0) {
            throw Error(ErrorKind::Format, at_line(path_, 1),
                        "empty file; expected a VTK legacy header '# vtk DataFile Version x.y'");
        }
        read_preamble();
        read_body();
        finish_geometry();
        return assemble();
    }

private:
    // --- Places, tokens and numbers ---

    // Where the last token began: a line while lines are meaningful, else a byte offset.
    std::string where() const {
        return lines_valid_ ? at_line(path_, s_.token_line()) : at_byte(path_, s_.token_offset());
    }
    // Where the value being decoded sits: its byte in binary data, its line in ASCII.
    std::string value_where() const {
        return binary_ ? at_byte(path_, value_offset_) : at_line(path_, s_.token_line());
    }
    [[noreturn]] void fail(ErrorKind kind, const std::string& message) const {
        throw Error(kind, where(), message);
    }
    [[noreturn]] void fail_value(const std::string& message) const {
        throw Error(ErrorKind::Format, value_where(), message);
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

    // Binary data starts after the newline that ends its header line.
    void end_header_line() {
        if (!binary_) return;
        std::string rest;
        s_.read_line(&rest);
        if (rest.find_first_not_of(" \t") != std::string::npos) {
            fail(ErrorKind::Format, "unexpected '" + rest + "' after an array header");
        }
    }

    // Counts what the declared arrays will hold, and refuses it past the memory limit.
    void reserve(const std::string& where, std::initializer_list<std::uint64_t> sizes) {
        std::uint64_t total = reserved_;
        for (std::uint64_t b : sizes) {
            if (b > std::numeric_limits<std::uint64_t>::max() - total) {
                throw Error(ErrorKind::LimitExceeded, where, "declared size overflows 64 bits");
            }
            total += b;
        }
        check_memory_limit(where, total, limit_);
        reserved_ = total;
    }
    std::uint64_t bytes(const std::string& where, std::uint64_t count, std::uint64_t size) const {
        return checked_product(where, std::numeric_limits<std::uint64_t>::max(), {count, size});
    }

    // --- Header ---

    void read_preamble() {
        binary_ = vtk_legacy::read_preamble(s_, path_, "polydata",
                                            "streamlines are read only from POLYDATA");
    }

    // --- The body: geometry, then CELL_DATA and POINT_DATA in either order ---

    void read_body() {
        std::string t;
        while (s_.next_token(&t)) {
            const std::string key = lower(t);
            const int cells = cell_section(key);
            if (key == "metadata") {
                skip_metadata(last_components_);
            } else if (key == "point_data" || key == "cell_data") {
                begin_section(key);
            } else if (section_ == Section::Geometry && key == "points") {
                read_points();
            } else if (section_ == Section::Geometry && cells >= 0) {
                read_cells(cells);
            } else if (section_ == Section::Geometry && key == "field") {
                read_field(false);  // dataset field data: not per point or cell
            } else if (section_ == Section::Geometry) {
                fail(ErrorKind::Format, "unexpected keyword '" + t + "' in the POLYDATA geometry");
            } else if (!read_attribute(t, key)) {
                fail(ErrorKind::Format,
                     "unexpected keyword '" + t + "' in " + section_name() +
                         (key == "points" || cells >= 0
                              ? " (geometry must come before CELL_DATA and POINT_DATA)"
                              : ""));
            }
        }
    }

    static int cell_section(const std::string& key) {
        for (int c = 0; c < 4; ++c)
            if (key == lower(kCellKeywords[c])) return c;
        return -1;
    }

    std::string section_name() const {
        return section_ == Section::PointData ? "POINT_DATA" : "CELL_DATA";
    }

    void read_points() {
        const std::string here = where();
        if (have_points_) fail(ErrorKind::Format, "second POINTS section");
        ArrayInfo a;
        a.where = here;
        a.name = a.keyword = "POINTS";
        a.tuples = integer<std::uint64_t>("point count", 0, kMaxCount);
        a.components = 3;
        a.type = token("data type");
        const TypeInfo type = number_type(a);
        const std::uint64_t values = checked_product(
            here, std::numeric_limits<std::uint64_t>::max(), {a.tuples, a.components});
        reserve(here, {bytes(here, a.tuples, sizeof(Vec3))});
        end_header_line();
        require_values(a, values, type);
        positions_.resize(a.tuples);
        read_numbers(a, values, type, [&](std::uint64_t i, const Number& v) {
            positions_[i / 3][static_cast<int>(i % 3)] = finite(a, v);
        });
        have_points_ = true;
        last_components_ = 3;
    }

    // "KEYWORD a b", then either the legacy runs or OFFSETS and CONNECTIVITY.
    void read_cells(int c) {
        const std::string here = where();
        const std::string keyword = kCellKeywords[c];
        if (seen_cells_[c]) fail(ErrorKind::Format, "second " + keyword + " section");
        seen_cells_[c] = true;
        const auto a = integer<std::uint64_t>("cell count", 0, kMaxCount);
        const auto b = integer<std::uint64_t>("connectivity size", 0, kMaxCount);
        end_header_line();
        if (offsets_follow()) {
            read_cells_offsets(c, a, b, here);
        } else {
            read_cells_legacy(c, a, b, here);
        }
        if (c == kLines) lines_where_ = here;
    }

    bool offsets_follow() {
        if (binary_) return lower(s_.peek_bytes(7)) == "offsets";
        const std::uint64_t at = s_.offset(), line = s_.line();
        std::string t;
        const bool yes = s_.next_token(&t) && lower(t) == "offsets";
        s_.seek(at, line);
        return yes;
    }

    // n cells in `size` integers: per cell its point count, then its point indices. Binary
    // files store them as big-endian int32.
    void read_cells_legacy(int c, std::uint64_t n, std::uint64_t size, const std::string& here) {
        const std::string keyword = kCellKeywords[c];
        if (size < n) {
            throw Error(ErrorKind::Format, here,
                        keyword + " " + std::to_string(n) + " " + std::to_string(size) +
                            ": the size counts each cell's point count and indices, so it cannot "
                            "be less than the number of cells");
        }
        ArrayInfo a;
        a.where = here;
        a.name = a.keyword = keyword;
        a.type = "int";
        a.components = 1;
        a.tuples = size;
        const TypeInfo type = *type_info(a.type);
        cells_[c] = n;
        if (c != kLines) {
            skip_array(a, type);
            return;
        }
        const std::uint64_t points = size - n;
        reserve(
            here,
            {bytes(here, n + 1, sizeof(std::uint64_t)), bytes(here, points, sizeof(std::uint64_t)),
             bytes(here, points, sizeof(StreamlinePoint)), bytes(here, n, sizeof(Streamline))});
        require_values(a, size, type);
        line_offsets_.reserve(n + 1);
        line_offsets_.push_back(0);
        line_conn_.reserve(points);
        std::uint64_t cell = 0, left = 0;
        read_numbers(a, size, type, [&](std::uint64_t i, const Number& v) {
            const std::int64_t k = integral(a, v);
            if (left > 0) {
                check_index(k, cell - 1);
                line_conn_.push_back(static_cast<std::uint64_t>(k));
                if (--left == 0) line_offsets_.push_back(line_conn_.size());
                return;
            }
            if (cell == n) {
                fail_value(keyword + " declares " + std::to_string(n) +
                           " cells, but its data holds more");
            }
            if (k < 0) {
                fail_value("cell " + std::to_string(cell) + " of " + keyword +
                           " has a negative point count " + std::to_string(k));
            }
            if (static_cast<std::uint64_t>(k) > size - i - 1) {
                fail_value("cell " + std::to_string(cell) + " of " + keyword + " declares " +
                           std::to_string(k) + " points, but only " + std::to_string(size - i - 1) +
                           " of the " + std::to_string(size) + " values of " + keyword +
                           " are left");
            }
            ++cell;
            left = static_cast<std::uint64_t>(k);
            if (left == 0) line_offsets_.push_back(line_conn_.size());
        });
        if (cell != n) {
            throw Error(ErrorKind::Format, here,
                        keyword + " declares " + std::to_string(n) + " cells, its " +
                            std::to_string(size) + " values hold " + std::to_string(cell));
        }
    }

    // VTK 5.x: "KEYWORD n_offsets n_conn", then "OFFSETS type" with n_offsets values (0, ...,
    // n_conn; one more than there are cells) and "CONNECTIVITY type" with n_conn indices.
    void read_cells_offsets(int c, std::uint64_t n_offsets, std::uint64_t n_conn,
                            const std::string& here) {
        const std::string keyword = kCellKeywords[c];
        const bool lines = c == kLines;
        const std::uint64_t n = n_offsets == 0 ? 0 : n_offsets - 1;
        if (n_offsets == 0 && n_conn != 0) {
            throw Error(ErrorKind::Format, here,
                        keyword + " 0 " + std::to_string(n_conn) +
                            ": connectivity without offsets (the first count is the number of "
                            "offsets, one more than the number of cells)");
        }
        cells_[c] = n;
        if (lines) {
            reserve(here, {bytes(here, n_offsets, sizeof(std::uint64_t)),
                           bytes(here, n_conn, sizeof(std::uint64_t)),
                           bytes(here, n_conn, sizeof(StreamlinePoint)),
                           bytes(here, n, sizeof(Streamline))});
        }

        token("OFFSETS");  // offsets_follow() saw it
        ArrayInfo off = cell_array("OFFSETS", keyword, n_offsets);
        const TypeInfo off_type = number_type(off);
        end_header_line();
        if (lines) {
            require_values(off, n_offsets, off_type);
            line_offsets_.reserve(n_offsets);
            read_numbers(off, n_offsets, off_type, [&](std::uint64_t i, const Number& v) {
                const std::int64_t k = integral(off, v);
                const std::int64_t prev = i == 0 ? 0 : std::int64_t(line_offsets_.back());
                if (i == 0 && k != 0) fail_value("the OFFSETS of " + keyword + " must start at 0");
                if (k < prev) {
                    fail_value("the OFFSETS of " + keyword + " decrease: " + std::to_string(k) +
                               " after " + std::to_string(prev));
                }
                if (static_cast<std::uint64_t>(k) > n_conn) {
                    fail_value("offset " + std::to_string(k) + " of " + keyword + " is past its " +
                               std::to_string(n_conn) + " connectivity entries");
                }
                line_offsets_.push_back(static_cast<std::uint64_t>(k));
            });
            if (n_offsets > 0 && line_offsets_.back() != n_conn) {
                throw Error(ErrorKind::Format, off.where,
                            "the last offset of " + keyword + " is " +
                                std::to_string(line_offsets_.back()) + ", but it declares " +
                                std::to_string(n_conn) + " connectivity entries");
            }
        } else {
            skip_array(off, off_type);
        }
        skip_metadata_if_next(1);

        const std::string t = token("CONNECTIVITY");
        if (lower(t) != "connectivity") {
            fail(ErrorKind::Format,
                 "expected CONNECTIVITY after the OFFSETS of " + keyword + ", got '" + t + "'");
        }
        ArrayInfo conn = cell_array("CONNECTIVITY", keyword, n_conn);
        const TypeInfo conn_type = number_type(conn);
        end_header_line();
        if (lines) {
            require_values(conn, n_conn, conn_type);
            line_conn_.reserve(n_conn);
            std::uint64_t cell = 0;
            read_numbers(conn, n_conn, conn_type, [&](std::uint64_t i, const Number& v) {
                while (line_offsets_[cell + 1] <= i) ++cell;
                check_index(integral(conn, v), cell);
                line_conn_.push_back(static_cast<std::uint64_t>(v.integer));
            });
        } else {
            skip_array(conn, conn_type);
        }
        last_components_ = 1;
    }

    ArrayInfo cell_array(const char* name, const std::string& keyword, std::uint64_t count) {
        ArrayInfo a;
        a.where = where();
        a.name = keyword + " " + name;
        a.keyword = name;
        a.type = token("data type");
        a.components = 1;
        a.tuples = count;
        return a;
    }

    void check_index(std::int64_t k, std::uint64_t cell) {
        if (k < 0 || (have_points_ && static_cast<std::uint64_t>(k) >= positions_.size())) {
            fail_value("cell " + std::to_string(cell) + " of LINES references point " +
                       std::to_string(k) + out_of_range_points());
        }
        if (!have_points_) check_later_ = true;
    }

    std::string out_of_range_points() const {
        if (!have_points_) return ", which cannot be";
        if (positions_.empty()) return ", but POINTS has none";
        return ", but POINTS has " + std::to_string(positions_.size()) + " (0 to " +
               std::to_string(positions_.size() - 1) + ")";
    }

    // Index checks for LINES that came before POINTS, once the geometry is complete.
    void finish_geometry() {
        if (geometry_done_) return;
        geometry_done_ = true;
        if (!line_conn_.empty() && !have_points_) {
            throw Error(ErrorKind::Format, lines_where_, "LINES without POINTS");
        }
        if (!check_later_) return;
        for (std::size_t cell = 0; cell + 1 < line_offsets_.size(); ++cell) {
            for (std::uint64_t j = line_offsets_[cell]; j < line_offsets_[cell + 1]; ++j) {
                if (line_conn_[j] >= positions_.size()) {
                    throw Error(ErrorKind::Format, lines_where_,
                                "cell " + std::to_string(cell) + " of LINES references point " +
                                    std::to_string(line_conn_[j]) + out_of_range_points());
                }
            }
        }
    }

    // --- Attributes ---

    void begin_section(const std::string& key) {
        const std::string here = where();
        const auto count = integer<std::uint64_t>("count", 0, kMaxCount);
        finish_geometry();
        const bool point = key == "point_data";
        bool& seen = point ? seen_point_data_ : seen_cell_data_;
        if (seen) {
            throw Error(ErrorKind::Format, here,
                        std::string("second ") + (point ? "POINT_DATA" : "CELL_DATA") + " section");
        }
        seen = true;
        section_ = point ? Section::PointData : Section::CellData;
        section_count_ = count;
        if (point && count != positions_.size()) {
            throw Error(ErrorKind::Format, here,
                        "POINT_DATA " + std::to_string(count) + " does not match POINTS " +
                            std::to_string(positions_.size()));
        }
        const std::uint64_t cells = cells_[0] + cells_[1] + cells_[2] + cells_[3];
        if (!point && count != cells) {
            throw Error(ErrorKind::Format, here,
                        "CELL_DATA " + std::to_string(count) + " does not match the " +
                            std::to_string(cells) + " cells (" + std::to_string(cells_[0]) +
                            " vertices, " + std::to_string(cells_[1]) + " lines, " +
                            std::to_string(cells_[2]) + " polygons, " + std::to_string(cells_[3]) +
                            " strips)");
        }
    }

    // One attribute array (the keywords of vtkDataReader::ReadPointData); false for an unknown
    // keyword.
    bool read_attribute(const std::string& t, const std::string& key) {
        if (key == "scalars") {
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
                    fail(ErrorKind::Format, "expected LOOKUP_TABLE after SCALARS " + a.name);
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
            a.tuples = integer<std::uint64_t>("table size", 0, kMaxCount);
            a.components = 4;
            a.type = binary_ ? "unsigned_char" : "float";
            array_data(a, /*candidate=*/false);
        } else if (key == "field") {
            read_field(true);
        } else {
            return false;
        }
        return true;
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
            a.tuples = integer<std::uint64_t>("tuple count", 0, kMaxCount);
            a.type = token("data type");
            array_data(a, in_section);
            // VTK 9 may follow each field array with its METADATA block.
            skip_metadata_if_next(a.components);
        }
    }

    void skip_metadata_if_next(std::uint64_t components) {
        const std::uint64_t at = s_.offset(), line = s_.line();
        std::string t;
        if (s_.next_token(&t) && lower(t) == "metadata") {
            skip_metadata(components);
        } else {
            s_.seek(at, line);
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
        }
    }

    // The arrays tracevol reads, by section and name.
    struct Wanted {
        std::uint64_t components;
        bool* have;
    };
    std::optional<Wanted> wanted(const std::string& name) {
        if (section_ == Section::PointData) {
            if (name == "velocity") return Wanted{3, &have_velocity_};
            if (name == "up") return Wanted{3, &have_up_};
            if (name == "arc_length") return Wanted{1, &have_arc_};
        } else {
            if (name == "termination_begin") return Wanted{1, &have_begin_};
            if (name == "termination_end") return Wanted{1, &have_end_};
        }
        return std::nullopt;
    }

    void array_data(ArrayInfo a, bool candidate = true) {
        if (a.where.empty()) a.where = where();
        const auto type = type_info(a.type);
        if (!type) {
            fail(ErrorKind::Unsupported,
                 "array '" + a.name + "' has unknown data type '" + a.type + "'");
        }
        end_header_line();
        last_components_ = a.components;
        const auto w = candidate ? wanted(a.name) : std::nullopt;
        if (!w) {
            skip_array(a, *type);
            return;
        }
        const std::string section = section_name();
        if (*w->have) {
            throw Error(ErrorKind::Format, a.where,
                        "second " + section + " array named '" + a.name + "'");
        }
        if (a.components != w->components) {
            throw Error(ErrorKind::Format, a.where,
                        "array '" + a.name + "' has " + std::to_string(a.components) +
                            (a.components == 1 ? " component" : " components") + "; expected " +
                            std::to_string(w->components));
        }
        if (a.tuples != section_count_) {
            throw Error(ErrorKind::Format, a.where,
                        "array '" + a.name + "' has " + std::to_string(a.tuples) + " tuples, " +
                            section + " has " + std::to_string(section_count_));
        }
        const TypeInfo num = number_type(a);
        const std::uint64_t values = checked_product(
            a.where, std::numeric_limits<std::uint64_t>::max(), {a.tuples, a.components});
        if (a.name == "velocity" || a.name == "up") {
            std::vector<Vec3>& dst = a.name == "velocity" ? velocity_ : up_;
            reserve(a.where, {bytes(a.where, a.tuples, sizeof(Vec3))});
            require_values(a, values, num);
            dst.resize(a.tuples);
            read_numbers(a, values, num, [&](std::uint64_t i, const Number& v) {
                dst[i / 3][static_cast<int>(i % 3)] = finite(a, v);
            });
        } else if (a.name == "arc_length") {
            reserve(a.where, {bytes(a.where, a.tuples, sizeof(double))});
            require_values(a, values, num);
            arc_.resize(a.tuples);
            read_numbers(a, values, num,
                         [&](std::uint64_t i, const Number& v) { arc_[i] = finite(a, v); });
        } else {
            std::vector<std::uint8_t>& dst = a.name == "termination_begin" ? begin_ : end_;
            reserve(a.where, {a.tuples});
            require_values(a, values, num);
            dst.resize(a.tuples);
            read_numbers(a, values, num, [&](std::uint64_t i, const Number& v) {
                if (!v.is_integer || v.integer < 0 || v.integer >= kTerminationCount) {
                    fail_value("array '" + a.name + "': termination code " + show(v) +
                               " is not an integer from 0 to " +
                               std::to_string(kTerminationCount - 1));
                }
                dst[i] = static_cast<std::uint8_t>(v.integer);
            });
        }
        *w->have = true;
    }

    TypeInfo number_type(const ArrayInfo& a) const {
        const auto type = type_info(a.type);
        if (!type) {
            throw Error(ErrorKind::Unsupported, a.where,
                        "array '" + a.name + "' has unknown data type '" + a.type + "'");
        }
        if (type->kind != ValueKind::Number) {
            throw Error(ErrorKind::Unsupported, a.where,
                        "array '" + a.name + "' has type " + a.type + "; it must hold numbers");
        }
        return *type;
    }

    // --- Values ---

    double finite(const ArrayInfo& a, const Number& v) const {
        if (!std::isfinite(v.real)) {
            fail_value("non-finite value " + show(v) + " in '" + a.name + "'");
        }
        return v.real;
    }

    std::int64_t integral(const ArrayInfo& a, const Number& v) const {
        if (!v.is_integer) fail_value("expected an integer in '" + a.name + "', got " + show(v));
        return v.integer;
    }

    // Before allocating for `count` values: does the rest of the file hold them?
    void require_values(const ArrayInfo& a, std::uint64_t count, const TypeInfo& type) {
        if (binary_) {
            require_bytes(a, bytes(a.where, count, type.size));
            return;
        }
        // Every value takes at least one character and a separator.
        if (count > (s_.remaining() + 1) / 2) {
            throw Error(ErrorKind::Format, a.where,
                        "file ends early: '" + a.name + "' declares " + std::to_string(count) +
                            " values, more than the " + std::to_string(s_.remaining()) +
                            " bytes left can hold");
        }
    }

    void require_bytes(const ArrayInfo& a, std::uint64_t n) const {
        vtk_legacy::require_bytes(s_, path_, "'" + a.name + "'", n);
    }

    // Calls sink(i, value) for each of `count` numbers; the caller checked require_values.
    template <typename Sink>
    void read_numbers(const ArrayInfo& a, std::uint64_t count, const TypeInfo& type, Sink&& sink) {
        if (binary_) {
            lines_valid_ = false;
            const std::uint64_t start = s_.offset();
            const std::size_t per_chunk = kStagingBytes / type.size;
            staging_.resize(
                static_cast<std::size_t>(std::min<std::uint64_t>(count, per_chunk) * type.size));
            for (std::uint64_t i = 0; i < count;) {
                const std::size_t k =
                    static_cast<std::size_t>(std::min<std::uint64_t>(count - i, per_chunk));
                s_.read_bytes(staging_.data(), k * type.size);
                for (std::size_t j = 0; j < k; ++j, ++i) {
                    value_offset_ = start + i * type.size;
                    sink(i, decode(&staging_[j * type.size], type.num));
                }
            }
            return;
        }
        std::string t;
        Number v;
        for (std::uint64_t i = 0; i < count; ++i) {
            if (!s_.next_token(&t)) ascii_ends(a, i, count);
            if (!parse_number(t, &v)) not_a_number(a, t);
            sink(i, v);
        }
    }

    void skip_array(const ArrayInfo& a, const TypeInfo& type) {
        const std::uint64_t values = checked_product(
            a.where, std::numeric_limits<std::uint64_t>::max(), {a.tuples, a.components});
        const std::uint64_t n = type.kind == ValueKind::Bit ? values / 8 + (values % 8 != 0)
                                                            : bytes(a.where, values, type.size);
        vtk_legacy::skip_array_values(s_, path_, "'" + a.name + "'", values, type.kind, n, binary_,
                                      &lines_valid_);
    }

    [[noreturn]] void not_a_number(const ArrayInfo& a, const std::string& t) const {
        vtk_legacy::not_a_number(s_, path_, "'" + a.name + "'", t);
    }

    [[noreturn]] void ascii_ends(const ArrayInfo& a, std::uint64_t got, std::uint64_t want) const {
        vtk_legacy::ascii_ends(s_, path_, "'" + a.name + "'", got, want);
    }

    // --- Assembly ---

    std::vector<Streamline> assemble() const {
        const std::size_t cells = line_offsets_.empty() ? 0 : line_offsets_.size() - 1;
        std::size_t nonempty = 0;
        for (std::size_t c = 0; c < cells; ++c) nonempty += line_offsets_[c + 1] > line_offsets_[c];
        std::vector<Streamline> out;
        out.reserve(nonempty);
        // Cell data numbers the vertices first, then the lines.
        const std::uint64_t first_cell = cells_[kVertices];
        for (std::size_t c = 0; c < cells; ++c) {
            const std::uint64_t b = line_offsets_[c], e = line_offsets_[c + 1];
            if (b == e) continue;
            Streamline s;
            s.points.resize(e - b);
            for (std::uint64_t j = b; j < e; ++j) {
                StreamlinePoint& p = s.points[j - b];
                const std::uint64_t id = line_conn_[j];
                p.position = positions_[id];
                if (have_velocity_) p.velocity = velocity_[id];
                if (have_up_) p.up = up_[id];
                if (have_arc_) p.arc_length = arc_[id];
            }
            fill_derived(s.points);
            check_derived(s.points, c);
            if (have_begin_) s.begin_reason = static_cast<Termination>(begin_[first_cell + c]);
            if (have_end_) s.end_reason = static_cast<Termination>(end_[first_cell + c]);
            s.seed = s.points.front().position;
            s.seed_index = 0;
            out.push_back(std::move(s));
        }
        return out;
    }

    // Tangents, chord lengths and l where the file has no arrays for them.
    void fill_derived(std::vector<StreamlinePoint>& pts) const {
        const std::size_t n = pts.size();
        if (!have_velocity_) {
            for (std::size_t i = 0; i < n; ++i) {
                const Vec3& a = pts[i == 0 ? 0 : i - 1].position;
                const Vec3& b = pts[i + 1 < n ? i + 1 : n - 1].position;
                pts[i].velocity = normalize(b - a);
            }
        }
        if (!have_arc_) {
            for (std::size_t i = 1; i < n; ++i) {
                pts[i].arc_length =
                    pts[i - 1].arc_length + distance(pts[i].position, pts[i - 1].position);
            }
        }
        const double total = pts.back().arc_length;
        for (StreamlinePoint& p : pts) p.l = n > 1 && total > 0 ? p.arc_length / total : 0.0;
    }

    // Finite inputs can still give a non-finite arc length or l: the chord between points
    // 1e160 apart squares past the largest double, and a finite arc_length divided by a tiny
    // last one overflows.
    void check_derived(const std::vector<StreamlinePoint>& pts, std::size_t cell) const {
        for (std::size_t k = 0; k < pts.size(); ++k) {
            if (std::isfinite(pts[k].arc_length) && std::isfinite(pts[k].l)) continue;
            const std::string what =
                have_arc_ ? "l = arc_length / the cell's last arc_length (" +
                                show(from_real(pts[k].arc_length)) + " / " +
                                show(from_real(pts.back().arc_length)) + ") is not finite"
                          : "the chord length from its first point is not finite (the points "
                            "are too far apart)";
            throw Error(ErrorKind::Format, lines_where_,
                        "cell " + std::to_string(cell) + " of LINES, point " + std::to_string(k) +
                            ": " + what);
        }
    }

    std::string path_;
    std::uint64_t limit_;
    Scanner s_;
    bool binary_ = false;
    bool lines_valid_ = true;         // false once binary data has been passed
    std::uint64_t value_offset_ = 0;  // of the binary value being decoded
    std::uint64_t reserved_ = 0;      // bytes the declared arrays and the result will take
    std::vector<std::uint8_t> staging_;

    // Geometry.
    bool have_points_ = false;
    std::vector<Vec3> positions_;
    bool seen_cells_[4] = {false, false, false, false};
    std::uint64_t cells_[4] = {0, 0, 0, 0};
    std::vector<std::uint64_t> line_offsets_;  // cells + 1 entries into line_conn_
    std::vector<std::uint64_t> line_conn_;     // point indices
    std::string lines_where_;
    bool check_later_ = false;  // LINES came before POINTS
    bool geometry_done_ = false;

    // Attributes.
    Section section_ = Section::Geometry;
    std::uint64_t section_count_ = 0;
    bool seen_point_data_ = false, seen_cell_data_ = false;
    std::uint64_t last_components_ = 0;  // of the last array, for a METADATA block after it
    bool have_velocity_ = false, have_up_ = false, have_arc_ = false;
    bool have_begin_ = false, have_end_ = false;
    std::vector<Vec3> velocity_, up_;
    std::vector<double> arc_;
    std::vector<std::uint8_t> begin_, end_;
};

}  // namespace

std::vector<Streamline> read_streamlines_vtk(const std::string& path, std::uint64_t memory_limit) {
    return PolydataReader(path, memory_limit).read();
}

}  // namespace tracevol
