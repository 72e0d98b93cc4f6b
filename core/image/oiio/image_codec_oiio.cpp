// libtracevol_image_oiio.so: the image codec of core/image/image_codec.h on OpenImageIO, loaded
// by image_io_module.cpp with dlopen on first use, so that a process that writes or reads no
// image never maps OpenImageIO's ~260 libraries. It exports one symbol (the entry of
// image_codec.h) and catches everything: no exception leaves it.
#include <OpenImageIO/imageio.h>

#include <exception>
#include <memory>
#include <string>

#include "core/image/image_codec.h"

namespace tracevol::image_codec {
namespace {

constexpr const char* kFixedExrDateTime = "2000:01:01 00:00:00";

CodecStatus failure(ErrorKind kind, std::string message) {
    return CodecStatus{false, kind, std::move(message)};
}

// OIIO keeps errors per thread; every failure fetches (and so clears) them.
std::string or_unknown(std::string oiio_text) {
    return oiio_text.empty() ? "unknown OpenImageIO error" : oiio_text;
}

template <typename Body>
CodecStatus guarded(Body&& body) {
    try {
        return body();
    } catch (const std::exception& e) {
        return failure(ErrorKind::Internal, std::string("OpenImageIO threw: ") + e.what());
    } catch (...) {
        return failure(ErrorKind::Internal, "OpenImageIO threw a non-standard exception");
    }
}

// Opens, writes and closes one image at `path`.
CodecStatus write_with_oiio(const std::string& path, const char* format,
                            const OIIO::ImageSpec& spec, OIIO::TypeDesc data_type,
                            const void* data) {
    auto out = OIIO::ImageOutput::create(path);
    if (!out)
        return failure(ErrorKind::Unsupported, std::string("OpenImageIO cannot write ") + format +
                                                   ": " + or_unknown(OIIO::geterror()));
    if (!out->open(path, spec))
        return failure(ErrorKind::Io, std::string("cannot open ") + format +
                                          " for writing: " + or_unknown(out->geterror()));
    const bool wrote = out->write_image(data_type, data);
    const bool closed = out->close();
    if (!wrote || !closed)
        return failure(ErrorKind::Io,
                       std::string("cannot write ") + format + ": " + or_unknown(out->geterror()));
    return {};
}

class OiioInputFile final : public InputFile {
public:
    OiioInputFile(std::unique_ptr<OIIO::ImageInput> in, FileSpec spec)
        : in_(std::move(in)), spec_(std::move(spec)) {}
    ~OiioInputFile() override {
        if (in_) in_->close();
    }
    const FileSpec& spec() const override { return spec_; }
    CodecStatus read_pixels(bool as_uint8, void* dst) override {
        return guarded([&] {
            const OIIO::TypeDesc type = as_uint8 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT;
            if (!in_->read_image(0, 0, 0, spec_.nchannels, type, dst))
                return failure(ErrorKind::Format,
                               "cannot decode pixels: " + or_unknown(in_->geterror()));
            return CodecStatus{};
        });
    }

private:
    std::unique_ptr<OIIO::ImageInput> in_;
    FileSpec spec_;
};

class OiioCodec final : public Codec {
public:
    std::string library_version() const override {
        return std::string("OpenImageIO ") + OIIO_VERSION_STRING;
    }

    CodecStatus write_png_rgba8(const std::string& path, int width, int height,
                                const std::uint8_t* rgba) override {
        return guarded([&] {
            OIIO::ImageSpec spec(width, height, 4, OIIO::TypeDesc::UINT8);
            spec.attribute("oiio:UnassociatedAlpha", 1);  // our alpha is straight already
            spec.attribute("oiio:dither", 0);
            spec.attribute("png:compressionLevel", 6);
            // Every row filtered by Sub (PNG_FILTER_SUB) instead of libpng's choice per row among
            // all five: within 2% of its size on tracevol's frames, a third less time to encode
            // (1080p: 89 -> 56 ms; docs/performance.md, "PNG rows filtered by Sub").
            spec.attribute("png:filter", 0x10);
            // No DateTime, no colour space: the file depends on the pixels only.
            return write_with_oiio(path, "PNG", spec, OIIO::TypeDesc::UINT8, rgba);
        });
    }

    CodecStatus write_exr(const std::string& path, int width, int height, bool with_depth,
                          const float* pixels) override {
        return guarded([&] {
            OIIO::ImageSpec spec(width, height, with_depth ? 5 : 4, OIIO::TypeDesc::HALF);
            spec.channelnames = {"R", "G", "B", "A"};
            spec.channelformats.assign(4, OIIO::TypeDesc::HALF);
            spec.alpha_channel = 3;
            if (with_depth) {
                spec.channelnames.push_back("Z");
                spec.channelformats.push_back(OIIO::TypeDesc::FLOAT);
                spec.z_channel = 4;
            }
            spec.attribute("compression", "zip");
            // OIIO stamps EXRs with the current time (capDate) unless told one: a fixed date
            // keeps the bytes a function of the pixels.
            spec.attribute("DateTime", kFixedExrDateTime);
            return write_with_oiio(path, "EXR", spec, OIIO::TypeDesc::FLOAT, pixels);
        });
    }

    CodecStatus open(const std::string& path, std::unique_ptr<InputFile>* out) override {
        return guarded([&] {
            OIIO::ImageSpec config;
            // Ask for straight alpha where the format stores it (PNG); see read_image.
            config.attribute("oiio:UnassociatedAlpha", 1);
            auto in = OIIO::ImageInput::open(path, &config);
            if (!in)
                return failure(ErrorKind::Format,
                               "cannot read image: " + or_unknown(OIIO::geterror()));
            const OIIO::ImageSpec& s = in->spec();
            FileSpec f;
            f.format = in->format_name();
            f.width = s.width;
            f.height = s.height;
            f.nchannels = s.nchannels;
            f.deep = s.deep;
            f.depth = s.depth;
            f.uint8 = s.format == OIIO::TypeDesc::UINT8 && s.channelformats.empty();
            f.alpha_channel = s.alpha_channel;
            f.z_channel = s.z_channel;
            // OIIO hands PNG over unassociated because we asked (and then says so in the spec).
            f.unassociated_alpha = s.get_int_attribute("oiio:UnassociatedAlpha", 0) != 0;
            for (int c = 0; c < s.nchannels; ++c) {
                f.channel_names.push_back(s.channelnames[std::size_t(c)]);
                f.channel_types.push_back(s.channelformat(c).c_str());
            }
            *out = std::make_unique<OiioInputFile>(std::move(in), std::move(f));
            return CodecStatus{};
        });
    }
};

}  // namespace
}  // namespace tracevol::image_codec

extern "C" __attribute__((visibility("default"))) tracevol::image_codec::Codec*
tracevol_image_codec(int abi) {
    if (abi != tracevol::image_codec::kAbiVersion) return nullptr;
    static tracevol::image_codec::OiioCodec codec;
    return &codec;
}
