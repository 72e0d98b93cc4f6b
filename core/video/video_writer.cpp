#include "core/video/video_writer.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <vector>

#include "core/io/atomic_file.h"
#include "core/util/error.h"
#include "core/video/video_module.h"

namespace tracevol {

namespace {

void check(const video_codec::Status& s, const std::string& path) {
    if (!s.ok) throw Error(s.kind, path, s.message);
}

std::string size_text(int w, int h) { return std::to_string(w) + " x " + std::to_string(h); }

}  // namespace

FrameRate frame_rate_of(double fps) {
    const double whole = std::round(fps);
    if (std::fabs(fps - whole) < 1e-9 && whole >= 1) return {int(whole), 1};
    const double ntsc = std::round(fps * 1.001);  // 29.97 -> 30
    if (ntsc >= 1 && std::fabs(fps - ntsc * 1000 / 1001) < 5e-3) return {int(ntsc) * 1000, 1001};
    // The nearest fraction with a denominator up to 1000 (a frame rate is rarely finer).
    FrameRate best{std::max(1, int(whole)), 1};
    double best_error = std::fabs(fps - best.value());
    for (int den = 2; den <= 1000 && best_error > 1e-9; ++den) {
        const int num = int(std::lround(fps * den));
        if (num < 1) continue;
        const double e = std::fabs(fps - double(num) / den);
        if (e < best_error - 1e-12) best = {num, den}, best_error = e;
    }
    return best;
}

const char* video_extension(VideoFormat format) {
    return format == VideoFormat::Webm ? ".webm" : ".mp4";
}

const char* to_string(VideoFormat format) { return format == VideoFormat::Webm ? "webm" : "mp4"; }

VideoInfo write_video(const std::string& path, int frames, int width, int height,
                      const VideoSettings& settings, const std::array<double, 3>& background,
                      const VideoFrameSource& source) {
    if (frames < 1 || width < 1 || height < 1 || !(settings.fps > 0 && settings.fps <= 240) ||
        settings.quality < 0 || settings.quality > 100)
        throw Error(ErrorKind::InvalidArgument, path,
                    "a video needs at least one frame, a size, fps in (0, 240] and quality in "
                    "[0, 100]");
    video_codec::Codec& codec = video_codec_module();
    video_codec::Settings s;
    s.container = settings.format == VideoFormat::Webm ? video_codec::Container::Webm
                                                       : video_codec::Container::Mp4;
    s.width = width;
    s.height = height;
    const FrameRate rate = frame_rate_of(settings.fps);
    s.fps_num = rate.num;
    s.fps_den = rate.den;
    s.quality = settings.quality;
    s.threads = kVideoEncoderThreads;

    VideoInfo info;
    info.rate = rate;
    write_named_file_atomically(path, [&](const std::string& tmp) {
        std::unique_ptr<video_codec::Encoder> encoder;
        video_codec::StreamInfo stream;
        check(codec.open(tmp, s, &encoder, &stream), path);
        info.codec = stream.codec;
        info.encoder = stream.encoder;
        info.width = stream.width;
        info.height = stream.height;
        info.padded = stream.width != width || stream.height != height;
        info.crf = stream.crf;
        info.qscale = stream.qscale;
        std::vector<std::uint8_t> rgb(std::size_t(width) * height * 3);
        for (int f = 0; f < frames; ++f) {
            const Image image = source(f);
            check_image(image, path);
            if (image.width != width || image.height != height)
                throw Error(ErrorKind::InvalidArgument, path,
                            "frame " + std::to_string(f) + " is " +
                                size_text(image.width, image.height) + ", not " +
                                size_text(width, height) + " like the video");
            // Straight alpha over the opaque background, then write_png's 8-bit rule.
            for (std::size_t p = 0; p < pixel_count(image); ++p) {
                const float* px = &image.rgba[4 * p];
                const float a = std::clamp(px[3], 0.0f, 1.0f);
                for (int c = 0; c < 3; ++c)
                    rgb[3 * p + c] = quantize_unorm8(a * px[c] + (1 - a) * float(background[c]));
            }
            check(encoder->add_frame(rgb.data(), width * 3), path);
        }
        check(encoder->finish(&info.frames), path);
    });
    std::error_code ec;
    info.bytes = std::filesystem::file_size(path, ec);
    return info;
}

}  // namespace tracevol
