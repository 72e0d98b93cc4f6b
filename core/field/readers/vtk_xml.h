// The small XML tokenizer of the VTK XML readers (vti_reader.cpp, vtk_collection_reader.cpp):
// elements, quoted attributes with entities decoded, character data, file offsets throughout;
// the declaration, processing instructions, comments and DOCTYPE are skipped unread (no
// external entities). Just enough XML for what VTK writes. Depends on core/util/error.h.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol::vtk_xml {

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

inline bool is_name_char(char c) {
    const auto u = static_cast<unsigned char>(c);
    return (u >= 'a' && u <= 'z') || (u >= 'A' && u <= 'Z') || (u >= '0' && u <= '9') || c == '_' ||
           c == ':' || c == '-' || c == '.' || u >= 0x80;
}

// A character or short excerpt as it may be shown in a message.
inline std::string shown(std::string_view s, std::size_t max = 24) {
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

inline std::vector<std::string_view> split_words(std::string_view s) {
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

inline std::string_view trim(std::string_view s) {
    while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
}

template <typename T>
inline bool parse_integer(std::string_view s, T* out) {
    s = trim(s);
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    if (s.empty()) return false;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
    return ec == std::errc() && end == s.data() + s.size();
}

// Locale-independent; accepts a leading '+', and nan/inf as iostreams write them.
inline bool parse_double(std::string_view s, double* out) {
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

inline void append_utf8(std::string* out, std::uint32_t cp) {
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
inline bool parse_char_ref(std::string_view s, std::uint32_t* cp) {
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
inline std::string decode_entities(std::string_view v) {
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

// The text of a small XML file that names other files (a .vtm, .pvt*, .pvd), read whole: one
// of more than max_bytes is refused as LimitExceeded, `what` saying what it is ("a .pvd
// collection") and `names` what it names ("its datasets").
inline std::string read_summary_text(const std::string& path, std::uint64_t max_bytes,
                                     const std::string& what, const std::string& names) {
    const std::uint64_t size = file_size(path);
    if (size > max_bytes) {
        throw Error(ErrorKind::LimitExceeded, path,
                    what + " of " + std::to_string(size) + " bytes; it names " + names +
                        " and should be a few KiB (at most " + std::to_string(max_bytes >> 20) +
                        " MiB)");
    }
    const std::vector<std::uint8_t> bytes = read_file_range(path, 0, size, max_bytes);
    return std::string(bytes.begin(), bytes.end());
}

// The root tag of a VTK XML file: <VTKFile>, else a Format error at its byte. Returns its
// type attribute (null when there is none).
inline const XmlAttr* vtk_file_type(const std::string& path, const XmlTag& root) {
    if (root.name != "VTKFile") {
        throw Error(ErrorKind::Format, at_byte(path, root.offset),
                    "not a VTK XML file: the root element is <" + root.name + ">");
    }
    return root.find("type");
}

}  // namespace tracevol::vtk_xml
