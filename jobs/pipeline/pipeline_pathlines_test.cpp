// Pathlines through a series in the pipeline: .vti files written from time-varying builtins
// against their closed forms (exact where the series holds the field exactly, an error that
// shrinks with the steps' spacing where it does not), a builtin series and its .vti files giving
// the same bytes on any thread count, a 2-D series traced in its plane, and the lines' cache key
// following every step's content.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/field/builtin/analytic_field.h"
#include "core/field/builtin/analytic_time_field.h"
#include "core/io/vtk_polydata_reader.h"
#include "core/streamline/curve_error.h"
#include "core/testing/field_vti.h"
#include "core/testing/scratch_dir.h"
#include "jobs/pipeline/pipeline.h"
#include "jobs/spec/spec_json.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;
using test_support::write_field_vti;

fs::path scratch(const std::string& name) {
    const fs::path d = fs::temp_directory_path() /
                       ("tracevol_pathseries_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    test_support::remove_if_the_test_passes(d);
    return d;
}

std::string bytes_of(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Builtin `name` at `steps` times evenly over [0, t_end], n^3 points, as dir/NAME_I.vti; the
// times as a JSON list.
std::string write_series(const fs::path& dir, const std::string& name, int steps, double t_end,
                         int n = 16) {
    fs::create_directories(dir);
    nlohmann::json times = nlohmann::json::array();
    for (int i = 0; i < steps; ++i) {
        const double t = t_end * i / (steps - 1);
        times.push_back(t);
        write_field_vti(dir / (name + "_" + std::to_string(i) + ".vti"),
                        make_analytic_field(name, {{"t", t}})->sample_grid({n, n, n}, 1));
    }
    return times.dump();
}

PipelineResult render(const std::string& spec_text, const fs::path& out, int threads = 2,
                      const std::string& cache = "") {
    RenderSpec spec = parse_render_spec(spec_text, "test");
    throw_spec_errors(resolve_field_series(&spec), "test");
    PipelineOptions o;
    o.out_dir = out.string();
    o.backend = "osmesa";
    o.threads = threads;
    o.cache_dir = cache;
    return run_pipeline(spec, o);
}

// A pathline spec on `field` (a JSON value), lines written, no frames.
std::string pathline_spec(const std::string& field, const std::string& lines) {
    return R"({"version": 1, "field": )" + field + R"(, "lines": {"source": "pathlines")" +
           (lines.empty() ? "" : ", " + lines) +
           R"(}, "output": {"png": false, "lines_vtk": true}})";
}

std::string glob_field(const fs::path& dir, const std::string& name, const std::string& times) {
    return R"({"series": ")" + (dir / (name + "_*.vti")).string() + R"(", "times": )" + times + "}";
}

// lines.vtk's lines with their times: the reader does not take the "time" point array (a FIELD
// array of big-endian doubles, one per point in file order), so this does.
std::vector<Streamline> read_pathlines(const fs::path& path) {
    std::vector<Streamline> lines = read_streamlines_vtk(path.string());
    const std::string bytes = bytes_of(path);
    const std::string key = "\ntime 1 ";
    const std::size_t at = bytes.find(key);
    EXPECT_NE(at, std::string::npos) << path;
    if (at == std::string::npos) return lines;
    std::size_t n = 0;
    const std::size_t eol = bytes.find('\n', at + 1);
    EXPECT_EQ(std::sscanf(bytes.c_str() + at + key.size(), "%zu double", &n), 1);
    std::size_t k = eol + 1;
    for (Streamline& l : lines) {
        for (std::size_t i = 0; i < l.points.size(); ++i, k += 8) {
            EXPECT_LE(k + 8, bytes.size());
            if (k + 8 > bytes.size()) return lines;
            std::uint64_t u = 0;
            for (int b = 0; b < 8; ++b) u = (u << 8) | static_cast<unsigned char>(bytes[k + b]);
            double t;
            std::memcpy(&t, &u, 8);
            l.times.push_back(t);
        }
    }
    EXPECT_EQ(k, eol + 1 + 8 * n);
    return lines;
}

// The largest distance of a point of `lines` (world, float32 in lines.vtk) from where the
// closed form puts the particle at the point's time.
double worst_error(const std::vector<Streamline>& lines, const AnalyticTimeField& exact) {
    double e = 0;
    for (const Streamline& l : lines) e = std::max(e, pathline_error(exact, l).max);
    return e;
}

const char* kCircleSeeds = R"("seeds": [[0.0, -0.2, 0.0], [-0.2, -0.3, 0.2], [0.1, -0.1, -0.3]])";

TEST(SeriesPathlines, VtiFilesMatchTheClosedFormBetterAsTheStepsCloseUp) {
    const fs::path dir = scratch("closed");
    // The translating vortex is linear in x and in t: the grid and the steps' linear
    // interpolation hold it exactly, so its pathlines through 9 files are exact to the float32
    // samples and positions.
    const std::string vt = write_series(dir / "vortex", "translating_vortex", 9, 4);
    render(pathline_spec(glob_field(dir / "vortex", "translating_vortex", vt),
                         R"("seeds": [[-0.5, 0.3, 0.0], [-0.2, -0.4, 0.3], [0.1, 0.2, -0.5]],
                            "integration": {"tolerance": 1e-6})"),
           dir / "vortex_out");
    const auto vortex = make_analytic_time_field("translating_vortex", {});
    const auto vl = read_pathlines(dir / "vortex_out/lines.vtk");
    ASSERT_EQ(vl.size(), 3u);
    for (const Streamline& l : vl) ASSERT_GT(l.points.size(), 20u);
    EXPECT_LT(worst_error(vl, *vortex), 1e-5);

    // The rotating uniform flow turns its vector: linear in time between steps it is the
    // chord of the turn, and the particles lag by O(dt^2). 5 against 17 steps over [0, 6].
    const auto rotating = make_analytic_time_field("rotating_uniform", {});
    auto error_with = [&](int steps) {
        const std::string name = "rot" + std::to_string(steps);
        const std::string t = write_series(dir / name, "rotating_uniform", steps, 6);
        render(pathline_spec(glob_field(dir / name, "rotating_uniform", t), kCircleSeeds),
               dir / (name + "_out"));
        const auto lines = read_pathlines(dir / (name + "_out/lines.vtk"));
        EXPECT_EQ(lines.size(), 3u);
        for (const Streamline& l : lines) {
            EXPECT_EQ(l.end_reason, Termination::OutOfTime);
            EXPECT_EQ(l.times.empty() ? -1.0 : l.times.back(), 6.0);
        }
        return worst_error(lines, *rotating);
    };
    const double e5 = error_with(5), e17 = error_with(17);
    EXPECT_GT(e5 / e17, 8) << "5 steps " << e5 << ", 17 steps " << e17;
    EXPECT_LT(e17, 0.02);
}

TEST(SeriesPathlines, ABuiltinSeriesAndItsVtiFilesGiveTheSameBytesOnAnyThreadCount) {
    const fs::path dir = scratch("same");
    const std::string times = write_series(dir / "data", "translating_vortex", 9, 4);
    const std::string builtin =
        R"({"source": "builtin:translating_vortex:16", "times": )" + times + "}";
    const std::string files = glob_field(dir / "data", "translating_vortex", times);
    // Seeds given (one leaves the box), and the automatic seeding of the field at the release
    // time; forward, and both ways from the middle of the range.
    const std::string seeded =
        R"("seeds": [[-0.5, 0.3, 0.0], [-0.2, -0.4, 0.3], [0.1, 0.2, -0.5], [0.9, 0.0, 0.0]])";
    for (const std::string& lines :
         {seeded, std::string(),
          seeded + R"(, "release_time": 2, "integration": {"direction": "both"})"}) {
        const fs::path a = dir / "builtin", b = dir / "files1", c = dir / "files2";
        render(pathline_spec(builtin, lines), a, 2);
        render(pathline_spec(files, lines), b, 1);
        render(pathline_spec(files, lines), c, 2);
        const std::string vtk = bytes_of(a / "lines.vtk");
        EXPECT_NE(vtk.find("tracevol pathlines"), std::string::npos);
        EXPECT_TRUE(vtk == bytes_of(b / "lines.vtk")) << "lines: " << lines;
        EXPECT_TRUE(vtk == bytes_of(c / "lines.vtk")) << "lines: " << lines;
        EXPECT_GE(read_streamlines_vtk((a / "lines.vtk").string()).size(), 3u);
        // Each step read once to check the grids, steps 0 and 1 for the field at the first
        // time (interval 0, which forward lines then start in), and each step once as the lines
        // walk the intervals: 9 + 2 + 7 forward; both ways from t = 2, 9 + 2 + 5 down from
        // [1.5, 2] (steps 4 to 0) + 5 up from [2, 2.5] (steps 4 to 8). Never more than two
        // held.
        const auto report = nlohmann::json::parse(bytes_of(c / "report.json"));
        EXPECT_EQ(report["time"]["steps_read"], lines.find("both") == std::string::npos ? 18 : 21)
            << "lines: " << lines;
        for (const fs::path& d : {a, b, c}) fs::remove_all(d);
    }
}

TEST(SeriesPathlines, ATwoDimensionalSeriesIsTracedInItsPlane) {
    // The translating vortex without its z drift on a 16 x 16 plane at z = 0.25, 9 steps: drawn
    // as a slab, its pathlines stay in the plane and are exact (linear in x and t) as the 3-D
    // series' are.
    const fs::path dir = scratch("flat");
    fs::create_directories(dir / "data");
    nlohmann::json times = nlohmann::json::array();
    const auto exact = make_analytic_time_field("translating_vortex", {{"uz", 0}});
    const double h = 2.0 / 15;
    for (int i = 0; i < 9; ++i) {
        const double t = 0.5 * i;
        times.push_back(t);
        std::vector<float> data;
        for (int y = 0; y < 16; ++y)
            for (int x = 0; x < 16; ++x) {
                const Vec3 v = exact->evaluate({-1 + h * x, -1 + h * y, 0.25}, t);
                data.insert(data.end(), {float(v.x), float(v.y), float(v.z)});
            }
        write_field_vti(dir / "data" / ("plane_" + std::to_string(i) + ".vti"),
                        VectorField({16, 16, 1}, {-1, -1, 0.25}, {h, h, 1}, data));
    }
    render(pathline_spec(glob_field(dir / "data", "plane", times.dump()),
                         R"("seeds": [[-0.5, 0.3, 0.25], [-0.2, -0.4, 0.25]],
                            "integration": {"tolerance": 1e-6})"),
           dir / "out");
    const auto lines = read_pathlines(dir / "out/lines.vtk");
    ASSERT_EQ(lines.size(), 2u);
    for (const Streamline& l : lines) {
        EXPECT_GT(l.points.size(), 20u);
        for (const StreamlinePoint& p : l.points) ASSERT_NEAR(p.position.z, 0.25, 1e-6);
        EXPECT_LT(pathline_error(*exact, l).max, 1e-5);
    }
}

TEST(SeriesPathlines, TheLinesCacheFollowsEveryStepsContent) {
    const fs::path dir = scratch("cache");
    const std::string times = write_series(dir / "data", "rotating_uniform", 5, 6);
    const std::string spec =
        pathline_spec(glob_field(dir / "data", "rotating_uniform", times), kCircleSeeds);
    const fs::path cache = dir / "cache";
    auto lines_why = [](const PipelineResult& r) {
        for (const StageReport& s : r.stages)
            if (s.name == "lines") return s.why;
        return std::string();
    };
    const PipelineResult first = render(spec, dir / "a", 2, cache.string());
    EXPECT_EQ(lines_why(first).find("cached"), std::string::npos);
    EXPECT_NE(lines_why(render(spec, dir / "b", 2, cache.string())).find("cached"),
              std::string::npos);
    EXPECT_TRUE(bytes_of(dir / "a/lines.vtk") == bytes_of(dir / "b/lines.vtk"));
    // The last step changed: the field at the first time is the same, the pathlines are not.
    write_field_vti(
        dir / "data/rotating_uniform_4.vti",
        make_analytic_field("rotating_uniform", {{"t", 5.0}})->sample_grid({16, 16, 16}, 1));
    EXPECT_EQ(lines_why(render(spec, dir / "c", 2, cache.string())).find("cached"),
              std::string::npos);
    EXPECT_TRUE(bytes_of(dir / "a/lines.vtk") != bytes_of(dir / "c/lines.vtk"));
}

}  // namespace
}  // namespace tracevol
