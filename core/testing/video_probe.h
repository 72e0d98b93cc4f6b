// Test support: a video read back by FFmpeg's own tools, independently of tracevol's module:
// ffprobe's view of the first video stream (its frames counted by decoding them) and the first
// frame decoded by ffmpeg to PNG; and PSNR over the colour channels. TRACEVOL_FFPROBE and
// TRACEVOL_FFMPEG are the tools' paths (find_program in CMake; the `ffmpeg` package of
// docker/deps.txt, role test). Header-only, for tests.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>

#include "core/image/image.h"
#include "core/image/image_io.h"

namespace tracevol::test_support {

// A command's standard output.
inline std::string capture(const std::string& cmd) {
    std::string out;
    FILE* p = ::popen(cmd.c_str(), "r");
    if (!p) return out;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
    ::pclose(p);
    return out;
}

// codec_name, width, height, r_frame_rate, nb_read_frames, pix_fmt, color_space of the first
// video stream, as ffprobe prints them.
inline std::map<std::string, std::string> probe_video(const std::string& path) {
    std::map<std::string, std::string> kv;
    const std::string tool = TRACEVOL_FFPROBE;
    EXPECT_FALSE(tool.empty() || tool.find("NOTFOUND") != std::string::npos)
        << "no ffprobe: install the ffmpeg package (docker/deps.txt, role test)";
    std::istringstream in(capture(tool +
                                  " -v error -count_frames -select_streams v:0 -show_entries "
                                  "stream=codec_name,width,height,r_frame_rate,nb_read_frames,"
                                  "pix_fmt,color_space -of default=noprint_wrappers=1 '" +
                                  path + "'"));
    for (std::string line; std::getline(in, line);)
        if (const auto eq = line.find('='); eq != std::string::npos)
            kv[line.substr(0, eq)] = line.substr(eq + 1);
    return kv;
}

// Expects ffprobe to read `codec` at width x height, frame rate `rate` ("24/1") and `frames`
// decoded frames in the file's first video stream.
inline void expect_video_stream(const std::string& path, const std::string& codec, int width,
                                int height, const std::string& rate, int frames) {
    auto p = probe_video(path);
    EXPECT_EQ(p["codec_name"], codec) << path;
    EXPECT_EQ(p["width"], std::to_string(width)) << path;
    EXPECT_EQ(p["height"], std::to_string(height)) << path;
    EXPECT_EQ(p["r_frame_rate"], rate) << path;
    EXPECT_EQ(p["nb_read_frames"], std::to_string(frames)) << path;
}

// The video's first frame as ffmpeg decodes it, written to `png` and read back.
inline Image decode_first_frame(const std::string& video, const std::string& png) {
    const std::string cmd =
        std::string(TRACEVOL_FFMPEG) + " -v error -y -i '" + video + "' -frames:v 1 '" + png + "'";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return read_image(png);
}

// PSNR of the colour channels over the top-left w x h of both images (alpha left out: a video
// has none), in dB; +inf when they are equal there.
inline double rgb_psnr(const Image& a, const Image& b, int w, int h) {
    double sum = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) {
                const double d = a.rgba[4 * (std::size_t(y) * a.width + x) + c] -
                                 b.rgba[4 * (std::size_t(y) * b.width + x) + c];
                sum += d * d;
            }
    const double mse = sum / (3.0 * w * h);
    return mse == 0 ? INFINITY : 10 * std::log10(1 / mse);
}

}  // namespace tracevol::test_support
