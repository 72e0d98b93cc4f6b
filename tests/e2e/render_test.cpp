// End-to-end: `tracevol render` on the example specs in docs/examples, frame ranges, the
// artifact cache, golden frames, and a run killed with SIGKILL.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "core/image/image.h"
#include "core/image/image_compare.h"
#include "core/image/image_io.h"
#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::tracevol;
using tracevol::e2e::work_dir;

const std::string kExamples = std::string(TRACEVOL_DOCS_DIR) + "/examples";

// A copy of an example with a small frame size and volumes, so CI renders it quickly.
fs::path small_copy(const fs::path& example, const fs::path& dir, int frames = -1) {
    nlohmann::json j = nlohmann::json::parse(slurp(example));
    j["output"]["width"] = 96;
    j["output"]["height"] = 72;
    // A time animation's frames follow from its series: one per step.
    if (frames > 0 && j.contains("animation") && j["animation"].contains("time"))
        j["animation"]["frames_per_step"] = 1;
    else if (frames > 0)
        j["animation"]["frames"] = frames;
    // Files the spec names are relative to its own folder: point them at the original.
    if (j.contains("lines") && j["lines"].contains("file")) {
        const fs::path f = j["lines"]["file"].get<std::string>();
        if (f.is_relative()) j["lines"]["file"] = (example.parent_path() / f).string();
    }
    const fs::path p = dir / example.filename();
    std::ofstream(p) << j.dump(2);
    return p;
}

std::string common(const fs::path& dir) {
    return " --quiet --cache-dir " + (dir / "cache").string() + " --out " + (dir / "out").string();
}

TEST(RenderCli, EveryExampleSpecRenders) {
    std::size_t examples = 0;
    for (const auto& e : fs::directory_iterator(kExamples)) {
        if (e.path().extension() != ".json") continue;
        ++examples;
        const fs::path dir = work_dir() / e.path().stem();
        fs::create_directories(dir);
        const fs::path spec = small_copy(e.path(), dir, 2);
        const Result r = tracevol("render " + spec.string() + common(dir));
        ASSERT_EQ(r.status, 0) << e.path() << "\n" << r.err;
        const auto report = nlohmann::json::parse(slurp(dir / "out" / "report.json"));
        EXPECT_FALSE(report["files"].empty()) << e.path();
        for (const auto& f : report["files"])
            EXPECT_TRUE(fs::exists(dir / "out" / f.get<std::string>())) << f;
    }
    EXPECT_GE(examples, 5u);
}

TEST(RenderCli, GoldenFramesOfTwoExamples) {
    for (const char* name : {"tornado_lit_orbit", "coherence_slice"}) {
        const fs::path dir = work_dir() / name;
        fs::create_directories(dir);
        const fs::path spec = small_copy(kExamples + "/" + name + ".json", dir, 1);
        const Result r = tracevol("render " + spec.string() + common(dir));
        ASSERT_EQ(r.status, 0) << r.err;
        const tracevol::Image frame =
            tracevol::read_image((dir / "out" / "frames" / "frame_0000.png").string());
        const tracevol::GoldenCheck g = tracevol::check_golden(
            frame, std::string(TRACEVOL_GOLDEN_DIR) + "/render_" + name + ".png", {},
            tracevol::golden_update_requested(), TRACEVOL_GOLDEN_OUT);
        EXPECT_TRUE(g.pass) << g.message;
    }
}

TEST(RenderCli, AFrameRangeEqualsThoseFramesOfTheFullRun) {
    const fs::path dir = work_dir();
    const fs::path spec = small_copy(kExamples + "/tornado_lit_orbit.json", dir, 3);
    ASSERT_EQ(tracevol("render " + spec.string() + common(dir)).status, 0);
    fs::rename(dir / "out", dir / "full");
    const Result r = tracevol("render " + spec.string() + common(dir) + " --frames 1:2");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out" / "frames" / "frame_0000.png"));
    for (const char* f : {"frame_0001.png", "frame_0002.png"})
        EXPECT_EQ(slurp(dir / "out" / "frames" / f), slurp(dir / "full" / "frames" / f)) << f;
}

TEST(RenderCli, ChangingOnlyTheCameraReusesLinesAndTraceVolume) {
    const fs::path dir = work_dir();
    const fs::path spec = small_copy(kExamples + "/tornado_lit_orbit.json", dir, 1);
    ASSERT_EQ(tracevol("render " + spec.string() + common(dir)).status, 0);
    nlohmann::json j = nlohmann::json::parse(slurp(spec));
    j["views"][0]["camera"] = {
        {"eye", {2.0, -1.0, 1.2}}, {"target", {0.5, 0.5, 0.5}}, {"up", {0, 0, 1}}, {"fov_deg", 35}};
    std::ofstream(spec) << j.dump(2);
    const Result r = tracevol("render " + spec.string() + common(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto report = nlohmann::json::parse(slurp(dir / "out" / "report.json"));
    std::map<std::string, bool> cached;
    for (const auto& s : report["stages"]) cached[s["name"]] = s["cached"];
    EXPECT_TRUE(cached["lines"]);
    EXPECT_TRUE(cached["trace_volume"]);
}

TEST(RenderCli, AnNrrdAppearanceRendersAsTheSameTexelsInRaw) {
    const fs::path dir = work_dir();
    // 8 x 8 x 16 opaque texels: red across U, green along l, blue across V.
    std::string rgba, rgb_float;
    for (int k = 0; k < 16; ++k)
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) {
                const unsigned char c[4] = {static_cast<unsigned char>(36 * i),
                                            static_cast<unsigned char>(k % 2 ? 230 : 20),
                                            static_cast<unsigned char>(255 - 30 * j), 255};
                rgba.append(reinterpret_cast<const char*>(c), 4);
                for (int ch = 0; ch < 3; ++ch) {
                    const float v = c[ch] / 255.0f;  // v * 255 rounds back to c[ch]
                    rgb_float.append(reinterpret_cast<const char*>(&v), sizeof v);
                }
            }
    std::ofstream(dir / "t.raw", std::ios::binary) << rgba;
    // The same file through a detached header, and RGB floats (alpha 255) attached.
    std::ofstream(dir / "t.nhdr") << "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 4 8 8 16\n"
                                     "encoding: raw\ndata file: t.raw\n";
    std::ofstream(dir / "t.nrrd", std::ios::binary)
        << "NRRD0005\ntype: float\ndimension: 4\nsizes: 3 8 8 16\nendian: little\n"
           "encoding: raw\n\n"
        << rgb_float;

    const fs::path spec = small_copy(kExamples + "/tornado_lit_orbit.json", dir, 1);
    const nlohmann::json base = nlohmann::json::parse(slurp(spec));
    auto render = [&](const std::string& name, const nlohmann::json& appearance) {
        nlohmann::json j = base;
        j["views"][0]["appearance"] = appearance;
        std::ofstream(spec) << j.dump(2);
        const std::string args =
            " --quiet --cache-dir " + (dir / "cache").string() + " --out " + (dir / name).string();
        return tracevol("render " + spec.string() + args);
    };
    auto frame = [&](const std::string& name) {
        return slurp(dir / name / "frames/frame_0000.png");
    };
    ASSERT_EQ(render("raw", {{"file", "t.raw"}, {"dims", {8, 8, 16}}}).status, 0);
    Result r = render("nhdr", {{"file", "t.nhdr"}});
    ASSERT_EQ(r.status, 0) << r.err;
    r = render("nrrd", {{"file", "t.nrrd"}, {"dims", {8, 8, 16}}});
    ASSERT_EQ(r.status, 0) << r.err;
    ASSERT_FALSE(frame("raw").empty());
    EXPECT_EQ(frame("nhdr"), frame("raw"));
    EXPECT_EQ(frame("nrrd"), frame("raw"));
    ASSERT_EQ(render("strips", "strips").status, 0);
    EXPECT_NE(frame("strips"), frame("raw"));  // the texture is what the frame shows

    // dims that disagree with the header are bad input, named by their JSON pointer.
    r = render("wrong", {{"file", "t.nrrd"}, {"dims", {8, 8, 8}}});
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("/views/0/appearance/dims"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("[8, 8, 16]"), std::string::npos) << r.err;
    const Result v = tracevol("validate " + spec.string());
    EXPECT_NE(v.status, 0);
    EXPECT_NE(v.err.find("/views/0/appearance/dims"), std::string::npos) << v.err;
}

TEST(RenderCli, BadSpecsAndFieldsAreBadInput) {
    const fs::path dir = work_dir();
    std::ofstream(dir / "broken.json")
        << "{\"version\": 1, \"views\": [{\"thickness\": 0, \"mode\": \"sketch\"}],"
           " \"animation\": {\"frames\": \"ten\"}, \"colour\": 3}";
    Result r = tracevol("render " + (dir / "broken.json").string() + common(dir));
    EXPECT_EQ(r.status, 2);
    for (const char* p : {"/views/0/thickness", "/views/0/mode", "/animation/frames", "/colour"})
        EXPECT_NE(r.err.find(p), std::string::npos) << p << "\n" << r.err;
    const fs::path spec = small_copy(kExamples + "/tornado_lit_orbit.json", dir, 1);
    r = tracevol("render " + spec.string() + common(dir) + " --field " +
                 (dir / "nothere.vti").string());
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("nothere.vti"), std::string::npos);
    EXPECT_FALSE(fs::exists(dir / "out" / "report.json"));
}

TEST(RenderCli, ATwoDimensionalFieldRendersAsASlab) {
    // A 13 x 13 x 1 slice with 2-component vectors (tests/data/make_solver_fixtures.py): the
    // trace volume grid needs depth, so the plane is drawn as a slab one cell thick, seen from
    // above.
    const fs::path dir = work_dir();
    const std::string field = std::string(TRACEVOL_TEST_DATA_DIR) + "/solver/slice_2d.vti";
    std::ofstream(dir / "slice.json") << R"({"version": 1, "field": ")" << field << R"(",
              "lines": {"source": "automatic", "max_lines": 8, "max_seconds": 20},
              "volumes": {"coherence": 24, "trace": 48},
              "views": [{"mode": "trace", "appearance": "lines", "thickness": 0.05}],
              "output": {"width": 64, "height": 64}})";
    const Result r = tracevol("render " + (dir / "slice.json").string() + common(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto report = nlohmann::json::parse(slurp(dir / "out" / "report.json"));
    EXPECT_EQ(report["field"]["flat_axis"], "z");
    EXPECT_NE(report["field"]["notes"].dump().find("drawn as a slab"), std::string::npos)
        << report["field"].dump();
    EXPECT_EQ(report["spec"]["volumes"]["trace"][2], 3) << report["spec"]["volumes"].dump();
    EXPECT_GT(report["integration"]["lines"].get<int>(), 0);
    const tracevol::Image frame =
        tracevol::read_image((dir / "out" / "frames" / "frame_0000.png").string());
    std::size_t drawn = 0;
    for (std::size_t i = 3; i < frame.rgba.size(); i += 4) drawn += frame.rgba[i] > 0.1f;
    EXPECT_GT(drawn, 50u) << "the slab drew almost nothing";
}

// Default cameras frame what the view draws: no drawn pixel on the frame's border, and margins
// on opposite sides within 10% of the frame's size of each other (trace views frame their
// lines; a coherence volume, its box). Before, the minimal spec and coherence_volume cut the
// box's bottom off, and manual_seeds left the top 40% of the frame empty.
TEST(RenderCli, DefaultCamerasFrameWhatTheyDraw) {
    const fs::path dir = work_dir();
    const std::pair<std::string, nlohmann::json> cases[] = {
        {"minimal", {{"version", 1}}},
        {"manual_seeds", nlohmann::json::parse(slurp(kExamples + "/manual_seeds.json"))},
        {"coherence_volume", nlohmann::json::parse(slurp(kExamples + "/coherence_volume.json"))}};
    for (auto [name, j] : cases) {
        SCOPED_TRACE(name);
        if (j.contains("views"))
            for (auto& v : j["views"]) v.erase("camera");
        j["output"] = {{"width", 200}, {"height", 150}};
        if (name != "coherence_volume") j["volumes"]["trace"] = 64;
        const fs::path spec = dir / (name + ".json");
        std::ofstream(spec) << j.dump(2);
        const fs::path out = dir / ("out_" + name);
        const Result r =
            tracevol("render " + spec.string() + " --quiet --threads 2 --out " + out.string());
        ASSERT_EQ(r.status, 0) << r.err;
        const tracevol::Image im =
            tracevol::read_image((out / "frames" / "frame_0000.png").string());
        // Drawn: a channel off the background (the corner pixel) by more than 8/255.
        int lo[2] = {im.width, im.height}, hi[2] = {-1, -1};
        for (int y = 0; y < im.height; ++y) {
            for (int x = 0; x < im.width; ++x) {
                const float* p = &im.rgba[4 * (std::size_t(y) * im.width + x)];
                bool drawn = false;
                for (int c = 0; c < 3; ++c) drawn |= std::abs(p[c] - im.rgba[c]) > 8.0f / 255;
                if (!drawn) continue;
                lo[0] = std::min(lo[0], x), hi[0] = std::max(hi[0], x);
                lo[1] = std::min(lo[1], y), hi[1] = std::max(hi[1], y);
            }
        }
        const int size[2] = {im.width, im.height};
        for (int a = 0; a < 2; ++a) {
            const int before = lo[a], after = size[a] - 1 - hi[a];
            EXPECT_GT(before, 0) << "axis " << a;
            EXPECT_GT(after, 0) << "axis " << a;
            EXPECT_LE(std::abs(before - after), 0.1 * size[a])
                << "axis " << a << ": margins " << before << " and " << after;
        }
        // The tighter axis is filled up to its margin (4% a side), not drawn from far away.
        EXPECT_GT(std::max(double(hi[0] - lo[0]) / size[0], double(hi[1] - lo[1]) / size[1]), 0.85);
    }
}

// Every builtin appearance with nothing else set draws a readable picture on the default white
// background: lines cover a share of the frame and reach a dark enough tone. Before, `solid`
// drew white on white (no pixel off the background), `particles` a pale cream, and the default
// strips nothing darker than 96/255.
TEST(RenderCli, EveryAppearanceIsReadableWithTheDefaults) {
    const fs::path dir = work_dir();
    for (const char* a : {"strips", "lines", "noise", "arrows", "bands", "particles", "solid"}) {
        SCOPED_TRACE(a);
        const nlohmann::json j = {{"version", 1},
                                  {"volumes", {{"trace", 64}}},
                                  {"views", nlohmann::json::array({{{"appearance", a}}})},
                                  {"output", {{"width", 160}, {"height", 120}}}};
        const fs::path spec = dir / (std::string(a) + ".json");
        std::ofstream(spec) << j.dump(2);
        const fs::path out = dir / (std::string("out_") + a);
        const Result r =
            tracevol("render " + spec.string() + " --quiet --threads 2 --out " + out.string());
        ASSERT_EQ(r.status, 0) << r.err;
        const tracevol::Image im =
            tracevol::read_image((out / "frames" / "frame_0000.png").string());
        std::size_t drawn = 0;
        float darkest = 1;
        for (std::size_t p = 0; p < std::size_t(im.width) * im.height; ++p) {
            const float* c = &im.rgba[4 * p];
            const float y = 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2];
            drawn += y < 1 - 24.0f / 255;
            darkest = std::min(darkest, y);
        }
        EXPECT_GT(double(drawn) / (im.width * im.height), 0.03);
        EXPECT_LT(darkest, 0.35f);
    }
}

TEST(RenderCli, AnUnknownBackendIsBadInputBeforeAnyStageRuns) {
    const fs::path dir = work_dir();
    const fs::path spec = small_copy(kExamples + "/tornado_lit_orbit.json", dir, 1);
    // Not --quiet: stderr would log "render: field started" had any stage begun.
    const Result r = tracevol("render " + spec.string() + " --backend bogus --out " +
                              (dir / "out").string() + " --cache-dir " + (dir / "cache").string());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("unknown GL backend 'bogus'; expected auto, egl, osmesa"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("started"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out"));
    EXPECT_FALSE(fs::exists(dir / "cache"));
}

TEST(RenderCli, AKilledRunLeavesNoPartialFileAndARerunCompletes) {
    const fs::path dir = work_dir();
    const fs::path spec = small_copy(kExamples + "/tornado_lit_orbit.json", dir, 40);
    const std::string cmd = std::string(TRACEVOL_BINARY) + " render " + spec.string() + common(dir);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        ::execl("/bin/sh", "sh", "-c", ("exec " + cmd + " 2>/dev/null").c_str(), nullptr);
        ::_exit(127);
    }
    // Kill it once a few frames are out.
    const fs::path frames = dir / "out" / "frames";
    for (int i = 0; i < 600; ++i) {
        std::error_code ec;
        std::size_t n = 0;
        for (const auto& e : fs::directory_iterator(frames, ec))
            n += e.path().extension() == ".png";
        if (n >= 3) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ::kill(pid, SIGKILL);
    int st = 0;
    ::waitpid(pid, &st, 0);
    ASSERT_TRUE(WIFSIGNALED(st));
    // Every file under its own name is complete (a hidden temporary may remain: the kill can
    // land mid-write), and every PNG decodes.
    for (const auto& e : fs::recursive_directory_iterator(dir / "out")) {
        if (!e.is_regular_file() || e.path().filename().string()[0] == '.') continue;
        if (e.path().extension() == ".png") {
            EXPECT_NO_THROW(tracevol::read_image(e.path().string())) << e.path();
        }
    }
    EXPECT_FALSE(fs::exists(dir / "out" / "report.json"));
    const Result r = tracevol("render " + spec.string() + common(dir));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(fs::exists(frames / "frame_0039.png"));
    EXPECT_TRUE(fs::exists(dir / "out" / "report.json"));
    for (const auto& e : fs::recursive_directory_iterator(dir / "out"))
        EXPECT_NE(e.path().filename().string()[0], '.')
            << "temporary left after the rerun: " << e.path();
}

}  // namespace
