// The boundary between tracevol_video and its encoder module, libtracevol_video_ffmpeg.so, the
// one place that links FFmpeg's libavformat, libavcodec and libswscale: plain data and a
// pure-virtual encoder. No exception crosses it; the module returns a Status and
// video_writer.cpp throws. Header-only; depends on core/util/error.h for ErrorKind only. Both
// sides are built by one CMake build, so they share a compiler and a libstdc++.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/util/error.h"

namespace tracevol::video_codec {

// Bumped whenever anything in this header changes; a module of another version is refused.
constexpr int kAbiVersion = 1;
// The module's one exported symbol: `extern "C" Codec* tracevol_video_codec(int abi)`, which
// returns the process-wide codec, or nullptr when `abi` is not its kAbiVersion.
constexpr const char* kEntrySymbol = "tracevol_video_codec";

struct Status {
    bool ok = true;
    ErrorKind kind = ErrorKind::Io;
    std::string message;  // the library's words; the caller adds the path
};

enum class Container { Mp4, Webm };

struct Settings {
    Container container = Container::Mp4;
    int width = 0, height = 0;  // of the frames given; the module pads where its codec needs it
    int fps_num = 24, fps_den = 1;
    int quality = 65;  // 0 (smallest) to 100 (best), mapped per codec (video_writer.h)
    int threads = 4;   // a fixed count: the bitstream depends on it
};

// What the module writes, once open() chose the codec.
struct StreamInfo {
    std::string codec;          // "h264", "vp9", "mpeg4"
    std::string encoder;        // "libx264", "libvpx-vp9", "mpeg4"
    int width = 0, height = 0;  // coded size: the frames', or one more where they were padded
    int crf = -1;               // the codec's own quality value the quality mapped to
    int qscale = -1;            // or its quantiser (MPEG-4 part 2)
};

class Encoder {
public:
    virtual ~Encoder() = default;
    // One frame, 8-bit RGB, rows top to bottom, `stride` bytes apart.
    virtual Status add_frame(const std::uint8_t* rgb, int stride) = 0;
    // Flushes the encoder, writes the trailer and closes the file; the encoder is done after.
    virtual Status finish(std::int64_t* frames_written) = 0;
};

class Codec {
public:
    virtual ~Codec() = default;
    // "libavformat 59.27.100, libavcodec 59.37.100, libswscale 6.7.100"
    virtual std::string library_version() const = 0;
    // Opens `path` (a temporary name; the container is Settings::container, whatever its
    // extension) for writing frames with `s`.
    virtual Status open(const std::string& path, const Settings& s, std::unique_ptr<Encoder>* out,
                        StreamInfo* info) = 0;
};

using EntryFunction = Codec* (*)(int abi);

}  // namespace tracevol::video_codec
