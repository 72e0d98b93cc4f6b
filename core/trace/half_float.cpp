#include "core/trace/half_float.h"

#include <cstring>

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#include <immintrin.h>
#define TRACEVOL_HAS_F16C_PATH 1
#endif

#include "core/util/large_array.h"
#include "core/util/parallel.h"

namespace tracevol {

std::uint16_t float_to_half(float f) {
    std::uint32_t x;
    std::memcpy(&x, &f, 4);
    const auto sign = static_cast<std::uint16_t>((x >> 16) & 0x8000u);
    const std::uint32_t a = x & 0x7fffffffu;
    if (a >= 0x7f800000u) {
        if (a == 0x7f800000u) return sign | 0x7c00u;
        // NaN: set the quiet bit so that a payload living in the low bits cannot turn into inf.
        return static_cast<std::uint16_t>(sign | 0x7e00u | ((a >> 13) & 0x3ffu));
    }
    // 65520 = 65504 + half an ulp: the tie goes to the even neighbour, 65536 = inf.
    if (a >= 0x477ff000u) return sign | 0x7c00u;
    const int e = static_cast<int>(a >> 23);       // biased float exponent
    if (e >= 113) {                                // |f| >= 2^-14: a normal half
        const std::uint32_t r = a - (112u << 23);  // rebias the exponent from 127 to 15
        std::uint32_t q = r >> 13;
        const std::uint32_t rem = r & 0x1fffu;
        if (rem > 0x1000u || (rem == 0x1000u && (q & 1u))) ++q;  // a carry bumps the exponent
        return static_cast<std::uint16_t>(sign | q);
    }
    if (e < 102) return sign;  // below 2^-25, half the smallest subnormal: rounds to zero
    // Subnormal half: the value in units of 2^-24, m 2^(e - 150) / 2^-24 = m >> (126 - e).
    const std::uint32_t m = (a & 0x7fffffu) | 0x800000u;
    const int shift = 126 - e;  // 14 .. 24
    std::uint32_t q = m >> shift;
    const std::uint32_t rem = m & ((1u << shift) - 1);
    const std::uint32_t mid = 1u << (shift - 1);
    if (rem > mid || (rem == mid && (q & 1u))) ++q;  // q = 0x400 is the smallest normal
    return static_cast<std::uint16_t>(sign | q);
}

std::uint16_t float_to_half_up(float f) {
    const std::uint16_t h = float_to_half(f);
    if (!(half_to_float(h) < f)) return h;  // also NaN
    if (h == 0x8000u) return 0x0001u;       // -0 -> the smallest positive subnormal
    return h & 0x8000u ? static_cast<std::uint16_t>(h - 1) : static_cast<std::uint16_t>(h + 1);
}

namespace {

#ifdef TRACEVOL_HAS_F16C_PATH
// AVX (with the OS saving its registers, which __builtin_cpu_supports checks) and F16C (CPUID
// leaf 1, ECX bit 29: clang 14's __builtin_cpu_supports does not know "f16c").
bool cpu_has_f16c() {
    static const bool has = [] {
        unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
        return __builtin_cpu_supports("avx") && __get_cpuid(1, &eax, &ebx, &ecx, &edx) &&
               (ecx & bit_F16C) != 0;
    }();
    return has;
}

// The whole groups of eight; returns how many were converted.
__attribute__((target("avx,f16c"))) std::size_t floats_to_half_f16c(const float* in, std::size_t n,
                                                                    float scale,
                                                                    std::uint16_t* out) {
    constexpr int kNearestEven = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
    const __m256 s = _mm256_set1_ps(scale);
    const bool scaled = scale != 1;
    std::size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        __m256 x = _mm256_loadu_ps(in + i);
        if (scaled) x = _mm256_mul_ps(x, s);  // the scalar path's one float multiply
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), _mm256_cvtps_ph(x, kNearestEven));
    }
    return i;
}

#endif

}  // namespace

void floats_to_half(const float* in, std::size_t n, float scale, std::uint16_t* out) {
    std::size_t i = 0;
#ifdef TRACEVOL_HAS_F16C_PATH
    if (cpu_has_f16c()) i = floats_to_half_f16c(in, n, scale, out);
#endif
    if (scale != 1)
        for (; i < n; ++i) out[i] = float_to_half(in[i] * scale);
    else
        for (; i < n; ++i) out[i] = float_to_half(in[i]);
}

std::vector<std::uint16_t> floats_to_half(std::span<const float> values, int threads) {
    std::vector<std::uint16_t> out;
    assign_large(out, values.size(), std::uint16_t(0));
    parallel_for(
        values.size(), threads,
        [&](std::size_t b, std::size_t e) {
            floats_to_half(values.data() + b, e - b, 1.0f, out.data() + b);
        },
        1 << 16);
    return out;
}

}  // namespace tracevol
