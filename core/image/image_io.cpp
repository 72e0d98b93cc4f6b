#include "core/image/image_io.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/io/atomic_file.h"
#include "core/util/error.h"

namespace tracevol {

namespace fs = std::filesystem;

namespace {

// Beyond this many values a file is not a frame or a golden image of ours.
constexpr std::uint64_t kMaxReadValues = std::uint64_t(1) << 28;
constexpr const char* kFixedExrDateTime = "2000:01:01 00:00:00";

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

// OIIO keeps errors per thread; every failure fetches (and so clears) them.
std::string or_unknown(std::string oiio_text) {
    return oiio_text.empty() ? "unknown OpenImageIO error" : oiio_text;
}

// Opens, writes and closes one image at `tmp_path`; errors name the final `path`.
void write_with_oiio(const std::string& path, const std::string& tmp_path, const char* format,
                     const OIIO::ImageSpec& spec, OIIO::TypeDesc data_type, const void* data) {
    auto out = OIIO::ImageOutput::create(tmp_path);
    if (!out)
        throw Error(ErrorKind::Unsupported, path,
                    std::string("OpenImageIO cannot write ") + format + ": " +
                        or_unknown(OIIO::geterror()));
    if (!out->open(tmp_path, spec))
        throw Error(
            ErrorKind::Io, path,
            std::string("cannot open ") + format + " for writing: " + or_unknown(out->geterror()));
    const bool wrote = out->write_image(data_type, data);
    const bool closed = out->close();
    if (!wrote || !closed)
        throw Error(ErrorKind::Io, path,
                    std::string("cannot write ") + format + ": " + or_unknown(out->geterror()));
}

}  // namespace

void write_png(const std::string& path, const Image& image) {
    check_image(image, path);
    require_extension(path, ".png", "PNG");
    std::vector<std::uint8_t> pixels(image.rgba.size());
    std::transform(image.rgba.begin(), image.rgba.end(), pixels.begin(), quantize_unorm8);

    OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:UnassociatedAlpha", 1);  // our alpha is straight already: keep it
    spec.attribute("oiio:dither", 0);
    spec.attribute("png:compressionLevel", 6);
    // No DateTime, no colour space: the file depends on the pixels only.
    write_named_file_atomically(path, [&](const std::string& tmp) {
        write_with_oiio(path, tmp, "PNG", spec, OIIO::TypeDesc::UINT8, pixels.data());
    });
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

    OIIO::ImageSpec spec(image.width, image.height, channels, OIIO::TypeDesc::HALF);
    spec.channelnames = {"R", "G", "B", "A"};
    spec.channelformats.assign(4, OIIO::TypeDesc::HALF);
    spec.alpha_channel = 3;
    if (with_depth) {
        spec.channelnames.push_back("Z");
        spec.channelformats.push_back(OIIO::TypeDesc::FLOAT);
        spec.z_channel = 4;
    }
    spec.attribute("compression", "zip");
    // OIIO stamps EXRs with the current time (capDate) unless told one: a fixed date keeps the
    // bytes a function of the pixels.
    spec.attribute("DateTime", kFixedExrDateTime);
    write_named_file_atomically(path, [&](const std::string& tmp) {
        write_with_oiio(path, tmp, "EXR", spec, OIIO::TypeDesc::FLOAT, pixels.data());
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

std::unique_ptr<OIIO::ImageInput> open_input(const std::string& path) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) throw Error(ErrorKind::Io, path, "no such image file");
    OIIO::ImageSpec config;
    // Ask for straight alpha where the format stores it (PNG); see read_image.
    config.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(path, &config);
    if (!in)
        throw Error(ErrorKind::Format, path, "cannot read image: " + or_unknown(OIIO::geterror()));
    return in;
}

int channel_index(const OIIO::ImageSpec& spec, const char* name) {
    for (int c = 0; c < spec.nchannels; ++c)
        if (spec.channelnames[std::size_t(c)] == name) return c;
    return -1;
}

}  // namespace

Image read_image(const std::string& path) {
    auto in = open_input(path);
    const OIIO::ImageSpec spec = in->spec();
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
    if (spec.format == OIIO::TypeDesc::UINT8 && spec.channelformats.empty()) {
        std::vector<std::uint8_t> bytes(values);
        if (!in->read_image(0, 0, 0, nch, OIIO::TypeDesc::UINT8, bytes.data()))
            throw Error(ErrorKind::Format, path,
                        "cannot decode pixels: " + or_unknown(in->geterror()));
        std::transform(bytes.begin(), bytes.end(), data.begin(), unorm8_to_float);
    } else if (!in->read_image(0, 0, 0, nch, OIIO::TypeDesc::FLOAT, data.data())) {
        throw Error(ErrorKind::Format, path, "cannot decode pixels: " + or_unknown(in->geterror()));
    }
    in->close();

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
    const bool associated = alpha >= 0 && spec.get_int_attribute("oiio:UnassociatedAlpha", 0) == 0;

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
    const OIIO::ImageSpec& spec = in->spec();
    ImageFileInfo info;
    info.format = in->format_name();
    info.width = spec.width;
    info.height = spec.height;
    for (int c = 0; c < spec.nchannels; ++c) {
        info.channel_names.push_back(spec.channelnames[std::size_t(c)]);
        info.channel_types.push_back(spec.channelformat(c).c_str());
    }
    in->close();
    return info;
}

}  // namespace tracevol
