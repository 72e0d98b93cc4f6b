// End-to-end: the same Burgers vortex written as each VTK dataset type a solver writes
// (tests/data/make_solver_fixtures.py) renders, through `tracevol render` with one spec, to
// frames that `tracevol compare` finds close to the frame of the ImageData reference; and a
// 2-D slice stored as a mesh renders as a slab.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "core/image/image.h"
#include "core/image/image_io.h"
#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::tracevol;
using tracevol::e2e::work_dir;

const std::string kSolver = std::string(TRACEVOL_TEST_DATA_DIR) + "/solver/";

// One spec for every file (given with --field, which a .vtm needs: a spec may not name one):
// explicit seeds around the core, a fixed camera, a small frame. field.resample.dims puts
// every mesh on the reference's own 13 x 13 x 5 grid (and the stretched .vtr too), so the
// frames differ only by interpolation inside the cells. The trace volume's grid is given too:
// from 48 alone it follows the box, which the reference's 9-digit spacing makes 2.000000004
// wide, and rounds to 24 or 25 voxels deep.
void write_spec(const fs::path& spec) {
    std::ofstream(spec) << R"({"version": 1,
      "field": {"source": ")"
                        << kSolver << R"(burgers_points.vti",
                "resample": {"dims": [13, 13, 5]}},
      "lines": {"source": "seeds",
                "seeds": [[0.5, 0, 0.1], [-0.5, 0, 0.1], [0, 0.5, 0.1], [0, -0.5, 0.1],
                          [0.3, 0.3, 0.05], [-0.3, -0.3, 0.05], [0.7, -0.2, 0.2]],
                "integration": {"step": 0.02, "direction": "both"}},
      "volumes": {"trace": [48, 48, 24]},
      "views": [{"mode": "trace", "appearance": "lines", "thickness": 0.045,
                 "camera": {"eye": [2.2, -2.6, 2.0], "target": [0, 0, 0.5], "fov_deg": 40}}],
      "output": {"width": 96, "height": 72}})";
}

struct Render {
    Result result;
    fs::path frame;
};

Render render(const fs::path& dir, const std::string& name, const std::string& file,
              const std::string& extra = "") {  // extra: more CLI flags
    const fs::path d = dir / name;
    fs::create_directories(d);
    write_spec(d / "spec.json");
    Render r;
    r.result = tracevol("render " + (d / "spec.json").string() + " --field " + kSolver + file +
                        " --quiet --cache-dir " + (d / "cache").string() + " --out " +
                        (d / "out").string() + extra);
    r.frame = d / "out" / "frames" / "frame_0000.png";
    return r;
}

TEST(SolverFormats, EveryDatasetTypeRendersLikeTheImageData) {
    const fs::path dir = work_dir();
    const Render ref = render(dir, "reference", "burgers_points.vti");
    ASSERT_EQ(ref.result.status, 0) << ref.result.err;
    // The reference must draw something, or every comparison would pass on empty frames.
    const tracevol::Image im = tracevol::read_image(ref.frame.string());
    std::size_t drawn = 0;
    for (std::size_t i = 3; i < im.rgba.size(); i += 4) drawn += im.rgba[i] > 0.1f;
    ASSERT_GT(drawn, 300u) << "the reference frame is almost empty";

    // SSIM against the reference frame, measured (fixtures as committed, 2026-12-20):
    //   .vts, legacy STRUCTURED_GRID, .vtu and legacy UNSTRUCTURED_GRID of tetrahedra, .vtm of
    //   two .vtu pieces: 1.000000, the frames bit-identical (every sample of the 13 x 13 x 5
    //   grid is a mesh vertex, so the resampled field is the reference's)
    //   .vtr (stretched x and y, resampled trilinearly onto the uniform grid): 0.997982
    //   (rmse 0.0086, 305 of 6912 pixels off by more than 2/255)
    // 0.99 leaves a margin of 4x the .vtr's gap; the O-grid below (another domain) scores 0.894.
    const std::string threshold = "0.99";
    const std::pair<const char*, const char*> files[] = {
        {"vtr", "burgers_rect.vtr"},
        {"vts", "burgers_grid.vts"},
        {"vtu", "burgers_tets.vtu"},
        {"legacy_structured", "burgers_grid.vtk"},
        {"legacy_unstructured", "burgers_tets.vtk"},
        {"vtm", "burgers_pieces.vtm"},
    };
    for (const auto& [name, file] : files) {
        const Render r = render(dir, name, file);
        ASSERT_EQ(r.result.status, 0) << file << ": " << r.result.err;
        const Result c = tracevol("compare " + r.frame.string() + " " + ref.frame.string() +
                                  " --metric ssim --threshold " + threshold + " --json --diff " +
                                  (dir / name / "diff.png").string());
        const auto j = nlohmann::json::parse(c.out, nullptr, false);
        EXPECT_EQ(c.status, 0) << file << ": " << c.out << c.err;
        RecordProperty(name, j.is_object() ? j["ssim"].dump() : c.out);
    }
}

TEST(SolverFormats, TheReferenceFrameTellsADifferentFlowApart) {
    // The comparison can fail: the O-grid (a hole at r < 0.2, the box's corners outside the
    // mesh) ends lines where the full box does not: SSIM 0.894, below the threshold above.
    const fs::path dir = work_dir();
    const Render ref = render(dir, "reference", "burgers_points.vti");
    const Render og = render(dir, "ogrid", "burgers_ogrid.vts");
    ASSERT_EQ(ref.result.status, 0) << ref.result.err;
    ASSERT_EQ(og.result.status, 0) << og.result.err;
    const Result c = tracevol("compare " + og.frame.string() + " " + ref.frame.string() +
                              " --metric ssim --threshold 0.99");
    EXPECT_EQ(c.status, 1) << c.out << c.err;
}

TEST(SolverFormats, ATwoDimensionalMeshRendersAsASlab) {
    // slice_2d.vts: the 13 x 13 x 1 slice as a StructuredGrid of quads, flat in z.
    const fs::path dir = work_dir();
    fs::create_directories(dir / "slice");
    std::ofstream(dir / "slice" / "spec.json")
        << R"({"version": 1, "field": ")" << kSolver << R"(slice_2d.vts",
      "lines": {"source": "seeds", "seeds": [[0.5, 0, 0.5], [-0.5, 0, 0.5], [0, 0.7, 0.5]]},
      "volumes": {"trace": 48},
      "views": [{"mode": "trace", "appearance": "lines", "thickness": 0.04}],
      "output": {"width": 96, "height": 72}})";
    const Result r =
        tracevol("render " + (dir / "slice" / "spec.json").string() + " --quiet --cache-dir " +
                 (dir / "cache").string() + " --out " + (dir / "out").string());
    ASSERT_EQ(r.status, 0) << r.err;
    const auto report = nlohmann::json::parse(slurp(dir / "out" / "report.json"));
    EXPECT_EQ(report["field"]["flat_axis"], "z") << report["field"].dump();
    EXPECT_GT(report["integration"]["lines"].get<int>(), 0);
    const tracevol::Image frame =
        tracevol::read_image((dir / "out" / "frames" / "frame_0000.png").string());
    std::size_t drawn = 0;
    for (std::size_t i = 3; i < frame.rgba.size(); i += 4) drawn += frame.rgba[i] > 0.1f;
    EXPECT_GT(drawn, 50u) << "the slab drew almost nothing";
}

}  // namespace
