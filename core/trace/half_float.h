// IEEE 754 binary16 ("half float") conversion for the GL RGB16F / RGBA16F textures the renderer
// uploads: float -> half rounds to nearest, ties to even, with subnormals, overflow to infinity
// and NaN kept NaN (quiet, top payload bits kept). Bit manipulation only, so the result does
// not depend on the FPU's rounding mode or flush-to-zero flags. Depends on nothing.
#pragma once

#include <bit>
#include <cstdint>
#include <span>
#include <vector>

namespace tracevol {

std::uint16_t float_to_half(float f);
// Exact: every half is a float. Inline: the raycaster's staging widens every voxel's d with it
// and l_rate reads seven per voxel (an out-of-line call was half of their time).
inline float half_to_float(std::uint16_t h) {
    const std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000u) << 16;
    const std::uint32_t e = (h >> 10) & 0x1fu;
    std::uint32_t m = h & 0x3ffu;
    std::uint32_t x;
    if (e == 31) {
        x = sign | 0x7f800000u | (m << 13);
    } else if (e != 0) {
        x = sign | ((e + 112) << 23) | (m << 13);
    } else if (m == 0) {
        x = sign;
    } else {
        // Subnormal: shift the leading one up to the implicit bit, one exponent step each.
        int shift = 0;
        while (!(m & 0x400u)) {
            m <<= 1;
            ++shift;
        }
        x = sign | static_cast<std::uint32_t>(113 - shift) << 23 | ((m & 0x3ffu) << 13);
    }
    return std::bit_cast<float>(x);
}
// The smallest half >= f (f finite; NaN gives NaN): a sentinel encoded this way still compares
// >= the float it stands for after the upload.
std::uint16_t float_to_half_up(float f);

// Element-wise float_to_half, multithreaded (threads = 0: all hardware threads).
std::vector<std::uint16_t> floats_to_half(std::span<const float> values, int threads = 0);

// out[i] = float_to_half(in[i] * scale) (scale 1: in[i] as it is) for i < n, on one thread.
// Where the CPU has F16C, eight at a time with
// its conversion instructions (round to nearest even, given by the instruction, not by MXCSR;
// the same bits as float_to_half for every float, checked exhaustively, and half_to_float is
// exact either way): 0.3 ns a value against 2.8 on this project's VM.
void floats_to_half(const float* in, std::size_t n, float scale, std::uint16_t* out);

}  // namespace tracevol
