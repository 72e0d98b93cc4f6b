// End-to-end: a time series written by the test (the builtin tornado at several t, as .vti, and
// a .pvd), `tracevol info` on it, `tracevol render` of a time animation from a glob in numeric
// order, and a step on another grid refused naming it with nothing written.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/field/builtin/analytic_field.h"
#include "core/testing/field_vti.h"
#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::tracevol;
using tracevol::e2e::work_dir;

// The tornado at time t on n^3 points, as ParaView would save it.
void write_tornado(const fs::path& path, double t, int n) {
    tracevol::test_support::write_field_vti(
        path, tracevol::make_analytic_field("tornado", {{"t", t}})->sample_grid({n, n, n}, 1));
}

// flow_2 ... flow_N+1 at t = 0, 10, 20, ...: lexically flow_10 and flow_11 sort before flow_2.
void write_series(const fs::path& dir, int steps, int n) {
    fs::create_directories(dir);
    for (int i = 0; i < steps; ++i)
        write_tornado(dir / ("flow_" + std::to_string(i + 2) + ".vti"), 10.0 * i, n);
}

TEST(SeriesCli, InfoPrintsTheStepsTheirTimesAndTheGrid) {
    const fs::path dir = work_dir();
    write_series(dir / "data", 10, 8);
    const Result r = tracevol("info '" + (dir / "data" / "flow_*.vti").string() + "'");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("series    10 steps, times 0 to 9"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("times     none in the files: 0, 1, 2, ... in order"), std::string::npos)
        << r.out;
    // Numeric order: step 8 is flow_10, step 9 flow_11.
    EXPECT_NE(r.out.find("step 0    t = 0          flow_2.vti"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("step 8    t = 8          flow_10.vti"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("step 9    t = 9          flow_11.vti"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("dims      8 x 8 x 8 (512 samples), every step"), std::string::npos);

    std::ofstream(dir / "data" / "run.pvd") << R"(<?xml version="1.0"?>
<VTKFile type="Collection" version="0.1"><Collection>
  <DataSet timestep="0.5" file="flow_3.vti"/>
  <DataSet timestep="0.25" file="flow_2.vti"/>
</Collection></VTKFile>
)";
    const Result p = tracevol("info " + (dir / "data" / "run.pvd").string() + " --json");
    ASSERT_EQ(p.status, 0) << p.err;
    const auto j = nlohmann::json::parse(p.out);
    ASSERT_EQ(j["series"].size(), 2u);
    EXPECT_EQ(j["series"][0]["time"], 0.25);
    EXPECT_EQ(fs::path(j["series"][0]["source"].get<std::string>()).filename(), "flow_2.vti");
    EXPECT_EQ(j["dims"], nlohmann::json({8, 8, 8}));
    EXPECT_EQ(j["times"]["from"], "pvd");

    const Result b = tracevol("info builtin:tornado:8 --times 0,5,10");
    ASSERT_EQ(b.status, 0) << b.err;
    EXPECT_NE(b.out.find("step 2    t = 10         builtin:tornado:8:t=10"), std::string::npos)
        << b.out;
    EXPECT_NE(b.out.find("times     given (times)"), std::string::npos) << b.out;
    const Result bad = tracevol("info builtin:tornado:8 --times 0,5,5");
    EXPECT_EQ(bad.status, 2);
    EXPECT_NE(bad.err.find("--times: times[2] = 5 is not after times[1] = 5"), std::string::npos)
        << bad.err;
    fs::remove_all(dir);
}

// The tornado at t as ParaView saves a step of a series: its time in FieldData (TimeValue).
void write_timed_tornado(const fs::path& path, double t, int n) {
    write_tornado(path, t, n);
    std::string s = slurp(path);
    const std::size_t end = s.find('>', s.find("<ImageData")) + 1;
    s.insert(end,
             "\n<FieldData><DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" "
             "format=\"ascii\">" +
                 std::to_string(t) + "</DataArray></FieldData>");
    std::ofstream(path, std::ios::binary) << s;
}

TEST(SeriesCli, TheFilesTimeValuesAreTheSeriesTimesUnlessTheSpecGivesTimes) {
    const fs::path dir = work_dir();
    fs::create_directories(dir / "data");
    for (int i = 0; i < 3; ++i)
        write_timed_tornado(dir / "data" / ("flow_" + std::to_string(i) + ".vti"), 2.5 * i, 8);
    const std::string glob = "'" + (dir / "data" / "flow_*.vti").string() + "'";
    const Result r = tracevol("info " + glob);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("times     each file's TimeValue (FieldData)"), std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("step 2    t = 5          flow_2.vti"), std::string::npos) << r.out;
    const Result j = tracevol("info " + glob + " --json");
    ASSERT_EQ(j.status, 0) << j.err;
    EXPECT_EQ(nlohmann::json::parse(j.out)["times"]["from"], "time_value");
    const Result given = tracevol("info " + glob + " --times 0,1,2 --json");
    ASSERT_EQ(given.status, 0) << given.err;
    EXPECT_EQ(nlohmann::json::parse(given.out)["times"]["from"], "given");
    EXPECT_EQ(nlohmann::json::parse(given.out)["times"]["last"], 2.0);
    // A render over them: frames at the files' times.
    std::ofstream(dir / "spec.json") << R"({"version": 1,
        "field": {"series": "data/flow_*.vti"},
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "animation": {"time": "steps"},
        "output": {"png": false, "lines_vtk": true}})";
    const Result render = tracevol("render " + (dir / "spec.json").string() + " --quiet --out " +
                                   (dir / "out").string());
    ASSERT_EQ(render.status, 0) << render.err;
    const auto report = nlohmann::json::parse(slurp(dir / "out" / "report.json"));
    EXPECT_EQ(report["time"]["steps"][2]["time"], 5.0);
    EXPECT_EQ(report["time"]["frames"][1]["time"], 2.5);
    // One step without a time among them: an error naming it, nothing written.
    write_tornado(dir / "data" / "flow_3.vti", 7.5, 8);
    const Result mixed = tracevol("render " + (dir / "spec.json").string() + " --quiet --out " +
                                  (dir / "out2").string());
    EXPECT_EQ(mixed.status, 2) << mixed.err;
    EXPECT_NE(mixed.err.find("flow_3.vti: has no TimeValue"), std::string::npos) << mixed.err;
    EXPECT_FALSE(fs::exists(dir / "out2" / "report.json"));
    fs::remove_all(dir);
}

TEST(SeriesCli, RenderATimeAnimationOfAGlobAndRefuseAStepOnAnotherGrid) {
    const fs::path dir = work_dir();
    write_series(dir / "data", 3, 12);
    std::ofstream(dir / "spec.json") << R"({"version": 1,
        "field": {"series": "data/flow_*.vti", "times": [0, 10, 20]},
        "lines": {"source": "automatic", "k_initial": 200, "k_min": 200, "k_max": 600,
                  "max_lines": 10},
        "volumes": {"trace": 24},
        "views": [{"mode": "trace", "thickness": 0.03}],
        "animation": {"time": "steps", "frames_per_step": 2, "orbit_deg_per_frame": 5},
        "output": {"width": 32, "height": 24}})";
    const std::string args = "render " + (dir / "spec.json").string() + " --quiet --cache-dir " +
                             (dir / "cache").string() + " --out ";
    const Result r = tracevol(args + (dir / "out").string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto report = nlohmann::json::parse(slurp(dir / "out" / "report.json"));
    EXPECT_EQ(report["frames"]["of"], 5);
    ASSERT_EQ(report["time"]["frames"].size(), 5u);
    EXPECT_EQ(report["time"]["steps"][2]["source"], "flow_4.vti");
    for (int f = 0; f < 5; ++f)
        EXPECT_TRUE(
            fs::exists(dir / "out" / "frames" / ("frame_000" + std::to_string(f) + ".png")));
    EXPECT_NE(slurp(dir / "out/frames/frame_0001.png"), slurp(dir / "out/frames/frame_0002.png"));
    // validate resolves the series too, and prints the frames' count.
    const Result v = tracevol("validate " + (dir / "spec.json").string());
    ASSERT_EQ(v.status, 0) << v.err;

    // The third step on a finer grid: refused, naming it, before anything is written.
    write_tornado(dir / "data" / "flow_4.vti", 20, 14);
    const Result bad = tracevol(args + (dir / "bad").string());
    EXPECT_NE(bad.status, 0);
    EXPECT_NE(bad.err.find("flow_4.vti"), std::string::npos) << bad.err;
    EXPECT_NE(bad.err.find("has 14 x 14 x 14 points where the first step"), std::string::npos)
        << bad.err;
    EXPECT_FALSE(fs::exists(dir / "bad" / "frames"));
    EXPECT_FALSE(fs::exists(dir / "bad" / "report.json"));
    fs::remove_all(dir);
}

}  // namespace
