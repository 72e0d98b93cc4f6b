// The text and byte scanner shared by the VTK legacy readers (STRUCTURED_POINTS fields and
// POLYDATA lines): buffered reading with line counting, byte offsets for errors, tokens, and
// cheap seeks; plus what both do the same: number tokens, the header preamble, skipping an
// array they do not load, and the errors about an array's data. Internal to those readers. Depends
// on core/io/file_bytes.h and core/util/error.h.
#pragma once

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol::vtk_legacy {

inline constexpr std::size_t kBufferBytes = 1 << 16;
// No line of a legacy header is anywhere near this long; a longer one means binary garbage.
inline constexpr std::size_t kMaxLineBytes = 1 << 16;

struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
};

inline bool is_space(int c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
}

inline std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

// VTK writes names with '%XX' escapes for spaces and other special characters.
inline std::string decode_name(const std::string& s) {
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size() &&
            std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
            out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            out += s[i];
        }
    }
    return out;
}

// Buffered reading with line counting, byte offsets and cheap seeks within the buffer.
class Scanner {
public:
    explicit Scanner(const std::string& path) : path_(path), size_(file_size(path)) {
        file_.reset(std::fopen(path.c_str(), "rb"));
        if (!file_) {
            throw Error(ErrorKind::Io, path, std::string("cannot open: ") + std::strerror(errno));
        }
        buf_.resize(kBufferBytes);
    }

    std::uint64_t size() const { return size_; }
    std::uint64_t offset() const { return buf_start_ + pos_; }
    std::uint64_t line() const { return line_; }
    std::uint64_t remaining() const { return size_ - std::min(size_, offset()); }
    // Line and offset where the last token began.
    std::uint64_t token_line() const { return tok_line_; }
    std::uint64_t token_offset() const { return tok_offset_; }

    // Next whitespace-separated token; false at the end of the file.
    bool next_token(std::string* tok) {
        tok->clear();
        int c;
        while ((c = peek()) >= 0 && is_space(c)) advance();
        if (c < 0) return false;
        tok_line_ = line_;
        tok_offset_ = offset();
        for (;;) {
            std::size_t end = pos_;
            while (end < len_ && !is_space(buf_[end])) ++end;
            tok->append(reinterpret_cast<const char*>(&buf_[pos_]), end - pos_);
            pos_ = end;
            if (tok->size() > kMaxLineBytes) {
                throw Error(ErrorKind::Format, at_line(path_, tok_line_),
                            "token longer than " + std::to_string(kMaxLineBytes) +
                                " bytes: not a VTK legacy file, or corrupt");
            }
            if (pos_ < len_ || !fill()) return true;
        }
    }

    // The rest of the current line, without its '\n' (and a trailing '\r'); false at the end
    // of the file when nothing is left.
    bool read_line(std::string* line) {
        line->clear();
        if (peek() < 0) return false;
        tok_line_ = line_;
        tok_offset_ = offset();
        int c;
        while ((c = peek()) >= 0) {
            advance();
            if (c == '\n') break;
            line->push_back(static_cast<char>(c));
            if (line->size() > kMaxLineBytes) {
                throw Error(ErrorKind::Format, at_line(path_, tok_line_),
                            "line longer than " + std::to_string(kMaxLineBytes) +
                                " bytes: not a VTK legacy file, or corrupt");
            }
        }
        if (!line->empty() && line->back() == '\r') line->pop_back();
        return true;
    }

    // Moves to `target`, where the line number is `line` (both from earlier calls).
    void seek(std::uint64_t target, std::uint64_t line) {
        line_ = line;
        if (target >= buf_start_ && target <= buf_start_ + len_) {
            pos_ = static_cast<std::size_t>(target - buf_start_);
            return;
        }
        if (fseeko(file_.get(), static_cast<off_t>(target), SEEK_SET) != 0) {
            throw Error(ErrorKind::Io, at_byte(path_, target), "cannot seek");
        }
        buf_start_ = target;
        pos_ = len_ = 0;
    }

    void skip_bytes(std::uint64_t n) { seek(offset() + n, line_); }

    void read_bytes(std::uint8_t* dst, std::size_t n) {
        while (n > 0) {
            if (pos_ == len_ && !fill()) {
                throw Error(ErrorKind::Format, at_byte(path_, offset()), "file ends early");
            }
            const std::size_t k = std::min(n, len_ - pos_);
            std::memcpy(dst, &buf_[pos_], k);
            pos_ += k;
            dst += k;
            n -= k;
        }
    }

    // Up to n of the next bytes, without moving.
    std::string peek_bytes(std::size_t n) {
        const std::uint64_t at = offset(), line = line_;
        std::string out(static_cast<std::size_t>(std::min<std::uint64_t>(n, remaining())), '\0');
        read_bytes(reinterpret_cast<std::uint8_t*>(out.data()), out.size());
        seek(at, line);
        return out;
    }

private:
    int peek() {
        if (pos_ == len_ && !fill()) return -1;
        return buf_[pos_];
    }
    void advance() {
        if (buf_[pos_] == '\n') ++line_;
        ++pos_;
    }
    bool fill() {
        buf_start_ += len_;
        pos_ = 0;
        len_ = std::fread(buf_.data(), 1, buf_.size(), file_.get());
        if (len_ == 0 && std::ferror(file_.get())) {
            throw Error(ErrorKind::Io, at_byte(path_, buf_start_), "read error");
        }
        return len_ > 0;
    }

    std::string path_;
    std::uint64_t size_;
    std::unique_ptr<std::FILE, FileCloser> file_;
    std::vector<std::uint8_t> buf_;
    std::uint64_t buf_start_ = 0;  // file offset of buf_[0]
    std::size_t pos_ = 0, len_ = 0;
    std::uint64_t line_ = 1;
    std::uint64_t tok_line_ = 1, tok_offset_ = 0;
};

// A real number token: from_chars, with a leading '+' allowed (but not "+-"); a finite literal
// too large or small for from_chars is read with strtod.
inline bool parse_real(const std::string& t, double* v) {
    const char* b = t.data();
    const char* e = t.data() + t.size();
    if (b != e && *b == '+') {
        ++b;
        if (b != e && *b == '-') return false;
    }
    const auto [p, ec] = std::from_chars(b, e, *v);
    // Out of range means a finite but huge or tiny literal; from_chars leaves *v alone.
    if (ec == std::errc::result_out_of_range) {
        *v = std::strtod(t.c_str(), nullptr);
        return p == e;
    }
    return ec == std::errc() && p == e;
}

// How a legacy array's values are stored: numbers, bits (packed in BINARY files) or strings.
enum class ValueKind { Number, Bit, String };

// The errors about one array's data, `what` naming it ("array 'velocity'", "'LINES'").
[[noreturn]] inline void not_a_number(const Scanner& s, const std::string& path,
                                      const std::string& what, const std::string& token) {
    throw Error(ErrorKind::Format, at_line(path, s.token_line()),
                "expected a number in " + what + ", got '" + token + "'");
}

[[noreturn]] inline void ascii_ends(const Scanner& s, const std::string& path,
                                    const std::string& what, std::uint64_t got,
                                    std::uint64_t want) {
    throw Error(ErrorKind::Format, at_line(path, s.line()),
                "file ends early: " + what + " has " + std::to_string(got) + " of its " +
                    std::to_string(want) + " values");
}

inline void require_bytes(const Scanner& s, const std::string& path, const std::string& what,
                          std::uint64_t bytes) {
    if (bytes > s.remaining()) {
        throw Error(ErrorKind::Format, at_byte(path, s.size()),
                    "file ends early: " + what + " needs " + std::to_string(bytes) +
                        " bytes from byte " + std::to_string(s.offset()) + ", the file has " +
                        std::to_string(s.remaining()) + " left");
    }
}

// Reads past `values` values of an array whose header was just read: `binary_bytes` bytes of
// numbers or bits in a BINARY file; in an ASCII file numbers, each checked, so that a short
// array is reported where it ends rather than at whatever keyword is then taken for its data;
// strings in either. Clears *lines_valid once binary data has been passed (line numbers mean
// nothing after it).
inline void skip_array_values(Scanner& s, const std::string& path, const std::string& what,
                              std::uint64_t values, ValueKind kind, std::uint64_t binary_bytes,
                              bool binary, bool* lines_valid) {
    if (kind == ValueKind::String && !binary) {
        // One string per line (VTK escapes spaces), so empty strings are empty lines.
        std::string rest, line;
        s.read_line(&rest);
        for (std::uint64_t i = 0; i < values; ++i)
            if (!s.read_line(&line)) ascii_ends(s, path, what, i, values);
        return;
    }
    if (kind == ValueKind::String) {
        *lines_valid = false;
        // Each string is its length (big-endian, the top two bits of the first byte saying
        // whether it takes 1, 2, 4 or 8 bytes) followed by its bytes.
        for (std::uint64_t i = 0; i < values; ++i) {
            std::uint8_t b[8];
            require_bytes(s, path, what, 1);
            s.read_bytes(b, 1);
            const int tag = b[0] >> 6;
            const std::size_t extra = tag == 3 ? 0 : tag == 2 ? 1 : tag == 1 ? 3 : 7;
            require_bytes(s, path, what, extra);
            s.read_bytes(b + 1, extra);
            std::uint64_t len = b[0] & 0x3f;  // the tag bits are zero for 8-byte lengths
            for (std::size_t k = 1; k <= extra; ++k) len = (len << 8) | b[k];
            require_bytes(s, path, what, len);
            s.skip_bytes(len);
        }
        return;
    }
    if (binary) {
        require_bytes(s, path, what, binary_bytes);
        s.skip_bytes(binary_bytes);
        *lines_valid = false;
        return;
    }
    std::string t;
    double v;
    for (std::uint64_t i = 0; i < values; ++i) {
        if (!s.next_token(&t)) ascii_ends(s, path, what, i, values);
        if (!parse_real(t, &v)) not_a_number(s, path, what, t);
    }
}

// " x.y " with from_chars (sscanf's %d is undefined on overflow). A part too large for an int
// reads as INT_MAX, which read_preamble reports as an unsupported version.
inline bool parse_version(const std::string& v, int* major, int* minor) {
    const char* p = v.data();
    const char* const end = v.data() + v.size();
    const auto part = [&](int* out) {
        const auto [next, ec] = std::from_chars(p, end, *out);
        if (ec == std::errc::result_out_of_range) {
            *out = std::numeric_limits<int>::max();
        } else if (ec != std::errc()) {
            return false;
        }
        p = next;
        return true;
    };
    while (p < end && is_space(*p)) ++p;
    if (!part(major) || p == end || *p++ != '.' || !part(minor)) return false;
    while (p < end && is_space(*p)) ++p;
    return p == end;
}

// The four header lines of a legacy file: magic and version (2.0 to 5.1), title, ASCII or
// BINARY, and DATASET `dataset` (lower case, e.g. "polydata"). Returns true for BINARY.
// `needs` ends the message for another dataset type ("only STRUCTURED_POINTS is supported");
// `also` lists other accepted types (space-separated), and `found` receives the type read
// (lower case).
inline bool read_preamble(Scanner& s, const std::string& path, const std::string& dataset,
                          const std::string& needs, const std::string& also = "",
                          std::string* found = nullptr) {
    auto fail = [&](ErrorKind kind, const std::string& message) {
        throw Error(kind, at_line(path, s.token_line()), message);
    };
    auto token = [&](const char* what) {
        std::string t;
        if (!s.next_token(&t)) {
            throw Error(ErrorKind::Format, at_line(path, s.line()),
                        std::string("file ends early: expected ") + what);
        }
        return t;
    };
    std::string line;
    s.read_line(&line);
    static constexpr char kMagic[] = "# vtk DataFile Version";
    if (line.compare(0, sizeof(kMagic) - 1, kMagic) != 0) {
        throw Error(
            ErrorKind::Format, at_line(path, 1),
            "not a VTK legacy file: the first line must start with '" + std::string(kMagic) + "'");
    }
    const std::string version = line.substr(sizeof(kMagic) - 1);
    int major = 0, minor = 0;
    if (!parse_version(version, &major, &minor)) {
        throw Error(ErrorKind::Format, at_line(path, 1),
                    "garbled version '" + version + "' in the VTK legacy header");
    }
    // Range-check the parts before combining them: a huge major would overflow.
    if (major < 2 || major > 5 || minor < 0 || minor > 9 || major * 10 + minor > 51) {
        throw Error(ErrorKind::Unsupported, at_line(path, 1),
                    "VTK legacy file version " + std::to_string(major) + "." +
                        std::to_string(minor) + "; supported are 2.0 to 5.1");
    }
    if (!s.read_line(&line)) {
        throw Error(ErrorKind::Format, at_line(path, 2), "file ends after the header line");
    }
    bool binary = false;
    const std::string mode = lower(token("ASCII or BINARY"));
    if (mode == "binary") {
        binary = true;
    } else if (mode != "ascii") {
        fail(ErrorKind::Format, "expected ASCII or BINARY on line 3, got '" + mode + "'");
    }
    const std::string keyword = lower(token("DATASET"));
    if (keyword == "field") {
        fail(ErrorKind::Unsupported, "file holds only FIELD data (a vtkDataObject); " + needs);
    }
    if (keyword != "dataset") fail(ErrorKind::Format, "expected DATASET, got '" + keyword + "'");
    const std::string type = token("dataset type");
    if (lower(type) != dataset &&
        (also.empty() || (" " + also + " ").find(" " + lower(type) + " ") == std::string::npos))
        fail(ErrorKind::Unsupported, "dataset type is " + type + "; " + needs);
    if (found) *found = lower(type);
    return binary;
}

}  // namespace tracevol::vtk_legacy
