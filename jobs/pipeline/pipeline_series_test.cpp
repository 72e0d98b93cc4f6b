// Time animations over a series: frames at the series' times that differ and repeat byte for
// byte (threads, frame ranges, cluster parts), in-between frames re-traced in the field at the
// interpolated time, a series of .vti files and its .pvd drawing what the builtin series draws,
// temporal against independent seeding (lines changed, frame-to-frame RMSE), the per-step cache
// and memory estimate, a video from the cluster parts' frames, and a step on another grid
// refused before anything is written.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "core/field/builtin/analytic_field.h"
#include "core/field/field_series.h"
#include "core/image/image_compare.h"
#include "core/image/image_io.h"
#include "core/io/file_bytes.h"
#include "core/io/vtk_polydata_reader.h"
#include "core/streamline/tracer.h"
#include "core/testing/field_vti.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"
#include "jobs/pipeline/pipeline.h"
#include "jobs/spec/spec_json.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
    const fs::path d =
        fs::temp_directory_path() / ("tracevol_series_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

// The tornado at t = 0, 10, 20 (its centre drifts with t), two frames per step interval.
const char* kTornadoTimes = R"({"version": 1,
    "field": {"source": "builtin:tornado:20", "times": [0, 10, 20]},
    "lines": {"source": "automatic", "k_initial": 200, "k_min": 200, "k_max": 600},
    "volumes": {"trace": 32},
    "views": [{"mode": "trace", "thickness": 0.03}],
    "animation": {"time": "steps", "frames_per_step": 2},
    "output": {"width": 48, "height": 36, "lines_vtk": true}})";

RenderSpec spec_of(const std::string& text) {
    RenderSpec spec = parse_render_spec(text, "test");
    throw_spec_errors(resolve_field_series(&spec), "test");
    return spec;
}

std::string bytes_of(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

PipelineResult render(const RenderSpec& spec, const fs::path& out, int threads = 2,
                      PipelinePart part = PipelinePart::All,
                      std::optional<std::pair<int, int>> frames = std::nullopt,
                      const std::string& cache = "") {
    PipelineOptions o;
    o.out_dir = out.string();
    o.backend = "osmesa";
    o.threads = threads;
    o.part = part;
    o.frames = frames;
    o.cache_dir = cache;
    return run_pipeline(spec, o);
}

nlohmann::json report_of(const fs::path& out) {
    return nlohmann::json::parse(bytes_of(out / "report.json"));
}

TEST(TimeAnimation, FramesFollowTheStepsDifferAndRepeatForAnyThreadCount) {
    const RenderSpec spec = spec_of(kTornadoTimes);
    ASSERT_EQ(spec.animation.frames, 5);
    EXPECT_EQ(spec.animation.frame_times, (std::vector<double>{0, 5, 10, 15, 20}));
    const fs::path a = scratch("threads_a"), b = scratch("threads_b");
    render(spec, a, 1);
    render(spec, b, 3);
    std::vector<std::string> frames;
    for (int f = 0; f < 5; ++f) {
        char name[32];
        std::snprintf(name, sizeof name, "frames/frame_%04d.png", f);
        frames.push_back(bytes_of(a / name));
        ASSERT_FALSE(frames.back().empty()) << name;
        EXPECT_EQ(frames.back(), bytes_of(b / name)) << name << ": another thread count";
        if (f > 0) {
            EXPECT_NE(frames[f], frames[f - 1]) << name << ": the flow moved";
        }
        char lines[32];
        std::snprintf(lines, sizeof lines, "lines/lines_%04d.vtk", f);
        EXPECT_TRUE(fs::exists(a / lines)) << lines;
    }
    const nlohmann::json rep = report_of(a);
    ASSERT_EQ(rep["time"]["frames"].size(), 5u);
    EXPECT_EQ(rep["time"]["steps"].size(), 3u);
    EXPECT_EQ(rep["time"]["frames"][1]["time"], 5.0);
    EXPECT_EQ(rep["time"]["frames"][1]["weight"], 0.5);
    // Two steps held at a time: each step read by the scan, then steps 0 and 1 again.
    EXPECT_LE(rep["time"]["steps_read"].get<int>(), 5);
    for (const auto& e : rep["time"]["frames"]) {
        EXPECT_GE(e["coherence"].get<double>(), e["target"].get<double>()) << e.dump();
        EXPECT_EQ(e["kept"].get<int>() + e["added"].get<int>(), e["lines"].get<int>());
    }
    EXPECT_EQ(rep["time"]["frames"][0]["kept"], 0);  // nothing before the first time
    EXPECT_GT(rep["time"]["frames"][1]["kept"].get<int>(), 0);
    fs::remove_all(a);
    fs::remove_all(b);
}

TEST(TimeAnimation, AFrameRangeAndTheClusterPartsDrawTheFullRunsFrames) {
    RenderSpec spec = spec_of(kTornadoTimes);
    spec.output.video = VideoSettings{};  // finalize encodes it from the frames tasks' frames
    const fs::path full = scratch("range_full"), part = scratch("range_part");
    render(spec, full);
    // Frames 3 and 4 alone: the temporal chain seeds times 0 to 2 first.
    render(spec, part, 2, PipelinePart::All, std::pair{3, 4});
    for (const char* f : {"frames/frame_0003.png", "frames/frame_0004.png", "lines/lines_0003.vtk"})
        EXPECT_EQ(bytes_of(full / f), bytes_of(part / f)) << f;
    EXPECT_FALSE(fs::exists(part / "frames/frame_0002.png"));

    // Prepare, two frames tasks and finalize through one cache.
    const fs::path cluster = scratch("range_cluster"), cache = scratch("range_cache");
    render(spec, cluster, 2, PipelinePart::Prepare, std::nullopt, cache.string());
    render(spec, cluster, 2, PipelinePart::Frames, std::pair{0, 1}, cache.string());
    render(spec, cluster, 1, PipelinePart::Frames, std::pair{2, 4}, cache.string());
    render(spec, cluster, 2, PipelinePart::Finalize, std::nullopt, cache.string());
    for (int f = 0; f < 5; ++f) {
        char frame[32], lines[32];
        std::snprintf(frame, sizeof frame, "frames/frame_%04d.png", f);
        std::snprintf(lines, sizeof lines, "lines/lines_%04d.vtk", f);
        EXPECT_EQ(bytes_of(full / frame), bytes_of(cluster / frame)) << frame;
        EXPECT_EQ(bytes_of(full / lines), bytes_of(cluster / lines)) << lines;
    }
    EXPECT_FALSE(fs::exists(part / "video.mp4"));  // frames 0-2 are not there
    const std::string video = bytes_of(full / "video.mp4");
    EXPECT_FALSE(video.empty());
    EXPECT_EQ(bytes_of(cluster / "video.mp4"), video);
    // A frames task without prepare's lines in the cache is an error, not a different chain.
    const fs::path empty_cache = scratch("range_empty_cache");
    try {
        render(spec, scratch("range_nolines"), 2, PipelinePart::Frames, std::pair{4, 4},
               empty_cache.string());
        FAIL() << "a frames task seeded lines prepare should have left";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("not in the cache"), std::string::npos) << e.what();
    }
    for (const fs::path& d : {full, part, cluster, cache, empty_cache}) fs::remove_all(d);
}

TEST(TimeAnimation, AnInBetweenFrameIsTracedInTheFieldAtItsTime) {
    // Fixed seeds: the lines at t = 2.5, a quarter of the way from step 0 to step 1, are the
    // lines of the field 0.75 v(t0) + 0.25 v(t1), not of either step (nor a blend of images).
    const RenderSpec spec = spec_of(R"({"version": 1,
        "field": {"source": "builtin:tornado:16", "times": [0, 10]},
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.2], [0.3, 0.6, 0.5]]},
        "animation": {"time": {"from": 0, "to": 10}, "frames": 5},
        "output": {"png": false, "lines_vtk": true}})");
    ASSERT_EQ(spec.animation.frame_times, (std::vector<double>{0, 2.5, 5, 7.5, 10}));
    const fs::path out = scratch("between");
    render(spec, out);
    FieldSeries series(spec.field.steps, {}, 1);
    for (int f : {0, 1, 4}) {
        const VectorField field = series.field_at(spec.animation.frame_times[f]);
        const std::vector<Streamline> expected =
            trace_streamlines(field, spec.lines.seeds, spec.lines.integration, 1);
        char name[32];
        std::snprintf(name, sizeof name, "lines/lines_%04d.vtk", f);
        const std::vector<Streamline> got = read_streamlines_vtk((out / name).string());
        ASSERT_EQ(got.size(), expected.size()) << name;
        for (std::size_t i = 0; i < got.size(); ++i) {
            ASSERT_EQ(got[i].points.size(), expected[i].points.size()) << name << " line " << i;
            // The file holds float32 positions.
            EXPECT_NEAR(got[i].points.back().position.x, expected[i].points.back().position.x,
                        1e-6);
            EXPECT_NEAR(got[i].points.back().position.y, expected[i].points.back().position.y,
                        1e-6);
        }
    }
    EXPECT_NE(bytes_of(out / "lines/lines_0001.vtk"), bytes_of(out / "lines/lines_0000.vtk"));
    EXPECT_NE(bytes_of(out / "lines/lines_0001.vtk"), bytes_of(out / "lines/lines_0002.vtk"));
    fs::remove_all(out);
}

// The builtin tornado at t, written as a .vti (float32 samples: what the builtin grid holds).
void write_tornado_vti(const fs::path& path, double t, int n) {
    test_support::write_field_vti(
        path, make_analytic_field("tornado", {{"t", t}})->sample_grid({n, n, n}, 1));
}

TEST(TimeAnimation, VtiFilesAndTheirPvdDrawWhatTheBuiltinSeriesDraws) {
    const fs::path dir = scratch("vti");
    fs::create_directories(dir / "data");
    for (int t : {0, 10, 20})
        write_tornado_vti(dir / "data" / ("tornado_" + std::to_string(t) + ".vti"), t, 20);
    std::ofstream(dir / "data" / "run.pvd") << R"(<?xml version="1.0"?>
<VTKFile type="Collection" version="0.1">
  <Collection>
    <DataSet timestep="0" file="tornado_0.vti"/>
    <DataSet timestep="10" file="tornado_10.vti"/>
    <DataSet timestep="20" file="tornado_20.vti"/>
  </Collection>
</VTKFile>
)";
    std::string builtin = kTornadoTimes;
    const std::string from = R"("field": {"source": "builtin:tornado:20", "times": [0, 10, 20]})";
    auto with_field = [&](const std::string& field) {
        std::string s = builtin;
        s.replace(s.find(from), from.size(), "\"field\": " + field);
        return s;
    };
    const fs::path a = dir / "builtin", b = dir / "pvd", c = dir / "glob";
    render(spec_of(builtin), a);
    // Relative to the spec's folder, as read_render_spec makes them.
    std::ofstream(dir / "pvd.json") << with_field(R"({"series": "data/run.pvd"})");
    std::ofstream(dir / "glob.json")
        << with_field(R"({"series": "data/tornado_*.vti", "times": [0, 10, 20]})");
    render(read_render_spec((dir / "pvd.json").string()), b);
    render(read_render_spec((dir / "glob.json").string()), c);
    for (int f = 0; f < 5; ++f) {
        char name[32];
        std::snprintf(name, sizeof name, "frames/frame_%04d.png", f);
        EXPECT_EQ(bytes_of(a / name), bytes_of(b / name)) << name << " (.pvd)";
        EXPECT_EQ(bytes_of(a / name), bytes_of(c / name)) << name << " (glob)";
    }
    const nlohmann::json rep = report_of(b);
    EXPECT_EQ(rep["time"]["steps"][1]["source"], "tornado_10.vti");
    EXPECT_EQ(rep["time"]["steps"][1]["time"], 10.0);
    // Without times the files' steps are at 0, 1, 2, in numeric order (tornado_0, _10, _20).
    std::ofstream(dir / "plain.json") << with_field(R"({"series": "data/tornado_*.vti"})");
    const RenderSpec plain = read_render_spec((dir / "plain.json").string());
    EXPECT_EQ(plain.animation.frame_times, (std::vector<double>{0, 0.5, 1, 1.5, 2}));
    EXPECT_EQ(fs::path(plain.field.steps[1].source).filename(), "tornado_10.vti");
    fs::remove_all(dir);
}

TEST(TimeAnimation, AStepOnAnotherGridIsRefusedNamingItAndNothingIsWritten) {
    const fs::path dir = scratch("grid");
    write_tornado_vti(dir / "flow_1.vti", 0, 12);
    write_tornado_vti(dir / "flow_2.vti", 1, 12);
    write_tornado_vti(dir / "flow_10.vti", 2, 14);  // the third step, in numeric order
    std::ofstream(dir / "spec.json") << R"({"version": 1,
        "field": {"series": "flow_*.vti"},
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "volumes": {"trace": 16},
        "animation": {"time": "steps"},
        "output": {"width": 16, "height": 16, "lines_vtk": true}})";
    const RenderSpec spec = read_render_spec((dir / "spec.json").string());
    ASSERT_EQ(spec.animation.frames, 3);
    try {
        render(spec, dir / "out");
        FAIL() << "a step on another grid was rendered";
    } catch (const Error& e) {
        EXPECT_EQ(fs::path(e.context()).filename(), "flow_10.vti") << e.what();
        EXPECT_NE(std::string(e.what()).find("has 14 x 14 x 14 points where the first step"),
                  std::string::npos)
            << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "out" / "frames"));
    EXPECT_FALSE(fs::exists(dir / "out" / "lines"));
    EXPECT_FALSE(fs::exists(dir / "out" / "report.json"));
    fs::remove_all(dir);
}

TEST(TimeAnimation, TemporalSeedingChangesFewerLinesThanIndependent) {
    const RenderSpec coherent = spec_of(kTornadoTimes);
    std::string text = kTornadoTimes;
    const std::string automatic = "\"source\": \"automatic\"";
    text.replace(text.find(automatic), automatic.size(),
                 automatic + ", \"temporal\": \"independent\"");
    const RenderSpec independent = spec_of(text);
    ASSERT_EQ(independent.lines.temporal, TemporalSeeding::Independent);
    const fs::path a = scratch("temporal_a"), b = scratch("temporal_b");
    render(coherent, a);
    render(independent, b);
    auto changed = [](const nlohmann::json& rep) {
        int n = 0;
        for (const auto& e : rep["time"]["frames"])
            n += e["added"].get<int>() + e["dropped"].get<int>();
        return n;
    };
    const nlohmann::json ra = report_of(a), rb = report_of(b);
    EXPECT_LT(changed(ra), changed(rb));
    // Lines that persist draw frames that change less from one to the next.
    auto mean_rmse = [](const fs::path& out) {
        double sum = 0;
        for (int f = 0; f < 4; ++f) {
            char x[32], y[32];
            std::snprintf(x, sizeof x, "frames/frame_%04d.png", f);
            std::snprintf(y, sizeof y, "frames/frame_%04d.png", f + 1);
            sum +=
                compare_images(read_image((out / x).string()), read_image((out / y).string()), {})
                    .rmse;
        }
        return sum / 4;
    };
    EXPECT_LT(mean_rmse(a), mean_rmse(b));
    // Both meet the target at every time.
    for (const auto* rep : {&ra, &rb})
        for (const auto& e : (*rep)["time"]["frames"])
            EXPECT_GE(e["coherence"].get<double>(), e["target"].get<double>());
    fs::remove_all(a);
    fs::remove_all(b);
}

TEST(TimeAnimation, EachTimesLinesAreCachedByItsStepsContent) {
    const RenderSpec spec = spec_of(kTornadoTimes);
    const fs::path out = scratch("cache_out"), cache = scratch("cache_dir");
    render(spec, out, 2, PipelinePart::All, std::nullopt, cache.string());
    const std::string first = bytes_of(out / "frames/frame_0003.png");
    const PipelineResult again =
        render(spec, out, 2, PipelinePart::All, std::nullopt, cache.string());
    int cached_lines = 0, lines = 0;
    for (const StageReport& s : again.stages) {
        if (s.name != "lines") continue;
        ++lines;
        cached_lines += s.cached;
        EXPECT_TRUE(s.time.has_value());
    }
    EXPECT_EQ(lines, 5);
    EXPECT_EQ(cached_lines, 5);
    EXPECT_EQ(bytes_of(out / "frames/frame_0003.png"), first);
    fs::remove_all(out);
    fs::remove_all(cache);
}

TEST(TimeAnimation, TheMemoryEstimateCountsTwoStepsAndTheFieldAtTheFramesTime) {
    const RenderSpec series = spec_of(kTornadoTimes);
    RenderSpec one = parse_render_spec(R"({"version": 1, "field": "builtin:tornado:20",
        "lines": {"source": "automatic", "k_initial": 200, "k_min": 200, "k_max": 600},
        "volumes": {"trace": 32}, "views": [{"mode": "trace", "thickness": 0.03}],
        "output": {"width": 48, "height": 36, "lines_vtk": true}})",
                                       "one");
    const Box box{{0, 0, 0}, {1, 1, 1}};
    const MemoryEstimate a = estimate_memory(series, {20, 20, 20}, box);
    const MemoryEstimate b = estimate_memory(one, {20, 20, 20}, box);
    EXPECT_EQ(a.field, 3 * b.field);
    EXPECT_EQ(a.lines, b.lines);
}

TEST(TimeAnimation, TheOrbitAndTheLOffsetCombineWithTime) {
    std::string text = kTornadoTimes;
    text.replace(
        text.find("\"frames_per_step\": 2"), 20,
        "\"frames_per_step\": 1, \"orbit_deg_per_frame\": 30, \"l_offset_per_frame\": 0.1");
    const RenderSpec spec = spec_of(text);
    ASSERT_EQ(spec.animation.frames, 3);
    const fs::path out = scratch("orbit");
    render(spec, out);
    // Frame 2 at t = 20 seen from 60 degrees round differs from the same time unturned.
    const fs::path plain = scratch("orbit_plain");
    render(spec_of(kTornadoTimes), plain);
    EXPECT_NE(bytes_of(out / "frames/frame_0002.png"), bytes_of(plain / "frames/frame_0004.png"));
    EXPECT_FALSE(bytes_of(out / "frames/frame_0002.png").empty());
    fs::remove_all(out);
    fs::remove_all(plain);
}

// --- pathlines in a time animation (particle paths) ------------------------------------------

// Four particles released at t = 1 into the moving tornado, steps at 0, 2, 4, 6, two frames per
// step interval: frames at 0, 1, ..., 6, the first before the release. The last particle leaves
// the box between t = 2 and 3; the others run to the series' end.
const char* kPathlinesInTime = R"({"version": 1,
    "field": {"source": "builtin:tornado:20", "times": [0, 2, 4, 6]},
    "lines": {"source": "pathlines", "release_time": 1,
              "seeds": [[0.5, 0.45, 0.2], [0.35, 0.6, 0.5], [0.62, 0.4, 0.75], [0.9, 0.9, 0.9]]},
    "volumes": {"trace": 24},
    "views": [{"mode": "trace", "thickness": 0.03}],
    "animation": {"time": "steps", "frames_per_step": 2},
    "output": {"width": 48, "height": 36, "lines_vtk": true}})";

// The point times of a pathline file (its "time" array: big-endian doubles, in point order);
// empty when it holds none (no line at all).
std::vector<double> vtk_times(const fs::path& path) {
    const std::string b = bytes_of(path);
    const std::string tag = "\ntime 1 ";
    const std::size_t at = b.find(tag);
    if (at == std::string::npos) return {};
    const std::size_t n = std::stoul(b.substr(at + tag.size()));
    std::size_t p = b.find('\n', at + 1) + 1;
    std::vector<double> t(n);
    for (std::size_t i = 0; i < n; ++i, p += 8) {
        std::uint64_t u = 0;
        for (int k = 0; k < 8; ++k) u = (u << 8) | std::uint8_t(b[p + k]);
        std::memcpy(&t[i], &u, 8);
    }
    return t;
}

std::string frame_name(const char* kind, int f) {
    char name[48];
    std::snprintf(name, sizeof name, "%s/%s_%04d.%s", kind,
                  std::strcmp(kind, "lines") ? "frame" : "lines", f,
                  std::strcmp(kind, "lines") ? "png" : "vtk");
    return name;
}

TEST(TimeAnimation, PathlinesGrowFromTheirReleaseToEachFramesTime) {
    const RenderSpec spec = spec_of(kPathlinesInTime);
    ASSERT_EQ(spec.animation.frame_times, (std::vector<double>{0, 1, 2, 3, 4, 5, 6}));
    const fs::path out = scratch("paths"), whole = scratch("paths_whole");
    test_support::remove_if_the_test_passes(out);
    test_support::remove_if_the_test_passes(whole);
    const PipelineResult result = render(spec, out);
    // The same pathlines without the animation: traced to the end of the series, as the last
    // frame's are.
    RenderSpec still = spec_of(kPathlinesInTime);
    still.animation = AnimationSpec{};
    render(still, whole);
    const std::vector<Streamline> full = read_streamlines_vtk((whole / "lines.vtk").string());
    const std::vector<double> full_times = vtk_times(whole / "lines.vtk");
    ASSERT_EQ(full.size(), 4u);
    ASSERT_EQ(full[3].end_reason, Termination::OutOfDomain);
    // Traced once (the stage without a time), cut at every frame's time.
    int traced = 0, cuts = 0;
    for (const StageReport& s : result.stages)
        if (s.name == "lines") (s.time ? cuts : traced) += 1;
    EXPECT_EQ(traced, 1);
    EXPECT_EQ(cuts, 7);
    const nlohmann::json rep = report_of(out);
    int ended_early = 0;  // frames that show a line which ended before their time
    for (int f = 0; f < 7; ++f) {
        const double t = spec.animation.frame_times[f];
        const fs::path file = out / frame_name("lines", f);
        const std::vector<Streamline> got = read_streamlines_vtk(file.string());
        const std::vector<double> times = vtk_times(file);
        SCOPED_TRACE("frame " + std::to_string(f) + ", t = " + std::to_string(t));
        EXPECT_EQ(rep["time"]["frames"][f]["lines"].get<std::size_t>(), got.size());
        if (t < 1) {
            // Before the release: no particle, nothing drawn.
            EXPECT_TRUE(got.empty());
            continue;
        }
        ASSERT_EQ(got.size(), full.size());
        std::size_t at = 0, full_at = 0;  // the lines' first point in the time arrays
        for (std::size_t i = 0; i < got.size(); ++i) {
            const std::vector<StreamlinePoint>& p = got[i].points;
            const std::vector<StreamlinePoint>& q = full[i].points;
            ASSERT_LE(p.size(), q.size());
            const double last = times[at + p.size() - 1];
            EXPECT_EQ(times[at], 1.0) << "line " << i << " starts at its release";
            for (std::size_t k = 0; k < p.size(); ++k) ASSERT_LE(times[at + k], t);
            const double full_last = full_times[full_at + q.size() - 1];
            if (full_last > t) {
                EXPECT_EQ(last, t) << "line " << i << " runs on: it ends on the frame's time";
            } else {
                EXPECT_EQ(p.size(), q.size()) << "line " << i << " ended before: kept whole";
                ended_early += full_last < t;
            }
            // The points before the end are the whole line's; the end lies on its segment.
            for (std::size_t k = 0; k + 1 < p.size(); ++k)
                ASSERT_EQ(p[k].position, q[k].position) << "line " << i << " point " << k;
            if (p.size() >= 2 && p.size() <= q.size()) {
                const std::size_t k = p.size() - 1;
                const Vec3 a = q[k - 1].position, b = q[k].position, e = p[k].position;
                EXPECT_LT(length(cross(b - a, e - a)), 1e-5 * length(b - a) + 1e-7);
                EXPECT_LE(dot(e - a, b - a), dot(b - a, b - a) * (1 + 1e-5));
            }
            at += p.size();
            full_at += q.size();
        }
    }
    // The last frame, at the series' end, draws the whole lines.
    EXPECT_EQ(bytes_of(out / frame_name("lines", 6)), bytes_of(whole / "lines.vtk"));
    // At the release the particles are dots; then the lines grow, frame by frame.
    for (int f = 2; f < 7; ++f)
        EXPECT_NE(bytes_of(out / frame_name("frames", f)),
                  bytes_of(out / frame_name("frames", f - 1)))
            << f;
    EXPECT_EQ(rep["integration"]["lines"], 4);
    EXPECT_EQ(ended_early, 4) << "the particle that left the box, at t = 3 to 6";
}

TEST(TimeAnimation, PathlinesOfAFrameRangeAndOfTheClusterPartsAreTheFullRunsBytes) {
    RenderSpec spec = spec_of(kPathlinesInTime);
    spec.output.video = VideoSettings{};
    const fs::path full = scratch("paths_full"), part = scratch("paths_part");
    const fs::path cluster = scratch("paths_cluster"), cache = scratch("paths_cache");
    for (const fs::path& d : {full, part, cluster, cache})
        test_support::remove_if_the_test_passes(d);
    render(spec, full, 2);
    // Frames 3 to 5 alone, on another thread count: the lines traced over the whole animation
    // all the same.
    render(spec, part, 1, PipelinePart::All, std::pair{3, 5});
    for (int f = 3; f <= 5; ++f)
        for (const char* kind : {"frames", "lines"}) {
            EXPECT_FALSE(bytes_of(full / frame_name(kind, f)).empty()) << frame_name(kind, f);
            EXPECT_EQ(bytes_of(full / frame_name(kind, f)), bytes_of(part / frame_name(kind, f)))
                << frame_name(kind, f);
        }
    EXPECT_FALSE(fs::exists(part / frame_name("frames", 2)));
    // Prepare traces them, two frames tasks cut and draw, finalize writes the lines and video.
    render(spec, cluster, 2, PipelinePart::Prepare, std::nullopt, cache.string());
    render(spec, cluster, 2, PipelinePart::Frames, std::pair{0, 2}, cache.string());
    render(spec, cluster, 1, PipelinePart::Frames, std::pair{3, 6}, cache.string());
    render(spec, cluster, 2, PipelinePart::Finalize, std::nullopt, cache.string());
    for (int f = 0; f < 7; ++f)
        for (const char* kind : {"frames", "lines"})
            EXPECT_EQ(bytes_of(full / frame_name(kind, f)), bytes_of(cluster / frame_name(kind, f)))
                << frame_name(kind, f);
    EXPECT_FALSE(bytes_of(full / "video.mp4").empty());
    EXPECT_EQ(bytes_of(cluster / "video.mp4"), bytes_of(full / "video.mp4"));
}

TEST(TimeAnimation, PathlinesThroughVtiFilesGrowAsThroughTheBuiltinSeries) {
    const fs::path dir = scratch("paths_vti");
    test_support::remove_if_the_test_passes(dir);
    fs::create_directories(dir / "data");
    for (int t : {0, 2, 4, 6})
        write_tornado_vti(dir / "data" / ("tornado_" + std::to_string(t) + ".vti"), t, 20);
    std::string files = kPathlinesInTime;
    const std::string from = R"("field": {"source": "builtin:tornado:20", "times": [0, 2, 4, 6]})";
    files.replace(files.find(from), from.size(),
                  R"("field": {"series": "data/tornado_*.vti", "times": [0, 2, 4, 6]})");
    std::ofstream(dir / "spec.json") << files;
    render(spec_of(kPathlinesInTime), dir / "builtin");
    render(read_render_spec((dir / "spec.json").string()), dir / "files");
    for (int f : {1, 3, 6})
        for (const char* kind : {"frames", "lines"}) {
            const std::string a = bytes_of(dir / "builtin" / frame_name(kind, f));
            EXPECT_FALSE(a.empty()) << frame_name(kind, f);
            EXPECT_EQ(a, bytes_of(dir / "files" / frame_name(kind, f))) << frame_name(kind, f);
        }
}

TEST(TimeAnimation, APathlineFramesTraceVolumeIsKeyedByItsCutTime) {
    const fs::path out = scratch("paths_keys"), cache = scratch("paths_keys_cache");
    test_support::remove_if_the_test_passes(out);
    test_support::remove_if_the_test_passes(cache);
    render(spec_of(kPathlinesInTime), out, 2, PipelinePart::All, std::nullopt, cache.string());
    // One frame per step: times 0, 2, 4, 6, all cut before; the lines (to the same last frame)
    // from the cache.
    std::string text = kPathlinesInTime;
    text.replace(text.find("\"frames_per_step\": 2"), 20, "\"frames_per_step\": 4");
    const PipelineResult again =
        render(spec_of(text), out, 2, PipelinePart::All, std::nullopt, cache.string());
    std::map<double, bool> trace_cached;
    bool lines_cached = false;
    for (const StageReport& s : again.stages) {
        if (s.name == "lines" && !s.time) lines_cached = s.cached;
        if (s.name == "trace_volume" && s.time) trace_cached[*s.time] = s.cached;
    }
    EXPECT_TRUE(lines_cached);
    ASSERT_EQ(trace_cached.size(), 13u);  // 0, 0.5, ..., 6
    for (const auto& [t, cached] : trace_cached)
        EXPECT_EQ(cached, t == std::floor(t)) << "t = " << t << ": cut before only at whole times";
}

}  // namespace
}  // namespace tracevol
