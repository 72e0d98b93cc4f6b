// The boundary between tracevol_image and its codec module, libtracevol_image_oiio.so, the one
// place that links OpenImageIO (and so its ~260 shared libraries): plain data and a pure-virtual
// codec. No exception crosses it; the module returns a CodecStatus and image_io.cpp throws.
// Header-only; depends on core/util/error.h for ErrorKind only (the module links nothing of
// ours). Both sides are built by one CMake build, so they share a compiler and a libstdc++.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/util/error.h"

namespace tracevol::image_codec {

// Bumped whenever anything in this header changes; a module of another version is refused.
constexpr int kAbiVersion = 1;
// The module's one exported symbol: `extern "C" Codec* tracevol_image_codec(int abi)`, which
// returns the process-wide codec, or nullptr when `abi` is not its kAbiVersion.
constexpr const char* kEntrySymbol = "tracevol_image_codec";

struct CodecStatus {
    bool ok = true;
    ErrorKind kind = ErrorKind::Io;
    std::string message;  // the library's words; the caller adds the path
};

// What an opened file holds, as OpenImageIO's ImageSpec says it.
struct FileSpec {
    std::string format;  // "png", "openexr"
    int width = 0, height = 0, nchannels = 0;
    bool deep = false;
    int depth = 1;       // > 1: a volume image
    bool uint8 = false;  // every channel is 8-bit unsigned
    int alpha_channel = -1, z_channel = -1;
    bool unassociated_alpha = false;  // colour is not premultiplied (oiio:UnassociatedAlpha)
    std::vector<std::string> channel_names, channel_types;
};

class InputFile {
public:
    virtual ~InputFile() = default;
    virtual const FileSpec& spec() const = 0;
    // Every channel of subimage 0 into `dst` (width * height * nchannels values): bytes when
    // `as_uint8`, else floats.
    virtual CodecStatus read_pixels(bool as_uint8, void* dst) = 0;
};

class Codec {
public:
    virtual ~Codec() = default;
    // "OpenImageIO 2.4.7"
    virtual std::string library_version() const = 0;
    // 8-bit RGBA, straight alpha, at `path` (a temporary name ending in .png): the settings of
    // write_png in image_io.h.
    virtual CodecStatus write_png_rgba8(const std::string& path, int width, int height,
                                        const std::uint8_t* rgba) = 0;
    // Half-float R G B A (premultiplied), plus float Z when `with_depth`, interleaved: the
    // settings of write_exr in image_io.h.
    virtual CodecStatus write_exr(const std::string& path, int width, int height, bool with_depth,
                                  const float* pixels) = 0;
    // Opens `path` for reading (straight alpha where the format stores it).
    virtual CodecStatus open(const std::string& path, std::unique_ptr<InputFile>* out) = 0;
};

using EntryFunction = Codec* (*)(int abi);

}  // namespace tracevol::image_codec
