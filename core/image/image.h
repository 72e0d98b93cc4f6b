// tracevol::Image: a rendered frame as a plain struct (float RGBA with straight alpha, optional
// first-hit depth), plus conversions from the renderer's premultiplied colour and the one 8-bit
// quantisation rule shared by PNG output and golden comparison. Standard library only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tracevol {

struct Image {
    int width = 0, height = 0;
    // width * height * 4 floats, R G B A per pixel, rows top to bottom (row 0 is the top of the
    // picture), pixels left to right. Alpha is straight (unassociated): colour is not multiplied
    // by alpha. Nominal range [0, 1]; writers clamp, the struct does not.
    std::vector<float> rgba;
    // Either empty (no depth) or width * height first-hit distances along the view ray, in
    // world units, same pixel order as rgba; +infinity where the ray hit nothing.
    std::vector<float> depth;
};

// A width x height image of transparent black, with a depth plane of +inf if `with_depth`.
Image make_image(int width, int height, bool with_depth = false);

std::size_t pixel_count(const Image& image);

// Throws Error(InvalidArgument, context) unless width and height are positive and rgba and depth
// have the sizes documented above.
void check_image(const Image& image, const std::string& context);

// From premultiplied RGBA (what front-to-back compositing produces): colour is divided by alpha
// where alpha > 0 and set to 0 where alpha <= 0 (such a pixel has no defined colour).
Image from_premultiplied(int width, int height, std::vector<float> premultiplied_rgba,
                         std::vector<float> depth = {});

// The image's RGBA with colour multiplied by alpha: the form OpenEXR stores and the form golden
// comparison measures.
std::vector<float> premultiplied_rgba(const Image& image);

// The 8-bit rule of write_png: round half up of clamp(x, 0, 1) * 255; NaN becomes 0.
std::uint8_t quantize_unorm8(float x);
inline float unorm8_to_float(std::uint8_t q) { return float(q) / 255.0f; }

// The image as write_png would store it and read_image would return it: every RGBA value
// replaced by unorm8_to_float(quantize_unorm8(x)). Depth is kept unchanged.
Image quantized_8bit(const Image& image);

}  // namespace tracevol
