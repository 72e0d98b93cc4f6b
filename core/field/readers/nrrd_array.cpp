// Format reference: http://teem.sourceforge.net/nrrd/format.html
#include "core/field/readers/nrrd_array.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <string_view>

#include "core/io/file_bytes.h"
#include "core/io/zlib_inflate.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

// A header longer than this is not a header: the blank line that ends it must come sooner.
constexpr std::uint64_t kMaxHeaderBytes = std::uint64_t(16) << 20;
constexpr int kMaxDimension = 16;  // teem's NRRD_DIM_MAX

using Field = NrrdField;
using Header = NrrdHeader;

// Field names as teem spells them, with the alternate spellings teem also accepts mapped to
// one canonical name.
const std::map<std::string, std::string>& field_names() {
    static const std::map<std::string, std::string> names = {
        {"dimension", "dimension"},
        {"type", "type"},
        {"sizes", "sizes"},
        {"endian", "endian"},
        {"encoding", "encoding"},
        {"content", "content"},
        {"number", "number"},
        {"block size", "block size"},
        {"blocksize", "block size"},
        {"spacings", "spacings"},
        {"thicknesses", "thicknesses"},
        {"axis mins", "axis mins"},
        {"axismins", "axis mins"},
        {"axis maxs", "axis maxs"},
        {"axismaxs", "axis maxs"},
        {"centers", "centers"},
        {"centerings", "centers"},
        {"labels", "labels"},
        {"units", "units"},
        {"kinds", "kinds"},
        {"min", "min"},
        {"max", "max"},
        {"old min", "old min"},
        {"oldmin", "old min"},
        {"old max", "old max"},
        {"oldmax", "old max"},
        {"data file", "data file"},
        {"datafile", "data file"},
        {"line skip", "line skip"},
        {"lineskip", "line skip"},
        {"byte skip", "byte skip"},
        {"byteskip", "byte skip"},
        {"sample units", "sample units"},
        {"sampleunits", "sample units"},
        {"space", "space"},
        {"space dimension", "space dimension"},
        {"space units", "space units"},
        {"space origin", "space origin"},
        {"space directions", "space directions"},
        {"measurement frame", "measurement frame"},
    };
    return names;
}

std::string lower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return out;
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
}

std::vector<std::string_view> split_words(std::string_view s) {
    std::vector<std::string_view> words;
    std::size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
        const std::size_t start = i;
        while (i < s.size() && !std::isspace(static_cast<unsigned char>(s[i]))) ++i;
        if (i > start) words.push_back(s.substr(start, i - start));
    }
    return words;
}

// Locale-independent; accepts a leading '+' and nan/inf as teem writes them ("nan", "NaN").
bool parse_double(std::string_view s, double* out) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return false;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
    return ec == std::errc() && end == s.data() + s.size();
}

bool parse_int(std::string_view s, std::int64_t* out) {
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return false;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
    return ec == std::errc() && end == s.data() + s.size();
}

std::optional<SampleType> parse_type(std::string_view text) {
    // teem's spellings (nrrdType airEnum), plus float32/float64 for other writers.
    static const std::map<std::string, SampleType> types = {
        {"signed char", SampleType::Int8},
        {"int8", SampleType::Int8},
        {"int8_t", SampleType::Int8},
        {"uchar", SampleType::UInt8},
        {"unsigned char", SampleType::UInt8},
        {"uint8", SampleType::UInt8},
        {"uint8_t", SampleType::UInt8},
        {"short", SampleType::Int16},
        {"short int", SampleType::Int16},
        {"signed short", SampleType::Int16},
        {"signed short int", SampleType::Int16},
        {"int16", SampleType::Int16},
        {"int16_t", SampleType::Int16},
        {"ushort", SampleType::UInt16},
        {"unsigned short", SampleType::UInt16},
        {"unsigned short int", SampleType::UInt16},
        {"uint16", SampleType::UInt16},
        {"uint16_t", SampleType::UInt16},
        {"int", SampleType::Int32},
        {"signed int", SampleType::Int32},
        {"int32", SampleType::Int32},
        {"int32_t", SampleType::Int32},
        {"uint", SampleType::UInt32},
        {"unsigned int", SampleType::UInt32},
        {"uint32", SampleType::UInt32},
        {"uint32_t", SampleType::UInt32},
        {"longlong", SampleType::Int64},
        {"long long", SampleType::Int64},
        {"long long int", SampleType::Int64},
        {"signed long long", SampleType::Int64},
        {"signed long long int", SampleType::Int64},
        {"int64", SampleType::Int64},
        {"int64_t", SampleType::Int64},
        {"ulonglong", SampleType::UInt64},
        {"unsigned long long", SampleType::UInt64},
        {"unsigned long long int", SampleType::UInt64},
        {"uint64", SampleType::UInt64},
        {"uint64_t", SampleType::UInt64},
        {"float", SampleType::Float32},
        {"float32", SampleType::Float32},
        {"double", SampleType::Float64},
        {"float64", SampleType::Float64},
    };
    // Collapse inner runs of spaces so "unsigned  char" matches too.
    std::string key;
    for (std::string_view w : split_words(text)) {
        if (!key.empty()) key += ' ';
        key += lower(w);
    }
    const auto it = types.find(key);
    if (it == types.end()) return std::nullopt;
    return it->second;
}

// Reads enough of the file to hold the whole header: up to the first blank line, or the whole
// file for a detached header. Grows the read geometrically so a small header costs one read.
std::vector<std::uint8_t> read_header_bytes(const std::string& path, std::uint64_t size,
                                            std::uint64_t limit) {
    std::uint64_t want = 64 << 10;
    for (;;) {
        const std::uint64_t n = std::min({want, size, kMaxHeaderBytes, limit});
        std::vector<std::uint8_t> bytes = read_file_range(path, 0, n, limit);
        const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
        if (n == size || text.find("\n\n") != std::string_view::npos ||
            text.find("\n\r\n") != std::string_view::npos) {
            return bytes;
        }
        if (n == limit) {
            check_memory_limit(at_byte(path, 0), n + 1, limit);  // the header alone is too big
        }
        if (n == kMaxHeaderBytes) {
            throw Error(
                ErrorKind::Format, at_byte(path, n),
                "no blank line ends the header within its first " + std::to_string(n) + " bytes");
        }
        want *= 4;
    }
}

// Header text shown in a message: printable, and short.
std::string shown(std::string_view text, std::size_t max = 64) {
    std::string out(text.substr(0, max));
    for (char& c : out) {
        if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
    }
    return text.size() > max ? out + "..." : out;
}

Header parse_header(const std::string& path, std::uint64_t memory_limit,
                    bool allow_external_files) {
    Header h;
    h.path = path;
    const std::uint64_t size = file_size(path);
    if (size == 0) throw Error(ErrorKind::Format, path, "empty file, expected an NRRD header");
    const std::vector<std::uint8_t> bytes = read_header_bytes(path, size, memory_limit);
    const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());

    std::size_t pos = 0;
    int line_no = 0;
    while (pos < text.size()) {
        std::size_t end = text.find('\n', pos);
        const bool has_newline = end != std::string_view::npos;
        if (!has_newline) end = text.size();
        std::string_view line = text.substr(pos, end - pos);
        pos = has_newline ? end + 1 : end;
        ++line_no;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);

        if (line_no == 1) {
            if (line.size() != 8 || line.substr(0, 7) != "NRRD000" || line[7] < '1' ||
                line[7] > '9') {
                throw Error(ErrorKind::Format, at_line(path, 1),
                            "not an NRRD file: expected the magic NRRD0001..NRRD0005, found '" +
                                shown(line, 16) + "'");
            }
            if (line[7] > '5') {
                throw Error(ErrorKind::Unsupported, at_line(path, 1),
                            "NRRD format version " + std::string(1, line[7]) +
                                " is newer than the 5 this reader knows");
            }
            continue;
        }
        if (line.empty()) {  // the blank line: attached data follows
            h.data_offset = pos;
            break;
        }
        h.last_line = line_no;
        if (line.front() == '#') continue;

        const std::size_t colon = line.find(':');
        if (colon == std::string_view::npos) {
            throw Error(ErrorKind::Format, at_line(path, line_no),
                        "expected 'field: value', 'key:=value' or a '#' comment");
        }
        const std::string name = lower(line.substr(0, colon));
        const auto known = field_names().find(name);
        const bool is_key_value = colon + 1 < line.size() && line[colon + 1] == '=';
        if (known == field_names().end() || is_key_value) {
            // key:=value pairs carry application metadata the field does not need.
            if (line.find(":=") != std::string_view::npos) continue;
            throw Error(ErrorKind::Format, at_line(path, line_no),
                        "unknown field '" + std::string(line.substr(0, colon)) + "'");
        }
        auto [it, inserted] = h.fields.try_emplace(
            known->second, Field{std::string(trim(line.substr(colon + 1))), line_no});
        if (!inserted) {
            throw Error(ErrorKind::Format, at_line(path, line_no),
                        "field '" + known->second + "' given twice (first on line " +
                            std::to_string(it->second.line) + ")");
        }
        // Detached data names another file: refused here, before any file but this one is
        // opened, when the caller reads only what it was given (a server reading an upload).
        if (known->second == "data file" && !allow_external_files) {
            throw Error(ErrorKind::Unsupported, at_line(path, line_no),
                        "'data file: " + shown(it->second.value) +
                            "' names another file; only this file may be read here, so its data "
                            "must follow the header's blank line (attached data, e.g. unu save "
                            "-f nrrd -e gzip)");
        }
        // "data file: LIST": the rest of the header is file names, refused later.
        if (known->second == "data file" && split_words(it->second.value).size() >= 1 &&
            split_words(it->second.value)[0] == "LIST") {
            break;
        }
    }
    return h;
}

// Per-axis field: exactly `dimension` words.
std::vector<std::string_view> axis_words(const Header& h, const Field& f, const char* name,
                                         int dimension) {
    std::vector<std::string_view> words = split_words(f.value);
    if (words.size() != std::size_t(dimension)) {
        throw Error(ErrorKind::Format, h.where(f),
                    std::string("'") + name + "' needs " + std::to_string(dimension) +
                        " values (one per axis), found " + std::to_string(words.size()));
    }
    return words;
}

std::vector<double> axis_numbers(const Header& h, const Field& f, const char* name, int dimension) {
    std::vector<double> out;
    for (std::string_view w : axis_words(h, f, name, dimension)) {
        double v;
        if (!parse_double(w, &v)) {
            throw Error(ErrorKind::Format, h.where(f),
                        std::string("'") + name + "': '" + std::string(w) + "' is not a number");
        }
        out.push_back(v);
    }
    return out;
}

// A space vector "(a,b,c)" with optional blanks; empty result for "none".
std::vector<double> parse_vector(const Header& h, const Field& f, std::string_view text) {
    text = trim(text);
    if (lower(text) == "none") return {};
    if (text.size() < 2 || text.front() != '(' || text.back() != ')') {
        throw Error(ErrorKind::Format, h.where(f),
                    "expected a vector like (1,0,0) or 'none', found '" + std::string(text) + "'");
    }
    std::vector<double> out;
    std::string_view inner = text.substr(1, text.size() - 2);
    for (;;) {
        const std::size_t comma = inner.find(',');
        double v;
        if (!parse_double(trim(inner.substr(0, comma)), &v)) {
            throw Error(ErrorKind::Format, h.where(f),
                        "bad number in vector '" + std::string(text) + "'");
        }
        out.push_back(v);
        if (comma == std::string_view::npos) break;
        inner.remove_prefix(comma + 1);
    }
    return out;
}

// The vectors of "space directions": one "(..)" or "none" per axis.
std::vector<std::vector<double>> parse_directions(const Header& h, const Field& f, int dimension) {
    std::vector<std::vector<double>> dirs;
    std::string_view rest = trim(f.value);
    while (!rest.empty()) {
        std::size_t end;
        if (rest.front() == '(') {
            end = rest.find(')');
            if (end == std::string_view::npos) {
                throw Error(ErrorKind::Format, h.where(f), "unclosed '(' in space directions");
            }
            ++end;
        } else {
            end = 0;
            while (end < rest.size() && !std::isspace(static_cast<unsigned char>(rest[end]))) ++end;
        }
        dirs.push_back(parse_vector(h, f, rest.substr(0, end)));
        rest = trim(rest.substr(end));
    }
    if (dirs.size() != std::size_t(dimension)) {
        throw Error(ErrorKind::Format, h.where(f),
                    "'space directions' needs " + std::to_string(dimension) +
                        " entries (one per axis), found " + std::to_string(dirs.size()));
    }
    return dirs;
}

// Dimension of the world space, from "space" or "space dimension" (0 if neither is given).
int space_dimension(const Header& h) {
    const Field* space = h.find("space");
    const Field* space_dim = h.find("space dimension");
    if (space && space_dim) {
        throw Error(ErrorKind::Format, h.where(*space_dim),
                    "give 'space' or 'space dimension', not both");
    }
    if (space_dim) {
        std::int64_t d;
        if (!parse_int(space_dim->value, &d) || d < 1) {
            throw Error(ErrorKind::Format, h.where(*space_dim),
                        "'space dimension' must be a positive integer");
        }
        return static_cast<int>(std::min<std::int64_t>(d, 1000));
    }
    if (!space) return 0;
    static const std::map<std::string, int> spaces = {
        {"right-anterior-superior", 3},
        {"ras", 3},
        {"left-anterior-superior", 3},
        {"las", 3},
        {"left-posterior-superior", 3},
        {"lps", 3},
        {"scanner-xyz", 3},
        {"3d-right-handed", 3},
        {"3d-left-handed", 3},
        {"right-anterior-superior-time", 4},
        {"rast", 4},
        {"left-anterior-superior-time", 4},
        {"last", 4},
        {"left-posterior-superior-time", 4},
        {"lpst", 4},
        {"scanner-xyz-time", 4},
        {"3d-right-handed-time", 4},
        {"3d-left-handed-time", 4},
    };
    const auto it = spaces.find(lower(space->value));
    if (it == spaces.end()) {
        throw Error(ErrorKind::Format, h.where(*space),
                    "unknown space '" + space->value + "' (e.g. RAS, LPS, 3D-right-handed)");
    }
    return it->second;
}

// Resolves "data file" to a single path, refusing the multi-file forms.
std::string data_file_path(const Header& h, const Field& f) {
    const std::vector<std::string_view> words = split_words(f.value);
    if (words.empty()) throw Error(ErrorKind::Format, h.where(f), "'data file' names no file");
    if (words[0] == "LIST") {
        throw Error(ErrorKind::Unsupported, h.where(f),
                    "'data file: LIST' (data split over several files) is not supported");
    }
    std::int64_t unused;
    if (words.size() >= 4 && words[0].find('%') != std::string_view::npos &&
        parse_int(words[1], &unused) && parse_int(words[2], &unused) &&
        parse_int(words[3], &unused)) {
        throw Error(ErrorKind::Unsupported, h.where(f),
                    "numbered data files ('" + std::string(words[0]) +
                        " min max step') are not supported; join them into one file");
    }
    std::filesystem::path p(f.value);
    if (p.is_relative()) p = std::filesystem::path(h.path).parent_path() / p;
    return p.string();
}

std::int64_t parse_skip(const Header& h, const char* name, std::int64_t min_value) {
    const Field* f = h.find(name);
    if (!f) return 0;
    std::int64_t v;
    if (!parse_int(f->value, &v) || v < min_value) {
        throw Error(ErrorKind::Format, h.where(*f),
                    std::string("'") + name + "' must be an integer >= " +
                        std::to_string(min_value) + ", found '" + f->value + "'");
    }
    return v;
}

// Byte offset in `path` just after `lines` newlines counted from `start`.
std::uint64_t skip_lines(const std::string& path, std::uint64_t start, std::int64_t lines,
                         std::uint64_t limit) {
    const std::uint64_t size = file_size(path);
    std::uint64_t pos = start;
    std::int64_t left = lines;
    while (left > 0) {
        if (pos >= size) {
            throw Error(ErrorKind::Format, at_byte(path, pos),
                        "file ends before the " + std::to_string(lines) +
                            " lines that 'line skip' says to skip");
        }
        const std::uint64_t n = std::min<std::uint64_t>(size - pos, 64 << 10);
        const std::vector<std::uint8_t> chunk = read_file_range(path, pos, n, limit);
        std::uint64_t i = 0;
        for (; i < n && left > 0; ++i) {
            if (chunk[i] == '\n') --left;
        }
        pos += i;
    }
    return pos;
}

std::vector<float> parse_ascii(const std::string& path, std::uint64_t offset, std::uint64_t count,
                               std::uint64_t limit) {
    const std::uint64_t size = file_size(path);
    const std::uint64_t text_bytes = offset < size ? size - offset : 0;
    check_memory_limit(path, text_bytes + 4 * count, limit);
    const std::vector<std::uint8_t> bytes = read_file_range(path, offset, text_bytes, limit);
    const char* text = reinterpret_cast<const char*>(bytes.data());
    std::vector<float> out;
    out.reserve(count);
    std::size_t i = 0;
    const auto is_sep = [](char c) {
        return c == ',' || std::isspace(static_cast<unsigned char>(c));
    };
    while (out.size() < count) {
        while (i < bytes.size() && is_sep(text[i])) ++i;
        if (i == bytes.size()) {
            throw Error(ErrorKind::Format, at_byte(path, size),
                        "ascii data ends after " + std::to_string(out.size()) + " of " +
                            std::to_string(count) + " values");
        }
        std::size_t end = i;
        while (end < bytes.size() && !is_sep(text[end])) ++end;
        double v;
        if (!parse_double(std::string_view(text + i, end - i), &v)) {
            throw Error(ErrorKind::Format, at_byte(path, offset + i),
                        "expected a number, found '" +
                            std::string(text + i, std::min<std::size_t>(end - i, 32)) + "'");
        }
        out.push_back(static_cast<float>(v));
        i = end;
    }
    return out;
}

}  // namespace

const NrrdField* NrrdHeader::find(const std::string& name) const {
    const auto it = fields.find(name);
    return it == fields.end() ? nullptr : &it->second;
}

const NrrdField& NrrdHeader::require(const std::string& name) const {
    const NrrdField* f = find(name);
    if (!f) throw Error(ErrorKind::Format, path, "missing required field '" + name + "'");
    return *f;
}

std::string NrrdHeader::where(const NrrdField& f) const { return at_line(path, f.line); }

NrrdHeader read_nrrd_header(const std::string& path, std::uint64_t memory_limit,
                            bool allow_external_files) {
    return parse_header(path, memory_limit, allow_external_files);
}

int nrrd_dimension(const NrrdHeader& h) {
    const Field& dim_field = h.require("dimension");
    std::int64_t dimension;
    if (!parse_int(dim_field.value, &dimension) || dimension < 1) {
        throw Error(ErrorKind::Format, h.where(dim_field),
                    "'dimension' must be a positive integer, found '" + dim_field.value + "'");
    }
    if (dimension > kMaxDimension) {
        throw Error(ErrorKind::Format, h.where(dim_field),
                    "dimension " + std::to_string(dimension) + " exceeds NRRD's " +
                        std::to_string(kMaxDimension) + " axes");
    }
    return int(dimension);
}

std::vector<std::int64_t> nrrd_sizes(const NrrdHeader& h, int dimension) {
    const Field& sizes_field = h.require("sizes");
    std::vector<std::int64_t> sizes(dimension);
    {
        const std::vector<std::string_view> words = axis_words(h, sizes_field, "sizes", dimension);
        for (int a = 0; a < dimension; ++a) {
            if (!parse_int(words[a], &sizes[a])) {
                throw Error(ErrorKind::Format, h.where(sizes_field),
                            "'sizes': '" + std::string(words[a]) + "' is not an integer");
            }
            if (sizes[a] < 1) {
                throw Error(ErrorKind::Format, h.where(sizes_field),
                            "'sizes' must be positive, axis " + std::to_string(a) + " has " +
                                std::to_string(sizes[a]));
            }
        }
    }
    return sizes;
}

NrrdLayout nrrd_layout(const NrrdHeader& h) {
    const Field& type_field = h.require("type");
    const std::optional<SampleType> type = parse_type(type_field.value);
    if (!type) {
        throw Error(lower(type_field.value) == "block" ? ErrorKind::Unsupported : ErrorKind::Format,
                    h.where(type_field),
                    "type '" + type_field.value + "' is not a scalar type (float, double, int...)");
    }

    const Field& enc_field = h.require("encoding");
    const std::string enc = lower(enc_field.value);
    NrrdEncoding encoding;
    if (enc == "raw") {
        encoding = NrrdEncoding::Raw;
    } else if (enc == "gzip" || enc == "gz") {
        encoding = NrrdEncoding::Gzip;
    } else if (enc == "ascii" || enc == "text" || enc == "txt") {
        encoding = NrrdEncoding::Ascii;
    } else if (enc == "hex" || enc == "bzip2" || enc == "bz2") {
        throw Error(ErrorKind::Unsupported, h.where(enc_field),
                    "encoding '" + enc_field.value +
                        "' is not supported; re-save with raw, gzip or ascii (unu save -e gzip)");
    } else {
        throw Error(
            ErrorKind::Format, h.where(enc_field),
            "unknown encoding '" + enc_field.value + "' (NRRD knows raw, ascii, hex, gzip, bzip2)");
    }

    bool big_endian = false;
    if (const Field* e = h.find("endian")) {
        const std::string v = lower(e->value);
        if (v != "little" && v != "big") {
            throw Error(ErrorKind::Format, h.where(*e),
                        "'endian' must be little or big, found '" + e->value + "'");
        }
        big_endian = v == "big";
    } else if (encoding != NrrdEncoding::Ascii && sample_size(*type) > 1) {
        throw Error(ErrorKind::Format, h.path,
                    "missing field 'endian', required for " + std::string(to_string(*type)) +
                        " data in " + enc + " encoding");
    }

    return {*type, encoding, big_endian};
}

std::optional<int> nrrd_component_axis(const NrrdHeader& h, int dimension) {
    if (const Field* kinds = h.find("kinds")) {
        // Teem's spatial kinds; any other (vector, 3-vector, covariant-vector, normal, list,
        // 2-vector, ...) holds components.
        const std::vector<std::string_view> words = axis_words(h, *kinds, "kinds", dimension);
        std::optional<int> found;
        for (int a = 0; a < dimension; ++a) {
            const std::string k = lower(words[a]);
            if (k == "space" || k == "domain" || k == "???" || k == "none") continue;
            if (found) {
                throw Error(ErrorKind::Unsupported, h.where(*kinds),
                            "kinds '" + kinds->value + "': axes " + std::to_string(*found) +
                                " and " + std::to_string(a) +
                                " both hold components; a vector field has one such axis "
                                "(kinds: vector space space space, or space space space "
                                "vector)");
            }
            found = a;
        }
        if (found) return found;
    }
    if (const Field* dirs_field = h.find("space directions")) {
        const auto dirs = parse_directions(h, *dirs_field, dimension);
        std::optional<int> found;
        for (int a = 0; a < dimension; ++a) {
            if (!dirs[a].empty()) continue;
            if (found) return std::nullopt;  // nrrd_geometry says what is wrong
            found = a;
        }
        return found;
    }
    return std::nullopt;
}

NrrdGeometry nrrd_geometry(const NrrdHeader& h, int dimension) {
    return nrrd_geometry(h, dimension, -1);
}

NrrdGeometry nrrd_geometry(const NrrdHeader& h, int dimension, int component_axis,
                           bool allow_oriented) {
    if (dimension < 3) {
        throw Error(ErrorKind::Unsupported, h.where(h.require("dimension")),
                    "dimension " + std::to_string(dimension) + ": a grid needs 3 spatial axes");
    }
    // The spatial axes in order: the last three, or all but the component axis.
    int spatial[3];
    for (int a = 0, n = 0, first = dimension - 3; a < dimension; ++a) {
        const bool space = component_axis < 0 ? a >= first : a != component_axis;
        if (space && n < 3) spatial[n++] = a;
    }
    const auto is_spatial = [&](int a) {
        return a == spatial[0] || a == spatial[1] || a == spatial[2];
    };
    NrrdGeometry g;
    const Field* dirs_field = h.find("space directions");
    const Field* origin_field = h.find("space origin");
    const Field* spacings = h.find("spacings");
    const int space_dim = space_dimension(h);
    if ((dirs_field || origin_field) && space_dim == 0) {
        throw Error(ErrorKind::Format, h.where(dirs_field ? *dirs_field : *origin_field),
                    "'space directions' and 'space origin' need a 'space' or 'space dimension'");
    }
    if (space_dim != 0 && space_dim != 3) {
        throw Error(
            ErrorKind::Unsupported, h.path,
            "space of dimension " + std::to_string(space_dim) + ": only 3D spaces are supported");
    }
    if (dirs_field && spacings) {
        throw Error(ErrorKind::Format, h.where(*spacings),
                    "'spacings' cannot be given with 'space directions' (line " +
                        std::to_string(dirs_field->line) + ")");
    }
    if (dirs_field) {
        const auto dirs = parse_directions(h, *dirs_field, dimension);
        for (int a = 0; a < dimension; ++a) {
            if (!is_spatial(a) && !dirs[a].empty()) {
                throw Error(ErrorKind::Unsupported, h.where(*dirs_field),
                            "axis " + std::to_string(a) +
                                " holds components, not space: its space direction must be "
                                "'none'");
            }
        }
        for (int a = 0; a < 3; ++a) {
            const std::vector<double>& d = dirs[spatial[a]];
            const std::string axis = "axis " + std::to_string(spatial[a]);
            if (d.size() != 3) {
                throw Error(ErrorKind::Format, h.where(*dirs_field),
                            axis + ": a spatial axis needs a 3-vector direction, found " +
                                (d.empty() ? std::string("'none'")
                                           : std::to_string(d.size()) + " components"));
            }
            // Axis-aligned: off-diagonal terms negligible next to the diagonal (writers that
            // round-trip through float leave ~1e-8 noise).
            const double diag = d[a];
            const double off = std::abs(d[(a + 1) % 3]) + std::abs(d[(a + 2) % 3]);
            if (allow_oriented && std::isfinite(diag) && std::isfinite(off) &&
                !(off <= 1e-6 * std::abs(diag))) {
                // A rotated grid: the caller resamples it; every axis must be a finite vector.
                std::array<Vec3, 3> axes;
                for (int b = 0; b < 3; ++b) {
                    const std::vector<double>& e = dirs[spatial[b]];
                    if (e.size() != 3 || !std::isfinite(e[0]) || !std::isfinite(e[1]) ||
                        !std::isfinite(e[2])) {
                        throw Error(ErrorKind::Format, h.where(*dirs_field),
                                    "axis " + std::to_string(spatial[b]) +
                                        ": a spatial axis needs a finite 3-vector direction");
                    }
                    axes[b] = {e[0], e[1], e[2]};
                }
                g.axes = axes;
                break;
            }
            if (!std::isfinite(diag) || !std::isfinite(off) || !(off <= 1e-6 * std::abs(diag))) {
                throw Error(ErrorKind::Unsupported, h.where(*dirs_field),
                            axis + " direction (" + std::to_string(d[0]) + "," +
                                std::to_string(d[1]) + "," + std::to_string(d[2]) +
                                ") is not along world axis " + std::to_string(a) +
                                ": this is a rotated (or sheared) grid, and only axis-aligned "
                                "grids are read; resample it onto axis-aligned points (ParaView: "
                                "Filters > Resample To Image, then save as .vti), or, to keep "
                                "its samples, write diagonal space directions and give seeds "
                                "and camera in the grid's own frame");
            }
            if (!(diag > 0)) {
                throw Error(ErrorKind::Unsupported, h.where(*dirs_field),
                            axis + " points backwards (spacing " + std::to_string(diag) +
                                "): flipped axes are not supported");
            }
            g.spacing[a] = diag;
        }
    } else if (spacings) {
        const std::vector<double> sp = axis_numbers(h, *spacings, "spacings", dimension);
        for (int a = 0; a < 3; ++a) {
            const double s = sp[spatial[a]];
            if (std::isnan(s)) continue;  // unknown: keep 1
            if (!std::isfinite(s) || s == 0) {
                throw Error(ErrorKind::Format, h.where(*spacings),
                            "spacing of axis " + std::to_string(spatial[a]) +
                                " must be finite and "
                                "non-zero");
            }
            if (s < 0) {
                throw Error(ErrorKind::Unsupported, h.where(*spacings),
                            "axis " + std::to_string(spatial[a]) + " has negative spacing " +
                                std::to_string(s) + ": flipped axes are not supported");
            }
            g.spacing[a] = s;
        }
    }

    if (origin_field) {
        const std::vector<double> o = parse_vector(h, *origin_field, origin_field->value);
        if (o.size() != 3 || !std::isfinite(o[0]) || !std::isfinite(o[1]) || !std::isfinite(o[2])) {
            throw Error(ErrorKind::Format, h.where(*origin_field),
                        "'space origin' must be a finite 3-vector like (0,0,0)");
        }
        g.origin = {o[0], o[1], o[2]};
    } else if (const Field* mins = h.find("axis mins")) {
        const std::vector<double> m = axis_numbers(h, *mins, "axis mins", dimension);
        std::vector<std::string_view> centers;
        if (const Field* c = h.find("centers")) centers = axis_words(h, *c, "centers", dimension);
        for (int a = 0; a < 3; ++a) {
            if (std::isnan(m[spatial[a]])) continue;
            if (!std::isfinite(m[spatial[a]])) {
                throw Error(ErrorKind::Format, h.where(*mins), "axis mins must be finite");
            }
            // A cell-centred axis's min is the cell's edge; its first sample is half a cell in.
            const bool cell = !centers.empty() && lower(centers[spatial[a]]) == "cell";
            g.origin[a] = m[spatial[a]] + (cell ? 0.5 * g.spacing[a] : 0.0);
        }
    }
    return g;
}

std::vector<float> read_nrrd_samples(const NrrdHeader& h, const NrrdLayout& layout,
                                     std::uint64_t values, std::uint64_t limit) {
    const std::string& path = h.path;
    const SampleType type = layout.type;
    const NrrdEncoding encoding = layout.encoding;
    const bool big_endian = layout.big_endian;

    // Where the data is.
    std::string data_path = path;
    std::uint64_t data_start = 0;
    if (const Field* f = h.find("data file")) {
        data_path = data_file_path(h, *f);
        std::error_code ec;
        if (!std::filesystem::is_regular_file(data_path, ec)) {
            // As written, and where a relative name was looked for (beside the header).
            throw Error(ErrorKind::Io, h.where(*f),
                        "data file '" + shown(f->value) + "'" +
                            (data_path != f->value ? " (" + data_path + ")" : "") +
                            " does not exist or is not a file");
        }
    } else if (h.data_offset) {
        data_start = *h.data_offset;
    } else {
        throw Error(ErrorKind::Format, at_line(path, h.last_line),
                    "header has neither a 'data file' field nor a blank line followed by data");
    }
    const std::int64_t line_skip = parse_skip(h, "line skip", 0);
    const std::int64_t byte_skip = parse_skip(h, "byte skip", -1);
    if (byte_skip == -1 && encoding != NrrdEncoding::Raw) {
        throw Error(ErrorKind::Unsupported, h.where(*h.find("byte skip")),
                    "'byte skip: -1' (data at the end of the file) only works with raw encoding");
    }
    const std::uint64_t after_lines = skip_lines(data_path, data_start, line_skip, limit);
    const std::uint64_t data_bytes = values * sample_size(type);

    std::vector<float> data;
    switch (encoding) {
        case NrrdEncoding::Raw: {
            std::uint64_t offset =
                after_lines + std::uint64_t(std::max<std::int64_t>(0, byte_skip));
            if (byte_skip == -1) {
                const std::uint64_t size = file_size(data_path);
                if (size < after_lines || size - after_lines < data_bytes) {
                    throw Error(ErrorKind::Format, at_byte(data_path, size),
                                "data ends early: needs " + std::to_string(data_bytes) +
                                    " bytes at the end of the file, it has " +
                                    std::to_string(size > after_lines ? size - after_lines : 0) +
                                    " after the header");
                }
                offset = size - data_bytes;
            }
            data = read_samples(data_path, offset, values, type, big_endian, limit);
            break;
        }
        case NrrdEncoding::Gzip: {
            const std::uint64_t size = file_size(data_path);
            const std::uint64_t packed = size > after_lines ? size - after_lines : 0;
            const std::uint64_t inflated = std::uint64_t(byte_skip) + data_bytes;
            check_memory_limit(data_path, packed + inflated + 4 * values, limit);
            const std::vector<std::uint8_t> compressed =
                read_file_range(data_path, after_lines, packed, limit);
            // byte skip counts bytes of the decompressed stream (as teem reads it).
            const std::vector<std::uint8_t> raw =
                inflate_bytes(compressed.data(), compressed.size(), inflated, limit,
                              at_byte(data_path, after_lines) + " (gzip data)");
            data.resize(values);
            decode_samples(raw.data() + byte_skip, values, type, big_endian, data.data());
            break;
        }
        case NrrdEncoding::Ascii:
            data = parse_ascii(data_path, after_lines + std::uint64_t(byte_skip), values, limit);
            break;
    }
    return data;
}

}  // namespace tracevol
