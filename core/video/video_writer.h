// Writing an animation's frames as one video file: MP4 (H.264 through libx264, or MPEG-4 part 2
// where FFmpeg lacks libx264) or WebM (VP9), 4:2:0 BT.709, encoded by the module of
// video_module.h. The file is written under a temporary name and renamed once complete, and its
// bytes depend only on the frames and the settings (a fixed encoder thread count, no
// timestamps or random IDs in the container). Depends on core/image/image.h and the module.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>

#include "core/image/image.h"

namespace tracevol {

enum class VideoFormat { Mp4, Webm };

struct VideoSettings {
    VideoFormat format = VideoFormat::Mp4;
    double fps = 24;  // (0, 240]
    // 0 (smallest file) to 100 (best picture), onto each codec's own scale, linearly:
    // H.264 CRF = 51 (100 - q) / 100 (65 -> CRF 18, x264's "visually lossless"), VP9 CRF =
    // 63 (100 - q) / 100 (65 -> 22), MPEG-4 part 2 qscale = 1 + 30 (100 - q) / 100; rounded.
    int quality = 65;
};

// The encoder's threads, whatever the job's --threads: x264 and libvpx code another bitstream
// for another thread count, and a render must give the same bytes on any machine.
constexpr int kVideoEncoderThreads = 4;

// What the encoder holds, per pixel of the frame, at most: libx264 (medium preset, 4 threads:
// its lookahead of 40 frames, references, half-size copies and motion data) measured at 1080p
// as 214 bytes (libvpx-vp9 148), plus the frame read back (float RGBA, 16) and its RGB (3),
// rounded up.
constexpr std::uint64_t kVideoBytesPerPixel = 256;

// A frame rate as the container stores it: integers n/1, NTSC's n*1000/1001 (23.976, 29.97,
// 59.94), else the nearest fraction with a denominator up to 1000.
struct FrameRate {
    int num = 24, den = 1;
    double value() const { return double(num) / den; }
};
FrameRate frame_rate_of(double fps);

// ".mp4", ".webm"; "mp4", "webm".
const char* video_extension(VideoFormat format);
const char* to_string(VideoFormat format);

struct VideoInfo {
    std::string codec;          // "h264", "vp9", "mpeg4"
    std::string encoder;        // "libx264", "libvpx-vp9", "mpeg4"
    int width = 0, height = 0;  // coded: the frames', one more where H.264 needed an even size
    bool padded = false;        // the last column or row was repeated to make it even
    std::int64_t frames = 0;
    FrameRate rate;
    int crf = -1, qscale = -1;  // what `quality` became for this codec (-1: not used)
    std::uint64_t bytes = 0;
};

// Frame `index` of the video (0, 1, ...), called in order. It may throw (a cancelled job, a
// missing frame file): the temporary is removed and the exception propagates.
using VideoFrameSource = std::function<Image(int index)>;

// Encodes `frames` frames of width x height from `source` into `path`, each composited over
// the opaque `background` (a video has no alpha) and quantised as write_png does, so that an
// opaque frame reaches the encoder with its PNG's bytes. Throws Error: InvalidArgument for
// bad settings or a frame of another size, Io or Unsupported (naming `path`) when the module
// or the encoder fails.
VideoInfo write_video(const std::string& path, int frames, int width, int height,
                      const VideoSettings& settings, const std::array<double, 3>& background,
                      const VideoFrameSource& source);

}  // namespace tracevol
