#include "core/util/base64.h"

#include <array>
#include <cctype>
#include <cstdio>

#include "core/util/error.h"

namespace tracevol {

namespace {

constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
constexpr std::uint8_t kInvalid = 0xff;
constexpr std::uint8_t kPad = 0xfe;

constexpr std::array<std::uint8_t, 256> make_table() {
    std::array<std::uint8_t, 256> t{};
    for (auto& v : t) v = kInvalid;
    for (int i = 0; i < 64; ++i) t[static_cast<unsigned char>(kAlphabet[i])] = std::uint8_t(i);
    t['='] = kPad;
    return t;
}
constexpr std::array<std::uint8_t, 256> kTable = make_table();

std::string describe(char c) {
    const auto u = static_cast<unsigned char>(c);
    char buf[32];
    if (std::isprint(u) && u != '\'') {
        std::snprintf(buf, sizeof buf, "'%c'", c);
    } else {
        std::snprintf(buf, sizeof buf, "byte 0x%02x", u);
    }
    return buf;
}

}  // namespace

std::size_t base64_decode(std::string_view text, std::uint8_t* out, const std::string& path,
                          std::uint64_t base_offset) {
    const std::size_t n = text.size();
    std::size_t written = 0;
    for (std::size_t q = 0; q < n; q += 4) {
        if (n - q < 4) {
            throw Error(ErrorKind::Format, at_byte(path, base_offset + q),
                        "base64 data ends inside a 4-character group (" + std::to_string(n) +
                            " characters)");
        }
        std::uint8_t v[4];
        int pads = 0;
        for (int c = 0; c < 4; ++c) {
            v[c] = kTable[static_cast<unsigned char>(text[q + c])];
            if (v[c] == kInvalid) {
                throw Error(ErrorKind::Format, at_byte(path, base_offset + q + c),
                            "invalid base64 character " + describe(text[q + c]));
            }
            if (v[c] == kPad) {
                // '=' may only fill the last one or two places of the final group.
                if (c < 2 || q + 4 != n) {
                    throw Error(ErrorKind::Format, at_byte(path, base_offset + q + c),
                                "base64 padding '=' in the middle of the data");
                }
                ++pads;
                v[c] = 0;
            } else if (pads > 0) {
                throw Error(ErrorKind::Format, at_byte(path, base_offset + q + c),
                            "base64 character after padding '='");
            }
        }
        const std::uint32_t bits = (std::uint32_t(v[0]) << 18) | (std::uint32_t(v[1]) << 12) |
                                   (std::uint32_t(v[2]) << 6) | std::uint32_t(v[3]);
        out[written++] = std::uint8_t(bits >> 16);
        if (pads < 2) out[written++] = std::uint8_t(bits >> 8);
        if (pads < 1) out[written++] = std::uint8_t(bits);
    }
    return written;
}

std::vector<std::uint8_t> base64_decode(std::string_view text, const std::string& path,
                                        std::uint64_t base_offset) {
    std::vector<std::uint8_t> out(base64_max_decoded_size(text.size() + 3));
    out.resize(base64_decode(text, out.data(), path, base_offset));
    return out;
}

std::string base64_encode(const std::uint8_t* data, std::size_t size) {
    std::string out;
    out.reserve(base64_encoded_size(size));
    for (std::size_t i = 0; i < size; i += 3) {
        const std::size_t left = size - i;
        std::uint32_t bits = std::uint32_t(data[i]) << 16;
        if (left > 1) bits |= std::uint32_t(data[i + 1]) << 8;
        if (left > 2) bits |= std::uint32_t(data[i + 2]);
        out += kAlphabet[(bits >> 18) & 63];
        out += kAlphabet[(bits >> 12) & 63];
        out += left > 1 ? kAlphabet[(bits >> 6) & 63] : '=';
        out += left > 2 ? kAlphabet[bits & 63] : '=';
    }
    return out;
}

}  // namespace tracevol
