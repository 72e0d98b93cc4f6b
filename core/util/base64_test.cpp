#include "core/util/base64.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/error.h"

namespace tracevol {
namespace {

std::vector<std::uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }

std::string encode(const std::string& s) {
    return base64_encode(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
}

// Decoding `text` must fail with a Format error naming "where" and containing `needle`.
void expect_decode_error(const std::string& text, const std::string& where,
                         const std::string& needle) {
    try {
        base64_decode(text, "data.vti", 100);
        ADD_FAILURE() << "no error decoding '" << text << "'";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Format);
        EXPECT_EQ(e.context(), where) << e.what();
        EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
            << "expected '" << needle << "' in: " << e.what();
    }
}

// RFC 4648, section 10.
TEST(Base64, Rfc4648TestVectors) {
    const std::pair<const char*, const char*> vectors[] = {
        {"", ""},
        {"f", "Zg=="},
        {"fo", "Zm8="},
        {"foo", "Zm9v"},
        {"foob", "Zm9vYg=="},
        {"fooba", "Zm9vYmE="},
        {"foobar", "Zm9vYmFy"},
    };
    for (const auto& [plain, coded] : vectors) {
        EXPECT_EQ(encode(plain), coded);
        EXPECT_EQ(base64_decode(coded, "x", 0), bytes_of(plain)) << coded;
    }
}

TEST(Base64, RoundTripsEveryByteValueAtEveryLength) {
    std::vector<std::uint8_t> all(256);
    for (int i = 0; i < 256; ++i) all[i] = static_cast<std::uint8_t>(255 - i);
    for (std::size_t n = 0; n <= all.size(); ++n) {
        const std::string text = base64_encode(all.data(), n);
        ASSERT_EQ(text.size(), base64_encoded_size(n));
        const std::vector<std::uint8_t> back = base64_decode(text, "x", 0);
        ASSERT_EQ(back, std::vector<std::uint8_t>(all.begin(), all.begin() + n)) << n;
    }
}

TEST(Base64, BothAlphabetEndsDecode) {
    // '+' and '/' are 62 and 63: all ones.
    EXPECT_EQ(base64_decode("++//", "x", 0), (std::vector<std::uint8_t>{0xfb, 0xef, 0xff}));
    EXPECT_EQ(base64_decode("AAAA", "x", 0), (std::vector<std::uint8_t>{0, 0, 0}));
}

TEST(Base64, BufferOverloadReturnsBytesWritten) {
    std::uint8_t out[6] = {9, 9, 9, 9, 9, 9};
    EXPECT_EQ(base64_decode("Zm9vYg==", out, "x", 0), 4u);
    EXPECT_EQ(out[0], 'f');
    EXPECT_EQ(out[3], 'b');
    EXPECT_EQ(out[4], 9);  // untouched past the decoded bytes
}

TEST(Base64, SizeHelpers) {
    EXPECT_EQ(base64_encoded_size(0), 0u);
    EXPECT_EQ(base64_encoded_size(1), 4u);
    EXPECT_EQ(base64_encoded_size(3), 4u);
    EXPECT_EQ(base64_encoded_size(4), 8u);
    EXPECT_EQ(base64_max_decoded_size(0), 0u);
    EXPECT_EQ(base64_max_decoded_size(8), 6u);
    EXPECT_EQ(base64_max_decoded_size(7), 3u);
}

TEST(Base64, BadCharacterNamesItsByteOffset) {
    expect_decode_error("Zm9v!mFy", "data.vti:byte 104", "invalid base64 character '!'");
    expect_decode_error("Zm9vYm\x01y", "data.vti:byte 106", "byte 0x01");
    // Whitespace is not part of a stream; the VTK reader splits streams on it first.
    expect_decode_error("Zm9v Zm9v", "data.vti:byte 104", "invalid base64 character ' '");
    expect_decode_error("Zm9v-_==", "data.vti:byte 104", "'-'");  // base64url is not accepted
}

TEST(Base64, PartialGroupIsAnError) {
    expect_decode_error("Zm9vYg", "data.vti:byte 104", "4-character group");
    expect_decode_error("Z", "data.vti:byte 100", "4-character group");
}

TEST(Base64, PaddingOnlyAtTheEnd) {
    expect_decode_error("Zg==Zm9v", "data.vti:byte 102", "padding '=' in the middle");
    expect_decode_error("=AAA", "data.vti:byte 100", "padding");
    expect_decode_error("A===", "data.vti:byte 101", "padding");
    expect_decode_error("Zg=a", "data.vti:byte 103", "after padding");
}

}  // namespace
}  // namespace tracevol
