// Tests of the binary16 conversion: every half round-trips, every rounding boundary (the
// midpoint between each pair of neighbouring halfs) rounds to even and its float neighbours
// round to the nearer half, plus subnormals, overflow, NaN and the round-up variant.
#include "core/trace/half_float.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

namespace tracevol {
namespace {

bool is_half_nan(std::uint16_t h) { return (h & 0x7c00u) == 0x7c00u && (h & 0x3ffu) != 0; }

float bits_to_float(std::uint32_t x) {
    float f;
    std::memcpy(&f, &x, 4);
    return f;
}

TEST(HalfFloat, KnownValues) {
    EXPECT_EQ(float_to_half(0.0f), 0x0000);
    EXPECT_EQ(float_to_half(-0.0f), 0x8000);
    EXPECT_EQ(float_to_half(1.0f), 0x3c00);
    EXPECT_EQ(float_to_half(-2.0f), 0xc000);
    EXPECT_EQ(float_to_half(0.5f), 0x3800);
    EXPECT_EQ(float_to_half(65504.0f), 0x7bff);   // the largest half
    EXPECT_EQ(float_to_half(65519.99f), 0x7bff);  // below the midpoint to 65536
    EXPECT_EQ(float_to_half(65520.0f), 0x7c00);   // the midpoint: to even, which is inf
    EXPECT_EQ(float_to_half(-1e10f), 0xfc00);
    EXPECT_EQ(float_to_half(std::numeric_limits<float>::infinity()), 0x7c00);
    EXPECT_EQ(float_to_half(-std::numeric_limits<float>::infinity()), 0xfc00);
    EXPECT_EQ(float_to_half(std::ldexp(1.0f, -14)), 0x0400);  // the smallest normal
    EXPECT_EQ(float_to_half(std::ldexp(1.0f, -24)), 0x0001);  // the smallest subnormal
    EXPECT_EQ(float_to_half(std::ldexp(3.0f, -24)), 0x0003);
    EXPECT_EQ(float_to_half(std::ldexp(1.0f, -25)), 0x0000);   // tie with 0: to even
    EXPECT_EQ(float_to_half(std::ldexp(3.0f, -25)), 0x0002);   // tie 1 / 2: to even
    EXPECT_EQ(float_to_half(std::ldexp(1.5f, -25)), 0x0001);   // above the tie
    EXPECT_EQ(float_to_half(-std::ldexp(1.0f, -26)), 0x8000);  // underflow keeps the sign
    EXPECT_EQ(float_to_half(std::numeric_limits<float>::denorm_min()), 0x0000);
    EXPECT_EQ(float_to_half(std::ldexp(1023.0f, -24)), 0x03ff);  // the largest subnormal
    // 1 + 2^-11 is the tie between 1 and 1 + 2^-10: to even (1); just above goes up.
    EXPECT_EQ(float_to_half(1.0f + std::ldexp(1.0f, -11)), 0x3c00);
    EXPECT_EQ(float_to_half(std::nextafter(1.0f + std::ldexp(1.0f, -11), 2.0f)), 0x3c01);
    EXPECT_EQ(float_to_half(1.0f + 3 * std::ldexp(1.0f, -11)), 0x3c02);  // tie 0x3c01/2: even
    EXPECT_FLOAT_EQ(half_to_float(0x3555), 0.333251953125f);
    EXPECT_EQ(half_to_float(0x0001), std::ldexp(1.0f, -24));
    EXPECT_EQ(half_to_float(0x83ff), -std::ldexp(1023.0f, -24));
}

TEST(HalfFloat, NaNStaysNaN) {
    EXPECT_TRUE(is_half_nan(float_to_half(std::numeric_limits<float>::quiet_NaN())));
    // A signalling NaN whose payload sits below the bits a half keeps.
    EXPECT_TRUE(is_half_nan(float_to_half(bits_to_float(0x7f800001u))));
    EXPECT_TRUE(is_half_nan(float_to_half(bits_to_float(0xff800001u))));
    EXPECT_EQ(float_to_half(bits_to_float(0xff800001u)) & 0x8000u, 0x8000u);
    EXPECT_TRUE(std::isnan(half_to_float(0x7e00)));
    EXPECT_TRUE(std::isnan(half_to_float(0x7c01)));
    EXPECT_TRUE(std::isinf(half_to_float(0x7c00)));
}

TEST(HalfFloat, EveryHalfRoundTrips) {
    for (std::uint32_t h = 0; h < 0x10000u; ++h) {
        const auto x = static_cast<std::uint16_t>(h);
        const float f = half_to_float(x);
        if (is_half_nan(x)) {
            ASSERT_TRUE(std::isnan(f)) << h;
            ASSERT_TRUE(is_half_nan(float_to_half(f))) << h;
            continue;
        }
        ASSERT_EQ(float_to_half(f), x) << h;
    }
}

TEST(HalfFloat, EveryRoundingBoundaryGoesToNearestEven) {
    // Between each pair of neighbouring finite halfs a < b (both signs, subnormals included,
    // and 65504 -> inf, whose midpoint is 65520): the midpoint (exact in float: 12 bits) goes to
    // the even one, the floats just below and above it to a and b.
    for (std::uint32_t h = 0; h < 0x7c00u; ++h) {
        for (std::uint32_t sign : {0u, 0x8000u}) {
            const auto a = static_cast<std::uint16_t>(sign | h);
            const auto b = static_cast<std::uint16_t>(sign | (h + 1));
            const double fa = half_to_float(a);
            const double fb = h + 1 == 0x7c00u ? (sign ? -65536.0 : 65536.0) : half_to_float(b);
            const auto mid = static_cast<float>(0.5 * (fa + fb));
            ASSERT_EQ(double(mid), 0.5 * (fa + fb));
            ASSERT_EQ(float_to_half(mid), (h & 1u) ? b : a) << h;
            ASSERT_EQ(float_to_half(std::nextafter(mid, float(fa))), a) << h;
            ASSERT_EQ(float_to_half(std::nextafter(mid, float(fb))), b) << h;
        }
    }
}

#ifdef __FLT16_MANT_DIG__
TEST(HalfFloat, AgreesWithTheCompilersFloat16) {
    // A sweep over all float bit patterns (every 4099th) against the compiler's conversion.
    for (std::uint64_t x = 0; x < (std::uint64_t(1) << 32); x += 4099) {
        const float f = bits_to_float(static_cast<std::uint32_t>(x));
        const _Float16 g = static_cast<_Float16>(f);
        std::uint16_t ref;
        std::memcpy(&ref, &g, 2);
        const std::uint16_t h = float_to_half(f);
        if (std::isnan(f)) {
            ASSERT_TRUE(is_half_nan(h));
        } else {
            ASSERT_EQ(h, ref) << std::hexfloat << f;
        }
    }
}
#endif

TEST(HalfFloat, RoundUpGivesTheSmallestHalfNotBelow) {
    for (float f : {0.023622047f, 1.0f, 0.1f, 3e-6f, 65504.0f, 65000.3f, -0.3f, -1e-7f, 0.0f}) {
        const std::uint16_t h = float_to_half_up(f);
        EXPECT_GE(half_to_float(h), f) << f;
        // The next half down is below f.
        const float below = half_to_float(h) == 0 ? -std::ldexp(1.0f, -24)
                            : (h & 0x8000u)       ? half_to_float(static_cast<std::uint16_t>(h + 1))
                                            : half_to_float(static_cast<std::uint16_t>(h - 1));
        EXPECT_LT(below, f) << f;
    }
    EXPECT_EQ(float_to_half_up(1.0f), 0x3c00);
    EXPECT_EQ(float_to_half_up(std::nextafter(1.0f, 2.0f)), 0x3c01);
    EXPECT_EQ(float_to_half_up(70000.0f), 0x7c00);
    EXPECT_EQ(float_to_half_up(-std::ldexp(1.0f, -30)), 0x8000);  // -0 >= -2^-30
}

TEST(HalfFloat, TheBulkConversionGivesTheScalarBitsForEveryKindOfFloat) {
    // Bit patterns from every exponent (subnormals, NaNs with payloads and infinities
    // included), each with low mantissas around the rounding point, in a run whose length is
    // no multiple of eight (the tail goes through the scalar path).
    std::vector<float> values;
    for (std::uint32_t sign : {0u, 0x80000000u})
        for (std::uint32_t e = 0; e < 256; ++e)
            for (std::uint32_t m : {0u, 1u, 0xfffu, 0x1000u, 0x1001u, 0x2000u, 0x3000u, 0x7fe000u,
                                    0x7ff000u, 0x7fffffu, 0x400000u, 0x12345u}) {
                const std::uint32_t x = sign | e << 23 | m;
                float f;
                std::memcpy(&f, &x, 4);
                values.push_back(f);
            }
    values.push_back(1.0f);
    ASSERT_NE(values.size() % 8, 0u);
    for (float scale : {1.0f, 0.25f, 3.0f, 1e-3f}) {
        std::vector<std::uint16_t> bulk(values.size());
        floats_to_half(values.data(), values.size(), scale, bulk.data());
        for (std::size_t i = 0; i < values.size(); ++i) {
            const float x = scale != 1 ? values[i] * scale : values[i];
            ASSERT_EQ(bulk[i], float_to_half(x)) << i << " " << values[i] << " x " << scale;
        }
    }
}

// Every one of the 2^32 floats (17 s on one core of this project's VM, so not in the suite):
// tracevol_core_tests --gtest_also_run_disabled_tests --gtest_filter='*EveryFloat*'.
TEST(HalfFloat, DISABLED_TheBulkConversionGivesTheScalarBitsForEveryFloat) {
    constexpr std::size_t kBlock = std::size_t(1) << 20;
    std::vector<float> in(kBlock);
    std::vector<std::uint16_t> out(kBlock);
    std::uint64_t differ = 0;
    for (std::uint64_t base = 0; base < (std::uint64_t(1) << 32); base += kBlock) {
        for (std::size_t j = 0; j < kBlock; ++j) {
            const auto x = static_cast<std::uint32_t>(base + j);
            std::memcpy(&in[j], &x, 4);
        }
        floats_to_half(in.data(), kBlock, 1.0f, out.data());
        for (std::size_t j = 0; j < kBlock; ++j) differ += out[j] != float_to_half(in[j]);
    }
    EXPECT_EQ(differ, 0u);
}

TEST(HalfFloat, ArrayConversionIsElementWise) {
    std::vector<float> values;
    for (int i = 0; i < 200000; ++i)
        values.push_back(std::ldexp(float(i % 977) - 488, i % 40 - 30));
    const std::vector<std::uint16_t> one = floats_to_half(values, 1);
    const std::vector<std::uint16_t> many = floats_to_half(values, 3);
    ASSERT_EQ(one.size(), values.size());
    EXPECT_EQ(one, many);
    for (std::size_t i = 0; i < values.size(); i += 97) EXPECT_EQ(one[i], float_to_half(values[i]));
}

}  // namespace
}  // namespace tracevol
