// IEEE 754 binary16 ("half float") conversion for the GL RGB16F / RGBA16F textures the renderer
// uploads: float -> half rounds to nearest, ties to even, with subnormals, overflow to infinity
// and NaN kept NaN (quiet, top payload bits kept). Bit manipulation only, so the result does
// not depend on the FPU's rounding mode or flush-to-zero flags. Depends on nothing.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace tracevol {

std::uint16_t float_to_half(float f);
float half_to_float(std::uint16_t h);  // exact: every half is a float
// The smallest half >= f (f finite; NaN gives NaN): a sentinel encoded this way still compares
// >= the float it stands for after the upload.
std::uint16_t float_to_half_up(float f);

// Element-wise float_to_half, multithreaded (threads = 0: all hardware threads).
std::vector<std::uint16_t> floats_to_half(std::span<const float> values, int threads = 0);

}  // namespace tracevol
