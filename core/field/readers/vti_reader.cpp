// VTK XML ImageData (.vti), RectilinearGrid (.vtr, resampled onto a uniform grid by
// rectilinear_resample.h), StructuredGrid (.vts) and UnstructuredGrid (.vtu, both resampled by
// mesh_resample.h) reader for the files vtkXMLImageDataWriter and ParaView write:
// ascii, inline base64 ("binary") and appended (raw or base64) arrays, uncompressed or zlib
// compressed, UInt32 or UInt64 block headers, either byte order. Several <Piece>s are assembled
// by their Extent into the WholeExtent (an UnstructuredGrid's pieces are concatenated). A small XML
// tokenizer reads the markup up to <AppendedData>; the appended blob is never parsed as XML, only
// read at the arrays' offsets. Format:
// https://docs.vtk.org/en/latest/design_documents/VTKFileFormats.html
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/mesh_resample.h"
#include "core/field/readers/rectilinear_resample.h"
#include "core/field/readers/sample_decode.h"
#include "core/field/readers/solver_arrays.h"
#include "core/field/readers/vtk_xml.h"
#include "core/io/file_bytes.h"
#include "core/io/zlib_inflate.h"
#include "core/util/base64.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

// The first read of the file; grown 4x until it holds all of the XML markup.
constexpr std::uint64_t kFirstReadBytes = 256 << 10;

using namespace vtk_xml;  // the tokenizer and its text helpers

// Decodes base64 that may be several padded streams back to back, with whitespace between
// 4-character groups: VTK encodes a compressed array's header and its blocks as separate
// streams, and line-wrapping writers put newlines in. Returns all the streams' bytes in order.
std::vector<std::uint8_t> decode_base64_streams(std::string_view text, const std::string& path,
                                                std::uint64_t base_offset) {
    std::vector<std::uint8_t> out(base64_max_decoded_size(text.size()));
    std::size_t written = 0, i = 0;
    while (i < text.size()) {
        if (is_space(text[i])) {
            ++i;
            continue;
        }
        // One stream: up to whitespace, or through the '=' padding that ends it.
        std::size_t j = i;
        while (j < text.size() && !is_space(text[j]) && text[j] != '=') ++j;
        while (j < text.size() && text[j] == '=') ++j;
        written +=
            base64_decode(text.substr(i, j - i), out.data() + written, path, base_offset + i);
        i = j;
    }
    out.resize(written);
    return out;
}

std::optional<SampleType> sample_type(const std::string& vtk_type) {
    static constexpr std::pair<const char*, SampleType> kTypes[] = {
        {"Int8", SampleType::Int8},       {"UInt8", SampleType::UInt8},
        {"Int16", SampleType::Int16},     {"UInt16", SampleType::UInt16},
        {"Int32", SampleType::Int32},     {"UInt32", SampleType::UInt32},
        {"Int64", SampleType::Int64},     {"UInt64", SampleType::UInt64},
        {"Float32", SampleType::Float32}, {"Float64", SampleType::Float64},
    };
    for (const auto& [name, type] : kTypes) {
        if (vtk_type == name) return type;
    }
    return std::nullopt;
}

using Extent = std::array<std::int64_t, 6>;  // x0 x1 y0 y1 z0 z1, inclusive

bool extent_empty(const Extent& e) { return e[1] < e[0] || e[3] < e[2] || e[5] < e[4]; }

std::uint64_t extent_points(const Extent& e) {
    if (extent_empty(e)) return 0;
    return std::uint64_t(e[1] - e[0] + 1) * std::uint64_t(e[3] - e[2] + 1) *
           std::uint64_t(e[5] - e[4] + 1);
}

std::string extent_text(const Extent& e) {
    std::string s;
    for (std::int64_t v : e) {
        if (!s.empty()) s += ' ';
        s += std::to_string(v);
    }
    return s;
}

struct ArrayInfo {
    std::string name;
    std::string type;  // as written: "Float32", ...
    std::uint64_t components = 1;
    std::string format;             // ascii, binary or appended
    std::optional<XmlAttr> offset;  // appended data: offset after the '_'
    std::optional<std::uint64_t> tuples;
    std::uint64_t tag_offset = 0;
    std::uint64_t content_begin = 0, content_end = 0;  // inline data, file offsets
};

struct Piece {
    Extent extent{};
    std::uint64_t offset = 0;                     // of the <Piece> tag
    std::optional<XmlAttr> active_vectors;        // PointData's Vectors="name"
    std::optional<XmlAttr> active_cell_vectors;   // CellData's Vectors="name"
    std::vector<ArrayInfo> arrays;                // point arrays, in file order
    std::vector<ArrayInfo> cell_arrays;           // cell arrays, in file order
    std::vector<ArrayInfo> coords;                // RectilinearGrid: x, y, z coordinates
    std::vector<ArrayInfo> points;                // StructuredGrid, UnstructuredGrid: <Points>
    std::vector<ArrayInfo> cells;                 // UnstructuredGrid: <Cells>
    std::uint64_t num_points = 0, num_cells = 0;  // UnstructuredGrid: NumberOfPoints, ...
};

enum class Grid { Image, Rectilinear, Structured, Unstructured };

// Which arrays of a piece: its point data, its cell data, or its points' coordinates.
enum class Attr { Point, Cell, Geometry };

enum class Compressor { None, Zlib, Other };

// Everything the markup says; rebuilt from scratch on each parse attempt.
struct Layout {
    bool big_endian = false;
    std::uint64_t header_bytes = 4;  // UInt32 header words unless header_type says UInt64
    Compressor compressor = Compressor::None;
    std::optional<XmlAttr> compressor_attr;
    bool image_seen = false;
    Grid grid = Grid::Image;
    std::optional<std::array<double, 9>> direction;  // a rotated image's Direction, row-major
    std::optional<XmlAttr> direction_attr;
    std::string dataset = "ImageData";  // the element below <VTKFile>
    std::uint64_t image_offset = 0;
    Extent whole{};
    Dims dims;
    Vec3 origin{0, 0, 0}, spacing{1, 1, 1};
    std::vector<Piece> pieces;
    std::vector<ArrayInfo> field_arrays;          // the dataset's FieldData (ParaView's TimeValue)
    std::optional<std::uint64_t> appended_start;  // file offset of the byte after '_'
    std::uint64_t appended_tag = 0;
    bool appended_base64 = false;
    std::vector<std::uint64_t> appended_offsets;  // of every appended DataArray
};

// An array's binary data (VTK header, then data or compressed blocks): decoded base64 held in
// memory, or appended raw bytes still in the file.
struct Payload {
    std::vector<std::uint8_t> decoded;  // base64: the decoded bytes
    bool in_file = false;
    std::uint64_t file_start = 0;  // raw: file offset of the header
    std::uint64_t size = 0;        // bytes available
    std::uint64_t text_start = 0;  // base64: file offset of the text
};

class VtiReader {
public:
    VtiReader(const std::string& path, const ReadOptions& options)
        : path_(path), options_(options), size_(file_size(path)) {}

    // The dataset as points and cells with the vectors on its points, not resampled.
    MeshField read_mesh_field() {
        MeshField out;
        as_mesh_ = &out;
        read();
        return out;
    }

    VectorField read() {
        if (size_ == 0) {
            throw Error(ErrorKind::Format, path_,
                        "empty file; expected VTK XML starting with '<?xml' or '<VTKFile'");
        }
        read_markup();
        choose_array();
        return load();
    }

    // The dataset's FieldData array TimeValue: its one value, or none. The markup is read only
    // up to the first <Piece> (VTK writes FieldData before it), unless the value is appended.
    std::optional<double> read_time_value() {
        if (size_ == 0) {
            throw Error(ErrorKind::Format, path_,
                        "empty file; expected VTK XML starting with '<?xml' or '<VTKFile'");
        }
        time_only_ = true;
        read_markup();
        const auto it = std::find_if(layout_.field_arrays.begin(), layout_.field_arrays.end(),
                                     [](const ArrayInfo& a) { return a.name == kTimeValueName; });
        if (it == layout_.field_arrays.end()) return std::nullopt;
        const ArrayInfo& a = *it;
        if (a.components != 1 || a.tuples.value_or(1) != 1) {
            fail(ErrorKind::Format, a.tag_offset,
                 std::string("FieldData array '") + kTimeValueName + "' holds " +
                     std::to_string(a.tuples.value_or(1)) + " tuples of " +
                     std::to_string(a.components) +
                     " components; ParaView writes the dataset's time as one value");
        }
        const double t = read_tuples<double>(a, 1, 1, "field value")[0];
        if (!std::isfinite(t)) {
            fail(ErrorKind::Format, a.tag_offset,
                 std::string("FieldData array '") + kTimeValueName + "' is not a finite time");
        }
        return t;
    }

private:
    // Reads the file's start until it holds all of the markup (everything, for inline data).
    void read_markup() {
        std::uint64_t want = kFirstReadBytes;
        for (;;) {
            const std::uint64_t n = std::min({want, size_, options_.memory_limit});
            head_ = read_file_range(path_, 0, n, options_.memory_limit);
            text_ = std::string_view(reinterpret_cast<const char*>(head_.data()), head_.size());
            layout_ = Layout{};
            try {
                parse(n == size_);
                break;
            } catch (const NeedMoreInput&) {
                if (n == options_.memory_limit) {
                    try {
                        check_memory_limit(path_, n + 1, options_.memory_limit);
                    } catch (const Error& e) {
                        throw Error(e.kind(), e.context(), "the XML markup alone " + e.message());
                    }
                }
                want = n > UINT64_MAX / 4 ? UINT64_MAX : n * 4;
            }
        }
        if (layout_.appended_start) {
            // The appended blob is read from the file where needed; drop what we hold of it.
            head_.resize(std::min<std::uint64_t>(head_.size(), *layout_.appended_start));
            head_.shrink_to_fit();
            text_ = std::string_view(reinterpret_cast<const char*>(head_.data()), head_.size());
        }
    }

    [[noreturn]] void fail(ErrorKind kind, std::uint64_t at, const std::string& message) const {
        throw Error(kind, at_byte(path_, at), message);
    }

    void parse(bool complete) {
        // Before any markup: optional UTF-8 byte order mark, whitespace, then '<'.
        std::size_t start = text_.substr(0, 3) == "\xef\xbb\xbf" ? 3 : 0;
        while (start < text_.size() && is_space(text_[start])) ++start;
        if (start == text_.size()) {
            if (!complete) throw NeedMoreInput{};
            fail(ErrorKind::Format, start, "file holds only whitespace; expected VTK XML");
        }
        if (text_[start] != '<') {
            fail(ErrorKind::Format, start,
                 "not a VTK XML file: expected '<?xml' or '<VTKFile', found '" +
                     shown(text_.substr(start, 16)) + "'");
        }
        XmlScanner xs(text_, complete, path_);
        xs.set_pos(start);
        struct Open {
            std::string name;
            std::uint64_t offset;
        };
        std::vector<Open> stack;
        bool root_seen = false;
        ArrayInfo* pending_content = nullptr;  // a point DataArray whose text comes next
        XmlTag t;
        for (;;) {
            if (!xs.next(&t)) {
                if (!root_seen) fail(ErrorKind::Format, size_, "no <VTKFile> element");
                fail(ErrorKind::Format, size_,
                     "file ends inside <" + stack.back().name + "> (opened at byte " +
                         std::to_string(stack.back().offset) + "); truncated?");
            }
            if (pending_content) {
                pending_content->content_begin = t.text_begin;
                pending_content->content_end = t.offset;
                pending_content = nullptr;
            }
            if (t.kind == XmlTag::Kind::End) {
                if (stack.empty() || stack.back().name != t.name) {
                    fail(ErrorKind::Format, t.offset,
                         "closing tag </" + t.name + "> does not match " +
                             (stack.empty() ? std::string("any open element")
                                            : "<" + stack.back().name + "> opened at byte " +
                                                  std::to_string(stack.back().offset)));
                }
                stack.pop_back();
                if (stack.empty()) break;  // </VTKFile>: anything after it is ignored
                continue;
            }
            if (stack.empty()) {
                if (root_seen) {
                    fail(ErrorKind::Format, t.offset, "second root element <" + t.name + ">");
                }
                if (t.name != "VTKFile") {
                    fail(ErrorKind::Format, t.offset,
                         "not a VTK XML file: the root element is <" + t.name +
                             ">, expected <VTKFile>");
                }
                root_seen = true;
                on_vtkfile(t);
            } else {
                // Where the tag sits: the names of its open ancestors below <VTKFile>.
                const auto under = [&](std::initializer_list<const char*> names) {
                    if (stack.size() != names.size() + 1) return false;
                    std::size_t i = 1;
                    for (const char* n : names) {
                        if (stack[i++].name != n) return false;
                    }
                    return true;
                };
                if (t.name == "DataArray") note_appended_offset(t);
                const char* ds = layout_.dataset.c_str();
                if (under({}) && t.name == layout_.dataset) {
                    on_image(t);
                } else if (under({}) && t.name == "AppendedData") {
                    if (on_appended(t, &xs, complete)) break;
                } else if (under({ds}) && t.name == "Piece") {
                    // Reading the time alone: FieldData came before the first piece; only an
                    // appended value needs the rest of the markup (where its data starts).
                    if (time_only_ && !appended_time_value()) return;
                    on_piece(t);
                } else if (under({ds, "Piece"}) && t.name == "PointData") {
                    if (const XmlAttr* v = t.find("Vectors")) {
                        layout_.pieces.back().active_vectors = *v;
                    }
                } else if (under({ds, "Piece"}) && t.name == "CellData") {
                    if (const XmlAttr* v = t.find("Vectors")) {
                        layout_.pieces.back().active_cell_vectors = *v;
                    }
                } else if (under({ds, "FieldData"}) && t.name == "DataArray") {
                    layout_.field_arrays.push_back(on_array(t));
                    if (t.kind == XmlTag::Kind::Start)
                        pending_content = &layout_.field_arrays.back();
                } else if ((under({ds, "Piece", "PointData"}) || under({ds, "Piece", "CellData"}) ||
                            (layout_.grid == Grid::Rectilinear &&
                             under({ds, "Piece", "Coordinates"})) ||
                            (mesh() && under({ds, "Piece", "Points"})) ||
                            (layout_.grid == Grid::Unstructured &&
                             under({ds, "Piece", "Cells"}))) &&
                           t.name == "DataArray") {
                    Piece& piece = layout_.pieces.back();
                    const std::string& section = stack.back().name;
                    std::vector<ArrayInfo>& arrays = section == "CellData"      ? piece.cell_arrays
                                                     : section == "Coordinates" ? piece.coords
                                                     : section == "Points"      ? piece.points
                                                     : section == "Cells"       ? piece.cells
                                                                                : piece.arrays;
                    arrays.push_back(on_array(t));
                    if (t.kind == XmlTag::Kind::Start) pending_content = &arrays.back();
                }
                // Anything else (FieldData, InformationKey, ...) is not needed.
            }
            if (t.kind == XmlTag::Kind::Start) stack.push_back({t.name, t.offset});
            if (stack.empty()) break;  // <VTKFile/>
        }
        if (!layout_.image_seen) {
            fail(ErrorKind::Format, 0, "no <" + layout_.dataset + "> element inside <VTKFile>");
        }
        if (layout_.pieces.empty()) {
            fail(ErrorKind::Format, layout_.image_offset,
                 "<" + layout_.dataset + "> holds no <Piece>");
        }
        std::sort(layout_.appended_offsets.begin(), layout_.appended_offsets.end());
    }

    void on_vtkfile(const XmlTag& t) {
        const XmlAttr* type = t.find("type");
        if (!type) {
            fail(ErrorKind::Format, t.offset,
                 "<VTKFile> has no type attribute; expected type=\"ImageData\"");
        }
        if (type->value == "RectilinearGrid") {
            layout_.grid = Grid::Rectilinear;
            layout_.dataset = "RectilinearGrid";
        } else if (type->value == "StructuredGrid") {
            layout_.grid = Grid::Structured;
            layout_.dataset = "StructuredGrid";
        } else if (type->value == "UnstructuredGrid") {
            layout_.grid = Grid::Unstructured;
            layout_.dataset = "UnstructuredGrid";
        } else if (type->value != "ImageData") {
            const std::string& v = type->value;
            // PImageData, PRectilinearGrid, PUnstructuredGrid, ... (not PolyData).
            const bool parallel = v.size() > 1 && v[0] == 'P' && v[1] >= 'A' && v[1] <= 'Z';
            fail(ErrorKind::Unsupported, type->offset,
                 "VTKFile type is '" + v +
                     "'; only ImageData (.vti), RectilinearGrid (.vtr), StructuredGrid (.vts) "
                     "and UnstructuredGrid (.vtu) files are supported" +
                     (parallel ? " (this is a parallel summary such as a .pvti: load one of its "
                                 "piece files, or merge the pieces in ParaView and save as .vti)"
                               : "; resample it onto an image in ParaView (Filters > Resample To "
                                 "Image) and save that as .vti"));
        }
        if (const XmlAttr* order = t.find("byte_order")) {
            if (order->value == "BigEndian") {
                layout_.big_endian = true;
            } else if (order->value != "LittleEndian") {
                fail(ErrorKind::Format, order->offset,
                     "byte_order '" + order->value + "'; expected LittleEndian or BigEndian");
            }
        }
        // Without header_type, as in VTK before file version 1.0: UInt32.
        if (const XmlAttr* h = t.find("header_type")) {
            if (h->value == "UInt64") {
                layout_.header_bytes = 8;
            } else if (h->value != "UInt32") {
                fail(ErrorKind::Format, h->offset,
                     "header_type '" + h->value + "'; expected UInt32 or UInt64");
            }
        }
        // Refused only when a binary array is loaded: ascii data does not use it.
        if (const XmlAttr* c = t.find("compressor"); c && !c->value.empty()) {
            layout_.compressor_attr = *c;
            layout_.compressor =
                c->value == "vtkZLibDataCompressor" ? Compressor::Zlib : Compressor::Other;
        }
    }

    std::vector<double> numbers(const XmlAttr& a, std::size_t count) const {
        const std::vector<std::string_view> words = split_words(a.value);
        if (words.size() != count) {
            fail(ErrorKind::Format, a.offset,
                 a.name + "=\"" + shown(a.value, 64) + "\" needs " + std::to_string(count) +
                     " numbers, found " + std::to_string(words.size()));
        }
        std::vector<double> out(count);
        for (std::size_t i = 0; i < count; ++i) {
            if (!parse_double(words[i], &out[i]) || !std::isfinite(out[i])) {
                fail(ErrorKind::Format, a.offset,
                     a.name + ": '" + shown(words[i]) + "' is not a finite number");
            }
        }
        return out;
    }

    Extent extent(const XmlTag& t, const char* name) const {
        const XmlAttr* a = t.find(name);
        if (!a) {
            fail(ErrorKind::Format, t.offset,
                 "<" + t.name + "> has no " + name + " attribute (six integers x0 x1 y0 y1 z0 z1)");
        }
        const std::vector<std::string_view> words = split_words(a->value);
        Extent e{};
        if (words.size() != 6) {
            fail(ErrorKind::Format, a->offset,
                 std::string(name) + "=\"" + shown(a->value, 64) +
                     "\" needs six integers (x0 x1 y0 y1 z0 z1), found " +
                     std::to_string(words.size()) + " values");
        }
        for (int i = 0; i < 6; ++i) {
            std::int32_t v;  // VTK extents are ints
            if (!parse_integer(words[i], &v)) {
                fail(ErrorKind::Format, a->offset,
                     std::string(name) + ": '" + shown(words[i]) + "' is not a 32-bit integer");
            }
            e[i] = v;
        }
        return e;
    }

    void on_image(const XmlTag& t) {
        if (layout_.image_seen) {
            fail(ErrorKind::Format, t.offset, "second <" + layout_.dataset + "> element");
        }
        layout_.image_seen = true;
        layout_.image_offset = t.offset;
        if (layout_.grid == Grid::Unstructured) return;  // its pieces count points and cells
        layout_.whole = extent(t, "WholeExtent");
        const XmlAttr& we = *t.find("WholeExtent");
        int d[3];
        for (int a = 0; a < 3; ++a) {
            const std::int64_t lo = layout_.whole[2 * a], hi = layout_.whole[2 * a + 1];
            if (hi < lo) {
                fail(ErrorKind::Format, we.offset,
                     "WholeExtent \"" + extent_text(layout_.whole) + "\": axis " +
                         std::to_string(a) + " runs from " + std::to_string(lo) + " to " +
                         std::to_string(hi) +
                         "; the upper bound must not be below the lower (empty image)");
            }
            if (hi - lo + 1 > std::numeric_limits<int>::max()) {
                fail(ErrorKind::LimitExceeded, we.offset,
                     "WholeExtent axis " + std::to_string(a) + " spans more than 2^31 points");
            }
            d[a] = static_cast<int>(hi - lo + 1);
        }
        layout_.dims = {d[0], d[1], d[2]};
        // The field we would allocate, refused before anything else is read.
        limited(at_byte(path_, we.offset),
                "WholeExtent \"" + extent_text(layout_.whole) + "\" (" + std::to_string(d[0]) +
                    " x " + std::to_string(d[1]) + " x " + std::to_string(d[2]) + " points)",
                {std::uint64_t(d[0]), std::uint64_t(d[1]), std::uint64_t(d[2]), 3, sizeof(float)});

        Vec3 origin{0, 0, 0};
        if (const XmlAttr* o = t.find("Origin")) {
            const std::vector<double> v = numbers(*o, 3);
            origin = {v[0], v[1], v[2]};
        }
        if (const XmlAttr* s = t.find("Spacing")) {
            const std::vector<double> v = numbers(*s, 3);
            for (int a = 0; a < 3; ++a) {
                if (v[a] < 0) {
                    fail(ErrorKind::Unsupported, s->offset,
                         "Spacing \"" + s->value + "\": axis " + std::to_string(a) +
                             " is negative; flipped axes are not supported");
                }
                if (v[a] == 0) {
                    fail(ErrorKind::Format, s->offset,
                         "Spacing \"" + s->value + "\": axis " + std::to_string(a) +
                             " is zero; spacing must be positive");
                }
                layout_.spacing[a] = v[a];
            }
        }
        if (const XmlAttr* dir = t.find("Direction")) {
            // VTK 9 writes the identity even for plain images; another (row-major) matrix
            // rotates the grid, which load() resamples onto an axis-aligned one.
            const std::vector<double> m = numbers(*dir, 9);
            for (int i = 0; i < 9; ++i) {
                if (std::abs(m[i] - (i % 4 == 0 ? 1.0 : 0.0)) > 1e-6) {
                    layout_.direction.emplace();
                    std::copy(m.begin(), m.end(), layout_.direction->begin());
                    layout_.direction_attr = *dir;
                    break;
                }
            }
        }
        // VTK places point (i, j, k) of the extent at origin + Direction (i, j, k) * spacing.
        Vec3 start;
        for (int a = 0; a < 3; ++a) {
            start[a] = static_cast<double>(layout_.whole[2 * a]) * layout_.spacing[a];
        }
        for (int a = 0; a < 3; ++a) {
            layout_.origin[a] = origin[a];
            for (int b = 0; b < 3; ++b) {
                const double d = layout_.direction ? (*layout_.direction)[3 * a + b] : a == b;
                layout_.origin[a] += d * start[b];
            }
        }
    }

    void on_piece(const XmlTag& t) {
        Piece p;
        p.offset = t.offset;
        if (layout_.grid == Grid::Unstructured) {
            p.num_points = count_attr(t, "NumberOfPoints");
            p.num_cells = count_attr(t, "NumberOfCells");
            total_points_ += p.num_points;
            total_cells_ += p.num_cells;
            // The mesh and its 3 floats per point, refused before anything is read: 3 doubles
            // and 3 floats per point, at least 8 + 8 + 1 bytes per cell.
            limited(at_byte(path_, t.offset),
                    "NumberOfPoints " + std::to_string(total_points_) + " over the pieces",
                    {total_points_, 36});
            limited(at_byte(path_, t.offset),
                    "NumberOfCells " + std::to_string(total_cells_) + " over the pieces",
                    {total_cells_, 17});
            layout_.pieces.push_back(std::move(p));
            return;
        }
        p.extent = extent(t, "Extent");
        // An empty extent is how VTK writes a piece with no points; it contributes nothing.
        if (!extent_empty(p.extent)) {
            for (int i = 0; i < 6; i += 2) {
                if (p.extent[i] < layout_.whole[i] || p.extent[i + 1] > layout_.whole[i + 1]) {
                    fail(ErrorKind::Format, t.find("Extent")->offset,
                         "Piece Extent \"" + extent_text(p.extent) +
                             "\" reaches outside the WholeExtent \"" + extent_text(layout_.whole) +
                             "\"");
                }
            }
        }
        layout_.pieces.push_back(std::move(p));
    }

    std::uint64_t count_attr(const XmlTag& t, const char* name) const {
        const XmlAttr* a = t.find(name);
        if (!a) {
            fail(ErrorKind::Format, t.offset,
                 "<Piece> of an UnstructuredGrid has no " + std::string(name) + " attribute");
        }
        std::uint64_t n;
        if (!parse_integer(a->value, &n)) {
            fail(ErrorKind::Format, a->offset,
                 std::string(name) + " \"" + shown(a->value) + "\" is not a non-negative integer");
        }
        return n;
    }

    bool mesh() const {
        return layout_.grid == Grid::Structured || layout_.grid == Grid::Unstructured;
    }

    bool has_points(const Piece& p) const {
        return layout_.grid == Grid::Unstructured ? p.num_points > 0 : !extent_empty(p.extent);
    }

    // The tuples of a piece's point, cell or coordinate arrays.
    std::uint64_t tuples_of(const Piece& p, Attr attr) const {
        if (layout_.grid == Grid::Unstructured) {
            return attr == Attr::Cell ? p.num_cells : p.num_points;
        }
        return extent_points(attr == Attr::Cell ? cells_of(p.extent) : p.extent);
    }

    ArrayInfo on_array(const XmlTag& t) const {
        ArrayInfo a;
        a.tag_offset = t.offset;
        if (const XmlAttr* v = t.find("Name")) a.name = v->value;
        if (const XmlAttr* v = t.find("type")) a.type = v->value;
        if (const XmlAttr* v = t.find("format")) a.format = v->value;
        if (const XmlAttr* v = t.find("offset")) a.offset = *v;
        if (const XmlAttr* v = t.find("NumberOfComponents")) {
            if (!parse_integer(v->value, &a.components) || a.components == 0) {
                fail(ErrorKind::Format, v->offset,
                     "NumberOfComponents \"" + shown(v->value) + "\" of array '" + a.name +
                         "' is not a positive integer");
            }
        }
        if (const XmlAttr* v = t.find("NumberOfTuples")) {
            std::uint64_t n;
            if (!parse_integer(v->value, &n)) {
                fail(ErrorKind::Format, v->offset,
                     "NumberOfTuples \"" + shown(v->value) + "\" of array '" + a.name +
                         "' is not a non-negative integer");
            }
            a.tuples = n;
        }
        return a;
    }

    // Every appended array's offset, so that base64 text can be cut where the next one starts.
    void note_appended_offset(const XmlTag& t) {
        const XmlAttr* f = t.find("format");
        const XmlAttr* o = t.find("offset");
        std::uint64_t v;
        if (f && o && f->value == "appended" && parse_integer(o->value, &v)) {
            layout_.appended_offsets.push_back(v);
        }
    }

    // Returns true when the markup is done: the '_' that starts the appended data was found.
    bool on_appended(const XmlTag& t, XmlScanner* xs, bool complete) {
        if (layout_.appended_start) fail(ErrorKind::Format, t.offset, "second <AppendedData>");
        layout_.appended_tag = t.offset;
        // As in VTK, anything but encoding="base64" is raw.
        if (const XmlAttr* e = t.find("encoding")) {
            if (e->value == "base64") {
                layout_.appended_base64 = true;
            } else if (e->value != "raw") {
                fail(ErrorKind::Format, e->offset,
                     "AppendedData encoding '" + e->value + "'; expected raw or base64");
            }
        }
        if (t.kind == XmlTag::Kind::Empty) return false;
        if (!xs->skip_space_to_end()) {
            if (!complete) throw NeedMoreInput{};
            fail(ErrorKind::Format, size_,
                 "file ends before the '_' that starts the appended data");
        }
        const std::uint64_t at = xs->pos();
        if (text_[at] != '_') {
            fail(ErrorKind::Format, at,
                 "expected '_' to start the appended data, found '" + shown(text_.substr(at, 1)) +
                     "'");
        }
        layout_.appended_start = at + 1;
        return true;
    }

    // checked_product, with the message saying what was being sized.
    std::uint64_t limited(const std::string& context, const std::string& what,
                          std::initializer_list<std::uint64_t> factors) const {
        try {
            return checked_product(context, options_.memory_limit, factors);
        } catch (const Error& e) {
            throw Error(e.kind(), e.context(), what + ": " + e.message());
        }
    }

    // Refuses `working` bytes on top of what is held for the whole read.
    void budget(const std::string& context, const std::string& what, std::uint64_t working) const {
        const std::uint64_t held = head_.size() + assembly_bytes_;
        const std::uint64_t total = working > UINT64_MAX - held ? UINT64_MAX : held + working;
        try {
            check_memory_limit(context, total, options_.memory_limit);
        } catch (const Error& e) {
            throw Error(e.kind(), e.context(), what + ": " + e.message());
        }
    }

    static std::string describe(const ArrayInfo& a) {
        return "'" + a.name + "' (" + std::to_string(a.components) +
               (a.components == 1 ? " component, " : " components, ") +
               (a.type.empty() ? std::string("no type") : a.type) + ")";
    }

    static std::string list_of(const std::vector<ArrayInfo>& arrays, const char* where) {
        std::string vectors, others;
        for (const ArrayInfo& a : arrays) {
            std::string& list = a.components == 3 ? vectors : others;
            if (!list.empty()) list += ", ";
            list += describe(a);
        }
        return std::string("3-component ") + where +
               " arrays: " + (vectors.empty() ? "none" : vectors) +
               (others.empty() ? "" : std::string("; other ") + where + " arrays: " + others);
    }

    std::string list_arrays(const Piece& p) const {
        return list_of(p.arrays, "point") +
               (p.cell_arrays.empty() ? "" : "; " + list_of(p.cell_arrays, "cell"));
    }

    static const ArrayInfo* find_array(const Piece& p, const std::string& name, bool cell) {
        for (const ArrayInfo& a : cell ? p.cell_arrays : p.arrays) {
            if (a.name == name) return &a;
        }
        return nullptr;
    }

    static bool is_marker(const ArrayInfo& a) {
        return a.name == kValidPointMaskName || a.name == kGhostArrayName;
    }

    const Piece& first_piece_with_points() const {
        const auto with_points = std::find_if(layout_.pieces.begin(), layout_.pieces.end(),
                                              [this](const Piece& p) { return has_points(p); });
        return with_points != layout_.pieces.end() ? *with_points : layout_.pieces.front();
    }

    // The array to load, from the first piece with points (VTK writes the same arrays in every
    // piece): the one named, else the active point vectors, the active cell vectors, the first
    // 3-component point array, cell array, then the first 2-component point or cell array.
    // Point data wins over cell data of the same name.
    void choose_array() {
        const Piece& p = first_piece_with_points();
        if (!options_.array_name.empty()) {
            chosen_ = options_.array_name;
            if (find_array(p, chosen_, false)) return;
            if (find_array(p, chosen_, true)) {
                chosen_cell_ = true;
                return;
            }
            throw Error(
                ErrorKind::InvalidArgument, path_,
                "no point or cell array named '" + options_.array_name + "'; " + list_arrays(p));
        }
        for (bool cell : {false, true}) {
            const std::optional<XmlAttr>& active = cell ? p.active_cell_vectors : p.active_vectors;
            if (!active) continue;
            if (!find_array(p, active->value, cell)) {
                fail(ErrorKind::Format, active->offset,
                     std::string(cell ? "CellData" : "PointData") + " Vectors=\"" + active->value +
                         "\" names no array of the piece; " + list_arrays(p));
            }
            chosen_ = active->value;
            chosen_cell_ = cell;
            return;
        }
        for (std::uint64_t components : {3, 2}) {
            for (bool cell : {false, true}) {
                for (const ArrayInfo& a : cell ? p.cell_arrays : p.arrays) {
                    if (a.components != components || is_marker(a)) continue;
                    chosen_ = a.name;
                    chosen_cell_ = cell;
                    return;
                }
            }
        }
        fail(ErrorKind::Format, p.offset,
             "no 3- or 2-component point or cell array to load as vectors; " + list_arrays(p) +
                 " (a vector field needs one; --array NAME picks one by name)");
    }

    // Whole-grid values of one array (points, cells, or the points' coordinates), `components`
    // per tuple, assembled from the pieces.
    template <typename Out = float>
    std::vector<Out> load_array(const std::string& name, Attr attr, std::uint64_t components) {
        const bool cell = attr == Attr::Cell;
        std::vector<const Piece*> pieces;
        for (const Piece& p : layout_.pieces) {
            if (has_points(p)) pieces.push_back(&p);
        }
        const std::string image = at_byte(path_, layout_.image_offset);
        if (layout_.grid == Grid::Unstructured) {
            if (pieces.size() == 1) return read_piece<Out>(*pieces[0], name, attr, components);
            // Pieces are concatenated: their points (and cells) are numbered one after another.
            const std::uint64_t tuples = cell ? total_cells_ : total_points_;
            const std::uint64_t bytes =
                limited(image, "assembling the pieces", {tuples, components * sizeof(Out)});
            budget(image, "assembling the pieces", bytes);
            assembly_bytes_ += bytes;
            std::vector<Out> data;
            data.reserve(components * tuples);
            for (const Piece* p : pieces) {
                const std::vector<Out> v = read_piece<Out>(*p, name, attr, components);
                data.insert(data.end(), v.begin(), v.end());
            }
            assembly_bytes_ -= bytes;
            return data;
        }
        const Dims grid = cell ? cell_dims(layout_.dims) : layout_.dims;
        const std::uint64_t tuples = grid.count();
        if (!mesh()) {
            if (const std::string problem =
                    grid_geometry_problem(layout_.dims, layout_.origin, layout_.spacing);
                !problem.empty()) {
                throw Error(ErrorKind::Format, image, "Origin and Spacing: " + problem);
            }
        }
        if (pieces.size() == 1 && pieces[0]->extent == layout_.whole) {
            return read_piece<Out>(*pieces[0], name, attr, components);
        }
        // Pieces share their boundary points, so coverage is tracked per tuple.
        const std::uint64_t bytes =
            limited(image, "assembling the pieces", {tuples, components * sizeof(Out) + 1});
        budget(image, "assembling the pieces", bytes);
        assembly_bytes_ += bytes;
        std::vector<Out> data(components * tuples);
        std::vector<std::uint8_t> covered(tuples);
        const std::int64_t nx = grid.x, ny = grid.y;
        for (const Piece* p : pieces) {
            const std::vector<Out> values = read_piece<Out>(*p, name, attr, components);
            const Extent e = cell ? cells_of(p->extent) : p->extent;
            const std::size_t row = static_cast<std::size_t>(e[1] - e[0] + 1);
            std::size_t src = 0;
            for (std::int64_t k = e[4]; k <= e[5]; ++k) {
                for (std::int64_t j = e[2]; j <= e[3]; ++j) {
                    const std::size_t dst = static_cast<std::size_t>(
                        ((k - layout_.whole[4]) * ny + (j - layout_.whole[2])) * nx +
                        (e[0] - layout_.whole[0]));
                    std::memcpy(&data[components * dst], &values[components * src],
                                components * row * sizeof(Out));
                    std::memset(&covered[dst], 1, row);
                    src += row;
                }
            }
        }
        const auto gap = std::find(covered.begin(), covered.end(), 0);
        if (gap != covered.end()) {
            const std::uint64_t n = static_cast<std::uint64_t>(gap - covered.begin());
            const std::uint64_t i = n % nx, j = n / nx % ny, k = n / nx / ny;
            fail(ErrorKind::Format, layout_.image_offset,
                 "the pieces do not cover the WholeExtent \"" + extent_text(layout_.whole) +
                     "\": " + (cell ? "cell (" : "point (") +
                     std::to_string(layout_.whole[0] + std::int64_t(i)) + ", " +
                     std::to_string(layout_.whole[2] + std::int64_t(j)) + ", " +
                     std::to_string(layout_.whole[4] + std::int64_t(k)) + ") lies in no piece");
        }
        assembly_bytes_ -= bytes;
        return data;
    }

    // The cells of a piece's point extent, in the whole extent's cell numbering: one fewer per
    // axis, one layer along an axis that is flat in the whole image.
    Extent cells_of(const Extent& e) const {
        Extent c = e;
        for (int a = 0; a < 3; ++a) {
            if (layout_.whole[2 * a + 1] > layout_.whole[2 * a]) c[2 * a + 1] = e[2 * a + 1] - 1;
        }
        return c;
    }

    // A 1-component marker array (mask or ghosts) of the points or cells, if the file has it.
    std::optional<std::vector<float>> load_marker(const char* name, bool cell) {
        const ArrayInfo* a = find_array(first_piece_with_points(), name, cell);
        if (!a) return std::nullopt;
        if (a->components != 1) {
            fail(ErrorKind::Format, a->tag_offset,
                 std::string(cell ? "cell" : "point") + " array '" + name + "' has " +
                     std::to_string(a->components) + " components; VTK writes it with 1");
        }
        return load_array(name, cell ? Attr::Cell : Attr::Point, 1);
    }

    VectorField load() {
        if (layout_.grid == Grid::Rectilinear || layout_.grid == Grid::Structured) {
            check_field_dims(path_, layout_.dims);  // the resampling checks the box
        } else if (layout_.grid == Grid::Image) {
            check_field_grid(path_, layout_.dims, layout_.origin, layout_.spacing);
        }
        const Piece& first = first_piece_with_points();
        const ArrayInfo& info = *find_array(first, chosen_, chosen_cell_);
        const std::uint64_t components = info.components;
        check_components(info, chosen_cell_);
        const std::uint64_t points = layout_.dims.count();
        std::vector<std::string> notes;
        std::vector<float> values =
            load_array(chosen_, chosen_cell_ ? Attr::Cell : Attr::Point, components);
        if (components != 3) {
            budget(at_byte(path_, info.tag_offset), "array '" + chosen_ + "'",
                   3 * values.size() / components * sizeof(float));
            values = to_three_components(std::move(values), components);
            notes.push_back("array '" + chosen_ + "' has 2 components, read as (u, v, 0)");
        }
        // What is held from here on counts against the limit as the markers are read.
        assembly_bytes_ = values.size() * sizeof(float);
        std::vector<std::uint8_t> cell_valid;
        if (auto ghosts = load_marker(kGhostArrayName, true)) {
            cell_valid = valid_from_ghosts(*ghosts, kHiddenCell);
            assembly_bytes_ += cell_valid.size();
            // A piece's ghost layer is another piece's cells: merged, they count once.
            if (as_mesh_)
                as_mesh_->cell_valid = valid_from_ghosts(*ghosts, kHiddenCell | kDuplicateCell);
        }
        if (as_mesh_ && chosen_cell_) {
            budget(at_byte(path_, info.tag_offset), "cell data kept for merging",
                   values.size() * sizeof(float));
            as_mesh_->cell_values = values;
            assembly_bytes_ += values.size() * sizeof(float);
        }
        if (mesh()) return load_mesh(std::move(values), std::move(cell_valid), info, notes);
        if (chosen_cell_) {
            const std::string here = at_byte(path_, info.tag_offset);
            limited(here, "cell data onto points", {points, 3, sizeof(float)});
            budget(here, "cell data onto points", points * 3 * sizeof(float));
            values = cell_to_point(values, layout_.dims, cell_valid);
            assembly_bytes_ = values.size() * sizeof(float);
            notes.push_back("cell array '" + chosen_ +
                            "' averaged onto the points (as ParaView's CellDatatoPointData)" +
                            (cell_valid.empty() ? "" : ", leaving out hidden cells"));
        } else if (!cell_valid.empty()) {
            const std::uint64_t n =
                mask_points(&values, points_of_valid_cells(cell_valid, layout_.dims));
            notes.push_back(masked_note("cell array vtkGhostType (hidden cells)", n, points));
        }
        mask_marked_points(
            &values, points, [&](const char* name) { return load_marker(name, false); }, &notes);
        if (as_mesh_) {
            // A piece of a parallel or multiblock file: its points and hexahedra (or quads).
            std::vector<double> pts;
            const Dims d = layout_.dims;
            limited(at_byte(path_, layout_.image_offset), "the piece's points",
                    {d.count(), 3 * sizeof(double) + 72});
            pts.reserve(3 * d.count());
            AxisCoordinates coords;
            if (layout_.grid == Grid::Rectilinear) coords = read_coordinates();
            for (int k = 0; k < d.z; ++k)
                for (int j = 0; j < d.y; ++j)
                    for (int i = 0; i < d.x; ++i) {
                        if (layout_.grid == Grid::Rectilinear) {
                            pts.insert(pts.end(), {coords[0][i], coords[1][j], coords[2][k]});
                            continue;
                        }
                        const double step[3] = {i * layout_.spacing.x, j * layout_.spacing.y,
                                                k * layout_.spacing.z};
                        for (int a = 0; a < 3; ++a) {
                            double p = layout_.origin[a];
                            for (int b = 0; b < 3; ++b) {
                                p += (layout_.direction ? (*layout_.direction)[3 * a + b]
                                                        : double(a == b)) *
                                     step[b];
                            }
                            pts.push_back(p);
                        }
                    }
            as_mesh_->mesh = structured_mesh(d, std::move(pts));
            as_mesh_->values = std::move(values);
            as_mesh_->notes = std::move(notes);
            return {};
        }
        if (layout_.grid == Grid::Rectilinear) {
            const AxisCoordinates coords = read_coordinates();
            assembly_bytes_ = 0;
            VectorField field =
                resample_rectilinear(coords, std::move(values), options_.memory_limit,
                                     at_byte(path_, layout_.image_offset), options_.resample);
            for (std::string& n : notes) field.add_note(std::move(n));
            return field;
        }
        if (layout_.direction) {
            // Axis b of the grid is column b of the Direction, times its spacing.
            std::array<Vec3, 3> axes;
            for (int b = 0; b < 3; ++b) {
                for (int a = 0; a < 3; ++a) {
                    axes[b][a] = (*layout_.direction)[3 * a + b] * layout_.spacing[b];
                }
            }
            assembly_bytes_ = 0;
            VectorField field = resample_oriented(
                layout_.dims, layout_.origin, axes, std::move(values), options_.memory_limit,
                at_byte(path_, layout_.direction_attr->offset), options_.resample);
            for (std::string& n : notes) field.add_note(std::move(n));
            return field;
        }
        VectorField field(layout_.dims, layout_.origin, layout_.spacing, std::move(values));
        for (std::string& n : notes) field.add_note(std::move(n));
        return field;
    }

    // A StructuredGrid or UnstructuredGrid: its cells, the chosen vectors on its points (cell
    // data averaged onto them), masked points NaN, then resampled onto a uniform grid.
    VectorField load_mesh(std::vector<float> values, const std::vector<std::uint8_t>& cell_valid,
                          const ArrayInfo& info, std::vector<std::string> notes) {
        const std::string here = at_byte(path_, layout_.image_offset);
        Mesh m = read_mesh();
        check_mesh(m, here);
        if (!cell_valid.empty()) {
            // Hidden cells take no part, as if the file did not have them.
            for (std::size_t c = 0; c < m.types.size() && c < cell_valid.size(); ++c) {
                if (!cell_valid[c]) m.types[c] = kVtkEmptyCell;
            }
        }
        assembly_bytes_ += m.bytes();
        const std::uint64_t points = m.num_points();
        if (chosen_cell_) {
            const std::string at = at_byte(path_, info.tag_offset);
            limited(at, "cell data onto points", {points, 3, sizeof(double) + sizeof(float)});
            budget(at, "cell data onto points", points * 3 * (sizeof(double) + sizeof(float)));
            values = mesh_cell_to_point(m, values, {});
            notes.push_back("cell array '" + chosen_ +
                            "' averaged onto the points (as ParaView's CellDatatoPointData)" +
                            (cell_valid.empty() ? "" : ", leaving out hidden cells"));
        }
        mask_marked_points(
            &values, points, [&](const char* name) { return load_marker(name, false); }, &notes);
        assembly_bytes_ = 0;
        if (as_mesh_) {
            as_mesh_->mesh = std::move(m);
            as_mesh_->values = std::move(values);
            as_mesh_->notes = std::move(notes);
            return {};
        }
        VectorField field = resample_mesh(
            m, values, layout_.grid == Grid::Unstructured ? "unstructured grid" : "structured grid",
            options_.resample, options_.memory_limit, here);
        for (std::string& n : notes) field.add_note(std::move(n));
        return field;
    }

    // Points of every piece, as doubles (3 per point).
    std::vector<double> read_points() {
        for (const Piece& p : layout_.pieces) {
            if (!has_points(p) || p.points.empty()) continue;
            if (p.points[0].components != 3) {
                fail(ErrorKind::Format, p.points[0].tag_offset,
                     "the <Points> array '" + p.points[0].name + "' has " +
                         std::to_string(p.points[0].components) +
                         " components; points have 3 (x, y, z)");
            }
        }
        return load_array<double>("", Attr::Geometry, 3);
    }

    Mesh read_mesh() {
        if (layout_.grid == Grid::Structured) {
            return structured_mesh(layout_.dims, read_points());
        }
        Mesh m;
        m.points = read_points();
        std::uint64_t base = 0;
        for (const Piece& p : layout_.pieces) {
            if (!has_points(p)) continue;
            const auto cell_array = [&](const char* name) -> const ArrayInfo& {
                for (const ArrayInfo& a : p.cells) {
                    if (a.name == name) return a;
                }
                fail(ErrorKind::Format, p.offset,
                     piece_name(p) + " has no <Cells> array '" + name +
                         "'; an UnstructuredGrid needs connectivity, offsets and types");
            };
            const ArrayInfo& offsets_info = cell_array("offsets");
            const ArrayInfo& types_info = cell_array("types");
            const ArrayInfo& conn_info = cell_array("connectivity");
            const std::vector<double> offsets =
                read_tuples<double>(offsets_info, p.num_cells, 1, "cell");
            const std::vector<double> types =
                read_tuples<double>(types_info, p.num_cells, 1, "cell");
            // VTK's offsets are where each cell ends; the last is the connectivity's length.
            double prev = 0;
            for (std::size_t c = 0; c < offsets.size(); ++c) {
                const double o = offsets[c];
                if (!(o >= prev) || o != std::floor(o) || o > 9e15) {
                    fail(ErrorKind::Format, offsets_info.tag_offset,
                         "cell offsets must be integers that never decrease; entry " +
                             std::to_string(c) + " is " + std::to_string(o) + " after " +
                             std::to_string(prev));
                }
                prev = o;
            }
            const std::uint64_t n_conn = offsets.empty() ? 0 : std::uint64_t(offsets.back());
            budget(at_byte(path_, conn_info.tag_offset), "cell connectivity",
                   checked_product(at_byte(path_, conn_info.tag_offset), UINT64_MAX,
                                   {n_conn, 2 * sizeof(double)}));
            const std::vector<double> conn = read_tuples<double>(conn_info, n_conn, 1, "point id");
            const std::int64_t start = m.offsets.back();
            for (std::size_t c = 0; c < offsets.size(); ++c) {
                m.offsets.push_back(start + std::int64_t(offsets[c]));
                const double t = types[c];
                if (!(t >= 0 && t <= 255) || t != std::floor(t)) {
                    fail(ErrorKind::Format, types_info.tag_offset,
                         "cell " + std::to_string(c) + " of " + piece_name(p) + " has type " +
                             std::to_string(t) + "; VTK cell types are integers 0 to 255");
                }
                m.types.push_back(std::uint8_t(t));
            }
            m.connectivity.reserve(m.connectivity.size() + conn.size());
            for (std::size_t i = 0; i < conn.size(); ++i) {
                const double id = conn[i];
                if (!(id >= 0 && id < double(p.num_points)) || id != std::floor(id)) {
                    fail(ErrorKind::Format, conn_info.tag_offset,
                         "connectivity entry " + std::to_string(i) + " of " + piece_name(p) +
                             " is " + std::to_string(id) + "; the piece has " +
                             std::to_string(p.num_points) + " points");
                }
                m.connectivity.push_back(std::int64_t(base) + std::int64_t(id));
            }
            base += p.num_points;
        }
        return m;
    }

    // A RectilinearGrid's coordinates, from every piece's <Coordinates> (x, y, z arrays in
    // that order, one value per point along the axis). Read as float, as the samples are.
    AxisCoordinates read_coordinates() {
        AxisCoordinates coords;
        std::vector<std::uint8_t> seen[3];
        for (int a = 0; a < 3; ++a) {
            coords[a].assign(layout_.dims[a], 0.0);
            seen[a].assign(layout_.dims[a], 0);
        }
        for (const Piece& p : layout_.pieces) {
            if (extent_empty(p.extent)) continue;
            if (p.coords.size() != 3) {
                fail(ErrorKind::Format, p.offset,
                     "the piece with Extent \"" + extent_text(p.extent) + "\" has " +
                         std::to_string(p.coords.size()) +
                         " arrays in <Coordinates>; a RectilinearGrid needs 3 (x, y, z)");
            }
            for (int a = 0; a < 3; ++a) {
                const ArrayInfo& info = p.coords[a];
                if (info.components != 1) {
                    fail(ErrorKind::Format, info.tag_offset,
                         "coordinate array '" + info.name + "' has " +
                             std::to_string(info.components) + " components; expected 1");
                }
                const std::int64_t lo = p.extent[2 * a], hi = p.extent[2 * a + 1];
                const std::vector<float> v =
                    read_tuples<float>(info, std::uint64_t(hi - lo + 1), 1, "coordinate");
                for (std::int64_t i = lo; i <= hi; ++i) {
                    const std::size_t at = static_cast<std::size_t>(i - layout_.whole[2 * a]);
                    coords[a][at] = v[static_cast<std::size_t>(i - lo)];
                    seen[a][at] = 1;
                }
            }
        }
        for (int a = 0; a < 3; ++a) {
            if (std::find(seen[a].begin(), seen[a].end(), 0) != seen[a].end()) {
                fail(ErrorKind::Format, layout_.image_offset,
                     std::string("the pieces' coordinates do not cover every point along ") +
                         "xyz"[a]);
            }
        }
        return coords;
    }

    // Vectors have 3 components, or 2 read as (u, v, 0).
    void check_components(const ArrayInfo& a, bool cell) const {
        if (a.components == 3 || a.components == 2) return;
        const std::string label = std::string(cell ? "cell" : "point") + " array '" + a.name + "'";
        std::string hint = "; a vector field needs 3 components (or 2, read as (u, v, 0))";
        if (a.components == 1) hint += ": this is a scalar array";
        if (a.components == 4) {
            hint +=
                ": 4 components may be a colour or a vector with a magnitude; make a "
                "3-component array (ParaView: Calculator, or Extract Component) and save it";
        }
        fail(ErrorKind::Format, a.tag_offset,
             "array '" + a.name + "' has " + std::to_string(a.components) +
                 (a.components == 1 ? " component" : " components") + hint + " (" + label +
                 "; --array NAME picks another)");
    }

    std::string piece_name(const Piece& p) const {
        return layout_.grid == Grid::Unstructured
                   ? "the piece at byte " + std::to_string(p.offset)
                   : "the piece with Extent \"" + extent_text(p.extent) + "\"";
    }

    template <typename Out>
    std::vector<Out> read_piece(const Piece& p, const std::string& name, Attr attr,
                                std::uint64_t components) {
        const bool cell = attr == Attr::Cell;
        const ArrayInfo* found = attr == Attr::Geometry
                                     ? (p.points.empty() ? nullptr : &p.points[0])
                                     : find_array(p, name, cell);
        const char* kind = cell ? "cell" : "point";
        if (!found && attr == Attr::Geometry) {
            fail(ErrorKind::Format, p.offset,
                 piece_name(p) + " has no <Points> array; a " + layout_.dataset +
                     " needs one (3 coordinates per point)");
        }
        if (!found) {
            fail(ErrorKind::Format, p.offset,
                 piece_name(p) + " has no " + kind + " array '" + name + "'; " + list_arrays(p));
        }
        const ArrayInfo& a = *found;
        if (a.components != components) {
            fail(ErrorKind::Format, a.tag_offset,
                 "array '" + a.name + "' has " + std::to_string(a.components) +
                     " components in this piece, " + std::to_string(components) + " in the first");
        }
        return read_tuples<Out>(a, tuples_of(p, attr), components,
                                attr == Attr::Geometry ? "point coordinate" : kind);
    }

    // The values of `a`: `tuples` tuples of `components` (checked against the tags).
    template <typename Out>
    std::vector<Out> read_tuples(const ArrayInfo& a, std::uint64_t tuples, std::uint64_t components,
                                 const char* kind) {
        const std::string here = at_byte(path_, a.tag_offset);
        const std::string label = "array '" + a.name + "'";
        const std::optional<SampleType> type = sample_type(a.type);
        if (!type) {
            fail(ErrorKind::Unsupported, a.tag_offset,
                 label + " has type '" + a.type +
                     "'; expected Float32, Float64 or an integer type (Int8 ... UInt64)");
        }
        if (a.tuples && *a.tuples != tuples) {
            fail(ErrorKind::Format, a.tag_offset,
                 label + " has NumberOfTuples=\"" + std::to_string(*a.tuples) +
                     "\", its piece has " + std::to_string(tuples) + " " + kind + "s");
        }
        // tuples <= the whole grid, already checked against the memory limit.
        const std::uint64_t values = components * tuples;
        Array arr{a,      *type,
                  tuples, components,
                  values, checked_product(here, UINT64_MAX, {values, sample_size(*type)}),
                  label};
        if (a.format == "ascii") return read_ascii<Out>(arr);
        if (a.format != "binary" && a.format != "appended") {
            fail(ErrorKind::Format, a.tag_offset,
                 label + " has format '" + a.format + "'; expected ascii, binary or appended");
        }
        if (layout_.compressor == Compressor::Other) {
            fail(ErrorKind::Unsupported, layout_.compressor_attr->offset,
                 "compressor '" + layout_.compressor_attr->value +
                     "' is not supported; re-save with zlib (vtkZLibDataCompressor) or no "
                     "compression");
        }
        Payload pl;
        if (a.format == "binary") {
            const std::string_view text =
                text_.substr(a.content_begin, a.content_end - a.content_begin);
            budget(here, label, base64_max_decoded_size(text.size()));
            pl.decoded = decode_base64_streams(text, path_, a.content_begin);
            pl.size = pl.decoded.size();
            pl.text_start = a.content_begin;
        } else {
            appended_payload(arr, &pl);
        }
        return decode_binary<Out>(arr, pl);
    }

    struct Array {
        const ArrayInfo& info;
        SampleType type;
        std::uint64_t tuples, components, values, raw_bytes;
        std::string label;
    };

    template <typename Out>
    std::vector<Out> read_ascii(const Array& arr) {
        const ArrayInfo& a = arr.info;
        budget(at_byte(path_, a.tag_offset), arr.label, arr.values * sizeof(Out));
        const std::string_view text =
            text_.substr(a.content_begin, a.content_end - a.content_begin);
        // Every value takes at least a character and a separator: refuse a count the text
        // cannot hold before allocating for it.
        if (arr.values > text.size() / 2 + 1) {
            fail(ErrorKind::Format, a.content_begin,
                 arr.label + " needs " + std::to_string(arr.values) + " ascii values, its " +
                     std::to_string(text.size()) + " characters cannot hold that many");
        }
        std::vector<Out> out(arr.values);
        std::uint64_t n = 0;
        std::size_t i = 0;
        while (i < text.size()) {
            while (i < text.size() && is_space(text[i])) ++i;
            if (i == text.size()) break;
            std::size_t end = i;
            while (end < text.size() && !is_space(text[end])) ++end;
            const std::string_view word = text.substr(i, end - i);
            if (n == arr.values) {
                fail(ErrorKind::Format, a.content_begin + i,
                     arr.label + " holds more than its " + std::to_string(arr.values) +
                         " values (" + std::to_string(arr.tuples) + " tuples x " +
                         std::to_string(arr.components) + ")");
            }
            double v;
            if (!parse_double(word, &v)) {
                fail(ErrorKind::Format, a.content_begin + i,
                     "expected a number in " + arr.label + ", found '" + shown(word) + "'");
            }
            out[n++] = static_cast<Out>(v);
            i = end;
        }
        if (n < arr.values) {
            fail(ErrorKind::Format, a.content_end,
                 arr.label + " holds " + std::to_string(n) + " of its " +
                     std::to_string(arr.values) + " values (" + std::to_string(arr.tuples) +
                     " tuples x " + std::to_string(arr.components) + ")");
        }
        return out;
    }

    void appended_payload(const Array& arr, Payload* pl) {
        const ArrayInfo& a = arr.info;
        if (!layout_.appended_start) {
            fail(ErrorKind::Format, a.tag_offset,
                 arr.label + " has format=\"appended\" but the file has no <AppendedData>");
        }
        if (!a.offset) {
            fail(ErrorKind::Format, a.tag_offset, arr.label + " is appended but has no offset");
        }
        std::uint64_t offset;
        if (!parse_integer(a.offset->value, &offset)) {
            fail(ErrorKind::Format, a.offset->offset,
                 arr.label + ": offset \"" + shown(a.offset->value) +
                     "\" is not a non-negative integer");
        }
        const std::uint64_t base = *layout_.appended_start;
        if (offset >= size_ - base) {
            fail(ErrorKind::Format, a.offset->offset,
                 arr.label + ": offset " + std::to_string(offset) +
                     " is past the end of the file (the appended data starts at byte " +
                     std::to_string(base) + ", the file has " + std::to_string(size_) + " bytes)");
        }
        const std::uint64_t start = base + offset;
        if (!layout_.appended_base64) {
            pl->in_file = true;
            pl->file_start = start;
            pl->size = size_ - start;
            return;
        }
        // The text runs to the next array's offset, or to the end of the appended section.
        const auto next = std::upper_bound(layout_.appended_offsets.begin(),
                                           layout_.appended_offsets.end(), offset);
        const std::uint64_t end =
            next != layout_.appended_offsets.end() && *next < size_ - base ? base + *next : size_;
        budget(at_byte(path_, start), arr.label,
               (end - start) + base64_max_decoded_size(end - start));
        const std::vector<std::uint8_t> bytes =
            read_file_range(path_, start, end - start, options_.memory_limit);
        std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
        text = text.substr(0, text.find('<'));  // </AppendedData>
        pl->decoded = decode_base64_streams(text, path_, start);
        pl->size = pl->decoded.size();
        pl->text_start = start;
    }

    // Where byte `pos` of the payload is, for errors: exact for raw data, the start of the
    // text for base64.
    std::string where(const Payload& pl, std::uint64_t pos) const {
        return at_byte(path_, pl.in_file ? pl.file_start + pos : pl.text_start);
    }

    // Bytes [pos, pos + count) of the payload; the pointer lives as long as `scratch` is
    // untouched.
    const std::uint8_t* get(const Array& arr, const Payload& pl, std::uint64_t pos,
                            std::uint64_t count, const std::string& what,
                            std::vector<std::uint8_t>* scratch) const {
        require(arr, pl, pos, count, what);
        if (!pl.in_file) return pl.decoded.data() + pos;
        *scratch = read_file_range(path_, pl.file_start + pos, count, options_.memory_limit);
        return scratch->data();
    }

    void require(const Array& arr, const Payload& pl, std::uint64_t pos, std::uint64_t count,
                 const std::string& what) const {
        if (pos <= pl.size && count <= pl.size - pos) return;
        if (pl.in_file) {
            fail(ErrorKind::Format, size_,
                 "file ends early: " + arr.label + " needs " + std::to_string(count) +
                     " bytes for its " + what + " from byte " +
                     std::to_string(pl.file_start + pos) + ", the file has " +
                     std::to_string(size_) + " bytes");
        }
        throw Error(ErrorKind::Format, at_byte(path_, pl.text_start),
                    arr.label + ": the base64 data decodes to " + std::to_string(pl.size) +
                        " bytes, too few for its " + what + " (needs " + std::to_string(count) +
                        " bytes from decoded byte " + std::to_string(pos) + "); truncated?");
    }

    template <typename Out>
    std::vector<Out> decode_binary(const Array& arr, const Payload& pl) {
        const std::uint64_t w = layout_.header_bytes;
        const auto word = [&](const std::uint8_t* p) -> std::uint64_t {
            return w == 4 ? load_scalar<std::uint32_t>(p, layout_.big_endian)
                          : load_scalar<std::uint64_t>(p, layout_.big_endian);
        };
        const std::string need =
            std::to_string(arr.tuples) + " tuples x " + std::to_string(arr.components) +
            " components of " + arr.info.type + " need " + std::to_string(arr.raw_bytes) + " bytes";
        const std::uint64_t out_bytes = arr.values * sizeof(Out);
        std::vector<std::uint8_t> scratch, header_scratch;

        if (layout_.compressor == Compressor::None) {
            // header: [byte count], then the data.
            const std::uint64_t n = word(get(arr, pl, 0, w, "header", &scratch));
            if (n != arr.raw_bytes) {
                throw Error(ErrorKind::Format, where(pl, 0),
                            arr.label + ": header declares " + std::to_string(n) +
                                " bytes of data; " + need);
            }
            require(arr, pl, w, n, "data");
            if (pl.in_file) {
                // Converted straight from the file in chunks, never held twice.
                const std::uint64_t held = head_.size() + assembly_bytes_;
                budget(where(pl, w), arr.label, out_bytes);
                if constexpr (std::is_same_v<Out, double>) {
                    return read_samples_double(path_, pl.file_start + w, arr.values, arr.type,
                                               layout_.big_endian, options_.memory_limit - held);
                } else {
                    return read_samples(path_, pl.file_start + w, arr.values, arr.type,
                                        layout_.big_endian, options_.memory_limit - held);
                }
            }
            budget(where(pl, w), arr.label, out_bytes);
            std::vector<Out> out(arr.values);
            decode_samples(pl.decoded.data() + w, arr.values, arr.type, layout_.big_endian,
                           out.data());
            return out;
        }

        // header: [nblocks, block size, last block size (0: full), compressed size of each
        // block], then the blocks.
        const std::uint8_t* h = get(arr, pl, 0, 3 * w, "compression header", &header_scratch);
        const std::uint64_t blocks = word(h), block_size = word(h + w), last = word(h + 2 * w);
        const std::string declared = "compression header declares " + std::to_string(blocks) +
                                     " blocks of " + std::to_string(block_size) +
                                     " bytes (last block " + std::to_string(last) + ")";
        bool consistent = blocks == 0 ? arr.raw_bytes == 0 : block_size > 0 && last <= block_size;
        if (consistent && blocks > 0) {
            // (blocks - 1) * block_size + (last ? last : block_size) == raw_bytes, overflow-free.
            consistent = blocks - 1 <= arr.raw_bytes / block_size &&
                         (blocks - 1) * block_size + (last ? last : block_size) == arr.raw_bytes;
        }
        if (!consistent) {
            throw Error(ErrorKind::Format, where(pl, 0),
                        arr.label + ": " + declared + ", which does not match the data: " + need);
        }
        const std::uint64_t sizes_bytes =
            limited(where(pl, 3 * w), arr.label + " block sizes", {blocks, w});
        budget(where(pl, 3 * w), arr.label, sizes_bytes);
        const std::uint8_t* sizes =
            get(arr, pl, 3 * w, sizes_bytes, "block sizes", &header_scratch);
        std::uint64_t pos = 3 * w + sizes_bytes, max_compressed = 0;
        for (std::uint64_t b = 0; b < blocks; ++b) {
            const std::uint64_t c = word(sizes + b * w);
            require(arr, pl, pos, c,
                    "zlib block " + std::to_string(b + 1) + " of " + std::to_string(blocks));
            pos += c;
            max_compressed = std::max(max_compressed, c);
        }
        // Held at once: the sizes, the data, one inflated block (and for a raw file one
        // compressed block), the floats.
        const std::uint64_t largest = blocks == 1 && last ? last : block_size;
        std::uint64_t working = 0;
        for (std::uint64_t b :
             {sizes_bytes, arr.raw_bytes, largest, pl.in_file ? max_compressed : 0, out_bytes}) {
            working = b > UINT64_MAX - working ? UINT64_MAX : working + b;
        }
        budget(where(pl, 0), arr.label, working);
        std::vector<std::uint8_t> raw(arr.raw_bytes);
        pos = 3 * w + sizes_bytes;
        for (std::uint64_t b = 0; b < blocks; ++b) {
            const std::uint64_t c = word(sizes + b * w);
            const std::uint64_t expect = b + 1 == blocks && last ? last : block_size;
            const std::string what =
                "zlib block " + std::to_string(b + 1) + " of " + std::to_string(blocks);
            const std::uint8_t* src = get(arr, pl, pos, c, what, &scratch);
            std::vector<std::uint8_t> block;
            try {
                block = inflate_bytes(src, c, expect, options_.memory_limit, where(pl, pos));
            } catch (const Error& e) {
                throw Error(e.kind(), e.context(), arr.label + ", " + what + ": " + e.message());
            }
            std::memcpy(raw.data() + b * block_size, block.data(), expect);
            pos += c;
        }
        std::vector<Out> out(arr.values);
        decode_samples(raw.data(), arr.values, arr.type, layout_.big_endian, out.data());
        return out;
    }

    bool appended_time_value() const {
        return std::any_of(
            layout_.field_arrays.begin(), layout_.field_arrays.end(),
            [](const ArrayInfo& a) { return a.name == kTimeValueName && a.format == "appended"; });
    }

    static constexpr const char* kTimeValueName = "TimeValue";

    std::string path_;
    const ReadOptions& options_;
    std::uint64_t size_;
    bool time_only_ = false;          // read_time_value: the markup up to the first piece will do
    std::vector<std::uint8_t> head_;  // the file's start: all of the markup
    std::string_view text_;           // head_ as text
    Layout layout_;
    std::string chosen_;                // name of the array to load
    bool chosen_cell_ = false;          // it is a cell array
    std::uint64_t assembly_bytes_ = 0;  // held while pieces are assembled and markers read
    std::uint64_t total_points_ = 0, total_cells_ = 0;  // UnstructuredGrid, over the pieces
    MeshField* as_mesh_ = nullptr;  // read_mesh_field: fill this instead of resampling
};

}  // namespace

VectorField read_vti(const std::string& path, const ReadOptions& options) {
    return VtiReader(path, options).read();
}

std::optional<double> read_vtk_xml_time_value(const std::string& path, const ReadOptions& options) {
    return VtiReader(path, options).read_time_value();
}

MeshField read_vtk_xml_mesh(const std::string& path, const ReadOptions& options) {
    return VtiReader(path, options).read_mesh_field();
}

}  // namespace tracevol
