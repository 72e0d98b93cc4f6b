// The video writer against an independent reader: ffprobe counts the frames and reads the
// stream's codec, size and rate; ffmpeg decodes the first frame to PNG, which must be within
// 35 dB PSNR (RGB) of the frame given. Also the module loader's errors, odd frame sizes,
// determinism and what a failing frame source leaves behind (nothing).
#include "core/video/video_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/image/image_io.h"
#include "core/testing/scratch_dir.h"
#include "core/testing/video_probe.h"
#include "core/util/error.h"
#include "core/video/video_module.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;
using VideoWriterTest = test_support::ScratchDirTest;
using test_support::probe_video;

// A smooth, render-like frame: a gradient with a bright disc that moves with `index`.
Image test_frame(int width, int height, int index) {
    Image im = make_image(width, height);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            float* p = &im.rgba[4 * (std::size_t(y) * width + x)];
            const double cx = 0.3 * width + 2.0 * index, cy = 0.5 * height;
            const double r = std::hypot(x - cx, y - cy) / (0.25 * height);
            const double disc = std::exp(-r * r * 2);
            p[0] = float(0.1 + 0.5 * x / width + 0.4 * disc);
            p[1] = float(0.2 + 0.3 * y / height + 0.5 * disc);
            p[2] = float(0.6 - 0.4 * x / width + 0.2 * disc);
            p[3] = 1;
        }
    return quantized_8bit(im);
}

Image first_frame(const std::string& video, const fs::path& dir) {
    return test_support::decode_first_frame(video, (dir / "decoded.png").string());
}

double rgb_psnr(const Image& a, const Image& b) {
    return test_support::rgb_psnr(a, b, b.width, b.height);
}

// The Error that body() throws; fails the test when it throws none.
template <typename Body>
Error error_of(Body&& body) {
    try {
        body();
    } catch (const Error& e) {
        return e;
    }
    ADD_FAILURE() << "no Error thrown";
    return Error(ErrorKind::Internal, "", "");
}

VideoInfo encode(const std::string& path, int frames, int w, int h, VideoSettings s) {
    return write_video(path, frames, w, h, s, {0, 0, 0},
                       [&](int i) { return test_frame(w, h, i); });
}

TEST(VideoFrameRate, WholeNtscAndFractionalRates) {
    EXPECT_EQ(frame_rate_of(24).num, 24);
    EXPECT_EQ(frame_rate_of(24).den, 1);
    EXPECT_EQ(frame_rate_of(29.97).num, 30000);
    EXPECT_EQ(frame_rate_of(29.97).den, 1001);
    EXPECT_EQ(frame_rate_of(23.976).num, 24000);
    EXPECT_EQ(frame_rate_of(12.5).num, 25);
    EXPECT_EQ(frame_rate_of(12.5).den, 2);
    EXPECT_EQ(frame_rate_of(0.5).num, 1);
    EXPECT_EQ(frame_rate_of(0.5).den, 2);
    EXPECT_NEAR(frame_rate_of(7.3).value(), 7.3, 1e-9);
}

TEST_F(VideoWriterTest, Mp4IsH264WithTheFramesSizeAndRate) {
    const std::string path = (dir_ / "v.mp4").string();
    const VideoInfo info = encode(path, 12, 96, 72, {VideoFormat::Mp4, 24, 65});
    EXPECT_EQ(info.codec, "h264");
    EXPECT_EQ(info.encoder, "libx264");
    EXPECT_EQ(info.crf, 18);  // 51 * 35 / 100
    EXPECT_EQ(info.frames, 12);
    EXPECT_FALSE(info.padded);
    EXPECT_EQ(info.bytes, fs::file_size(path));
    test_support::expect_video_stream(path, "h264", 96, 72, "24/1", 12);
    auto p = probe_video(path);
    EXPECT_EQ(p["pix_fmt"], "yuv420p");
    EXPECT_EQ(p["color_space"], "bt709");
    const double psnr = rgb_psnr(first_frame(path, dir_), test_frame(96, 72, 0));
    EXPECT_GE(psnr, 35.0);
    std::printf("mp4 first frame: %.1f dB, %llu bytes\n", psnr, (unsigned long long)info.bytes);
}

TEST_F(VideoWriterTest, WebmIsVp9WithTheFramesSizeAndRate) {
    const std::string path = (dir_ / "v.webm").string();
    const VideoInfo info = encode(path, 12, 96, 72, {VideoFormat::Webm, 30, 65});
    EXPECT_EQ(info.codec, "vp9");
    EXPECT_EQ(info.crf, 22);  // 63 * 35 / 100, rounded
    EXPECT_EQ(info.frames, 12);
    auto p = probe_video(path);
    EXPECT_EQ(p["codec_name"], "vp9");
    EXPECT_EQ(p["width"], "96");
    EXPECT_EQ(p["height"], "72");
    EXPECT_EQ(p["r_frame_rate"], "30/1");
    EXPECT_EQ(p["nb_read_frames"], "12");
    const double psnr = rgb_psnr(first_frame(path, dir_), test_frame(96, 72, 0));
    EXPECT_GE(psnr, 35.0);
    std::printf("webm first frame: %.1f dB, %llu bytes\n", psnr, (unsigned long long)info.bytes);
}

TEST_F(VideoWriterTest, OddSizesArePaddedForH264AndKeptForVp9) {
    const std::string mp4 = (dir_ / "odd.mp4").string(), webm = (dir_ / "odd.webm").string();
    const VideoInfo a = encode(mp4, 3, 95, 71, {VideoFormat::Mp4, 24, 65});
    EXPECT_TRUE(a.padded);
    EXPECT_EQ(a.width, 96);
    EXPECT_EQ(a.height, 72);
    auto p = probe_video(mp4);
    EXPECT_EQ(p["width"], "96");
    EXPECT_EQ(p["height"], "72");
    EXPECT_EQ(p["nb_read_frames"], "3");
    // The frame itself is the top-left 95 x 71, the padding a copy of its edge.
    const Image decoded = first_frame(mp4, dir_);
    EXPECT_GE(test_support::rgb_psnr(decoded, test_frame(95, 71, 0), 95, 71), 35.0);

    const VideoInfo b = encode(webm, 3, 95, 71, {VideoFormat::Webm, 24, 65});
    EXPECT_FALSE(b.padded);
    p = probe_video(webm);
    EXPECT_EQ(p["width"], "95");
    EXPECT_EQ(p["height"], "71");
    EXPECT_GE(rgb_psnr(first_frame(webm, dir_), test_frame(95, 71, 0)), 35.0);
}

TEST_F(VideoWriterTest, SameFramesSameBytes) {
    for (VideoFormat f : {VideoFormat::Mp4, VideoFormat::Webm}) {
        const std::string a = fs::path(dir_ / "a").replace_extension(video_extension(f)).string();
        const std::string b = fs::path(dir_ / "b").replace_extension(video_extension(f)).string();
        encode(a, 6, 64, 48, {f, 24, 65});
        encode(b, 6, 64, 48, {f, 24, 65});
        std::ifstream ia(a, std::ios::binary), ib(b, std::ios::binary);
        const std::string sa((std::istreambuf_iterator<char>(ia)), {});
        const std::string sb((std::istreambuf_iterator<char>(ib)), {});
        EXPECT_FALSE(sa.empty());
        EXPECT_TRUE(sa == sb) << to_string(f);
    }
}

TEST_F(VideoWriterTest, QualityMapsToTheCodecsScale) {
    const VideoInfo lo = encode((dir_ / "lo.mp4").string(), 4, 96, 72, {VideoFormat::Mp4, 24, 10});
    const VideoInfo hi = encode((dir_ / "hi.mp4").string(), 4, 96, 72, {VideoFormat::Mp4, 24, 100});
    EXPECT_EQ(lo.crf, 46);  // 51 * 90 / 100 = 45.9
    EXPECT_EQ(hi.crf, 0);
    EXPECT_GT(hi.bytes, lo.bytes);
    const VideoInfo vp = encode((dir_ / "q.webm").string(), 2, 64, 48, {VideoFormat::Webm, 24, 0});
    EXPECT_EQ(vp.crf, 63);
}

TEST_F(VideoWriterTest, TransparentPixelsShowTheBackground) {
    const std::string path = (dir_ / "alpha.webm").string();
    Image clear = make_image(64, 48);  // transparent black everywhere
    write_video(path, 1, 64, 48, {VideoFormat::Webm, 24, 90}, {1.0, 0.5, 0.0},
                [&](int) { return clear; });
    const Image d = first_frame(path, dir_);
    EXPECT_NEAR(d.rgba[0], 1.0, 0.03);
    EXPECT_NEAR(d.rgba[1], 0.5, 0.03);
    EXPECT_NEAR(d.rgba[2], 0.0, 0.03);
}

TEST_F(VideoWriterTest, ASourceThatFailsLeavesNoFile) {
    const std::string path = (dir_ / "stopped.mp4").string();
    const Error e = error_of([&] {
        write_video(path, 10, 64, 48, {}, {0, 0, 0}, [&](int i) {
            if (i == 4) throw Error(ErrorKind::Cancelled, "frames", "cancelled");
            return test_frame(64, 48, i);
        });
    });
    EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
    EXPECT_TRUE(fs::is_empty(dir_)) << "a temporary or the video was left";
}

TEST_F(VideoWriterTest, AFrameOfAnotherSizeIsAnError) {
    const std::string path = (dir_ / "sizes.webm").string();
    const Error e = error_of([&] {
        write_video(path, 2, 64, 48, {VideoFormat::Webm, 24, 65}, {0, 0, 0},
                    [&](int i) { return test_frame(i == 0 ? 64 : 32, 48, i); });
    });
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
    EXPECT_NE(e.message().find("frame 1 is 32 x 48, not 64 x 48"), std::string::npos)
        << e.message();
    EXPECT_TRUE(fs::is_empty(dir_));
}

// The MP4 fallback where FFmpeg lacks libx264: the test hook TRACEVOL_VIDEO_AVOID_ENCODERS
// (docs/testing.md) makes the module see no libx264, so MPEG-4 part 2 encodes the file.
class AvoidedEncoders {
public:
    explicit AvoidedEncoders(const char* names) {
        ::setenv("TRACEVOL_VIDEO_AVOID_ENCODERS", names, 1);
    }
    ~AvoidedEncoders() { ::unsetenv("TRACEVOL_VIDEO_AVOID_ENCODERS"); }
};

TEST_F(VideoWriterTest, WithoutLibx264Mp4IsMpeg4Part2WithTheFramesSizeAndRate) {
    const AvoidedEncoders no_x264("libx264");
    const std::string path = (dir_ / "v.mp4").string();
    const VideoInfo info = encode(path, 12, 96, 72, {VideoFormat::Mp4, 24, 65});
    EXPECT_EQ(info.codec, "mpeg4");
    EXPECT_EQ(info.encoder, "mpeg4");
    EXPECT_EQ(info.crf, -1);
    EXPECT_EQ(info.qscale, 12);  // 1 + 30 * 35 / 100, rounded
    EXPECT_EQ(info.frames, 12);
    EXPECT_EQ(info.bytes, fs::file_size(path));
    test_support::expect_video_stream(path, "mpeg4", 96, 72, "24/1", 12);
    EXPECT_EQ(probe_video(path)["pix_fmt"], "yuv420p");
    const double psnr = rgb_psnr(first_frame(path, dir_), test_frame(96, 72, 0));
    EXPECT_GE(psnr, 35.0);
    std::printf("mpeg4 first frame: %.1f dB, %llu bytes\n", psnr, (unsigned long long)info.bytes);
    // Odd sizes are padded as for H.264; the same frames give the same bytes.
    const std::string odd = (dir_ / "odd.mp4").string();
    const VideoInfo o = encode(odd, 3, 95, 71, {VideoFormat::Mp4, 30, 65});
    EXPECT_TRUE(o.padded);
    test_support::expect_video_stream(odd, "mpeg4", 96, 72, "30/1", 3);
    EXPECT_GE(test_support::rgb_psnr(first_frame(odd, dir_), test_frame(95, 71, 0), 95, 71), 35.0);
    const std::string again = (dir_ / "again.mp4").string();
    encode(again, 12, 96, 72, {VideoFormat::Mp4, 24, 65});
    std::ifstream ia(path, std::ios::binary), ib(again, std::ios::binary);
    EXPECT_TRUE(std::string((std::istreambuf_iterator<char>(ia)), {}) ==
                std::string((std::istreambuf_iterator<char>(ib)), {}));
}

TEST_F(VideoWriterTest, WithNeitherLibx264NorMpeg4AnMp4IsUnsupportedAndLeavesNoFile) {
    const AvoidedEncoders neither("libx264,mpeg4");
    const Error e = error_of([&] { encode((dir_ / "v.mp4").string(), 2, 64, 48, {}); });
    EXPECT_EQ(e.kind(), ErrorKind::Unsupported);
    EXPECT_NE(e.message().find("neither libx264 nor an MPEG-4 encoder"), std::string::npos)
        << e.message();
    EXPECT_TRUE(fs::is_empty(dir_));
}

TEST(VideoModule, LoadsFromThisBuildAndNamesItsLibraries) {
    const std::vector<std::string> c = video_module_candidates();
    ASSERT_GE(c.size(), 3u);
    EXPECT_EQ(fs::path(c[0]).filename(), kVideoModuleName);
    EXPECT_TRUE(fs::is_regular_file(c.back())) << c.back();
    video_codec::Codec& codec = video_codec_module();
    EXPECT_EQ(&video_codec_module(), &codec);
    EXPECT_EQ(codec.library_version().rfind("libavformat ", 0), 0u) << codec.library_version();
    const VideoModuleLoad m = video_module_load();
    EXPECT_TRUE(m.loaded);
    EXPECT_GT(m.load_seconds, 0.0);
}

TEST(VideoModule, AMissingOrForeignModuleIsAnErrorNamingTheFix) {
    Error e = error_of([] { load_video_module_at("/nonexistent/libtracevol_video_ffmpeg.so"); });
    EXPECT_EQ(e.kind(), ErrorKind::Io);
    EXPECT_NE(e.message().find("cannot load the video module"), std::string::npos);
    EXPECT_NE(e.message().find("--target tracevol_video_ffmpeg"), std::string::npos);
    e = error_of([] { load_video_module_at("libz.so.1"); });  // loads, but is no module of ours
    EXPECT_NE(e.message().find("no symbol tracevol_video_codec"), std::string::npos) << e.message();
}

}  // namespace
}  // namespace tracevol
