// End-to-end: one flow written in different units and at different origins renders the same
// frames and seeds the same lines (in cell units) from the minimal spec and from a lit view
// whose lengths are relative to the data; fields far from a cube get volumes that follow their
// box and frames that show lines (issue 14).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/image/image.h"
#include "core/image/image_io.h"
#include "core/io/vtk_polydata_reader.h"
#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::tracevol;
using tracevol::e2e::work_dir;

struct Grid {
    int nx, ny, nz;
    double origin[3];
    double spacing;
};

// A swirl about the box's vertical axis with a slow rise, in unit coordinates of the grid
// (x = i / (nx - 1) ...), so the same samples whatever the spacing and origin.
void write_swirl(const fs::path& path, const Grid& g) {
    std::ofstream f(path, std::ios::binary);
    char head[512];
    std::snprintf(head, sizeof head,
                  "# vtk DataFile Version 3.0\nswirl\nBINARY\nDATASET STRUCTURED_POINTS\n"
                  "DIMENSIONS %d %d %d\nORIGIN %.17g %.17g %.17g\nSPACING %.17g %.17g %.17g\n"
                  "POINT_DATA %d\nVECTORS v float\n",
                  g.nx, g.ny, g.nz, g.origin[0], g.origin[1], g.origin[2], g.spacing, g.spacing,
                  g.spacing, g.nx * g.ny * g.nz);
    f << head;
    for (int k = 0; k < g.nz; ++k)
        for (int j = 0; j < g.ny; ++j)
            for (int i = 0; i < g.nx; ++i) {
                const double x = double(i) / (g.nx - 1), y = double(j) / (g.ny - 1),
                             z = double(k) / (g.nz - 1);
                const float v[3] = {float(-(y - 0.5) + 0.2 * (x - 0.5) * (z - 0.5)),
                                    float((x - 0.5) + 0.2 * (y - 0.5) * (z - 0.5)),
                                    float(0.15 + 0.3 * std::sin(3 * x) * (z - 0.2))};
                for (float c : v) {  // big-endian, as VTK legacy binary is
                    std::uint32_t u;
                    std::memcpy(&u, &c, 4);
                    const unsigned char b[4] = {
                        static_cast<unsigned char>(u >> 24), static_cast<unsigned char>(u >> 16),
                        static_cast<unsigned char>(u >> 8), static_cast<unsigned char>(u)};
                    f.write(reinterpret_cast<const char*>(b), 4);
                }
            }
    f << "\n";
}

fs::path write_spec(const fs::path& dir, const std::string& name, nlohmann::json j) {
    const fs::path p = dir / (name + ".json");
    std::ofstream(p) << j.dump(2);
    return p;
}

// Renders `spec` into dir/out_NAME; returns that folder.
fs::path render(const fs::path& dir, const std::string& name, const fs::path& spec) {
    const fs::path out = dir / ("out_" + name);
    const Result r = tracevol("render " + spec.string() + " --quiet --threads 2 --cache-dir " +
                              (dir / "cache").string() + " --out " + out.string());
    EXPECT_EQ(r.status, 0) << name << "\n" << r.err;
    return out;
}

// Pixels that differ from the background (the top-left pixel) by more than 8/255.
double drawn_fraction(const fs::path& png) {
    const tracevol::Image im = tracevol::read_image(png.string());
    std::size_t drawn = 0;
    const std::size_t n = std::size_t(im.width) * im.height;
    for (std::size_t p = 0; p < n; ++p)
        for (int c = 0; c < 3; ++c)
            if (std::fabs(im.rgba[4 * p + c] - im.rgba[c]) > 8.0f / 255) {
                ++drawn;
                break;
            }
    return double(drawn) / double(n);
}

// A line's points in cells of its grid, without points within 1e-6 cells of the one before.
std::vector<tracevol::Vec3> in_cells(const tracevol::Streamline& l, const Grid& g) {
    std::vector<tracevol::Vec3> out;
    for (const auto& p : l.points) {
        const tracevol::Vec3 o{g.origin[0], g.origin[1], g.origin[2]};
        const tracevol::Vec3 c = (p.position - o) / g.spacing;
        if (out.empty() || distance(out.back(), c) > 1e-6) out.push_back(c);
    }
    return out;
}

// The largest distance from a point of `a` to the polyline `b`.
double farthest(const std::vector<tracevol::Vec3>& a, const std::vector<tracevol::Vec3>& b) {
    double worst = 0;
    for (const auto& p : a) {
        double best = b.empty() ? 1e300 : distance(p, b[0]);
        for (std::size_t i = 0; i + 1 < b.size(); ++i) {
            const tracevol::Vec3 ab = b[i + 1] - b[i];
            const double len2 = dot(ab, ab);
            const double t = len2 > 0 ? std::clamp(dot(p - b[i], ab) / len2, 0.0, 1.0) : 0.0;
            best = std::min(best, distance(p, b[i] + ab * t));
        }
        worst = std::max(worst, best);
    }
    return worst;
}

constexpr double kUnitSpacing = 1.0 / 31;
const Grid kGrids[] = {
    {32, 32, 32, {0, 0, 0}, kUnitSpacing}, {32, 32, 32, {0, 0, 0}, 1e-5},
    {32, 32, 32, {0, 0, 0}, 1000},         {32, 32, 32, {4.5e6, 5.2e6, 0}, kUnitSpacing},
    {32, 32, 32, {4.5e6, 5.2e6, 0}, 1e-5}, {32, 32, 32, {4.5e6, 5.2e6, 0}, 1000},
};

TEST(Units, TheSameFlowInAnyUnitsAndAtAnyOriginGivesTheSameFramesAndLines) {
    const fs::path dir = work_dir();
    const nlohmann::json lit_view = {{"name", "lit"},
                                     {"thickness", "0.8%"},
                                     {"fade", "0.4%"},
                                     {"lighting", true},
                                     {"clip_planes", {{{"normal", {0, 1, 0}}, {"offset", "5%"}}}},
                                     {"background", {0.1, 0.1, 0.12, 1}}};
    std::vector<fs::path> minimal, lit;
    std::vector<std::vector<tracevol::Streamline>> lines;
    for (std::size_t g = 0; g < std::size(kGrids); ++g) {
        const std::string name = "f" + std::to_string(g);
        const fs::path field = dir / (name + ".vtk");
        write_swirl(field, kGrids[g]);
        nlohmann::json m = {{"version", 1}, {"field", field.string()}};
        m["output"] = {{"width", 160}, {"height", 120}, {"lines_vtk", true}};
        const fs::path out = render(dir, name, write_spec(dir, name, m));
        minimal.push_back(out / "frames" / "frame_0000.png");
        lines.push_back(tracevol::read_streamlines_vtk((out / "lines.vtk").string(), 1 << 30));
        nlohmann::json l = {{"version", 1}, {"field", field.string()}};
        l["views"] =
            nlohmann::json::array({lit_view});  // {lit_view} is the object itself under clang
        l["output"] = {{"width", 160}, {"height", 120}};
        lit.push_back(render(dir, name + "_lit", write_spec(dir, name + "_lit", l)) / "frames" /
                      "frame_0000.png");
    }
    // The unit box shows the flow at all: several lines, a good share of the pixels (the lit
    // view's thin tubes, about 2 pixels wide, cover 2.5% at their true thickness and with
    // their edges anti-aliased over a pixel inside T; a trace band of T had fattened them by up
    // to a voxel, past 3%).
    EXPECT_GE(lines[0].size(), 8u);
    EXPECT_GT(drawn_fraction(minimal[0]), 0.03) << minimal[0];
    EXPECT_GT(drawn_fraction(lit[0]), 0.02) << lit[0];
    for (std::size_t g = 1; g < std::size(kGrids); ++g) {
        SCOPED_TRACE("grid " + std::to_string(g));
        EXPECT_GT(drawn_fraction(minimal[g]), 0.03) << minimal[g];
        EXPECT_GT(drawn_fraction(lit[g]), 0.02) << lit[g];
        // The golden tests' verdict: at most 0.1% of the pixels off by more than 2/255.
        for (const auto* frames : {&minimal, &lit}) {
            const Result c = tracevol("compare " + (*frames)[g].string() + " " +
                                      (*frames)[0].string() + " --metric bad-fraction");
            EXPECT_EQ(c.status, 0) << (*frames)[g] << "\n" << c.out << c.err;
        }
        // The same lines in cell units, (p - origin) / spacing: every point of either within
        // 1e-3 cells of the other polyline (both ways: the same curve, the same extent). The
        // points themselves may differ where a step ends on a face: whether the last clip
        // lands exactly on the previous point, or a step is cut there, is decided by round-off
        // of the world coordinates, and changes a point, not the curve.
        ASSERT_EQ(lines[g].size(), lines[0].size());
        for (std::size_t i = 0; i < lines[0].size(); ++i) {
            const auto a = in_cells(lines[0][i], kGrids[0]), b = in_cells(lines[g][i], kGrids[g]);
            EXPECT_LT(std::max(farthest(a, b), farthest(b, a)), 1e-3) << "line " << i;
        }
    }
}

// `trace` and `seed` integrate relative to the box corner as render does: the same seeds, given
// in world coordinates of each grid, give the same lines in cell units, and `seed` the same
// seeds. Within 1e-3 cells plus what the world coordinates in the files can hold: a double near
// 4.5e7 steps by 7.5e-9, 7.5e-3 cells of 1e-6. Integrated in world coordinates instead, lines
// were 0.035 to 0.066 cells off there and seeding's lines up to 15 cells (1.9 at 4.5e6).
TEST(Units, TraceAndSeedGiveTheSameLinesInCellsAtAnyOrigin) {
    const fs::path dir = work_dir();
    const Grid grids[] = {{32, 32, 32, {0, 0, 0}, kUnitSpacing},
                          {32, 32, 32, {4.5e6, 5.2e6, 0}, 1e-5},
                          {32, 32, 32, {4.5e7, -4.5e7, 3e6}, 1e-6}};
    const tracevol::Vec3 seed_cells[] = {{10.3, 12.7, 5.1}, {20.5, 8.25, 17}, {15, 15, 28.75}};
    std::vector<std::vector<tracevol::Streamline>> traced, seeded;
    for (std::size_t g = 0; g < std::size(grids); ++g) {
        const Grid& grid = grids[g];
        const std::string name = "t" + std::to_string(g);
        const fs::path field = dir / (name + ".vtk");
        write_swirl(field, grid);
        std::string seeds;
        for (const tracevol::Vec3& c : seed_cells) {
            char b[128];
            std::snprintf(b, sizeof b, " --seed %.17g,%.17g,%.17g",
                          grid.origin[0] + c.x * grid.spacing, grid.origin[1] + c.y * grid.spacing,
                          grid.origin[2] + c.z * grid.spacing);
            seeds += b;
        }
        const fs::path lines = dir / (name + "_lines.vtk");
        const Result t = tracevol("trace --field " + field.string() + seeds + " --out " +
                                  lines.string() + " --threads 2");
        ASSERT_EQ(t.status, 0) << t.err;
        traced.push_back(tracevol::read_streamlines_vtk(lines.string(), 1 << 30));
        const fs::path out = dir / (name + "_seed");
        const Result s = tracevol("seed --field " + field.string() +
                                  " --max-lines 6 --threads 2 --out " + out.string());
        ASSERT_EQ(s.status, 0) << s.err;
        seeded.push_back(tracevol::read_streamlines_vtk((out / "lines.vtk").string(), 1 << 30));
        const auto report = nlohmann::json::parse(slurp(out / "seeding.json"));
        // The coherence grid is reported where it lies, in world coordinates.
        for (int a = 0; a < 3; ++a) {
            EXPECT_EQ(report["grid"]["origin"][a].get<double>(), grid.origin[a]) << name;
        }
    }
    for (std::size_t g = 1; g < std::size(grids); ++g) {
        SCOPED_TRACE("grid " + std::to_string(g));
        const Grid& grid = grids[g];
        double far = 0;
        for (int a = 0; a < 3; ++a) {
            far = std::max({far, std::fabs(grid.origin[a]),
                            std::fabs(grid.origin[a] + (grid.nx - 1) * grid.spacing)});
        }
        const double ulp_cells = (std::nextafter(far, INFINITY) - far) / grid.spacing;
        const double tolerance = 1e-3 + 1.5 * ulp_cells;
        for (const auto* set : {&traced, &seeded}) {
            const auto& ref = (*set)[0];
            const auto& got = (*set)[g];
            ASSERT_EQ(got.size(), ref.size());
            for (std::size_t i = 0; i < ref.size(); ++i) {
                const auto a = in_cells(ref[i], grids[0]), b = in_cells(got[i], grids[g]);
                EXPECT_LT(std::max(farthest(a, b), farthest(b, a)), tolerance)
                    << (set == &traced ? "trace" : "seed") << " line " << i;
            }
        }
    }
}

TEST(Units, TallThinFieldsGetVolumesThatFollowTheirBoxAndShowLines) {
    const fs::path dir = work_dir();
    struct Case {
        Grid grid;
        std::vector<int> trace;
    };
    // round(127 * extent / longest extent) + 1 voxels across, 128 along z.
    const Case cases[] = {{{8, 8, 256, {0, 0, 0}, 1}, {4, 4, 128}},
                          {{126, 126, 512, {0, 0, 0}, 1}, {32, 32, 128}}};
    for (const Case& c : cases) {
        const std::string name = "tall" + std::to_string(c.grid.nx);
        SCOPED_TRACE(name);
        const fs::path field = dir / (name + ".vtk");
        write_swirl(field, c.grid);
        nlohmann::json m = {{"version", 1}, {"field", field.string()}};
        m["output"] = {{"width", 160}, {"height", 120}};
        const fs::path out = render(dir, name, write_spec(dir, name, m));
        const auto report = nlohmann::json::parse(slurp(out / "report.json"));
        EXPECT_EQ(report["spec"]["volumes"]["trace"], nlohmann::json(c.trace)) << report["spec"];
        EXPECT_GE(report["seeding"]["history"].back()["lines"].get<int>(), 8);
        EXPECT_GT(drawn_fraction(out / "frames" / "frame_0000.png"), 0.01);
    }
}

}  // namespace
