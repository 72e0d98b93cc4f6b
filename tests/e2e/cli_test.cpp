// End-to-end: the real `tracevol` binary, as a user or a cluster script runs it.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::tracevol;
using tracevol::e2e::work_dir;

const std::string kData = TRACEVOL_TEST_DATA_DIR;

TEST(Cli, UsageWithoutArguments) {
    const Result r = tracevol("");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("usage: tracevol"), std::string::npos);
    EXPECT_EQ(tracevol("--help").status, 0);
    const Result bad = tracevol("frobnicate");
    EXPECT_EQ(bad.status, 2);
    EXPECT_NE(bad.err.find("unknown command 'frobnicate'"), std::string::npos);
}

TEST(Cli, InfoOnABuiltinAsJson) {
    const Result r = tracevol("info builtin:tornado:24 --json");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["dims"], nlohmann::json::array({24, 24, 24}));
    EXPECT_EQ(j["samples"], 24 * 24 * 24);
    EXPECT_EQ(j["invalid_samples"], 0);
    EXPECT_EQ(j["memory_bytes"], 24 * 24 * 24 * 12);
    EXPECT_GT(j["speed"]["max"].get<double>(), j["speed"]["mean"].get<double>());
    EXPECT_DOUBLE_EQ(j["bounds"][0][1].get<double>(), 1.0);
}

TEST(Cli, InfoOnFilesOfEachFormat) {
    for (const char* f :
         {"/nrrd/raw_le.nrrd", "/vtk/legacy_binary_v42.vtk", "/vtk/vti_appended_raw_u32.vti"}) {
        const Result r = tracevol("info " + kData + f + " --json");
        ASSERT_EQ(r.status, 0) << f << ": " << r.err;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_EQ(j["samples"].get<int>(),
                  j["dims"][0].get<int>() * j["dims"][1].get<int>() * j["dims"][2].get<int>())
            << f;
    }
    // Plain text names the fields a user looks for.
    const Result t = tracevol("info builtin:abc:16");
    ASSERT_EQ(t.status, 0);
    for (const char* key : {"dims", "spacing", "bounds", "speed", "invalid", "memory"})
        EXPECT_NE(t.out.find(key), std::string::npos) << key;
}

TEST(Cli, InfoSaysWhatTheReaderMadeOfSolverOutput) {
    // tests/data/make_solver_fixtures.py: one Burgers vortex in the forms solvers write.
    const std::pair<const char*, const char*> cases[] = {
        {"/solver/burgers_cells.vti", "cell array 'velocity' averaged onto the points"},
        {"/solver/resampled_mask.vti", "vtkValidPointMask marks 360 of 845 points invalid"},
        {"/solver/vector_last.nrrd", "the vector components are on axis 3"},
        {"/solver/burgers_rect.vtr", "rectilinear grid of 17 x 15 x 5 points"},
        {"/solver/burgers_rect.vtk", "resampled onto a uniform"},
        {"/solver/slice_2d.vti", "2 components, read as (u, v, 0)"},
        {"/solver/burgers_rotated.vti", "rotated image of 13 x 13 x 5 points"},
        {"/solver/burgers_ogrid.vts", "structured grid of 1125 points and 768 cells"},
        {"/solver/burgers_tets.vtu", "unstructured grid of 845 points and 3456 cells"},
        {"/solver/burgers_tets42.vtk", "unstructured grid of 845 points and 3456 cells"},
        {"/solver/burgers_split.pvtu", "merged PUnstructuredGrid (2 pieces"},
    };
    for (const auto& [f, note] : cases) {
        const Result r = tracevol("info " + kData + f + " --json");
        ASSERT_EQ(r.status, 0) << f << ": " << r.err;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_NE(j["notes"].dump().find(note), std::string::npos) << f << ": " << j["notes"];
    }
    const Result flat = tracevol("info " + kData + "/solver/slice_2d.vti");
    EXPECT_NE(flat.out.find("2-D: an x-y plane"), std::string::npos) << flat.out;
    // --array finds a cell array; --resample fixes the grid; polygonal data is refused with
    // what to do.
    EXPECT_EQ(tracevol("info " + kData + "/solver/burgers_cells.vtk --array velocity").status, 0);
    const Result fixed =
        tracevol("info " + kData + "/solver/burgers_tets.vtu --resample 21x21x6 --json");
    ASSERT_EQ(fixed.status, 0) << fixed.err;
    EXPECT_NE(fixed.out.find("21 x 21 x 6"), std::string::npos) << fixed.out;
    const Result vtp = tracevol("info " + (work_dir() / "surface.vtp").string());
    EXPECT_NE(vtp.status, 0);
    EXPECT_NE(vtp.err.find("Resample To Image"), std::string::npos) << vtp.err;
}

TEST(Cli, TraceWritesPolydataAndAJsonSummary) {
    const fs::path dir = work_dir();
    const fs::path out = dir / "lines.vtk";
    const Result r = tracevol(
        "trace --field builtin:tornado:32 --seed 0.5,0.5,0.2 --seed 0.3,0.6,0.5 "
        "--seed 5,5,5 --ascii --json --out " +
        out.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["lines"], 3);
    ASSERT_EQ(j["per_line"].size(), 3u);
    EXPECT_EQ(j["per_line"][2]["points"], 0);  // the seed outside the box
    EXPECT_EQ(j["per_line"][2]["end"], "out_of_domain");
    const int points = j["points"];
    EXPECT_GT(points, 20);
    const std::string vtk = slurp(out);
    EXPECT_EQ(vtk.rfind("# vtk DataFile Version 4.2\n", 0), 0u);
    EXPECT_NE(vtk.find("DATASET POLYDATA\nPOINTS " + std::to_string(points) + " float\n"),
              std::string::npos);
    EXPECT_NE(vtk.find("LINES 2 " + std::to_string(points + 2) + "\n"), std::string::npos);
    for (const char* a :
         {"\ntermination_begin 1 2 int\n", "\ntermination_end 1 2 int\n",
          "VECTORS velocity float\n", "\ntangent 3 ", "\nup 3 ", "\narc_length 1 ", "\nl 1 "})
        EXPECT_NE(vtk.find(a), std::string::npos) << a;
}

// --max-length in the units a user thinks in, as the spec's lengths: "N%" of the box diagonal,
// "N cells" of the grid's spacing, or world units; per direction, so a line through the seed
// is at most twice it long.
TEST(Cli, MaxLengthTakesWorldUnitsAShareOfTheDiagonalOrCells) {
    // builtin:tornado:32 spans the unit box: diagonal sqrt(3), cell 1/31.
    const std::pair<const char*, double> cases[] = {
        {"25%", 0.25 * std::sqrt(3.0)}, {"10 cells", 10.0 / 31}, {"0.2", 0.2}};
    for (const auto& [arg, per_direction] : cases) {
        SCOPED_TRACE(arg);
        const Result r = tracevol(std::string("trace --field builtin:tornado:32 --seed "
                                              "0.5,0.5,0.5 --json --max-length '") +
                                  arg + "'");
        ASSERT_EQ(r.status, 0) << r.err;
        const auto line = nlohmann::json::parse(r.out)["per_line"][0];
        EXPECT_EQ(line["begin"], "max_length");
        EXPECT_EQ(line["end"], "max_length");
        EXPECT_NEAR(line["length"].get<double>(), 2 * per_direction, 1e-9);
    }
    for (const char* bad : {"abc", "-1%", "0 cells", "5 voxels"}) {
        SCOPED_TRACE(bad);
        const Result r = tracevol(std::string("trace --field builtin:tornado:32 --seed "
                                              "0.5,0.5,0.5 --json --max-length '") +
                                  bad + "'");
        EXPECT_EQ(r.status, 2);
        EXPECT_NE(r.err.find("--max-length"), std::string::npos) << r.err;
    }
}

TEST(Cli, SameBytesForAnyThreadCount) {
    const fs::path dir = work_dir();
    std::ofstream(dir / "seeds.txt")
        << "# x y z\n0.5 0.5 0.1\n0.3 0.5 0.5\n0.7 0.5 0.5\n0.5 0.3 0.8\n"
           "0.2 0.2 0.2\n0.8 0.8 0.6\n0.5 0.7 0.3\n0.5 0.5 0.9\n";
    std::string first;
    for (const char* threads : {"1", "2", "7"}) {
        const fs::path out = dir / (std::string("t") + threads + ".vtk");
        const Result r =
            tracevol("trace --field builtin:tornado:32 --seeds " + (dir / "seeds.txt").string() +
                     " --threads " + threads + " --out " + out.string());
        ASSERT_EQ(r.status, 0) << r.err;
        const std::string bytes = slurp(out);
        ASSERT_GT(bytes.size(), 1000u);
        if (first.empty()) first = bytes;
        EXPECT_EQ(bytes, first) << "threads " << threads;
    }
}

TEST(Cli, BadInputGivesAClearErrorAndKeepsTheOldOutput) {
    const fs::path dir = work_dir();
    const fs::path out = dir / "lines.vtk";
    std::ofstream(out) << "previous result";
    std::ofstream(dir / "short.vtk")
        << "# vtk DataFile Version 3.0\nx\nBINARY\nDATASET STRUCTURED_POINTS\n"
           "DIMENSIONS 4 4 4\nPOINT_DATA 64\nVECTORS v float\nabc";
    struct Case {
        std::string args, expect;
        int status;
    };
    const std::vector<Case> cases = {
        {"trace --field " + (dir / "missing.nrrd").string() + " --seed 0,0,0", "missing.nrrd", 1},
        {"trace --field " + (dir / "short.vtk").string() + " --seed 0,0,0", "short.vtk", 1},
        {"trace --field builtin:nosuch --seed 0,0,0", "nosuch", 2},
        {"trace --field builtin:tornado:16 --seed 1,2", "--seed", 2},
        {"trace --field builtin:tornado:16 --seed 0.5,0.5,0.5 --integrator euler", "euler", 2},
        {"trace --field builtin:tornado:16 --seed 0.5,0.5,0.5 --tolerance -1", "--tolerance", 2},
        {"trace --field builtin:tornado:16 --seed 0.5,0.5,0.5 --bogus", "--bogus", 2},
        {"trace --field builtin:tornado:16 --seeds " + (dir / "none.txt").string(), "none.txt", 1},
        {"trace --field builtin:tornado:100000 --seed 0.5,0.5,0.5", "out of range", 2},
        {"trace --field builtin:tornado:1024 --max-memory 1G --seed 0.5,0.5,0.5", "memory limit",
         1},
    };
    for (const Case& c : cases) {
        const Result r = tracevol(c.args + " --out " + out.string());
        EXPECT_EQ(r.status, c.status) << c.args << "\n" << r.err;
        EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << "\n" << r.err;
        EXPECT_NE(r.err.find("error"), std::string::npos) << c.args;
        EXPECT_EQ(slurp(out), "previous result") << c.args;
    }
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
    EXPECT_EQ(files, 2u);  // lines.vtk and short.vtk: no temporaries left behind
}

TEST(Cli, MemoryLimitRefusesBeforeAllocating) {
    const Result r = tracevol("info builtin:tornado:512 --max-memory 64M");
    EXPECT_EQ(r.status, 1);
    EXPECT_NE(r.err.find("limit"), std::string::npos) << r.err;
}

TEST(Cli, BenchTraceQuickPrintsATableAndWritesCsv) {
    const fs::path dir = work_dir();
    const fs::path csv = dir / "trace.csv";
    const Result r = tracevol("bench trace --quick --seeds 4 --csv " + csv.string());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("steps/s/core"), std::string::npos);
    EXPECT_NE(r.out.find("machine:"), std::string::npos);
    EXPECT_NE(r.out.find("relative to fixed-step RK4"), std::string::npos);
    const std::string text = slurp(csv);
    EXPECT_EQ(text.rfind("field,integrator,setting,value,lines,points,field_evals,steps,mean_err,"
                         "max_err,seconds\n",
                         0),
              0u);
    std::size_t rows = 0;
    for (char c : text) rows += c == '\n';
    EXPECT_GT(rows, 10u);
    EXPECT_NE(text.find("tornado (exact),dp54,"), std::string::npos);
    EXPECT_NE(text.find("tornado 64^3 grid,rk4,"), std::string::npos);
    // Pathlines against their closed forms, at both step limits.
    EXPECT_NE(r.out.find("us/line"), std::string::npos);
    EXPECT_NE(text.find("vortex max 2,dp54,"), std::string::npos);
    EXPECT_NE(text.find("rotating max 100,rk4,"), std::string::npos);
}

TEST(Cli, BenchSeedingQuickReportsTimeAndMemoryPerVoxel) {
    const fs::path dir = work_dir();
    const fs::path csv = dir / "seeding.csv";
    const Result r = tracevol("bench seeding --quick --threads 2 --csv " + csv.string());
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("machine:"), std::string::npos);
    EXPECT_NE(r.out.find("threads: 2;"), std::string::npos);
    EXPECT_NE(r.out.find("B/voxel"), std::string::npos);
    const std::string text = slurp(csv);
    ASSERT_EQ(text.rfind("field,threads,lines,iterations,mean_coherence,stop,total_seconds,"
                         "cpu_seconds,trace_seconds,update_seconds,peak_rss_bytes,bytes_per_voxel,"
                         "full_update_seconds,incremental_update_ms,traced,reused,crossed\n",
                         0),
              0u);
    // One row per grid, each with a peak that at least holds the field (12 bytes a voxel).
    for (const char* field : {"builtin:tornado:24,2,", "builtin:tornado:32,2,"}) {
        const std::size_t at = text.find(field);
        ASSERT_NE(at, std::string::npos) << field;
        std::vector<std::string> cells;
        std::stringstream row(text.substr(at, text.find('\n', at) - at));
        for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
        ASSERT_EQ(cells.size(), 17u);
        EXPECT_EQ(cells[5], "target");
        EXPECT_GT(std::stod(cells[11]), 12.0) << field;
    }
    EXPECT_NE(r.out.find("beats"), std::string::npos);
    // A size that is no grid is refused, naming the option.
    const Result bad = tracevol("bench seeding --size 1x");
    EXPECT_EQ(bad.status, 2);  // a usage error
    EXPECT_NE(bad.err.find("--size"), std::string::npos) << bad.err;
}

TEST(Cli, FilesInAFolderWhoseNameIsNotUtf8AreReadAndTheirReportsWritten) {
    // A Latin-1 disk: "daten_\xe9" is no UTF-8. seeding.json, report.json and --json output
    // are JSON, which is; they name the file with U+FFFD for the byte instead of failing once
    // the work is done (as they did: "internal error: invalid UTF-8 byte").
    const fs::path dir = work_dir() / "daten_\xe9";
    fs::create_directories(dir);
    {
        std::ofstream f(dir / "flow.vtk");
        f << "# vtk DataFile Version 3.0\nuniform\nASCII\nDATASET STRUCTURED_POINTS\n"
             "DIMENSIONS 4 4 4\nORIGIN 0 0 0\nSPACING 1 1 1\nPOINT_DATA 64\nVECTORS v float\n";
        for (int i = 0; i < 64; ++i) f << "1 0.2 0\n";
    }
    std::ofstream(dir / "spec.json")
        << R"({"version": 1, "field": "flow.vtk", "lines": {"source": "automatic"},
               "views": [{"mode": "trace"}], "output": {"width": 16, "height": 12}})";
    const std::string shown = "daten_\xef\xbf\xbd";  // U+FFFD
    const Result seed = tracevol("seed --field '" + (dir / "flow.vtk").string() + "' --out '" +
                                 (dir / "seed").string() + "'");
    ASSERT_EQ(seed.status, 0) << seed.err;
    const auto seeding = nlohmann::json::parse(slurp(dir / "seed" / "seeding.json"));
    EXPECT_NE(seeding["field"].get<std::string>().find(shown), std::string::npos);
    const Result info = tracevol("info '" + (dir / "flow.vtk").string() + "' --json");
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_TRUE(nlohmann::json::accept(info.out)) << info.out;
    const Result render = tracevol("render '" + (dir / "spec.json").string() +
                                   "' --no-cache --quiet --out '" + (dir / "out").string() + "'");
    ASSERT_EQ(render.status, 0) << render.err;
    const auto report = nlohmann::json::parse(slurp(dir / "out" / "report.json"));
    EXPECT_NE(report["spec"]["field"]["source"].get<std::string>().find(shown), std::string::npos);
    EXPECT_TRUE(fs::exists(dir / "out" / "frames" / "frame_0000.png"));
}

TEST(Cli, SeedWritesLinesCoherenceAndAReport) {
    const fs::path dir = work_dir();
    const std::string common =
        "seed --field builtin:tornado:24 --k-initial 200 --k-min 200 --k-max 600 ";
    const Result r = tracevol(common + "--json --threads 1 --out " + (dir / "a").string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["method"], "coherence");
    EXPECT_EQ(j["stop"], "target");
    EXPECT_GE(j["mean_coherence"].get<double>(), j["target"].get<double>());
    const int lines = j["lines"];
    EXPECT_GE(lines, 2);
    EXPECT_EQ(j["iterations"].size(), std::size_t(lines));
    EXPECT_EQ(nlohmann::json::parse(slurp(dir / "a" / "seeding.json")), j);
    const std::string vtk = slurp(dir / "a" / "lines.vtk");
    EXPECT_NE(vtk.find("DATASET POLYDATA"), std::string::npos);
    EXPECT_NE(vtk.find("LINES " + std::to_string(lines) + " "), std::string::npos);
    // coherence.vti is VTK XML image data; tracevol reads it back (its 3-component array is the
    // interpolated tangent).
    const Result info = tracevol("info --json " + (dir / "a" / "coherence.vti").string());
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_EQ(nlohmann::json::parse(info.out)["dims"], nlohmann::json::array({24, 24, 24}));
    // The same bytes with more threads.
    ASSERT_EQ(tracevol(common + "--threads 2 --out " + (dir / "b").string()).status, 0);
    EXPECT_EQ(slurp(dir / "b" / "lines.vtk"), vtk);
    EXPECT_EQ(slurp(dir / "b" / "coherence.vti"), slurp(dir / "a" / "coherence.vti"));
}

TEST(Cli, SeedBaselinesNeedALineCount) {
    const fs::path dir = work_dir();
    Result r = tracevol("seed --field builtin:tornado:16 --method random --out " + dir.string());
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("--max-lines"), std::string::npos) << r.err;
    r = tracevol("seed --field builtin:tornado:16 --method grid --max-lines 6 --json --out " +
                 dir.string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["lines"], 6);
    EXPECT_EQ(j["stop"], "line_budget");
    r = tracevol("seed --field builtin:tornado:16 --theta-deg 95 --out " + dir.string());
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("--theta-deg"), std::string::npos);
}

// Writes `text` to dir/name and returns the path.
std::string write_file(const fs::path& dir, const std::string& name, const std::string& text) {
    const fs::path p = dir / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
}

bool has_raw_byte_above_ascii(const std::string& s) {
    return std::any_of(s.begin(), s.end(), [](char c) { return (unsigned char)c >= 0x80; });
}

TEST(Cli, SpecsThatAreNotJsonExitTwoNamingThePlace) {
    const fs::path dir = work_dir();
    struct Case {
        std::string name, text, expect;
    };
    const std::vector<Case> cases = {
        {"utf8.json", "{\"version\": 1, \"views\": [{\"name\": \"a\xff\"}]}",
         "utf8.json:line 1, column 37, byte 36: not UTF-8: \\xff"},
        {"big.json", "{\"version\": 1,\n \"animation\": {\"l_offset_per_frame\": 1e400}}",
         "big.json:line 2, column 38, byte 52: the number 1e400 is too large"},
        {"nan.json", R"({"version": 1, "field": {"max_memory": "nan"}})",
         "/field/max_memory: expected a byte count"},
        {"minus_nan.json", R"({"version": 1, "field": {"max_memory": "-nan"}})",
         "/field/max_memory: expected a byte count"},
    };
    for (const Case& c : cases) {
        const std::string spec = write_file(dir, c.name, c.text);
        for (const std::string& command :
             {"validate " + spec,
              "render " + spec + " --quiet --no-cache --out " + (dir / "out").string()}) {
            const Result r = tracevol(command);
            EXPECT_EQ(r.status, 2) << command << c.name << "\n" << r.err;
            EXPECT_NE(r.err.find(c.expect), std::string::npos) << command << c.name << "\n"
                                                               << r.err;
            EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
            EXPECT_FALSE(has_raw_byte_above_ascii(r.err)) << r.err;
        }
    }
    EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(Cli, AMissingSpecIsABadArgument) {
    const fs::path dir = work_dir();
    for (const char* command : {"validate ", "render --quiet "}) {
        const Result r = tracevol(command + (dir / "nope.json").string());
        EXPECT_EQ(r.status, 2) << command << r.err;
        EXPECT_NE(r.err.find("nope.json: no such spec file"), std::string::npos) << r.err;
        const Result d = tracevol(command + dir.string());
        EXPECT_EQ(d.status, 2) << command << d.err;
        EXPECT_NE(d.err.find("is a folder"), std::string::npos) << d.err;
    }
}

TEST(Cli, NumbersThatAreNotFiniteOrDoNotFitAreRefusedNamingTheOption) {
    const fs::path dir = work_dir();
    const std::string trace = "trace --field builtin:tornado:16 --json --seed 0.5,0.5,0.5 ";
    const std::string seed = "seed --field builtin:tornado:16 --out " + (dir / "s").string() + " ";
    const std::string spec = write_file(dir, "ok.json", R"({"version": 1, "output": {"png": false,
        "lines_vtk": true}, "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]}})");
    const std::string render = "render " + spec + " --quiet --out " + (dir / "r").string() + " ";
    struct Case {
        std::string args, option;
    };
    const std::vector<Case> cases = {
        {"trace --field builtin:tornado:16 --json --seed 0.5,nan,1", "--seed"},
        {trace + "--threads nan", "--threads"},
        {trace + "--threads 0.5", "--threads"},
        {trace + "--max-memory nan", "--max-memory"},
        {trace + "--max-memory 1e400", "--max-memory"},
        {trace + "--max-memory infG", "--max-memory"},
        {trace + "--tolerance nan", "--tolerance"},
        {trace + "--critical-speed nan", "--critical-speed"},
        {trace + "--rel-tolerance nan", "--rel-tolerance"},
        {trace + "--rel-tolerance 2", "--rel-tolerance"},
        {trace + "--max-angle nan --integrator rk4-angle", "--max-angle"},
        {trace + "--raw-dims 99999999999x1x1", "--raw-dims"},
        {trace + "--raw-dims 4x4x4 --raw-spacing nan,1,1", "--raw-spacing"},
        {trace + "--raw-dims 4x4x4 --raw-header nan", "--raw-header"},
        {seed + "--min-length nan", "--min-length"},
        {seed + "--min-spacing -1", "--min-spacing"},
        {seed + "--theta-deg nan", "--theta-deg"},
        {seed + "--resolution 99999999999", "--resolution"},
        {render + "--frames 99999999999", "--frames"},
        {render + "--max-memory nan", "--max-memory"},
        {render + "--cache-limit -nan", "--cache-limit"},
        {"info builtin:tornado:16 --max-memory nan", "--max-memory"},
    };
    for (const Case& c : cases) {
        const Result r = tracevol(c.args);
        EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
        EXPECT_NE(r.err.find("error: " + c.option + ":"), std::string::npos) << c.args << "\n"
                                                                             << r.err;
    }
}

TEST(Cli, ValidateReportsTheDocumentTheFilesAndTheBoxAtOnce) {
    const fs::path dir = work_dir();
    // One error of each round: an unknown key (the document), a missing texture (files), a
    // seed and a slice outside the builtin box (the box).
    const std::string spec = write_file(dir, "rounds.json", R"({"version": 1,
        "field": "builtin:tornado:32",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5], [5, 5, 5]]},
        "views": [{"appearance": {"file": "missing.raw", "dims": 8}},
                  {"mode": "coherence_slice", "slice": {"position": 7}}],
        "colour": 3})");
    Result r = tracevol("validate " + spec);
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("4 errors:"), std::string::npos) << r.err;
    for (const char* p : {"/colour: unknown key", "/views/0/appearance/file: no such file",
                          "/lines/seeds/1: [5, 5, 5] is outside the field's box",
                          "/views/1/slice/position: 7 is not in [0, 1]"})
        EXPECT_NE(r.err.find(p), std::string::npos) << p << "\n" << r.err;
    // When the box cannot be known, the output says so rather than staying silent.
    r = tracevol("validate " + spec + " --field " + (dir / "nothere.vti").string());
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("/field/source: no such file"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("/views/0/appearance/file"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("not checked: the field's box"), std::string::npos) << r.err;
    // A bad seed voids the box check of the seeds (their indices), not of the slice.
    r = tracevol("validate " + write_file(dir, "seeds.json", R"({"version": 1,
        "lines": {"source": "seeds", "seeds": [[1, 2], [5, 5, 5]]},
        "views": [{"mode": "coherence_slice", "slice": {"position": 7}}]})"));
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("/lines/seeds/0: expected [x, y, z], got an array of 2 numbers"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("/lines/seeds/1"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("/views/0/slice/position"), std::string::npos) << r.err;
}

TEST(Cli, ValidateTakesThreadsAndMaxMemoryAsRenderDoes) {
    const fs::path dir = work_dir();
    const std::string spec = write_file(
        dir, "big.json",
        R"({"version": 1, "volumes": {"trace": 1024}, "output": {"width": 4096, "height": 4096}})");
    Result r = tracevol("validate " + spec + " --max-memory 1G");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("more than --max-memory (1024 MiB)"), std::string::npos) << r.err;
    // render refuses the same spec with the same limit, before any work.
    r = tracevol("render " + spec + " --quiet --no-cache --max-memory 1G --out " +
                 (dir / "out").string());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("more than the limit of 1024 MiB"), std::string::npos) << r.err;
    r = tracevol("validate " + spec + " --max-memory 64G");
    EXPECT_EQ(r.status, 0) << r.err;
    // A valid spec's estimate is printed, with the stage that holds the most.
    EXPECT_NE(r.err.find("memory estimate: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(" MiB at the frames_staging stage (field "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("under --max-memory (65536 MiB)"), std::string::npos) << r.err;
    // --threads reads the field with --load-field.
    const std::string file =
        write_file(dir, "file.json",
                   R"({"version": 1, "field": ")" + kData + R"(/vtk/legacy_binary_v42.vtk"})");
    r = tracevol("validate " + file + " --load-field --threads 2");
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find("field file read"), std::string::npos) << r.err;
    EXPECT_EQ(tracevol("validate " + file + " --threads 0.5").status, 2);
}

TEST(Cli, HelpSaysWhichCommandsTakeThreadsAndMaxMemory) {
    // What the README's "Using it" says, command by command.
    for (const char* c : {"info", "trace", "seed", "render", "validate"}) {
        const Result r = tracevol(std::string(c) + " --help");
        ASSERT_EQ(r.status, 0) << c;
        EXPECT_NE(r.out.find("--threads N"), std::string::npos) << c;
        EXPECT_NE(r.out.find("--max-memory BYTES"), std::string::npos) << c;
    }
    const Result compare = tracevol("compare --help");
    EXPECT_EQ(compare.out.find("--threads"), std::string::npos);
    EXPECT_EQ(compare.out.find("--max-memory"), std::string::npos);
    // bench trace times one core by default; the others use them all.
    EXPECT_NE(tracevol("bench trace --help").out.find("threads (default 1"), std::string::npos);
    for (const char* b : {"seeding", "render"})
        EXPECT_NE(tracevol(std::string("bench ") + b + " --help").out.find("(default: all cores)"),
                  std::string::npos)
            << b;
}

TEST(Cli, TraceSaysWhichSeedsAreOutsideTheBox) {
    const fs::path dir = work_dir();
    const fs::path out = dir / "lines.vtk";
    Result r = tracevol("trace --field builtin:tornado:16 --seed 0.5,0.5,0.5 --seed 5,5,5 --out " +
                        out.string());
    EXPECT_EQ(r.status, 0) << r.err;  // one line has points: it is written
    EXPECT_NE(r.err.find("--seed 5,5,5: [5, 5, 5] is outside the field's box [0, 0, 0] to "
                         "[1, 1, 1]: no line"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("--seed 0.5,0.5,0.5:"), std::string::npos) << r.err;
    ASSERT_TRUE(fs::exists(out));
    // No line with points: nothing written, the old output kept; every seed outside the box
    // is a bad argument (exit 2), as in render.
    std::ofstream(out) << "previous result";
    r = tracevol("trace --field builtin:tornado:16 --seed 5,5,5 --seed -1,0,0 --out " +
                 out.string());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("--seed -1,0,0: [-1, 0, 0] is outside"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("error: --seed: every seed is outside the field's box"), std::string::npos)
        << r.err;
    EXPECT_EQ(slurp(out), "previous result");
    const std::string seeds = write_file(dir, "seeds.txt", "2 2 2\n-3 0 0\n");
    r = tracevol("trace --field builtin:tornado:16 --json --seeds " + seeds);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(seeds + ": seed 2: [-3, 0, 0] is outside"), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST(Cli, RenderInAPipeLogsEveryStage) {
    const fs::path dir = work_dir();
    const std::string spec = write_file(dir, "lines.json", R"({"version": 1,
        "output": {"png": false, "lines_vtk": true},
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]}})");
    // stderr goes to a file here, not a terminal: the log form, not the progress bar.
    const Result r = tracevol("render " + spec + " --no-cache --out " + (dir / "out").string());
    ASSERT_EQ(r.status, 0) << r.err;
    for (const char* line : {"render: field started\n", "render: field done (",
                             "render: lines started\n", "render: lines done ("})
        EXPECT_NE(r.err.find(line), std::string::npos) << line << "\n" << r.err;
    EXPECT_EQ(r.err.find('\r'), std::string::npos) << r.err;
}

}  // namespace
