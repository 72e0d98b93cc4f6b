// End-to-end: `tracevol render` with lines source "pathlines": a builtin time-varying field's
// pathlines drawn and written with their times, on the closed form; a series of .vti files'
// pathlines drawn through all of its steps to the end of its times; a steady field's pathlines
// are its streamlines traced in time; bad release times and keys are spec errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/field/builtin/analytic_field.h"
#include "core/field/builtin/analytic_time_field.h"
#include "core/image/image.h"
#include "core/image/image_io.h"
#include "core/io/vtk_polydata_reader.h"
#include "core/testing/field_vti.h"
#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::tracevol;
using tracevol::e2e::work_dir;

std::string common(const fs::path& dir, const char* out = "out") {
    return " --quiet --no-cache --backend osmesa --out " + (dir / out).string();
}

TEST(PathlinesCli, ATranslatingVortexRendersItsPathlinesWithTheirTimes) {
    const fs::path dir = work_dir();
    std::ofstream(dir / "spec.json") << R"({"version": 1,
        "field": "builtin:translating_vortex:32",
        "lines": {"source": "pathlines",
                  "seeds": [[-0.5, 0.3, -0.4], [-0.5, -0.3, 0.0], [-0.2, 0.2, 0.3]],
                  "release_time": 0.5, "duration": 3},
        "volumes": {"trace": 48},
        "output": {"width": 96, "height": 72, "lines_vtk": true}})";
    const Result r = tracevol("render " + (dir / "spec.json").string() + common(dir));
    ASSERT_EQ(r.status, 0) << r.err;

    // The frame draws the lines.
    const tracevol::Image img = tracevol::read_image((dir / "out/frames/frame_0000.png").string());
    int drawn = 0;  // pixels unlike the background of the corner
    for (std::size_t i = 0; i < img.rgba.size(); i += 4) {
        float d = 0;
        for (int c = 0; c < 4; ++c) d = std::max(d, std::abs(img.rgba[i + c] - img.rgba[c]));
        drawn += d > 0.1f;
    }
    EXPECT_GT(drawn, 200);

    // report.json: each line ran for its duration; the spec echoes the release time.
    const auto report = nlohmann::json::parse(slurp(dir / "out/report.json"));
    EXPECT_EQ(report["spec"]["lines"]["release_time"], 0.5);
    EXPECT_EQ(report["integration"]["lines"], 3);
    EXPECT_EQ(report["integration"]["terminations"]["max_time"], 3);

    // lines.vtk: pathlines with a time array, each point where the closed form puts the
    // particle at that time (float32 positions: 1e-6 of the box).
    const std::string vtk = slurp(dir / "out/lines.vtk");
    EXPECT_NE(vtk.find("tracevol pathlines"), std::string::npos);
    EXPECT_NE(vtk.find("\ntime 1 "), std::string::npos);
    const auto lines = tracevol::read_streamlines_vtk((dir / "out/lines.vtk").string());
    ASSERT_EQ(lines.size(), 3u);
    const auto field = tracevol::make_analytic_time_field("translating_vortex", {});
    const tracevol::Vec3 seeds[3] = {{-0.5, 0.3, -0.4}, {-0.5, -0.3, 0.0}, {-0.2, 0.2, 0.3}};
    for (int i = 0; i < 3; ++i) {
        ASSERT_GT(lines[i].points.size(), 10u);
        EXPECT_LT(distance(lines[i].points.front().position, seeds[i]), 1e-6);
        EXPECT_LT(distance(lines[i].points.back().position, field->path_map(seeds[i], 0.5, 3.5)),
                  1e-4);
    }
}

TEST(PathlinesCli, ASteadyFieldsPathlinesAreItsStreamlinesInTime) {
    const fs::path dir = work_dir();
    const std::string seeds = R"("seeds": [[0.3, 0.2, 0.1], [-0.4, 0.5, -0.2]])";
    std::ofstream(dir / "path.json")
        << R"({"version": 1, "field": "builtin:spiral:32", "lines": {"source": "pathlines", )"
        << seeds << R"(}, "output": {"png": false, "lines_vtk": true}})";
    std::ofstream(dir / "stream.json")
        << R"({"version": 1, "field": "builtin:spiral:32", "lines": {"source": "seeds", )" << seeds
        << R"(, "integration": {"time": true, "direction": "forward"}},
            "output": {"png": false, "lines_vtk": true}})";
    ASSERT_EQ(tracevol("render " + (dir / "path.json").string() + common(dir, "path")).status, 0);
    ASSERT_EQ(tracevol("render " + (dir / "stream.json").string() + common(dir, "stream")).status,
              0);
    const auto p = tracevol::read_streamlines_vtk((dir / "path/lines.vtk").string());
    const auto s = tracevol::read_streamlines_vtk((dir / "stream/lines.vtk").string());
    ASSERT_EQ(p.size(), s.size());
    for (std::size_t i = 0; i < p.size(); ++i) {
        ASSERT_EQ(p[i].points.size(), s[i].points.size());
        EXPECT_EQ(p[i].end_reason, s[i].end_reason);
        for (std::size_t k = 0; k < p[i].points.size(); ++k)
            ASSERT_EQ(p[i].points[k].position, s[i].points[k].position) << i << " " << k;
    }
    // Released at 0 (a steady field has no time range) and run until the box ends them.
    const auto report = nlohmann::json::parse(slurp(dir / "path/report.json"));
    EXPECT_EQ(report["spec"]["lines"]["release_time"], 0.0);
}

TEST(PathlinesCli, BadReleaseTimesAndKeysAreSpecErrors) {
    const fs::path dir = work_dir();
    std::ofstream(dir / "bad.json") << R"({"version": 1,
        "field": "builtin:rotating_uniform:16:t_end=2",
        "lines": {"source": "pathlines", "seeds": [[0, 0, 0]], "release_time": 3,
                  "duration": -1, "theta_deg": 20,
                  "integration": {"cell_steps": true, "time": true}}})";
    const Result r = tracevol("render " + (dir / "bad.json").string() + common(dir));
    EXPECT_EQ(r.status, 2);
    for (const char* p : {"/lines/release_time", "/lines/duration", "/lines/theta_deg",
                          "/lines/integration/cell_steps", "/lines/integration/time"})
        EXPECT_NE(r.err.find(p), std::string::npos) << p << "\n" << r.err;
    EXPECT_NE(r.err.find("outside the field's time range [0, 2]"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir / "out" / "report.json"));
}

// The translating vortex at t on 16^3 points, as a .vti of a series.
void write_vortex(const fs::path& path, double t) {
    tracevol::test_support::write_field_vti(
        path, tracevol::make_analytic_field("translating_vortex", {{"t", t}})
                  ->sample_grid({16, 16, 16}, 1));
}

TEST(PathlinesCli, ASeriesOfFilesRendersItsPathlinesToTheEndOfItsTimes) {
    // 9 files at t = 0, 0.5, ..., 4 in a folder beside the spec, found by a glob; times given.
    const fs::path dir = work_dir();
    fs::create_directories(dir / "run");
    for (int i = 0; i < 9; ++i)
        write_vortex(dir / "run" / ("vortex_" + std::to_string(i) + ".vti"), 0.5 * i);
    std::ofstream(dir / "spec.json") << R"({"version": 1,
        "field": {"series": "run/vortex_*.vti", "times": [0, 0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4]},
        "lines": {"source": "pathlines",
                  "seeds": [[-0.5, 0.3, -0.4], [-0.5, -0.3, 0.0], [-0.2, 0.2, 0.3], [0.9, 0.0, 0.0]]},
        "volumes": {"trace": 48},
        "animation": {"frames": 2, "orbit_deg_per_frame": 20},
        "output": {"width": 96, "height": 72, "lines_vtk": true}})";
    const Result r = tracevol("render " + (dir / "spec.json").string() + common(dir));
    ASSERT_EQ(r.status, 0) << r.err;

    // Both frames draw the lines.
    for (const char* name : {"frame_0000.png", "frame_0001.png"}) {
        const tracevol::Image img = tracevol::read_image((dir / "out/frames" / name).string());
        int drawn = 0;  // pixels unlike the background of the corner
        for (std::size_t i = 0; i < img.rgba.size(); i += 4) {
            float d = 0;
            for (int c = 0; c < 4; ++c) d = std::max(d, std::abs(img.rgba[i + c] - img.rgba[c]));
            drawn += d > 0.1f;
        }
        EXPECT_GT(drawn, 200) << name;
    }

    // Released at the series' first time (the default); three particles stay in the box to
    // its last time and end out_of_time, the one released near its edge leaves it.
    const auto report = nlohmann::json::parse(slurp(dir / "out/report.json"));
    EXPECT_EQ(report["spec"]["lines"]["release_time"], 0.0);
    EXPECT_EQ(report["integration"]["lines"], 4);
    EXPECT_EQ(report["integration"]["terminations"]["out_of_time"], 3);
    EXPECT_EQ(report["integration"]["terminations"]["out_of_domain"], 1);
    EXPECT_EQ(report["time"]["steps"].size(), 9u);
    const auto lines = tracevol::read_streamlines_vtk((dir / "out/lines.vtk").string());
    ASSERT_EQ(lines.size(), 4u);
    const auto field = tracevol::make_analytic_time_field("translating_vortex", {});
    const tracevol::Vec3 seeds[3] = {{-0.5, 0.3, -0.4}, {-0.5, -0.3, 0.0}, {-0.2, 0.2, 0.3}};
    for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(lines[i].end_reason, tracevol::Termination::OutOfTime);
        // Where the closed form puts the particle at t = 4 (the series holds this field
        // exactly: float32 samples and positions).
        EXPECT_LT(distance(lines[i].points.back().position, field->path_map(seeds[i], 0, 4)), 1e-5);
    }
    EXPECT_EQ(lines[3].end_reason, tracevol::Termination::OutOfDomain);
}

}  // namespace
