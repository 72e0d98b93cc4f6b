// End-to-end: `tracevol render` with output.video. ffprobe (an independent reader) counts the
// frames and reads the codec, size and rate; ffmpeg decodes the first frame, which must be
// within 35 dB PSNR of the PNG frame the render wrote. Also frames: false, odd sizes, several
// views, frame ranges into one folder, the same bytes whatever --threads says, and a time
// animation's video with its first frame's parts.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "core/image/image.h"
#include "core/image/image_io.h"
#include "core/testing/video_probe.h"
#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::tracevol;
using tracevol::e2e::work_dir;
using tracevol::test_support::rgb_psnr;

// A small lit trace animation of the tornado with a video; `output` is merged into "output".
fs::path video_spec(const fs::path& dir, const json& output, int frames = 6,
                    const json& views = json()) {
    json j = json::parse(R"({"version": 1, "field": "builtin:tornado:20",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.2], [0.3, 0.6, 0.5], [0.7, 0.4, 0.3]]},
        "volumes": {"trace": 32},
        "views": [{"mode": "trace", "appearance": "particles", "thickness": 0.04,
                   "lighting": true, "background": [0.1, 0.1, 0.15]}],
        "animation": {"orbit_deg_per_frame": 8, "l_offset_per_frame": 0.1},
        "output": {"width": 96, "height": 72}})");
    j["animation"]["frames"] = frames;
    for (auto it = output.begin(); it != output.end(); ++it) j["output"][it.key()] = it.value();
    if (!views.is_null()) j["views"] = views;
    const fs::path p = dir / "spec.json";
    std::ofstream(p) << j.dump(2);
    return p;
}

std::string render(const fs::path& spec, const fs::path& out, const std::string& more = "") {
    const Result r = tracevol("render " + spec.string() + " --quiet --no-cache --backend osmesa " +
                              more + " --out " + out.string());
    EXPECT_EQ(r.status, 0) << r.err;
    return r.err;
}

tracevol::Image first_frame(const fs::path& video, const fs::path& dir) {
    const fs::path png = dir / ("decoded_" + video.stem().string() + ".png");
    return tracevol::test_support::decode_first_frame(video.string(), png.string());
}

std::map<std::string, std::string> probe(const fs::path& video) {
    return tracevol::test_support::probe_video(video.string());
}

json report_of(const fs::path& out) { return json::parse(slurp(out / "report.json")); }

// video.mp4's first frame decodes to its PNG (96 x 72) within lossy coding's error.
void expect_first_frame_is_the_png(const fs::path& out, const fs::path& dir, const char* what) {
    const tracevol::Image png = tracevol::read_image((out / "frames/frame_0000.png").string());
    const double psnr = rgb_psnr(first_frame(out / "video.mp4", dir), png, 96, 72);
    EXPECT_GE(psnr, 35.0);
    std::printf("[ psnr     ] %s first frame against its PNG: %.1f dB\n", what, psnr);
}

TEST(Video, Mp4BesideTheFramesWithTheirCountRateAndSize) {
    const fs::path dir = work_dir();
    const fs::path out = dir / "out";
    render(video_spec(dir, {{"video", {{"format", "mp4"}, {"fps", 12}}}}), out);
    const json r = report_of(out);
    ASSERT_EQ(r["videos"].size(), 1u) << r.dump(2);
    const json& v = r["videos"][0];
    EXPECT_EQ(v["path"], "video.mp4");
    EXPECT_EQ(v["codec"], "h264");
    EXPECT_EQ(v["frames"], 6);
    EXPECT_EQ(v["fps"], 12.0);
    EXPECT_EQ(v["frame_rate"], "12/1");
    EXPECT_EQ(v["width"], 96);
    EXPECT_EQ(v["height"], 72);
    EXPECT_EQ(v["bytes"], fs::file_size(out / "video.mp4"));
    EXPECT_EQ(r["video_io"]["module"], "libtracevol_video_ffmpeg.so");
    const json files = r["files"];
    EXPECT_NE(std::find(files.begin(), files.end(), "video.mp4"), files.end());
    EXPECT_NE(std::find(files.begin(), files.end(), "frames/frame_0005.png"), files.end());
    tracevol::test_support::expect_video_stream((out / "video.mp4").string(), "h264", 96, 72,
                                                "12/1", 6);
    expect_first_frame_is_the_png(out, dir, "mp4");
}

TEST(Video, WithoutLibx264TheMp4IsMpeg4Part2AndTheReportSaysSo) {
    // The test hook of docs/testing.md: the module takes libx264 as missing.
    ::setenv("TRACEVOL_VIDEO_AVOID_ENCODERS", "libx264", 1);
    struct Unset {  // also when the render throws: the later tests must find libx264
        ~Unset() { ::unsetenv("TRACEVOL_VIDEO_AVOID_ENCODERS"); }
    } unset;
    const fs::path dir = work_dir();
    const fs::path out = dir / "out";
    render(video_spec(dir, {{"video", {{"format", "mp4"}, {"fps", 12}}}}), out);
    const json r = report_of(out);
    ASSERT_EQ(r["videos"].size(), 1u) << r.dump(2);
    const json& v = r["videos"][0];
    EXPECT_EQ(v["codec"], "mpeg4");
    EXPECT_EQ(v["encoder"], "mpeg4");
    EXPECT_EQ(v["qscale"], 12);
    EXPECT_FALSE(v.contains("crf"));
    EXPECT_EQ(v["frames"], 6);
    tracevol::test_support::expect_video_stream((out / "video.mp4").string(), "mpeg4", 96, 72,
                                                "12/1", 6);
    expect_first_frame_is_the_png(out, dir, "mpeg4");
}

TEST(Video, WebmAloneWithFramesFalse) {
    const fs::path dir = work_dir();
    const fs::path out = dir / "out";
    render(video_spec(dir, {{"video", {{"format", "webm"}}}, {"frames", false}}), out);
    const json r = report_of(out);
    EXPECT_EQ(r["files"], json({"video.webm"}));  // the report lists all but itself
    EXPECT_EQ(r["videos"][0]["codec"], "vp9");
    EXPECT_FALSE(fs::exists(out / "frames"));  // nothing else in the folder
    auto p = probe(out / "video.webm");
    EXPECT_EQ(p["codec_name"], "vp9");
    EXPECT_EQ(p["nb_read_frames"], "6");
    EXPECT_EQ(p["r_frame_rate"], "24/1");
    // The first frame against the same spec's PNG, rendered apart.
    const fs::path png_out = dir / "png";
    render(video_spec(dir, {{"png", true}}), png_out, "--frames 0:0");
    const tracevol::Image png = tracevol::read_image((png_out / "frames/frame_0000.png").string());
    const double psnr = rgb_psnr(first_frame(out / "video.webm", dir), png, 96, 72);
    EXPECT_GE(psnr, 35.0);
    std::printf("[ psnr     ] webm first frame against its PNG: %.1f dB\n", psnr);
}

TEST(Video, AnOddSizeIsPaddedByOnePixelInMp4) {
    const fs::path dir = work_dir();
    const fs::path out = dir / "out";
    render(video_spec(dir, {{"width", 95}, {"height", 71}, {"video", json::object()}}, 3), out);
    const json v = report_of(out)["videos"][0];
    EXPECT_EQ(v["width"], 96);
    EXPECT_EQ(v["height"], 72);
    EXPECT_EQ(v["padded"], true);
    auto p = probe(out / "video.mp4");
    EXPECT_EQ(p["width"], "96");
    EXPECT_EQ(p["height"], "72");
    EXPECT_EQ(p["nb_read_frames"], "3");
    const tracevol::Image png = tracevol::read_image((out / "frames/frame_0000.png").string());
    EXPECT_GE(rgb_psnr(first_frame(out / "video.mp4", dir), png, 95, 71), 35.0);
}

TEST(Video, OnePerViewNamedLikeTheFrames) {
    const fs::path dir = work_dir();
    const fs::path out = dir / "out";
    const json views = json::parse(R"([{"name": "tubes", "mode": "trace", "thickness": 0.04},
        {"name": "slice", "mode": "coherence_slice"}])");
    render(video_spec(dir, {{"video", json::object()}, {"frames", false}}, 2, views), out);
    const json r = report_of(out);
    EXPECT_EQ(r["files"], json({"video_tubes.mp4", "video_slice.mp4"}));
    EXPECT_EQ(r["videos"][1]["view"], "slice");
    EXPECT_EQ(probe(out / "video_slice.mp4")["nb_read_frames"], "2");
}

TEST(Video, FrameRangesIntoOneFolderWriteTheVideoWhenTheFramesAreComplete) {
    const fs::path dir = work_dir();
    const fs::path out = dir / "out";
    const fs::path spec = video_spec(dir, {{"video", json::object()}, {"frames", false}});
    render(spec, out, "--frames 0:2");
    json r = report_of(out);
    EXPECT_TRUE(r["videos"].empty());
    EXPECT_EQ(r["videos_skipped"],
              "frames 3-5 of 0-5 are not in frames/ yet: a run that draws them writes the videos");
    EXPECT_FALSE(fs::exists(out / "video.mp4"));
    EXPECT_TRUE(fs::exists(out / "frames/frame_0002.png"));  // kept for the run that completes
    render(spec, out, "--frames 3:5");
    r = report_of(out);
    ASSERT_EQ(r["videos"].size(), 1u) << r.dump(2);
    EXPECT_EQ(probe(out / "video.mp4")["nb_read_frames"], "6");
    EXPECT_FALSE(fs::exists(out / "frames/frame_0002.png"));  // frames: false, video complete
    // The same bytes as one run of all frames.
    render(spec, dir / "whole");
    EXPECT_EQ(slurp(out / "video.mp4"), slurp(dir / "whole" / "video.mp4"));
}

TEST(Video, SameBytesWhateverTheThreadCount) {
    const fs::path dir = work_dir();
    const fs::path spec = video_spec(dir, {{"video", {{"format", "webm"}}}, {"frames", false}}, 4);
    render(spec, dir / "one", "--threads 1");
    render(spec, dir / "two", "--threads 2");
    const std::string a = slurp(dir / "one" / "video.webm");
    EXPECT_FALSE(a.empty());
    EXPECT_TRUE(a == slurp(dir / "two" / "video.webm"));
}

TEST(Video, ATimeAnimationsVideoHasEveryFrameTimeAndTheFirstFramesParts) {
    // The tornado at t = 0, 10, 20, two frames per step interval: 5 frame times, each traced
    // in the field at its time and drawn with the one context and shaders.
    const fs::path dir = work_dir();
    json j = json::parse(R"({"version": 1,
        "field": {"source": "builtin:tornado:20", "times": [0, 10, 20]},
        "lines": {"source": "automatic", "k_initial": 200, "k_min": 200, "k_max": 600},
        "volumes": {"trace": 32},
        "views": [{"mode": "trace", "thickness": 0.03, "lighting": true}],
        "animation": {"time": "steps", "frames_per_step": 2},
        "output": {"width": 64, "height": 48, "video": {"fps": 10}}})");
    const fs::path spec = dir / "spec.json";
    std::ofstream(spec) << j.dump(2);
    const fs::path out = dir / "out";
    const Result whole = tracevol("render " + spec.string() +
                                  " --quiet --no-cache --backend osmesa --out " + out.string());
    ASSERT_EQ(whole.status, 0) << whole.err;
    const json r = report_of(out);
    ASSERT_EQ(r["time"]["frames"].size(), 5u) << r.dump(2);
    ASSERT_EQ(r["videos"].size(), 1u) << r.dump(2);
    EXPECT_EQ(r["videos"][0]["frames"], 5);
    auto p = probe(out / "video.mp4");
    EXPECT_EQ(p["nb_read_frames"], "5");
    EXPECT_EQ(p["r_frame_rate"], "10/1");
    const tracevol::Image png = tracevol::read_image((out / "frames/frame_0000.png").string());
    EXPECT_GE(rgb_psnr(first_frame(out / "video.mp4", dir), png, 64, 48), 35.0);
    // One frames stage per time; the first has the parts, made on the context thread.
    int frames_stages = 0;
    for (const json& s : r["stages"]) {
        if (s["name"] != "frames" || !s["run"].get<bool>()) continue;
        EXPECT_TRUE(s.contains("time")) << s.dump();
        if (frames_stages++ == 0) {
            ASSERT_TRUE(s.contains("parts")) << s.dump(2);
            EXPECT_EQ(s["parts"]["context_on_thread"], true);
            EXPECT_GE(s["parts"]["first_frame_seconds"].get<double>(), 0.0);
            ASSERT_EQ(s["parts"]["compile"].size(), 1u) << s.dump(2);
            EXPECT_EQ(s["parts"]["compile"][0]["variant"], "trace lit sharp");
        } else {
            EXPECT_FALSE(s.contains("parts")) << s.dump(2);
        }
    }
    EXPECT_EQ(frames_stages, 5);

    // Two frame ranges into one folder: the second run writes the video, the same bytes.
    const fs::path parts = dir / "parts";
    for (const char* range : {"0:1", "2:4"}) {
        const Result part =
            tracevol("render " + spec.string() + " --quiet --no-cache --backend osmesa --frames " +
                     range + " --out " + parts.string());
        ASSERT_EQ(part.status, 0) << part.err;
    }
    EXPECT_EQ(slurp(parts / "video.mp4"), slurp(out / "video.mp4"));
}

TEST(Video, ValidateNamesTheBadVideoKeys) {
    const fs::path dir = work_dir();
    const fs::path spec = video_spec(dir, {{"video", {{"format", "avi"}, {"fps", 0}}}});
    const Result r = tracevol("validate " + spec.string());
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("/output/video/format: expected one of \"mp4\", \"webm\", got \"avi\""),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("/output/video/fps: 0 is not in (0, 240]"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace
