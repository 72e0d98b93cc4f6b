// VTK XML ImageData (.vti) and RectilinearGrid (.vtr, resampled onto a uniform grid by
// rectilinear_resample.h) reader for the files vtkXMLImageDataWriter and ParaView write:
// ascii, inline base64 ("binary") and appended (raw or base64) arrays, uncompressed or zlib
// compressed, UInt32 or UInt64 block headers, either byte order. Several <Piece>s are assembled
// by their Extent into the WholeExtent. A small XML tokenizer reads the markup up to
// <AppendedData>; the appended blob is never parsed as XML, only read at the arrays' offsets.
// Format: https://docs.vtk.org/en/latest/design_documents/VTKFileFormats.html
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
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/rectilinear_resample.h"
#include "core/field/readers/sample_decode.h"
#include "core/field/readers/solver_arrays.h"
#include "core/io/file_bytes.h"
#include "core/io/zlib_inflate.h"
#include "core/util/base64.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

// The first read of the file; grown 4x until it holds all of the XML markup.
constexpr std::uint64_t kFirstReadBytes = 256 << 10;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

bool is_name_char(char c) {
    const auto u = static_cast<unsigned char>(c);
    return (u >= 'a' && u <= 'z') || (u >= 'A' && u <= 'Z') || (u >= '0' && u <= '9') || c == '_' ||
           c == ':' || c == '-' || c == '.' || u >= 0x80;
}

// A character or short excerpt as it may be shown in a message.
std::string shown(std::string_view s, std::size_t max = 24) {
    std::string out;
    for (char c : s.substr(0, max)) {
        const auto u = static_cast<unsigned char>(c);
        if (u >= 0x20 && u < 0x7f) {
            out += c;
        } else {
            static constexpr char kHex[] = "0123456789abcdef";
            out += "\\x";
            out += kHex[u >> 4];
            out += kHex[u & 15];
        }
    }
    return s.size() > max ? out + "..." : out;
}

std::vector<std::string_view> split_words(std::string_view s) {
    std::vector<std::string_view> words;
    std::size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && is_space(s[i])) ++i;
        const std::size_t start = i;
        while (i < s.size() && !is_space(s[i])) ++i;
        if (i > start) words.push_back(s.substr(start, i - start));
    }
    return words;
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
}

template <typename T>
bool parse_integer(std::string_view s, T* out) {
    s = trim(s);
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return false;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
    return ec == std::errc() && end == s.data() + s.size();
}

// Locale-independent; accepts a leading '+', and nan/inf as iostreams write them.
bool parse_double(std::string_view s, double* out) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return false;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
    if (ec == std::errc::result_out_of_range && end == s.data() + s.size()) {
        // A finite literal beyond double's range: VTK never writes one, treat it as infinite.
        *out = s.front() == '-' ? -HUGE_VAL : HUGE_VAL;
        return true;
    }
    return ec == std::errc() && end == s.data() + s.size();
}

void append_utf8(std::string* out, std::uint32_t cp) {
    if (cp < 0x80) {
        *out += static_cast<char>(cp);
    } else if (cp < 0x800) {
        *out += static_cast<char>(0xc0 | (cp >> 6));
        *out += static_cast<char>(0x80 | (cp & 0x3f));
    } else if (cp < 0x10000) {
        *out += static_cast<char>(0xe0 | (cp >> 12));
        *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
        *out += static_cast<char>(0x80 | (cp & 0x3f));
    } else {
        *out += static_cast<char>(0xf0 | (cp >> 18));
        *out += static_cast<char>(0x80 | ((cp >> 12) & 0x3f));
        *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3f));
        *out += static_cast<char>(0x80 | (cp & 0x3f));
    }
}

// "#38" or "#x26" (without the '#') as a code point.
bool parse_char_ref(std::string_view s, std::uint32_t* cp) {
    int base = 10;
    if (!s.empty() && (s[0] == 'x' || s[0] == 'X')) {
        base = 16;
        s.remove_prefix(1);
    }
    if (s.empty()) return false;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *cp, base);
    return ec == std::errc() && end == s.data() + s.size() && *cp > 0 && *cp < 0x110000;
}

// Attribute values with the predefined and numeric entities replaced (VTK escapes '&', '<',
// '>' and quotes in array names). An unknown entity is kept as written.
std::string decode_entities(std::string_view v) {
    std::string out;
    out.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
        const std::size_t semi = v[i] == '&' ? v.find(';', i) : std::string_view::npos;
        if (semi == std::string_view::npos || semi - i > 12) {
            out += v[i];
            continue;
        }
        const std::string_view e = v.substr(i + 1, semi - i - 1);
        std::uint32_t cp = 0;
        if (e == "lt") {
            out += '<';
        } else if (e == "gt") {
            out += '>';
        } else if (e == "amp") {
            out += '&';
        } else if (e == "quot") {
            out += '"';
        } else if (e == "apos") {
            out += '\'';
        } else if (e.size() >= 2 && e[0] == '#' && parse_char_ref(e.substr(1), &cp)) {
            append_utf8(&out, cp);
        } else {
            out += v[i];
            continue;
        }
        i = semi;
    }
    return out;
}

struct XmlAttr {
    std::string name;
    std::string value;         // entities decoded
    std::uint64_t offset = 0;  // of the attribute's name in the file
};

struct XmlTag {
    enum class Kind { Start, End, Empty };  // <a ...>, </a>, <a .../>
    Kind kind = Kind::Start;
    std::string name;
    std::vector<XmlAttr> attrs;
    std::uint64_t offset = 0;      // of '<'
    std::uint64_t end = 0;         // one past '>'
    std::uint64_t text_begin = 0;  // where the character data before this tag begins

    const XmlAttr* find(std::string_view n) const {
        for (const XmlAttr& a : attrs) {
            if (a.name == n) return &a;
        }
        return nullptr;
    }
};

// Thrown by the tokenizer when the bytes read so far end inside the markup: the reader reads
// more of the file and starts over.
struct NeedMoreInput {};

// Just enough XML for VTK's output: elements, quoted attributes, character data; skips the
// declaration, processing instructions, comments and DOCTYPE. Offsets are file offsets.
class XmlScanner {
public:
    XmlScanner(std::string_view text, bool complete, const std::string& path)
        : text_(text), complete_(complete), path_(path) {}

    std::uint64_t pos() const { return pos_; }

    // The next tag; false at the end of the file.
    bool next(XmlTag* t) {
        for (;;) {
            const std::size_t text_begin = pos_;
            const std::size_t lt = text_.find('<', pos_);
            if (lt == std::string_view::npos) {
                if (!complete_) throw NeedMoreInput{};
                pos_ = text_.size();
                return false;
            }
            pos_ = lt;
            const std::string_view rest = text_.substr(lt);
            if (rest.size() < 9 && !complete_) throw NeedMoreInput{};  // "<![CDATA[" is 9
            if (rest.substr(0, 2) == "<?") {
                pos_ = find("?>", lt + 2, lt, "a processing instruction") + 2;
                continue;
            }
            if (rest.substr(0, 4) == "<!--") {
                pos_ = find("-->", lt + 4, lt, "a comment") + 3;
                continue;
            }
            if (rest.substr(0, 9) == "<![CDATA[") {
                throw Error(ErrorKind::Unsupported, at_byte(path_, lt),
                            "CDATA sections are not supported (VTK does not write them)");
            }
            if (rest.substr(0, 2) == "<!") {
                pos_ = find(">", lt + 2, lt, "a declaration") + 1;
                continue;
            }
            t->attrs.clear();
            t->offset = lt;
            t->text_begin = text_begin;
            ++pos_;
            if (peek(lt) == '/') {
                ++pos_;
                t->kind = XmlTag::Kind::End;
                t->name = name(lt, "an element name");
                skip_space();
                if (peek(lt) != '>') {
                    fail(pos_, "expected '>' to close </" + t->name + ">, found '" +
                                   shown(text_.substr(pos_, 1)) + "'");
                }
                t->end = ++pos_;
                return true;
            }
            t->name = name(lt, "an element name");
            for (;;) {
                const bool spaced = pos_ < text_.size() && is_space(text_[pos_]);
                skip_space();
                const char c = peek(lt);
                if (c == '>') {
                    ++pos_;
                    t->kind = XmlTag::Kind::Start;
                    break;
                }
                if (c == '/') {
                    ++pos_;
                    if (peek(lt) != '>') fail(pos_, "expected '>' after '/' in <" + t->name + ">");
                    ++pos_;
                    t->kind = XmlTag::Kind::Empty;
                    break;
                }
                if (!spaced) {
                    fail(pos_, "expected whitespace, '>' or '/>' in <" + t->name + ">, found '" +
                                   shown(text_.substr(pos_, 1)) + "'");
                }
                const std::uint64_t at = pos_;
                std::string attr = name(lt, "an attribute name");
                skip_space();
                if (peek(lt) != '=') fail(pos_, "expected '=' after attribute '" + attr + "'");
                ++pos_;
                skip_space();
                const char quote = peek(lt);
                if (quote != '"' && quote != '\'') {
                    fail(pos_, "expected a quoted value for attribute '" + attr + "'");
                }
                const std::size_t close = text_.find(quote, pos_ + 1);
                if (close == std::string_view::npos) ends_inside(lt, "a tag");
                const std::string_view raw = text_.substr(pos_ + 1, close - pos_ - 1);
                if (const std::size_t bad = raw.find('<'); bad != std::string_view::npos) {
                    fail(pos_ + 1 + bad,
                         "'<' inside the value of attribute '" + attr + "' (unclosed quote?)");
                }
                if (t->find(attr)) fail(at, "attribute '" + attr + "' given twice");
                t->attrs.push_back({std::move(attr), decode_entities(raw), at});
                pos_ = close + 1;
            }
            t->end = pos_;
            return true;
        }
    }

    // Skips XML whitespace; false if the bytes read so far end first.
    bool skip_space_to_end() {
        skip_space();
        return pos_ < text_.size();
    }
    void set_pos(std::uint64_t p) { pos_ = static_cast<std::size_t>(p); }

private:
    [[noreturn]] void fail(std::uint64_t at, const std::string& message) const {
        throw Error(ErrorKind::Format, at_byte(path_, at), message);
    }
    [[noreturn]] void ends_inside(std::uint64_t start, const char* what) const {
        if (!complete_) throw NeedMoreInput{};
        throw Error(ErrorKind::Format, at_byte(path_, text_.size()),
                    std::string("file ends inside ") + what + " that starts at byte " +
                        std::to_string(start));
    }
    std::size_t find(std::string_view s, std::size_t from, std::uint64_t start, const char* what) {
        const std::size_t p = text_.find(s, from);
        if (p == std::string_view::npos) ends_inside(start, what);
        return p;
    }
    void skip_space() {
        while (pos_ < text_.size() && is_space(text_[pos_])) ++pos_;
    }
    char peek(std::uint64_t start) {
        if (pos_ >= text_.size()) ends_inside(start, "a tag");
        return text_[pos_];
    }
    std::string name(std::uint64_t start, const char* what) {
        const std::size_t begin = pos_;
        while (pos_ < text_.size() && is_name_char(text_[pos_])) ++pos_;
        if (pos_ == text_.size()) ends_inside(start, "a tag");
        if (pos_ == begin) {
            fail(pos_, std::string("expected ") + what + ", found '" +
                           shown(text_.substr(pos_, 1)) + "'");
        }
        return std::string(text_.substr(begin, pos_ - begin));
    }

    std::string_view text_;
    bool complete_;
    const std::string& path_;
    std::size_t pos_ = 0;
};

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
    std::uint64_t offset = 0;                    // of the <Piece> tag
    std::optional<XmlAttr> active_vectors;       // PointData's Vectors="name"
    std::optional<XmlAttr> active_cell_vectors;  // CellData's Vectors="name"
    std::vector<ArrayInfo> arrays;               // point arrays, in file order
    std::vector<ArrayInfo> cell_arrays;          // cell arrays, in file order
    std::vector<ArrayInfo> coords;               // RectilinearGrid: x, y, z coordinates
};

enum class Compressor { None, Zlib, Other };

// Everything the markup says; rebuilt from scratch on each parse attempt.
struct Layout {
    bool big_endian = false;
    std::uint64_t header_bytes = 4;  // UInt32 header words unless header_type says UInt64
    Compressor compressor = Compressor::None;
    std::optional<XmlAttr> compressor_attr;
    bool image_seen = false;
    bool rectilinear = false;                        // a RectilinearGrid: coordinates per axis
    std::optional<std::array<double, 9>> direction;  // a rotated image's Direction, row-major
    std::optional<XmlAttr> direction_attr;
    std::string dataset = "ImageData";  // the element below <VTKFile>
    std::uint64_t image_offset = 0;
    Extent whole{};
    Dims dims;
    Vec3 origin{0, 0, 0}, spacing{1, 1, 1};
    std::vector<Piece> pieces;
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

    VectorField read() {
        if (size_ == 0) {
            throw Error(ErrorKind::Format, path_,
                        "empty file; expected VTK XML starting with '<?xml' or '<VTKFile'");
        }
        read_markup();
        choose_array();
        return load();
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
                    on_piece(t);
                } else if (under({ds, "Piece"}) && t.name == "PointData") {
                    if (const XmlAttr* v = t.find("Vectors")) {
                        layout_.pieces.back().active_vectors = *v;
                    }
                } else if (under({ds, "Piece"}) && t.name == "CellData") {
                    if (const XmlAttr* v = t.find("Vectors")) {
                        layout_.pieces.back().active_cell_vectors = *v;
                    }
                } else if ((under({ds, "Piece", "PointData"}) || under({ds, "Piece", "CellData"}) ||
                            (layout_.rectilinear && under({ds, "Piece", "Coordinates"}))) &&
                           t.name == "DataArray") {
                    Piece& piece = layout_.pieces.back();
                    const std::string& section = stack.back().name;
                    std::vector<ArrayInfo>& arrays = section == "CellData"      ? piece.cell_arrays
                                                     : section == "Coordinates" ? piece.coords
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
            layout_.rectilinear = true;
            layout_.dataset = "RectilinearGrid";
        } else if (type->value != "ImageData") {
            const std::string& v = type->value;
            // PImageData, PRectilinearGrid, PUnstructuredGrid, ... (not PolyData).
            const bool parallel = v.size() > 1 && v[0] == 'P' && v[1] >= 'A' && v[1] <= 'Z';
            fail(ErrorKind::Unsupported, type->offset,
                 "VTKFile type is '" + v +
                     "'; only ImageData (.vti) and RectilinearGrid (.vtr) files are supported" +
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
        const auto with_points =
            std::find_if(layout_.pieces.begin(), layout_.pieces.end(),
                         [](const Piece& p) { return !extent_empty(p.extent); });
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

    // Whole-grid values of one array (points, or cells with `cell`), `components` per tuple,
    // assembled from the pieces.
    std::vector<float> load_array(const std::string& name, bool cell, std::uint64_t components) {
        const Dims grid = cell ? cell_dims(layout_.dims) : layout_.dims;
        const std::uint64_t tuples = grid.count();
        std::vector<const Piece*> pieces;
        for (const Piece& p : layout_.pieces) {
            if (!extent_empty(p.extent)) pieces.push_back(&p);
        }
        const std::string image = at_byte(path_, layout_.image_offset);
        if (const std::string problem =
                grid_geometry_problem(layout_.dims, layout_.origin, layout_.spacing);
            !problem.empty()) {
            throw Error(ErrorKind::Format, image, "Origin and Spacing: " + problem);
        }
        if (pieces.size() == 1 && pieces[0]->extent == layout_.whole) {
            return read_piece(*pieces[0], name, cell, components);
        }
        // Pieces share their boundary points, so coverage is tracked per tuple.
        const std::uint64_t bytes =
            limited(image, "assembling the pieces", {tuples, components * sizeof(float) + 1});
        budget(image, "assembling the pieces", bytes);
        assembly_bytes_ += bytes;
        std::vector<float> data(components * tuples);
        std::vector<std::uint8_t> covered(tuples);
        const std::int64_t nx = grid.x, ny = grid.y;
        for (const Piece* p : pieces) {
            const std::vector<float> values = read_piece(*p, name, cell, components);
            const Extent e = cell ? cells_of(p->extent) : p->extent;
            const std::size_t row = static_cast<std::size_t>(e[1] - e[0] + 1);
            std::size_t src = 0;
            for (std::int64_t k = e[4]; k <= e[5]; ++k) {
                for (std::int64_t j = e[2]; j <= e[3]; ++j) {
                    const std::size_t dst = static_cast<std::size_t>(
                        ((k - layout_.whole[4]) * ny + (j - layout_.whole[2])) * nx +
                        (e[0] - layout_.whole[0]));
                    std::memcpy(&data[components * dst], &values[components * src],
                                components * row * sizeof(float));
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
        return load_array(name, cell, 1);
    }

    VectorField load() {
        if (layout_.rectilinear) {
            check_field_dims(path_, layout_.dims);  // resample_rectilinear checks its box
        } else {
            check_field_grid(path_, layout_.dims, layout_.origin, layout_.spacing);
        }
        const Piece& first = first_piece_with_points();
        const ArrayInfo& info = *find_array(first, chosen_, chosen_cell_);
        const std::uint64_t components = info.components;
        check_components(info, chosen_cell_);
        const std::uint64_t points = layout_.dims.count();
        std::vector<std::string> notes;
        std::vector<float> values = load_array(chosen_, chosen_cell_, components);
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
        }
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
        if (auto mask = load_marker(kValidPointMaskName, false)) {
            const std::uint64_t n = mask_points(&values, valid_from_mask(*mask));
            notes.push_back(masked_note(kValidPointMaskName, n, points));
        }
        if (auto ghosts = load_marker(kGhostArrayName, false)) {
            const std::uint64_t n = mask_points(&values, valid_from_ghosts(*ghosts, kHiddenPoint));
            notes.push_back(masked_note("point array vtkGhostType (hidden points)", n, points));
        }
        if (layout_.rectilinear) {
            const AxisCoordinates coords = read_coordinates();
            assembly_bytes_ = 0;
            VectorField field =
                resample_rectilinear(coords, std::move(values), options_.memory_limit,
                                     at_byte(path_, layout_.image_offset));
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
            VectorField field = resample_oriented(layout_.dims, layout_.origin, axes,
                                                  std::move(values), options_.memory_limit,
                                                  at_byte(path_, layout_.direction_attr->offset));
            for (std::string& n : notes) field.add_note(std::move(n));
            return field;
        }
        VectorField field(layout_.dims, layout_.origin, layout_.spacing, std::move(values));
        for (std::string& n : notes) field.add_note(std::move(n));
        return field;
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
                    read_tuples(info, std::uint64_t(hi - lo + 1), 1, "coordinate");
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

    std::vector<float> read_piece(const Piece& p, const std::string& name, bool cell,
                                  std::uint64_t components) {
        const ArrayInfo* found = find_array(p, name, cell);
        const char* kind = cell ? "cell" : "point";
        if (!found) {
            fail(ErrorKind::Format, p.offset,
                 "the piece with Extent \"" + extent_text(p.extent) + "\" has no " + kind +
                     " array '" + name + "'; " + list_arrays(p));
        }
        const ArrayInfo& a = *found;
        if (a.components != components) {
            fail(ErrorKind::Format, a.tag_offset,
                 "array '" + a.name + "' has " + std::to_string(a.components) +
                     " components in this piece, " + std::to_string(components) + " in the first");
        }
        return read_tuples(a, extent_points(cell ? cells_of(p.extent) : p.extent), components,
                           kind);
    }

    // The values of `a`: `tuples` tuples of `components` (checked against the tags).
    std::vector<float> read_tuples(const ArrayInfo& a, std::uint64_t tuples,
                                   std::uint64_t components, const char* kind) {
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
        if (a.format == "ascii") return read_ascii(arr);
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
        return decode_binary(arr, pl);
    }

    struct Array {
        const ArrayInfo& info;
        SampleType type;
        std::uint64_t tuples, components, values, raw_bytes;
        std::string label;
    };

    std::vector<float> read_ascii(const Array& arr) {
        const ArrayInfo& a = arr.info;
        budget(at_byte(path_, a.tag_offset), arr.label, arr.values * sizeof(float));
        const std::string_view text =
            text_.substr(a.content_begin, a.content_end - a.content_begin);
        // Every value takes at least a character and a separator: refuse a count the text
        // cannot hold before allocating for it.
        if (arr.values > text.size() / 2 + 1) {
            fail(ErrorKind::Format, a.content_begin,
                 arr.label + " needs " + std::to_string(arr.values) + " ascii values, its " +
                     std::to_string(text.size()) + " characters cannot hold that many");
        }
        std::vector<float> out(arr.values);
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
            out[n++] = static_cast<float>(v);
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

    std::vector<float> decode_binary(const Array& arr, const Payload& pl) {
        const std::uint64_t w = layout_.header_bytes;
        const auto word = [&](const std::uint8_t* p) -> std::uint64_t {
            return w == 4 ? load_scalar<std::uint32_t>(p, layout_.big_endian)
                          : load_scalar<std::uint64_t>(p, layout_.big_endian);
        };
        const std::string need =
            std::to_string(arr.tuples) + " tuples x " + std::to_string(arr.components) +
            " components of " + arr.info.type + " need " + std::to_string(arr.raw_bytes) + " bytes";
        const std::uint64_t out_bytes = arr.values * sizeof(float);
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
                return read_samples(path_, pl.file_start + w, arr.values, arr.type,
                                    layout_.big_endian, options_.memory_limit - held);
            }
            budget(where(pl, w), arr.label, out_bytes);
            std::vector<float> out(arr.values);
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
        std::vector<float> out(arr.values);
        decode_samples(raw.data(), arr.values, arr.type, layout_.big_endian, out.data());
        return out;
    }

    std::string path_;
    const ReadOptions& options_;
    std::uint64_t size_;
    std::vector<std::uint8_t> head_;  // the file's start: all of the markup
    std::string_view text_;           // head_ as text
    Layout layout_;
    std::string chosen_;                // name of the array to load
    bool chosen_cell_ = false;          // it is a cell array
    std::uint64_t assembly_bytes_ = 0;  // held while pieces are assembled and markers read
};

}  // namespace

VectorField read_vti(const std::string& path, const ReadOptions& options) {
    return VtiReader(path, options).read();
}

}  // namespace tracevol
