#include "core/image/image.h"

#include <cmath>
#include <limits>
#include <utility>

#include "core/util/error.h"

namespace tracevol {

Image make_image(int width, int height, bool with_depth) {
    if (width <= 0 || height <= 0)
        throw Error(
            ErrorKind::InvalidArgument, "make_image",
            "size " + std::to_string(width) + "x" + std::to_string(height) + " is not positive");
    Image image;
    image.width = width;
    image.height = height;
    image.rgba.assign(pixel_count(image) * 4, 0.0f);
    if (with_depth) image.depth.assign(pixel_count(image), std::numeric_limits<float>::infinity());
    return image;
}

std::size_t pixel_count(const Image& image) {
    if (image.width <= 0 || image.height <= 0) return 0;
    return std::size_t(image.width) * std::size_t(image.height);
}

void check_image(const Image& image, const std::string& context) {
    const std::string size = std::to_string(image.width) + "x" + std::to_string(image.height);
    if (image.width <= 0 || image.height <= 0)
        throw Error(ErrorKind::InvalidArgument, context, "image size " + size + " is not positive");
    const std::size_t n = pixel_count(image);
    if (image.rgba.size() != n * 4)
        throw Error(ErrorKind::InvalidArgument, context,
                    "image " + size + " needs " + std::to_string(n * 4) + " RGBA values, has " +
                        std::to_string(image.rgba.size()));
    if (!image.depth.empty() && image.depth.size() != n)
        throw Error(ErrorKind::InvalidArgument, context,
                    "image " + size + " needs 0 or " + std::to_string(n) + " depth values, has " +
                        std::to_string(image.depth.size()));
}

Image from_premultiplied(int width, int height, std::vector<float> premultiplied_rgba,
                         std::vector<float> depth) {
    Image image;
    image.width = width;
    image.height = height;
    image.rgba = std::move(premultiplied_rgba);
    image.depth = std::move(depth);
    check_image(image, "from_premultiplied");
    for (std::size_t i = 0; i < image.rgba.size(); i += 4) {
        const float a = image.rgba[i + 3];
        for (int c = 0; c < 3; ++c) image.rgba[i + c] = a > 0 ? image.rgba[i + c] / a : 0.0f;
    }
    return image;
}

std::vector<float> premultiplied_rgba(const Image& image) {
    std::vector<float> out = image.rgba;
    for (std::size_t i = 0; i + 3 < out.size(); i += 4)
        for (int c = 0; c < 3; ++c) out[i + c] *= out[i + 3];
    return out;
}

std::uint8_t quantize_unorm8(float x) {
    if (!(x > 0)) return 0;  // also NaN
    if (x >= 1) return 255;
    return std::uint8_t(std::floor(double(x) * 255.0 + 0.5));
}

Image quantized_8bit(const Image& image) {
    Image out = image;
    for (float& v : out.rgba) v = unorm8_to_float(quantize_unorm8(v));
    return out;
}

}  // namespace tracevol
