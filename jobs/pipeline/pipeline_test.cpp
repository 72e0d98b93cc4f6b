#include "jobs/pipeline/pipeline.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/coherence/coherence_volume.h"
#include "core/coherence/nearest_line_field.h"
#include "core/image/image_io.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"
#include "jobs/spec/spec_json.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

RenderSpec small_spec() {
    return parse_render_spec(R"({"version": 1, "field": "builtin:tornado:24",
        "lines": {"source": "automatic", "k_initial": 200, "k_min": 200, "k_max": 600},
        "volumes": {"trace": 32},
        "views": [{"mode": "trace", "thickness": 0.03}],
        "output": {"width": 32, "height": 24}})",
                             "test");
}

fs::path out_dir(const char* name) {
    const fs::path d = fs::temp_directory_path() / (std::string("tracevol_pipeline_") + name + "_" +
                                                    std::to_string(::getpid()));
    fs::remove_all(d);
    test_support::remove_if_the_test_passes(d);
    return d;
}

TEST(Pipeline, RunsOnlyTheStagesTheSpecNeeds) {
    PipelineOptions o;
    o.out_dir = out_dir("stages").string();
    o.backend = "osmesa";
    const PipelineResult r = run_pipeline(small_spec(), o);
    std::map<std::string, StageReport> by_name;
    for (const StageReport& s : r.stages) by_name[s.name] = s;
    EXPECT_TRUE(by_name["lines"].run);
    EXPECT_TRUE(by_name["coherence"].run);  // automatic seeding builds it
    EXPECT_TRUE(by_name["trace_volume"].run);
    EXPECT_FALSE(by_name["normals"].run);  // no view is lit
    EXPECT_EQ(by_name["normals"].why, "no view is lit");
    EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / "frames" / "frame_0000.png"));
    EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / "report.json"));
}

// Automatic seeding builds the coherence volume; lines taken from the cache bring what their
// seeding reached with them (lines-KEY.json), so a run whose views and outputs show no
// coherence leaves the volume out and reports the same sections. Without that record (an
// older cache, a damaged file) the volume is built as before.
TEST(Pipeline, CachedAutomaticLinesLeaveTheCoherenceVolumeOutWhenNothingShowsIt) {
    const fs::path dir = out_dir("cached_seeding");
    PipelineOptions o;
    o.backend = "osmesa";
    o.cache_dir = (dir / "cache").string();
    auto run = [&](const char* name) {
        o.out_dir = (dir / name).string();
        const PipelineResult r = run_pipeline(small_spec(), o);
        std::map<std::string, StageReport> by_name;
        for (const StageReport& s : r.stages) by_name[s.name] = s;
        return std::pair{by_name, nlohmann::json::parse(r.report_json)};
    };
    const auto [first, first_report] = run("first");
    EXPECT_TRUE(first.at("coherence").run);
    ASSERT_TRUE(first_report.contains("seeding"));
    EXPECT_FALSE(first_report["seeding"].contains("cached"));

    const auto [second, second_report] = run("second");
    EXPECT_NE(second.at("lines").why.find("cached"), std::string::npos) << second.at("lines").why;
    EXPECT_FALSE(second.at("coherence").run) << second.at("coherence").why;
    EXPECT_NE(second.at("coherence").why.find("from the cache"), std::string::npos);
    ASSERT_TRUE(second_report.contains("seeding"));
    EXPECT_EQ(second_report["seeding"]["cached"], true);
    nlohmann::json seeding = second_report["seeding"];
    seeding.erase("cached");
    EXPECT_EQ(seeding, first_report["seeding"]);
    EXPECT_EQ(second_report["coherence"], first_report["coherence"]);
    EXPECT_TRUE(fs::exists(dir / "second" / "frames" / "frame_0000.png"));

    std::size_t records = 0;
    for (const auto& e : fs::directory_iterator(dir / "cache"))
        if (e.path().extension() == ".json" && e.path().filename().string().rfind("lines-", 0) == 0) {
            std::ofstream(e.path()) << "{\"seeding\": ";  // damaged
            ++records;
        }
    EXPECT_EQ(records, 1u);
    const auto [third, third_report] = run("third");
    EXPECT_TRUE(third.at("coherence").run) << third.at("coherence").why;
    EXPECT_EQ(third_report["coherence"], first_report["coherence"]);
}

TEST(Pipeline, ALineThatLeavesTheBoxEndsInARoundCapBeyondTheFace) {
    // Issue 16 item 7: the trace volume spanned the field's box, so a tube that leaves it was
    // cut flat at the face (a hard edge, lit by the radial normals of eq. 6: a seam and a
    // bright point). The volume now reaches the band past every face: the cap is drawn there.
    // A line along x through the centre, T = 0.1, seen from +z with the face x = 1 at the
    // frame's centre column; 0.218 world units from the centre to the frame's side.
    const RenderSpec spec = parse_render_spec(R"({"version": 1,
        "field": "builtin:uniform:16:vx=1:vy=0:vz=0",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "volumes": {"trace": 64},
        "views": [{"mode": "trace", "appearance": "solid", "thickness": 0.1, "halo": false,
                   "background": [1, 1, 1, 0],
                   "camera": {"eye": [1, 0.5, 3], "target": [1, 0.5, 0.5], "up": [0, 1, 0],
                              "fov_deg": 10}}],
        "output": {"width": 64, "height": 64}})",
                                              "test");
    PipelineOptions o;
    o.out_dir = out_dir("cap").string();
    o.backend = "osmesa";
    run_pipeline(spec, o);
    const Image img = read_image((fs::path(o.out_dir) / "frames" / "frame_0000.png").string());
    const double per_pixel = 2.5 * std::tan(5 * M_PI / 180) / 32;  // world units
    // Drawn rows in the column at world x (alpha above one half).
    auto half_height = [&](double x) {
        const int col = int(std::lround(31.5 + (x - 1) / per_pixel));
        int rows = 0;
        for (int y = 0; y < img.height; ++y)
            if (img.rgba[4 * (std::size_t(y) * img.width + col) + 3] > 0.5f) ++rows;
        return rows * per_pixel / 2;
    };
    EXPECT_NEAR(half_height(0.9), 0.1, 2 * per_pixel);  // the tube, inside the box
    // Beyond the face: a hemisphere, sqrt(T^2 - (x - 1)^2) high (a flat cut drew nothing).
    for (double dx : {0.03, 0.06, 0.08})
        EXPECT_NEAR(half_height(1 + dx), std::sqrt(0.01 - dx * dx), 2 * per_pixel) << dx;
    EXPECT_EQ(half_height(1.13), 0);
    fs::remove_all(o.out_dir);
}

TEST(Pipeline, FramesDrawnAfterTheCpuVolumesWentAreTheFramesDrawnWithThemKept) {
    // Unless trace.vti is written, the normals stage makes the binary16 copy first and drops
    // the float volume's l, U, V and line, the frames stage drops the rest of it before the
    // empty-space grid and the normals once GL holds them (the HD job's peak 1.18 -> 0.88
    // GiB). What GL draws from must not change: a lit view, two frames of an l-offset
    // animation, with and without trace.vti.
    const char* spec_text = R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.3], [0.3, 0.6, 0.6]]},
        "volumes": {"trace": 32},
        "views": [{"mode": "trace", "appearance": "bands", "lighting": true, "thickness": 0.06}],
        "animation": {"frames": 2, "l_offset_per_frame": 0.05},
        "output": {"width": 48, "height": 32, "trace_vti": TRACE_VTI}})";
    const fs::path dir = out_dir("dropped_volumes");
    auto frames = [&](const char* trace_vti) {
        std::string text = spec_text;
        text.replace(text.find("TRACE_VTI"), 9, trace_vti);
        PipelineOptions o;
        o.backend = "osmesa";
        o.out_dir = (dir / trace_vti).string();
        run_pipeline(parse_render_spec(text, "test"), o);
        EXPECT_EQ(fs::exists(dir / trace_vti / "trace.vti"), std::string(trace_vti) == "true");
        std::vector<std::vector<float>> out;
        for (const char* f : {"frame_0000.png", "frame_0001.png"})
            out.push_back(read_image((dir / trace_vti / "frames" / f).string()).rgba);
        return out;
    };
    const auto kept = frames("true"), dropped = frames("false");
    // The early binary16 copy ran only without trace.vti.
    const auto normals_why = [&](const char* trace_vti) {
        std::ifstream f(dir / trace_vti / "report.json");
        const nlohmann::json report = nlohmann::json::parse(f);
        for (const auto& stage : report["stages"])
            if (stage["name"] == "normals") return stage["why"].get<std::string>();
        return std::string();
    };
    EXPECT_NE(normals_why("false").find("binary16 trace volume made first"), std::string::npos);
    EXPECT_EQ(normals_why("true").find("binary16"), std::string::npos);
    ASSERT_EQ(kept.size(), 2u);
    EXPECT_NE(kept[0], kept[1]);  // the animation moves the texture
    EXPECT_EQ(kept, dropped);
}

TEST(Pipeline, AFrameWrittenBesideTheNextOnesDrawingFailsTheJobNamingIt) {
    // Frames are written on a thread while the next one is drawn (FrameWriter): the same bytes
    // as one after the other, and a write that fails still fails the job, naming its file.
    const char* spec_text = R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.3]]},
        "volumes": {"trace": 24},
        "views": [{"mode": "trace", "thickness": 0.06}],
        "animation": {"frames": 4, "orbit_deg_per_frame": 20},
        "output": {"width": 40, "height": 30}})";
    const fs::path dir = out_dir("frame_writer");
    PipelineOptions o;
    o.backend = "osmesa";
    o.out_dir = (dir / "all").string();
    const PipelineResult all = run_pipeline(parse_render_spec(spec_text, "test"), o);
    std::vector<std::string> pngs;
    for (const std::string& f : all.files)
        if (f.ends_with(".png")) pngs.push_back(f);
    ASSERT_EQ(pngs, (std::vector<std::string>{"frames/frame_0000.png", "frames/frame_0001.png",
                                              "frames/frame_0002.png", "frames/frame_0003.png"}));
    // Each frame as write_png makes it from the frame drawn alone (a frame range).
    for (int f = 0; f < 4; ++f) {
        o.out_dir = (dir / ("one" + std::to_string(f))).string();
        o.frames = std::make_pair(f, f);
        run_pipeline(parse_render_spec(spec_text, "test"), o);
        const std::string name = "frames/frame_000" + std::to_string(f) + ".png";
        std::ifstream a(dir / "all" / name, std::ios::binary),
            b(fs::path(o.out_dir) / name, std::ios::binary);
        EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}),
                  std::string(std::istreambuf_iterator<char>(b), {}))
            << name;
    }
    // The last frame cannot be made (a folder is in the way): its write ends after the drawing
    // does, and still fails the job, naming it.
    o.frames.reset();
    o.out_dir = (dir / "blocked").string();
    fs::create_directories(dir / "blocked" / "frames" / "frame_0003.png" / "x");
    try {
        run_pipeline(parse_render_spec(spec_text, "test"), o);
        FAIL() << "the blocked frame did not fail the job";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("frame_0003.png"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(fs::exists(dir / "blocked" / "frames" / "frame_0002.png"));
    for (const auto& e : fs::directory_iterator(dir / "blocked" / "frames"))
        EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

TEST(Pipeline, ALinesOnlyJobMakesNoVolumesAndNoGlContext) {
    PipelineOptions o;
    o.out_dir = out_dir("lines_only").string();
    const PipelineResult r =
        run_pipeline(parse_render_spec(R"({"version": 1, "field": "builtin:tornado:24",
            "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.2], [0.3, 0.6, 0.5]]},
            "output": {"png": false, "lines_vtk": true}})",
                                       "lines-only"),
                     o);
    for (const StageReport& s : r.stages) {
        const bool expected = s.name == "field" || s.name == "lines" || s.name == "outputs";
        EXPECT_EQ(s.run, expected) << s.name << ": " << s.why;
    }
    EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / "lines.vtk"));
    EXPECT_FALSE(fs::exists(fs::path(o.out_dir) / "frames"));
    EXPECT_NE(r.report_json.find("\"backend\": \"\""), std::string::npos);  // no GL context
}

TEST(Pipeline, CancellingStopsTheSeedingLoopAndWritesNoReport) {
    std::atomic<bool> cancel{false};
    PipelineOptions o;
    o.out_dir = out_dir("cancel").string();
    o.cancel = &cancel;
    o.progress = [&](const PipelineProgress& p) {
        if (p.stage == "lines") cancel = true;  // as a server would from another thread
    };
    try {
        run_pipeline(small_spec(), o);
        FAIL() << "not cancelled";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
        EXPECT_EQ(e.context(), "lines");  // the stage it stopped in
    }
    EXPECT_FALSE(fs::exists(fs::path(o.out_dir) / "report.json"));
}

TEST(Pipeline, CancellingTheVideoEncodeLeavesNoVideoAndKeepsItsFrames) {
    std::atomic<bool> cancel{false};
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.2]]},
        "volumes": {"trace": 24},
        "views": [{"mode": "trace", "thickness": 0.05}],
        "animation": {"frames": 8, "orbit_deg_per_frame": 5},
        "output": {"width": 32, "height": 24, "video": {}, "frames": false}})",
                                              "test");
    PipelineOptions o;
    o.out_dir = out_dir("cancel_video").string();
    o.backend = "osmesa";
    o.cancel = &cancel;
    int encoded = 0;
    o.progress = [&](const PipelineProgress& p) {
        if (p.stage == "outputs" && p.fraction > 0 && ++encoded == 3) cancel = true;
    };
    try {
        run_pipeline(spec, o);
        FAIL() << "not cancelled";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
        EXPECT_EQ(e.context(), "outputs");
    }
    EXPECT_EQ(encoded, 3);  // stopped at the next frame
    std::vector<std::string> left;
    for (const auto& e : fs::directory_iterator(o.out_dir)) left.push_back(e.path().filename());
    EXPECT_EQ(left, std::vector<std::string>{"frames"}) << "a video, a temporary or a report";
    // The frames stay until a video is complete: a run that finishes can still encode them.
    EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / "frames" / "frame_0007.png"));
    fs::remove_all(o.out_dir);
}

TEST(Pipeline, TheMemoryEstimateCountsTheVideoEncoder) {
    RenderSpec spec = small_spec();
    const MemoryEstimate without = estimate_memory(spec, {24, 24, 24}, Box{{0, 0, 0}, {1, 1, 1}});
    EXPECT_EQ(without.video, 0u);
    spec.output.video = VideoSettings{};
    const MemoryEstimate with = estimate_memory(spec, {24, 24, 24}, Box{{0, 0, 0}, {1, 1, 1}});
    EXPECT_EQ(with.video, 32u * 24 * kVideoBytesPerPixel);
    // The encoder runs in the outputs stage, once the frames stage's buffers went.
    ASSERT_EQ(without.stages.back().name, std::string("frames"));
    ASSERT_EQ(with.stages.back().name, std::string("outputs"));
    EXPECT_EQ(with.stages.back().video, with.video);
    EXPECT_EQ(with.stages.back().frames, 0u);
    EXPECT_GE(with.peak(), without.peak());
    EXPECT_NE(without.describe().find(", video 0)"), std::string::npos) << without.describe();
}

// The estimate is the most any stage holds, not the sum of all: for each of these scenes what
// the stages charged to the budget stays under it, so a job the estimate admits is not stopped
// by its own accounting, and the peak is below the parts' sum once volumes go between stages.
TEST(Pipeline, TheEstimateIsTheStagesPeakAndCoversWhatTheyHold) {
    struct Scene {
        const char* name;
        bool frees;  // something goes before the peak (the seeding's volumes, the float volume)
        const char* json;
    };
    const Scene scenes[] = {
        {"lit", true, R"({"version": 1, "field": "builtin:tornado:24",
            "lines": {"source": "automatic", "k_initial": 200, "k_min": 200, "k_max": 600},
            "volumes": {"trace": 32},
            "views": [{"mode": "trace", "thickness": 0.03, "lighting": true}],
            "output": {"width": 32, "height": 24}})"},
        // The volumes outweigh the frame, as in an HD job: what goes in the frames stage (the
        // normals, the float volume, the normals stage's binary16 copy) must be given back.
        {"lit_fine_trace", true, R"({"version": 1, "field": "builtin:tornado:24",
            "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5], [0.3, 0.6, 0.4]]},
            "volumes": {"trace": 96},
            "views": [{"mode": "trace", "lighting": true}],
            "output": {"width": 16, "height": 12}})"},
        {"lit_trace_vti", false, R"({"version": 1, "field": "builtin:tornado:24",
            "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5], [0.3, 0.6, 0.4]]},
            "volumes": {"trace": 32},
            "views": [{"mode": "trace", "lighting": true}],
            "output": {"width": 32, "height": 24, "exr": true, "trace_vti": true}})"},
        {"coherence_views", true, R"({"version": 1, "field": "builtin:abc:24",
            "lines": {"source": "automatic", "k_initial": 200, "k_min": 200, "k_max": 600},
            "volumes": {"trace": 32},
            "views": [{"mode": "blend"}, {"mode": "coherence_slice"}],
            "output": {"width": 32, "height": 24, "coherence_vti": true}})"},
        {"unlit_seeds", false, R"({"version": 1, "field": "builtin:hill:24",
            "lines": {"source": "seeds", "seeds": [[0.1, 0.2, 0.3], [-0.2, 0.1, 0.4]]},
            "volumes": {"trace": 40},
            "views": [{"mode": "trace"}], "output": {"width": 40, "height": 30}})"},
    };
    for (const Scene& sc : scenes) {
        SCOPED_TRACE(sc.name);
        PipelineOptions o;
        o.out_dir = out_dir((std::string("estimate_peak_") + sc.name).c_str()).string();
        o.threads = 2;
        const PipelineResult r = run_pipeline(parse_render_spec(sc.json, sc.name), o);
        const auto report = nlohmann::json::parse(r.report_json);
        const auto estimate = report["memory_estimate_bytes"].get<std::uint64_t>();
        const auto held = report["memory"]["peak_bytes"].get<std::uint64_t>();
        EXPECT_GT(held, 0u);
        EXPECT_LE(held, estimate) << report["memory"].dump();
        const auto& parts = report["memory"]["estimate"];
        std::uint64_t sum = 0;
        for (const char* k : {"field", "lines", "seeding", "drawn_lines", "coherence",
                              "trace_volume", "normals", "frames", "video"})
            sum += parts[k].get<std::uint64_t>();
        if (sc.frees) EXPECT_LT(estimate, sum) << parts.dump();
        EXPECT_LE(estimate, sum) << parts.dump();
        EXPECT_TRUE(parts["peak_stage"].is_string());
    }
}

// Automatic seeding's nearest-line field and coherence volume go after the coherence stage
// unless coherence.vti is written, whether or not a view draws coherence (it draws the filtered
// copy made in that stage); the report still gives the coherence they reached.
TEST(Pipeline, TheSeedingsVolumesGoUnlessCoherenceVtiIsWritten) {
    for (const bool coherence_view : {false, true}) {
        SCOPED_TRACE(coherence_view ? "with a coherence view" : "a trace view alone");
        auto run = [&](bool coherence_vti) {
            RenderSpec spec =
                parse_render_spec(std::string(R"({"version": 1, "field": "builtin:tornado:24",
                "lines": {"source": "automatic", "k_initial": 200, "k_min": 200, "k_max": 600},
                "volumes": {"trace": 32}, "views": [{"mode": "trace", "thickness": 0.03})") +
                                      (coherence_view ? R"(, {"mode": "coherence_slice"})" : "") +
                                      R"(], "output": {"width": 32, "height": 24}})",
                                  "test");
            spec.output.coherence_vti = coherence_vti;
            PipelineOptions o;
            o.out_dir =
                out_dir((std::string("seeding_volumes_") + (coherence_vti ? "kept" : "gone") +
                         (coherence_view ? "_view" : ""))
                            .c_str())
                    .string();
            return nlohmann::json::parse(run_pipeline(spec, o).report_json);
        };
        const auto gone = run(false), kept = run(true);
        auto held_after = [](const nlohmann::json& report, const char* stage) {
            for (const auto& s : report["stages"])
                if (s["name"] == stage) return s["memory_bytes"].get<std::uint64_t>();
            ADD_FAILURE() << stage;
            return std::uint64_t(0);
        };
        // 24^3 voxels of the nearest-line field and the coherence volume (on the field's grid).
        const std::uint64_t volumes =
            std::uint64_t(24 * 24 * 24) * (NearestLineField::kBytesPerVoxel +
                                           CoherenceVolume::bytes_per_voxel(/*own_grid=*/true));
        EXPECT_GE(held_after(kept, "trace_volume"), held_after(gone, "trace_volume") + volumes);
        EXPECT_EQ(held_after(kept, "coherence"), held_after(gone, "coherence"));
        ASSERT_TRUE(gone.contains("coherence"));
        EXPECT_EQ(gone["coherence"], kept["coherence"]);
        EXPECT_EQ(gone["coherence"]["mean"], gone["seeding"]["reached"]);
        EXPECT_LE(gone["memory"]["peak_bytes"], gone["memory_estimate_bytes"]);
    }
}

TEST(Pipeline, ACancelBeforeTheFirstStageNamesIt) {
    // A job cancelled before it reported any progress (a DELETE racing the job's start) still
    // says where it stopped.
    std::atomic<bool> cancel{true};
    PipelineOptions o;
    o.out_dir = out_dir("cancel_first").string();
    o.cancel = &cancel;
    try {
        run_pipeline(small_spec(), o);
        FAIL() << "not cancelled";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
        EXPECT_EQ(e.context(), "field");
    }
}

TEST(Pipeline, RefusesSpecsAboveTheMemoryLimit) {
    PipelineOptions o;
    o.out_dir = out_dir("memory").string();
    o.memory_limit = 1 << 20;
    try {
        run_pipeline(small_spec(), o);
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded);
        EXPECT_NE(std::string(e.what()).find("MiB"), std::string::npos);
    }
}

// n seeds spread through the unit box, as JSON.
std::string seeds_json(int n, double lo = 0.05, double hi = 0.95) {
    std::string j = "[";
    for (int i = 0; i < n; ++i) {
        // A low-discrepancy sequence: every seed differs, none on the box's faces.
        const double u[3] = {std::fmod(0.5 + i * 0.7548776662, 1.0),
                             std::fmod(0.5 + i * 0.5698402910, 1.0), (i + 0.5) / n};
        char b[96];
        std::snprintf(b, sizeof b, "%s[%.6f, %.6f, %.6f]", i ? ", " : "", lo + (hi - lo) * u[0],
                      lo + (hi - lo) * u[1], lo + (hi - lo) * u[2]);
        j += b;
    }
    return j + "]";
}

Error run_expecting_error(const RenderSpec& spec, const PipelineOptions& o) {
    try {
        run_pipeline(spec, o);
    } catch (const Error& e) {
        return e;
    }
    ADD_FAILURE() << "no error";
    return Error(ErrorKind::Internal, "", "");
}

TEST(Pipeline, TheEstimateCountsTheLines) {
    // The issue's case: 100 000 seeds were accepted under --job-memory 1G and took 5.7 GB.
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:64",
        "lines": {"source": "seeds", "seeds": )" + seeds_json(100000) +
                                                  R"(}})",
                                              "100k seeds");
    const Box box{{0, 0, 0}, {1, 1, 1}};
    const MemoryEstimate e = estimate_memory(spec, {64, 64, 64}, box);
    // Per line at most 2 x (10 diagonals / 2 cells + 1) + 1 points of 88 bytes: about 96 kB.
    EXPECT_GT(e.lines, std::uint64_t(100000) * 90000);
    EXPECT_GT(e.peak(), std::uint64_t(1) << 30);
    PipelineOptions o;
    o.out_dir = out_dir("estimate").string();
    o.memory_limit = std::uint64_t(1) << 30;
    const Error err = run_expecting_error(spec, o);
    EXPECT_EQ(err.kind(), ErrorKind::LimitExceeded);
    EXPECT_NE(std::string(err.what()).find("lines 9"), std::string::npos) << err.what();
    // Fewer, shorter lines fit: 100 000 seeds of at most 2 x 5 steps.
    const RenderSpec short_lines =
        parse_render_spec(R"({"version": 1,
        "field": "builtin:tornado:64", "lines": {"source": "seeds", "seeds": )" +
                              seeds_json(100000) + R"(, "integration": {"max_steps": 5}}})",
                          "short lines");
    EXPECT_LT(estimate_memory(short_lines, {64, 64, 64}, box).peak(), std::uint64_t(1) << 30);
}

TEST(Pipeline, AStageStopsAtTheBudgetWhenTheEstimateWasTooLow) {
    // Hill's vortex has closed streamlines: with the loop test off these run to max_length,
    // and at a tolerance of 1e-6 in steps of about half a cell, four times the points the
    // estimate counts (max_length at max_step, 2 cells).
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:hill:32",
        "lines": {"source": "seeds", "seeds": )" + seeds_json(200, -0.5, 0.5) +
                                                  R"(,
            "integration": {"tolerance": 1e-6, "max_length": 20, "loop_visits": 1000000}},
        "output": {"png": false, "lines_vtk": true}})",
                                              "hill");
    const std::uint64_t limit = std::uint64_t(6) << 20;
    const MemoryEstimate e = estimate_memory(spec, {32, 32, 32}, {{-2, -2, -2}, {2, 2, 2}});
    ASSERT_LT(e.peak(), limit) << e.describe();  // the estimate lets it start
    PipelineOptions o;
    o.out_dir = out_dir("budget").string();
    o.memory_limit = limit;
    const Error err = run_expecting_error(spec, o);
    EXPECT_EQ(err.kind(), ErrorKind::LimitExceeded);
    EXPECT_EQ(err.context(), "lines");
    EXPECT_NE(err.message().find("over the job's memory limit of 6.00 MiB"), std::string::npos)
        << err.what();
    // With room enough it runs, and the report says what the job held.
    o.memory_limit = std::uint64_t(64) << 20;
    const PipelineResult r = run_pipeline(spec, o);
    const auto report = nlohmann::json::parse(r.report_json);
    EXPECT_GT(report["memory"]["peak_bytes"].get<std::uint64_t>(), limit);
    EXPECT_EQ(report["memory"]["limit_bytes"], o.memory_limit);
    EXPECT_GT(report["stages"][1]["memory_bytes"].get<std::uint64_t>(), limit);  // lines
    EXPECT_GT(report["stages"][1]["process_peak_rss_bytes"].get<std::uint64_t>(), 0u);
}

// VmHWM of this process, in KiB (0 if unreadable).
std::uint64_t peak_rss_kib() {
    std::ifstream f("/proc/self/status");
    for (std::string line; std::getline(f, line);)
        if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6));
    return 0;
}

TEST(Pipeline, ARunLeavesTheProcesssPeakMemoryAsItWasAndReportsIt) {
    // A peak made before the run (96 MiB touched, then freed) is still the process's peak
    // after it: the run does not reset the kernel's high-water mark, which made /usr/bin/time
    // and the report's last stage show only the last stage's peak.
    {
        std::vector<char> spike(std::size_t(96) << 20);
        for (std::size_t i = 0; i < spike.size(); i += 4096) spike[i] = 1;
        ASSERT_EQ(spike[4096], 1);
    }
    const std::uint64_t before = peak_rss_kib();
    if (before == 0) GTEST_SKIP() << "no VmHWM in /proc/self/status here";
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "output": {"png": false, "lines_vtk": true}})",
                                              "peak");
    PipelineOptions o;
    o.out_dir = out_dir("peak").string();
    const PipelineResult r = run_pipeline(spec, o);
    EXPECT_GE(peak_rss_kib(), before);
    // Each stage reports the peak so far: never below the one before, the last the run's.
    const auto report = nlohmann::json::parse(r.report_json);
    std::uint64_t so_far = 0;
    for (const auto& stage : report["stages"]) {
        const auto peak = stage["process_peak_rss_bytes"].get<std::uint64_t>();
        EXPECT_GE(peak, so_far) << stage["name"];
        so_far = peak;
    }
    EXPECT_GE(so_far, before * 1024);
}

TEST(Pipeline, AnUnknownBackendFailsBeforeAnyStage) {
    PipelineOptions o;
    o.out_dir = out_dir("backend").string();
    o.backend = "bogus";
    bool any_stage = false;
    o.progress = [&](const PipelineProgress&) { any_stage = true; };
    const Error e = run_expecting_error(small_spec(), o);
    EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("unknown GL backend 'bogus'"), std::string::npos);
    EXPECT_FALSE(any_stage);
}

// How long run_pipeline takes to throw Cancelled once the flag is set `delay_s` into `stage`
// (from another thread, as the server's DELETE, timeout and SIGTERM do); -1 if it did not.
double seconds_to_cancel(const RenderSpec& spec, const std::string& stage, double delay_s) {
    std::atomic<bool> cancel{false};
    std::atomic<bool> in_stage{false};
    PipelineOptions o;
    o.out_dir = out_dir(("latency_" + stage).c_str()).string();
    o.backend = "osmesa";
    o.threads = 2;
    o.cancel = &cancel;
    std::string last_stage;
    o.progress = [&](const PipelineProgress& p) {
        last_stage = p.stage;
        if (p.stage == stage) in_stage = true;
    };
    std::chrono::steady_clock::time_point set;
    std::thread canceller([&] {
        while (!in_stage) std::this_thread::sleep_for(std::chrono::milliseconds(5));
        std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
        set = std::chrono::steady_clock::now();
        cancel = true;
    });
    double seconds = -1;
    try {
        run_pipeline(spec, o);
        ADD_FAILURE() << "the job finished before it was cancelled";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Cancelled) << e.what();
        EXPECT_EQ(e.context(), stage) << e.what();
        seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - set).count();
    }
    canceller.join();
    EXPECT_EQ(last_stage, stage);  // stopped inside it, not at the next stage
    EXPECT_FALSE(fs::exists(fs::path(o.out_dir) / "report.json"));
    std::printf("[ latency  ] cancelled %.3f s after the flag, in stage %s\n", seconds,
                stage.c_str());
    return seconds;
}

// The stage each test below cancels takes 7 to 45 s uncancelled on a 2-core VM (llvmpipe);
// cancelled inside it, the job must stop well within the 1 s docs/api.md promises. With the
// checks only between stages, seeding iterations and frames (before issue 10) each of them
// failed, the stop coming 6 to 45 s after the flag. The bound is twice the promise: these are
// functional checks on a shared machine, not speed targets.
constexpr double kCancelBound = 2.0;

TEST(PipelineCancel, WithinABigSeedBatch) {
    // 40 000 lines of the tornado in one batch: about 7 s on two threads.
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:64",
        "lines": {"source": "seeds", "seeds": )" + seeds_json(40000) +
                                                  R"(},
        "output": {"png": false, "lines_vtk": true}})",
                                              "big batch");
    const double s = seconds_to_cancel(spec, "lines", 0.5);
    EXPECT_GE(s, 0);
    EXPECT_LT(s, kCancelBound);
}

TEST(PipelineCancel, WithinASeedingIteration) {
    // Automatic seeding with 40 000 candidates per iteration: one iteration traces them all,
    // about 10 s; the loop itself only looks at the flag between iterations.
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:64",
        "lines": {"source": "automatic", "k_initial": 40000, "k_min": 40000, "k_max": 40000,
                  "max_lines": 5},
        "output": {"png": false, "lines_vtk": true}})",
                                              "big seeding iteration");
    const double s = seconds_to_cancel(spec, "lines", 0.5);
    EXPECT_GE(s, 0);
    EXPECT_LT(s, kCancelBound);
}

TEST(PipelineCancel, WithinTheCoherenceVolume) {
    // 4000 lines into a 160^3 nearest-line field and coherence volume: about 13 s, nearly all
    // of it in the nearest-line field's blocks. Cancelled 1.5 s in, after the coherence
    // volume's own set-up (about half a second), so inside those blocks.
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:32",
        "lines": {"source": "seeds", "seeds": )" + seeds_json(4000) +
                                                  R"(},
        "volumes": {"coherence": 160},
        "output": {"png": false, "coherence_vti": true}})",
                                              "big coherence volume");
    const double s = seconds_to_cancel(spec, "coherence", 1.5);
    EXPECT_GE(s, 0);
    EXPECT_LT(s, kCancelBound);
}

TEST(PipelineCancel, WithinABigTraceVolume) {
    // A band of 0.3 box widths on a 128^3 grid: every segment touches a tenth of the voxels,
    // about 14 s.
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:32",
        "lines": {"source": "seeds", "seeds": )" + seeds_json(40) +
                                                  R"(},
        "volumes": {"trace": 128}, "views": [{"mode": "trace", "thickness": 0.3}],
        "output": {"width": 32, "height": 24}})",
                                              "big trace volume");
    const double s = seconds_to_cancel(spec, "trace_volume", 0.5);
    EXPECT_GE(s, 0);
    EXPECT_LT(s, kCancelBound);
}

TEST(PipelineCancel, WithinABigFrame) {
    // One 1920 x 1080 frame of the coherence volume at a twentieth of a voxel per step: about
    // 24 s on llvmpipe, drawn in bands of rows of about 0.1 s each.
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:32",
        "lines": {"source": "seeds", "seeds": )" + seeds_json(6) +
                                                  R"(},
        "volumes": {"coherence": 128},
        "views": [{"mode": "coherence_volume", "step_voxels": 0.05}],
        "output": {"width": 1920, "height": 1080}})",
                                              "big frame");
    const double s = seconds_to_cancel(spec, "frames", 0.5);
    EXPECT_GE(s, 0);
    EXPECT_LT(s, kCancelBound);
}

}  // namespace
}  // namespace tracevol
