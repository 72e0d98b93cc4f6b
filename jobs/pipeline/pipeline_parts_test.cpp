// The parts of a job (prepare, frame ranges, finalize: PipelinePart) against one full run:
// the same frame and artifact bytes, no cached stage computed again, and what each part skips.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/testing/scratch_dir.h"
#include "core/util/error.h"
#include "jobs/pipeline/pipeline.h"
#include "jobs/spec/spec_json.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

// Lit trace view (normals), automatic seeding, lines.vtk and trace.vti: every cached stage.
RenderSpec parts_spec() {
    return parse_render_spec(R"({"version": 1, "field": "builtin:tornado:20",
        "lines": {"source": "automatic", "max_lines": 8},
        "volumes": {"coherence": 16, "trace": 24},
        "views": [{"mode": "trace", "thickness": 0.03, "lighting": true}],
        "animation": {"frames": 5, "orbit_deg_per_frame": 7, "l_offset_per_frame": 0.1},
        "output": {"width": 32, "height": 24, "lines_vtk": true, "trace_vti": true}})",
                             "test");
}

fs::path dir_of(const char* name) {
    const fs::path d = fs::temp_directory_path() /
                       (std::string("tracevol_parts_") + name + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    test_support::remove_if_the_test_passes(d);
    return d;
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// The options of a part of a job in `out`, its cache inside, its report at out/r.json.
PipelineOptions part_options(const fs::path& out, PipelinePart part) {
    PipelineOptions o;
    o.out_dir = out.string();
    o.backend = "osmesa";
    o.cache_dir = (out / "cache").string();
    o.report_path = (out / "r.json").string();
    o.part = part;
    return o;
}

std::map<std::string, StageReport> by_name(const PipelineResult& r) {
    std::map<std::string, StageReport> m;
    for (const StageReport& s : r.stages) m[s.name] = s;
    return m;
}

TEST(PipelineParts, PrepareFrameRangesAndFinalizeMakeTheBytesOfOneRun) {
    const RenderSpec spec = parts_spec();
    PipelineOptions whole;
    whole.out_dir = dir_of("whole").string();
    whole.backend = "osmesa";
    run_pipeline(spec, whole);

    const fs::path out = dir_of("parts");
    PipelineOptions o;
    o.out_dir = out.string();
    o.backend = "osmesa";
    o.cache_dir = (out / "cache").string();
    o.report_path = (out / "prepare.json").string();
    o.part = PipelinePart::Prepare;
    const auto prepare = by_name(run_pipeline(spec, o));
    EXPECT_TRUE(prepare.at("lines").run && !prepare.at("lines").cached);
    EXPECT_TRUE(prepare.at("trace_volume").run && !prepare.at("trace_volume").cached);
    EXPECT_TRUE(prepare.at("normals").run);
    EXPECT_FALSE(prepare.at("frames").run);
    EXPECT_EQ(prepare.at("frames").why, "prepare: the frames tasks render them");
    EXPECT_FALSE(prepare.at("outputs").run);
    EXPECT_FALSE(fs::exists(out / "frames"));

    for (std::pair<int, int> range : {std::pair{0, 1}, std::pair{2, 4}}) {
        o.part = PipelinePart::Frames;
        o.frames = range;
        o.report_path = (out / ("frames" + std::to_string(range.first) + ".json")).string();
        const auto f = by_name(run_pipeline(spec, o));
        // Nothing prepare cached is computed again; coherence is not drawn, so not built.
        for (const char* s : {"lines", "trace_volume", "normals"}) EXPECT_TRUE(f.at(s).cached) << s;
        EXPECT_FALSE(f.at("coherence").run);
        EXPECT_TRUE(f.at("frames").run);
        EXPECT_FALSE(f.at("outputs").run);
    }
    o.part = PipelinePart::Finalize;
    o.frames.reset();
    o.report_path = (out / "finalize.json").string();
    const auto fin = by_name(run_pipeline(spec, o));
    EXPECT_FALSE(fin.at("frames").run);
    EXPECT_TRUE(fin.at("outputs").run);

    for (int f = 0; f < 5; ++f)
        for (const std::string& name : frame_files(spec, f))
            EXPECT_EQ(slurp(out / name), slurp(fs::path(whole.out_dir) / name)) << name;
    for (const char* a : {"lines.vtk", "trace.vti"})
        EXPECT_EQ(slurp(out / a), slurp(fs::path(whole.out_dir) / a)) << a;
    fs::remove_all(out);
    fs::remove_all(whole.out_dir);
}

// A blend view draws coherence: prepare caches what the frames draw of it, the frames tasks
// read it instead of building the volume.
TEST(PipelineParts, CoherenceDrawnByTheFramesIsPreparedOnce) {
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:20",
        "lines": {"source": "automatic", "max_lines": 8},
        "volumes": {"coherence": 16, "trace": 24},
        "views": [{"mode": "blend", "thickness": 0.03},
                  {"name": "slice", "mode": "coherence_slice", "slice": {"axis": "z", "position": 0.5}}],
        "animation": {"frames": 3, "orbit_deg_per_frame": 10},
        "output": {"width": 32, "height": 24}})",
                                              "test");
    PipelineOptions whole;
    whole.out_dir = dir_of("coh_whole").string();
    whole.backend = "osmesa";
    run_pipeline(spec, whole);
    const fs::path out = dir_of("coh_parts");
    PipelineOptions o = part_options(out, PipelinePart::Prepare);
    run_pipeline(spec, o);
    o.part = PipelinePart::Frames;
    o.frames = std::pair{0, 2};
    const auto f = by_name(run_pipeline(spec, o));
    EXPECT_TRUE(f.at("coherence").run);
    EXPECT_TRUE(f.at("coherence").cached) << f.at("coherence").why;
    for (int i = 0; i < 3; ++i)
        for (const std::string& name : frame_files(spec, i))
            EXPECT_EQ(slurp(out / name), slurp(fs::path(whole.out_dir) / name)) << name;
    fs::remove_all(out);
    fs::remove_all(whole.out_dir);
}

TEST(PipelineParts, AFramesPartWithoutPrepareIsAnErrorNotASecondBuild) {
    const fs::path out = dir_of("no_prepare");
    PipelineOptions o;
    o.out_dir = out.string();
    o.backend = "osmesa";
    o.cache_dir = (out / "cache").string();
    o.part = PipelinePart::Frames;
    o.frames = std::pair{0, 0};
    try {
        run_pipeline(parts_spec(), o);
        FAIL() << "ran without prepare's artifacts";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Io);
        EXPECT_NE(std::string(e.what()).find("not in the cache"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(out / "frames"));
    fs::remove_all(out);
}

TEST(PipelineParts, APartNeedsACacheFolder) {
    PipelineOptions o;
    o.out_dir = dir_of("no_cache").string();
    o.part = PipelinePart::Prepare;
    EXPECT_THROW(run_pipeline(parts_spec(), o), Error);
}

TEST(PipelineParts, FrameFilesNameOneFilePerViewAndFormat) {
    RenderSpec spec = parts_spec();
    EXPECT_EQ(frame_files(spec, 7), std::vector<std::string>{"frames/frame_0007.png"});
    spec.output.exr = true;
    spec.views.push_back(spec.views[0]);
    spec.views[0].name = "a";
    EXPECT_EQ(
        frame_files(spec, 7),
        (std::vector<std::string>{"frames/frame_0007_a.png", "frames/frame_0007_a.exr",
                                  "frames/frame_0007_view0.png", "frames/frame_0007_view0.exr"}));
}

TEST(PipelineParts, FinalizeEncodesTheVideoFromTheFramesTasksFiles) {
    // The particles of docs/examples/video.json, small: 6 frames, only the video kept.
    const RenderSpec spec = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:20",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.2], [0.3, 0.6, 0.5]]},
        "volumes": {"trace": 24},
        "views": [{"mode": "trace", "appearance": "particles", "thickness": 0.04}],
        "animation": {"frames": 6, "orbit_deg_per_frame": 10, "l_offset_per_frame": 0.1},
        "output": {"width": 32, "height": 24, "video": {"format": "webm", "fps": 12},
                   "frames": false}})",
                                              "test");
    PipelineOptions whole;
    whole.out_dir = dir_of("video_whole").string();
    whole.backend = "osmesa";
    const PipelineResult w = run_pipeline(spec, whole);
    EXPECT_EQ(w.files, (std::vector<std::string>{"video.webm", "report.json"}));

    const fs::path out = dir_of("video_parts");
    PipelineOptions o = part_options(out, PipelinePart::Prepare);
    run_pipeline(spec, o);
    o.part = PipelinePart::Frames;
    o.frames = std::pair{0, 3};
    run_pipeline(spec, o);
    EXPECT_TRUE(fs::exists(out / "frames" / "frame_0003.png"));  // the video's source, for now
    EXPECT_FALSE(fs::exists(out / "video.webm"));
    // Finalize before every frame is there: an error that names them, and no video.
    o.part = PipelinePart::Finalize;
    o.frames.reset();
    try {
        run_pipeline(spec, o);
        ADD_FAILURE() << "finalized without frames 4-5";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Io);
        EXPECT_NE(e.message().find("frames 4-5 of 0-5 are not in frames/"), std::string::npos)
            << e.what();
    }
    EXPECT_FALSE(fs::exists(out / "video.webm"));
    o.part = PipelinePart::Frames;
    o.frames = std::pair{4, 5};
    run_pipeline(spec, o);
    o.part = PipelinePart::Finalize;
    o.frames.reset();
    const PipelineResult fin = run_pipeline(spec, o);
    EXPECT_EQ(fin.files, std::vector<std::string>{"video.webm"});
    EXPECT_EQ(slurp(out / "video.webm"), slurp(fs::path(whole.out_dir) / "video.webm"));
    EXPECT_FALSE(fs::exists(out / "frames" / "frame_0000.png"));  // frames: false
    const auto report = nlohmann::json::parse(fin.report_json);
    ASSERT_EQ(report["videos"].size(), 1u) << report.dump(2);
    EXPECT_EQ(report["videos"][0]["frames"], 6);
    EXPECT_EQ(report["videos"][0]["frame_rate"], "12/1");
    fs::remove_all(out);
    fs::remove_all(whole.out_dir);
}

TEST(PipelineParts, VideoFilesAndTheFrameFilesTheyKeep) {
    RenderSpec spec = parts_spec();
    EXPECT_TRUE(video_files(spec).empty());
    spec.output.png = false;
    spec.output.video = VideoSettings{};
    // The PNG frames are written as the video's source, and not kept.
    EXPECT_EQ(frame_files(spec, 2), std::vector<std::string>{"frames/frame_0002.png"});
    EXPECT_TRUE(frame_files(spec, 2, FrameFiles::Kept).empty());
    EXPECT_EQ(video_files(spec), std::vector<std::string>{"video.mp4"});
    spec.output.png = true;
    EXPECT_EQ(frame_files(spec, 2, FrameFiles::Kept), frame_files(spec, 2));
    spec.output.frames = false;
    EXPECT_TRUE(frame_files(spec, 2, FrameFiles::Kept).empty());
    spec.views.push_back(spec.views[0]);
    spec.views[0].name = "a";
    spec.views[1].name = std::string(64, 'b');  // the longest name, whole in every file name
    spec.output.video->format = VideoFormat::Webm;
    EXPECT_EQ(video_files(spec),
              (std::vector<std::string>{"video_a.webm", "video_" + spec.views[1].name + ".webm"}));
    EXPECT_EQ(frame_files(spec, 2)[1], "frames/frame_0002_" + spec.views[1].name + ".png");
}

}  // namespace
}  // namespace tracevol
