#include "core/image/image_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/image/image_io_module.h"
#include "core/io/atomic_file.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace tracevol {

namespace fs = std::filesystem;

namespace {

// Beyond this many values a file is not a frame or a golden image of ours.
constexpr std::uint64_t kMaxReadValues = std::uint64_t(1) << 28;

std::string lower_extension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

void require_extension(const std::string& path, const char* ext, const char* format) {
    if (lower_extension(path) != ext)
        throw Error(ErrorKind::InvalidArgument, path,
                    std::string(format) + " output needs a " + ext + " file name");
}

void check(const image_codec::CodecStatus& status, const std::string& path) {
    if (!status.ok) throw Error(status.kind, path, status.message);
}

}  // namespace

Rgba8Image quantize_rgba8(const Image& image, int threads) {
    check_image(image, "image");
    Rgba8Image out;
    out.width = image.width;
    out.height = image.height;
    out.rgba.resize(image.rgba.size());
    parallel_for(
        image.rgba.size(), threads,
        [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) out.rgba[i] = quantize_unorm8(image.rgba[i]);
        },
        std::size_t(1) << 18);
    return out;
}

void write_png(const std::string& path, const Rgba8Image& image) {
    require_extension(path, ".png", "PNG");
    if (image.width <= 0 || image.height <= 0 ||
        image.rgba.size() != std::size_t(image.width) * std::size_t(image.height) * 4)
        throw Error(ErrorKind::InvalidArgument, path, "pixel data does not match the size");
    image_codec::Codec& codec = image_codec_module();
    write_named_file_atomically(path, [&](const std::string& tmp) {
        check(codec.write_png_rgba8(tmp, image.width, image.height, image.rgba.data()), path);
    });
}

void write_png(const std::string& path, const Image& image) {
    check_image(image, path);
    require_extension(path, ".png", "PNG");
    write_png(path, quantize_rgba8(image));
}

void write_exr(const std::string& path, const Image& image) {
    check_image(image, path);
    require_extension(path, ".exr", "EXR");
    const bool with_depth = !image.depth.empty();
    const int channels = with_depth ? 5 : 4;
    const std::vector<float> premultiplied = premultiplied_rgba(image);
    std::vector<float> pixels(pixel_count(image) * channels);
    for (std::size_t p = 0; p < pixel_count(image); ++p) {
        for (int c = 0; c < 4; ++c) pixels[p * channels + c] = premultiplied[p * 4 + c];
        if (with_depth) pixels[p * channels + 4] = image.depth[p];
    }

    image_codec::Codec& codec = image_codec_module();
    write_named_file_atomically(path, [&](const std::string& tmp) {
        check(codec.write_exr(tmp, image.width, image.height, with_depth, pixels.data()), path);
    });
}

void write_image(const std::string& path, const Image& image) {
    const std::string ext = lower_extension(path);
    if (ext == ".png") return write_png(path, image);
    if (ext == ".exr") return write_exr(path, image);
    throw Error(ErrorKind::Unsupported, path,
                "unknown image extension '" + ext + "' (expected .png or .exr)");
}

namespace {

std::unique_ptr<image_codec::InputFile> open_input(const std::string& path) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) throw Error(ErrorKind::Io, path, "no such image file");
    std::unique_ptr<image_codec::InputFile> in;
    check(image_codec_module().open(path, &in), path);
    return in;
}

int channel_index(const image_codec::FileSpec& spec, const char* name) {
    for (int c = 0; c < spec.nchannels; ++c)
        if (spec.channel_names[std::size_t(c)] == name) return c;
    return -1;
}

}  // namespace

Image read_image(const std::string& path) {
    auto in = open_input(path);
    const image_codec::FileSpec spec = in->spec();
    if (spec.deep || spec.depth > 1)
        throw Error(ErrorKind::Unsupported, path, "deep and volume images are not supported");
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
        throw Error(ErrorKind::Format, path, "image has no pixels");
    const std::uint64_t values =
        std::uint64_t(spec.width) * std::uint64_t(spec.height) * std::uint64_t(spec.nchannels);
    if (values > kMaxReadValues)
        throw Error(ErrorKind::LimitExceeded, path,
                    std::to_string(spec.width) + "x" + std::to_string(spec.height) + "x" +
                        std::to_string(spec.nchannels) + " values exceed the limit of " +
                        std::to_string(kMaxReadValues));

    const int nch = spec.nchannels;
    std::vector<float> data(values);
    // 8-bit files are read as bytes and converted here, so a PNG reads back as exactly the
    // floats quantized_8bit() produces.
    if (spec.uint8) {
        std::vector<std::uint8_t> bytes(values);
        check(in->read_pixels(true, bytes.data()), path);
        std::transform(bytes.begin(), bytes.end(), data.begin(), unorm8_to_float);
    } else {
        check(in->read_pixels(false, data.data()), path);
    }
    in.reset();  // closes the file

    int rgb[3] = {channel_index(spec, "R"), channel_index(spec, "G"), channel_index(spec, "B")};
    if (rgb[0] < 0 && rgb[1] < 0 && rgb[2] < 0) {
        int grey = channel_index(spec, "Y");
        if (grey < 0 && nch <= 2) grey = 0;  // unnamed grey (+ alpha)
        rgb[0] = rgb[1] = rgb[2] = grey;
    }
    const int alpha = spec.alpha_channel >= 0 ? spec.alpha_channel : channel_index(spec, "A");
    const int z = spec.z_channel >= 0 ? spec.z_channel : channel_index(spec, "Z");
    // OIIO hands PNG over unassociated because we asked (and then says so in the spec); every
    // other format with alpha (OpenEXR above all) stores colour premultiplied.
    const bool associated = alpha >= 0 && !spec.unassociated_alpha;

    Image image;
    image.width = spec.width;
    image.height = spec.height;
    const std::size_t n = pixel_count(image);
    image.rgba.resize(n * 4);
    if (z >= 0) image.depth.resize(n);
    for (std::size_t p = 0; p < n; ++p) {
        const float* px = &data[p * std::size_t(nch)];
        float* out = &image.rgba[p * 4];
        const float a = alpha >= 0 ? px[alpha] : 1.0f;
        for (int c = 0; c < 3; ++c) {
            const float v = rgb[c] >= 0 ? px[rgb[c]] : 0.0f;
            out[c] = !associated ? v : (a > 0 ? v / a : 0.0f);
        }
        out[3] = a;
        if (z >= 0) image.depth[p] = px[z];
    }
    return image;
}

ImageFileInfo read_image_info(const std::string& path) {
    auto in = open_input(path);
    const image_codec::FileSpec& spec = in->spec();
    ImageFileInfo info;
    info.format = spec.format;
    info.width = spec.width;
    info.height = spec.height;
    info.channel_names = spec.channel_names;
    info.channel_types = spec.channel_types;
    return info;
}

}  // namespace tracevol
