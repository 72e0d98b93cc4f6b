// Writing and reading tracevol::Image files through OpenImageIO: 8-bit straight-alpha PNG for
// frames and golden images, half-float EXR with a float depth channel. Writes are atomic and
// repeatable (same image, same bytes). OIIO stays behind this header, in a module loaded on first
// use (image_io_module.h): a process that calls none of these never maps OpenImageIO, and one
// whose module is missing gets Error(Unsupported) naming it. Depends on core/image/image.h and
// core/util/error.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/image/image.h"

namespace tracevol {

// 8-bit RGBA PNG, straight alpha as PNG defines it (OIIO is told the data is unassociated, so
// it neither premultiplies nor divides), values quantised by quantize_unorm8, no colour-space
// chunk, no timestamp, zlib level 6. Depth is not stored. Throws Error naming `path`.
void write_png(const std::string& path, const Image& image);

// write_png in two halves, so that a frame's encoding can run beside the next frame's drawing:
// the quantised pixels (4 bytes a pixel, on all threads), then their encoding and atomic write.
struct Rgba8Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgba;  // width * height * 4, rows top to bottom
};
Rgba8Image quantize_rgba8(const Image& image, int threads = 0);
void write_png(const std::string& path, const Rgba8Image& image);

// OpenEXR, zip compression, scanlines, and the fixed capture date 2000:01:01 00:00:00 (OIIO
// would otherwise stamp the current time). Channels R G B A as half floats holding
// *premultiplied* colour (the OpenEXR convention, so compositors read it right; colour under
// alpha 0 is therefore lost), plus Z as 32-bit float first-hit depth when the image has depth
// (float, not half: half keeps only ~3 significant digits of a world-space distance; +inf kept).
void write_exr(const std::string& path, const Image& image);

// write_png or write_exr by the extension of `path` (.png, .exr; case-insensitive); any other
// extension is Error(Unsupported).
void write_image(const std::string& path, const Image& image);

// Reads subimage 0 of a PNG or EXR (or anything else OIIO reads) as float RGBA with straight
// alpha: channels are found by name (R G B A, or Y for grey; missing colour -> 0, missing
// alpha -> 1), associated-alpha files (EXR) are divided by alpha, 8-bit values become
// unorm8_to_float(q) exactly. A Z channel, if present, becomes depth. Throws Error(Io) if the
// file cannot be opened, Error(Format) if OIIO cannot decode it.
Image read_image(const std::string& path);

// What a file holds, for checks and for a `compare` command: OIIO's format name ("png",
// "openexr"), size, channel names in file order and each channel's type ("uint8", "half",
// "float").
struct ImageFileInfo {
    std::string format;
    int width = 0, height = 0;
    std::vector<std::string> channel_names;
    std::vector<std::string> channel_types;
};
ImageFileInfo read_image_info(const std::string& path);

}  // namespace tracevol
