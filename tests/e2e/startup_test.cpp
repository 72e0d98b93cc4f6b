// End-to-end: which processes load OpenImageIO and FFmpeg. `tracevol` opens its image module
// (libtracevol_image_oiio.so, and through it OpenImageIO's ~260 libraries) only to read or
// write an image, so every command that writes none starts without it; a render loads it on a
// thread and says in report.json what that cost; the video module (FFmpeg) is opened only to
// write a video. The dynamic loader itself says what it
// loaded (LD_DEBUG=files lists every object, those opened with dlopen included), so the
// binary needs no test-only flag.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::work_dir;

// Runs `LD_DEBUG=files tracevol ARGS`, stdout to `dir`/out.txt; the loader's lines go to stderr.
Result traced_run(const fs::path& dir, const std::string& args) {
    const fs::path err = dir / "loader.txt", out = dir / "out.txt";
    const std::string cmd = "LD_DEBUG=files " + std::string(TRACEVOL_BINARY) + " " + args + " >" +
                            out.string() + " 2>" + err.string();
    Result r;
    const int st = std::system(cmd.c_str());
    r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
}

bool loaded(const Result& r, const std::string& name) {
    return r.err.find("file=" + name) != std::string::npos ||
           r.err.find("/" + name) != std::string::npos;
}

std::string one_line_spec(const fs::path& dir) {
    const fs::path p = dir / "one_line.json";
    std::ofstream(p) << R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "views": [{"mode": "trace", "lighting": true}],
        "output": {"width": 16, "height": 16, "png": true, "exr": true}})";
    return p.string();
}

TEST(Startup, CommandsThatWriteNoImageNeverLoadOpenImageIo) {
    const fs::path dir = work_dir();
    const std::string spec = one_line_spec(dir);
    for (const std::string& args :
         {std::string("--help"), std::string("info builtin:tornado:16"), "validate " + spec,
          "trace --field builtin:tornado:16 --seed 0.5,0.5,0.5 --out " + (dir / "l.vtk").string(),
          "seed --field builtin:tornado:16 --max-lines 2 --out " + (dir / "seed").string()}) {
        const Result r = traced_run(dir, args);
        ASSERT_EQ(r.status, 0) << args << "\n" << r.out;
        // The loader did report (so the absence below means something).
        ASSERT_TRUE(loaded(r, "libstdc++.so.6")) << args << ": no LD_DEBUG output";
        EXPECT_FALSE(loaded(r, "libtracevol_image_oiio.so")) << args;
        EXPECT_FALSE(loaded(r, "libOpenImageIO")) << args;
        EXPECT_FALSE(loaded(r, "libtracevol_video_ffmpeg.so")) << args;
        EXPECT_FALSE(loaded(r, "libavcodec.so")) << args;
    }
}

// FFmpeg's libraries come with the video module, which only a render with a video opens. (A
// render that writes PNG frames maps libavcodec all the same: OpenImageIO links it.)
TEST(Startup, OnlyARenderWithAVideoLoadsTheVideoModule) {
    const fs::path dir = work_dir();
    Result r = traced_run(dir, "render " + one_line_spec(dir) + " --no-cache --quiet --out " +
                                   (dir / "frames").string());
    ASSERT_EQ(r.status, 0) << r.out;
    ASSERT_TRUE(loaded(r, "libtracevol_image_oiio.so"));  // the loader did report
    EXPECT_FALSE(loaded(r, "libtracevol_video_ffmpeg.so"));
    EXPECT_TRUE(nlohmann::json::parse(slurp(dir / "frames" / "report.json"))["video_io"].is_null());

    const fs::path lines = dir / "lines_only.json";
    std::ofstream(lines) << R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "output": {"png": false, "lines_vtk": true}})";
    r = traced_run(
        dir, "render " + lines.string() + " --no-cache --quiet --out " + (dir / "lines").string());
    ASSERT_EQ(r.status, 0) << r.out;
    ASSERT_TRUE(loaded(r, "libstdc++.so.6"));
    EXPECT_FALSE(loaded(r, "libavcodec.so"));
    EXPECT_FALSE(loaded(r, "libtracevol_video_ffmpeg.so"));

    const fs::path video = dir / "video.json";
    std::ofstream(video) << R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "views": [{"mode": "trace"}],
        "output": {"width": 16, "height": 16, "video": {}, "frames": false}})";
    r = traced_run(
        dir, "render " + video.string() + " --no-cache --quiet --out " + (dir / "video").string());
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_TRUE(loaded(r, "libtracevol_video_ffmpeg.so"));
    const auto j = nlohmann::json::parse(slurp(dir / "video" / "report.json"));
    EXPECT_EQ(j["video_io"]["module"], "libtracevol_video_ffmpeg.so") << j["video_io"].dump();
    EXPECT_EQ(j["video_io"]["library"].get<std::string>().rfind("libavformat ", 0), 0u);
}

TEST(Startup, ARenderLoadsTheModuleAndReportsWhatItCost) {
    const fs::path dir = work_dir();
    const Result r = traced_run(dir, "render " + one_line_spec(dir) + " --no-cache --quiet --out " +
                                         (dir / "out").string());
    ASSERT_EQ(r.status, 0) << r.out << r.err.substr(0, 2000);
    EXPECT_TRUE(loaded(r, "libtracevol_image_oiio.so"));
    EXPECT_TRUE(loaded(r, "libOpenImageIO"));
    const auto j = nlohmann::json::parse(slurp(dir / "out" / "report.json"));
    ASSERT_TRUE(j["image_io"].is_object()) << j.dump(2);
    const auto& m = j["image_io"];
    EXPECT_EQ(fs::path(m["module"].get<std::string>()).filename(), "libtracevol_image_oiio.so");
    EXPECT_EQ(m["library"].get<std::string>().rfind("OpenImageIO ", 0), 0u) << m.dump();
    EXPECT_GT(m["load_seconds"].get<double>(), 0.0);
    EXPECT_GE(m["frames_waited_seconds"].get<double>(), 0.0);
    EXPECT_TRUE(fs::is_regular_file(dir / "out" / "frames" / "frame_0000.png"));
    EXPECT_TRUE(fs::is_regular_file(dir / "out" / "frames" / "frame_0000.exr"));
}

TEST(Startup, ARenderWithoutFramesReportsNoImageModule) {
    const fs::path dir = work_dir();
    const fs::path spec = dir / "lines_only.json";
    std::ofstream(spec) << R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "output": {"png": false, "lines_vtk": true}})";
    const Result r = traced_run(
        dir, "render " + spec.string() + " --no-cache --quiet --out " + (dir / "out").string());
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_FALSE(loaded(r, "libOpenImageIO"));
    const auto j = nlohmann::json::parse(slurp(dir / "out" / "report.json"));
    EXPECT_TRUE(j["image_io"].is_null()) << j["image_io"].dump();
}

// A job refused before its first stage leaves while the module still loads: the process must
// wait for the load before exit() runs the destructors that the half-loaded libraries have
// registered (DCMTK's logger asserted and aborted, exit 134, in 3 of 4 runs without the wait).
TEST(Startup, AJobRefusedBeforeItsStagesExitsCleanlyWhileTheModuleLoads) {
    const fs::path dir = work_dir();
    const fs::path spec = dir / "big.json";
    std::ofstream(spec)
        << R"({"version": 1, "volumes": {"trace": 1024}, "output": {"width": 4096, "height": 4096}})";
    for (int run = 0; run < 5; ++run) {
        const Result r = traced_run(dir, "render " + spec.string() +
                                             " --quiet --no-cache --max-memory 1G --out " +
                                             (dir / "out").string());
        ASSERT_EQ(r.status, 2) << "run " << run << ": "
                               << r.err.substr(r.err.size() > 3000 ? r.err.size() - 3000 : 0);
        EXPECT_TRUE(loaded(r, "libtracevol_image_oiio.so"));  // the load had begun
    }
}

// A copy of the binary alone in a folder outside the build tree, where no module is: the
// render fails before any stage, naming the module and where it was looked for; commands that
// need no image still work.
TEST(Startup, AMissingModuleIsAClearErrorOnlyWhereImagesAreNeeded) {
    const fs::path dir = work_dir();
    const fs::path alone = dir / "bin" / "tracevol";
    fs::create_directories(alone.parent_path());
    fs::copy_file(TRACEVOL_BINARY, alone);
    fs::permissions(alone, fs::perms::owner_all);
    const std::string spec = one_line_spec(dir);
    const auto run = [&](const std::string& args) {
        const std::string cmd = alone.string() + " " + args + " >" + (dir / "o.txt").string() +
                                " 2>" + (dir / "e.txt").string();
        const int st = std::system(cmd.c_str());
        return std::make_pair(WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(dir / "e.txt"));
    };
    EXPECT_EQ(run("info builtin:tornado:16").first, 0);
    const auto [status, err] =
        run("render " + spec + " --no-cache --quiet --out " + (dir / "out").string());
    EXPECT_EQ(status, 1) << err;
    EXPECT_NE(err.find("libtracevol_image_oiio.so"), std::string::npos) << err;
    EXPECT_NE(err.find("lib/tracevol"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(dir / "out" / "report.json"));
}

// The binary and its image module without the video module: a render with a video fails
// before any stage, naming the module; one without a video does not need it.
TEST(Startup, AMissingVideoModuleFailsAVideoRenderAtOnce) {
    const fs::path dir = work_dir();
    const fs::path bin = dir / "bin";
    fs::create_directories(bin);
    fs::copy_file(TRACEVOL_BINARY, bin / "tracevol");
    fs::permissions(bin / "tracevol", fs::perms::owner_all);
    const fs::path build = fs::path(TRACEVOL_BINARY).parent_path();
    for (const char* f : {"libtracevol_image_oiio.so", "libtracevol_image_oiio.so.libs"})
        fs::copy_file(build / f, bin / f);
    const fs::path spec = dir / "video.json";
    std::ofstream(spec) << R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "views": [{"mode": "trace"}],
        "output": {"width": 16, "height": 16, "video": {}}})";
    const auto run = [&](const std::string& args) {
        const std::string cmd =
            (bin / "tracevol").string() + " " + args + " >/dev/null 2>" + (dir / "e.txt").string();
        const int st = std::system(cmd.c_str());
        return std::make_pair(WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(dir / "e.txt"));
    };
    const auto [status, err] =
        run("render " + spec.string() + " --no-cache --quiet --out " + (dir / "out").string());
    EXPECT_EQ(status, 1) << err;
    EXPECT_NE(err.find("libtracevol_video_ffmpeg.so"), std::string::npos) << err;
    EXPECT_NE(err.find("lib/tracevol"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(dir / "out" / "frames"));  // no stage ran
    EXPECT_EQ(
        run("render " + one_line_spec(dir) + " --no-cache --quiet --out " + (dir / "png").string())
            .first,
        0);
}

}  // namespace
