#include "core/field/readers/sample_decode.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace tracevol {
namespace {

TEST(SampleDecode, DoublesBeyondFloatRangeBecomeInfinite) {
    const double in[4] = {1e300, -1e300, 0.25, std::numeric_limits<double>::quiet_NaN()};
    std::uint8_t bytes[sizeof in];
    std::memcpy(bytes, in, sizeof in);
    float out[4];
    decode_samples(bytes, 4, SampleType::Float64, /*big_endian=*/!host_is_little_endian(), out);
    EXPECT_EQ(out[0], std::numeric_limits<float>::infinity());
    EXPECT_EQ(out[1], -std::numeric_limits<float>::infinity());
    EXPECT_EQ(out[2], 0.25f);
    EXPECT_TRUE(std::isnan(out[3]));
}

TEST(SampleDecode, IntegersConvertByValueInEitherByteOrder) {
    const std::uint8_t be[4] = {0xff, 0xfe, 0x01, 0x00};  // int16 big-endian: -2, 256
    float out[2];
    decode_samples(be, 2, SampleType::Int16, /*big_endian=*/true, out);
    EXPECT_EQ(out[0], -2.0f);
    EXPECT_EQ(out[1], 256.0f);
    decode_samples(be, 2, SampleType::UInt16, /*big_endian=*/false, out);
    EXPECT_EQ(out[0], 65279.0f);  // 0xfeff
    EXPECT_EQ(out[1], 1.0f);
}

}  // namespace
}  // namespace tracevol
