// Golden images of every raycaster mode and feature (paper §4), rendered on llvmpipe at
// 160 x 120 and compared with core/image's metric (a pixel is bad above 2/255 on any
// premultiplied channel; at most 0.1% bad pixels). TRACEVOL_UPDATE_GOLDEN=1 rewrites them;
// a failure leaves <name>_rendered.png and <name>_diff.png in the build tree's golden_out/.
#include "core/render/raycaster.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <memory>

#include "core/coherence/coherence_volume.h"
#include "core/coherence/nearest_line_field.h"
#include "core/field/builtin/analytic_field.h"
#include "core/image/image_compare.h"
#include "core/streamline/tracer.h"
#include "core/trace/half_float.h"
#include "core/trace/trace_volume.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

constexpr double kThickness = 0.03, kFade = 0.012;

// One scene shared by every test: six tornado lines in a 48^3 trace volume and their
// coherence, in one GL context.
struct Scene {
    std::unique_ptr<GlContext> context;
    std::unique_ptr<Raycaster> raycaster;
    VoxelGrid grid;
    std::vector<Streamline> lines;
    TraceVolume trace;
    std::vector<std::uint16_t> trace16;
    std::vector<float> gradient;
    EmptySpaceVolume empty;
    std::unique_ptr<NearestLineField> nearest;
    std::unique_ptr<CoherenceVolume> coherence;
};

// Built by the first test that needs it and destroyed after the last (SceneEnvironment), so
// that the context and the raycaster's GL objects go through their destructors in every run,
// the sanitizer build's included.
Scene* built_scene = nullptr;

class SceneEnvironment : public ::testing::Environment {
public:
    void TearDown() override {
        delete built_scene;
        built_scene = nullptr;
    }
};
const ::testing::Environment* const scene_environment =
    ::testing::AddGlobalTestEnvironment(new SceneEnvironment);

Scene* make_scene() {
    auto* s = new Scene;
    const auto analytic = make_analytic_field("tornado", {});
    const VectorField field = analytic->sample_grid({32, 32, 32});
    s->lines = trace_streamlines(field,
                                 {{0.5, 0.5, 0.1},
                                  {0.3, 0.5, 0.5},
                                  {0.7, 0.5, 0.5},
                                  {0.5, 0.3, 0.8},
                                  {0.2, 0.2, 0.2},
                                  {0.8, 0.8, 0.6}},
                                 {}, 0);
    s->grid = VoxelGrid::spanning(field.bounds(), {48, 48, 48});
    TraceVolumeOptions to;
    to.band = render_band(kThickness, s->grid);  // as the pipeline builds it
    s->trace = build_trace_volume(s->lines, s->grid, to);
    s->trace16 = s->trace.rgba16f();
    s->gradient = distance_gradient(s->trace);
    s->empty = build_empty_space(s->lines, s->grid);
    s->nearest = std::make_unique<NearestLineField>(s->grid);
    s->coherence = std::make_unique<CoherenceVolume>(field, s->grid);
    s->coherence->update(*s->nearest, s->nearest->add_lines(s->lines));
    GlContextOptions go;
    s->context = create_gl_context(go);
    s->raycaster = std::make_unique<Raycaster>(*s->context);
    RaycastVolumes v;
    v.grid = s->grid;
    v.trace = s->trace16.data();
    v.empty_space = &s->empty;
    v.band = float(s->trace.band);
    v.normals = s->gradient.data();
    v.coherence = s->coherence->coherence().data();
    v.coherence_distance = s->nearest->distance().data();
    s->raycaster->set_volumes(v);
    s->raycaster->set_appearance(make_appearance(Appearance::Strips));
    return s;
}

Scene& scene() {
    if (built_scene == nullptr) built_scene = make_scene();
    return *built_scene;
}

RaycastView base_view() {
    RaycastView v;
    v.width = 160;
    v.height = 120;
    // The unit box from the front-low side (what default_camera gave before it framed the
    // box's corners): the goldens of these tests are about the raycaster, not the framing.
    const double back = 1.15;  // times the diagonal / sqrt(3)
    v.camera.target = {0.5, 0.5, 0.5};
    v.camera.eye = v.camera.target + Vec3{0, -1.6, 0.7} * back;
    v.camera.up = {0, 0, 1};
    v.thickness = kThickness;
    v.fade = kFade;
    return v;
}

void expect_golden(const Image& image, const std::string& name) {
    const GoldenCheck g =
        check_golden(image, std::string(TRACEVOL_GOLDEN_DIR) + "/" + name + ".png",
                     CompareOptions{}, golden_update_requested(), TRACEVOL_GOLDEN_OUT);
    EXPECT_TRUE(g.pass) << g.message;
}

TEST(Raycaster, TraceStripsUnlit) {
    expect_golden(scene().raycaster->render(base_view()), "trace_strips");
}

TEST(Raycaster, TraceLitWithHalo) {
    RaycastView v = base_view();
    v.lighting = true;
    v.halo = true;
    expect_golden(scene().raycaster->render(v), "trace_lit_halo");
}

TEST(Raycaster, EveryAppearance) {
    for (Appearance a : {Appearance::Lines, Appearance::Noise, Appearance::Arrows,
                         Appearance::Bands, Appearance::Particles}) {
        scene().raycaster->set_appearance(make_appearance(a));
        RaycastView v = base_view();
        v.lighting = a != Appearance::Particles;
        expect_golden(scene().raycaster->render(v), "appearance_" + std::string(to_string(a)));
    }
    scene().raycaster->set_appearance(make_appearance(Appearance::Strips));
}

TEST(Raycaster, ClippingDepthCueAndBackground) {
    RaycastView v = base_view();
    v.clip_planes = {{{0, -1, 0}, 0.5}};  // keep y <= 0.5
    v.depth_cue = 0.7;
    v.background[0] = 0.1, v.background[1] = 0.12, v.background[2] = 0.2;
    const Image img = scene().raycaster->render(v);
    expect_golden(img, "trace_clip_depthcue");
    // A corner pixel sees only the background, with no depth.
    EXPECT_NEAR(img.rgba[0], 0.1, 1e-6);
    EXPECT_NEAR(img.rgba[2], 0.2, 1e-6);
    EXPECT_TRUE(std::isinf(img.depth[0]));
}

TEST(Raycaster, AnimationOffsetsTheTextureAlongTheLine) {
    RaycastView v = base_view();
    scene().raycaster->set_appearance(make_appearance(Appearance::Bands));
    const Image a = scene().raycaster->render(v);
    v.l_offset = 0.05;
    const Image b = scene().raycaster->render(v);
    v.l_offset = 1.0;  // a whole period of the texture: the first frame again
    const Image c = scene().raycaster->render(v);
    scene().raycaster->set_appearance(make_appearance(Appearance::Strips));
    EXPECT_FALSE(compare_images(b, a, {}).pass);
    EXPECT_TRUE(compare_images(c, a, {}).pass) << compare_images(c, a, {}).summary;
    // Depth is where the tube starts, the same in every frame.
    EXPECT_EQ(a.depth, b.depth);
}

TEST(Raycaster, CoherenceViews) {
    RaycastView v = base_view();
    v.mode = RenderMode::CoherenceSlice;
    v.slice_axis = 2;
    v.slice_position = 0.5;
    expect_golden(scene().raycaster->render(v), "coherence_slice");
    v.mode = RenderMode::CoherenceVolume;
    v.coherence_k = 0.15;
    expect_golden(scene().raycaster->render(v), "coherence_volume");
    v.mode = RenderMode::Blend;
    v.lighting = true;
    expect_golden(scene().raycaster->render(v), "coherence_blend");
}

TEST(Raycaster, EmptySpaceSkippingLeavesTheImageUnchanged) {
    RaycastView v = base_view();
    v.lighting = true;
    const Image fast = scene().raycaster->render(v);
    v.skip_empty = false;
    const Image slow = scene().raycaster->render(v);
    EXPECT_EQ(fast.rgba, slow.rgba);
    EXPECT_EQ(fast.depth, slow.depth);
}

TEST(Raycaster, EmptySpaceSkippingLeavesClippedImagesUnchanged) {
    // The search for the next sample skips clipping; it is tested on the samples found.
    RaycastView v = base_view();
    v.clip_planes = {{{0, -1, 0}, 0.5}, {{1, 0, 1}, -0.8}};
    v.depth_cue = 0.5;
    const Image fast = scene().raycaster->render(v);
    v.skip_empty = false;
    const Image slow = scene().raycaster->render(v);
    EXPECT_EQ(fast.rgba, slow.rgba);
    EXPECT_EQ(fast.depth, slow.depth);
}

TEST(Raycaster, EmptySpaceSkippingWithABandOfTLeavesTheImageUnchanged) {
    // A band of only T (less than render_band() gives, as a caller may build it): the
    // raycaster keeps the empty-space grid's whole filtering margin (RaycastVolumes::band).
    Scene& s = scene();
    TraceVolumeOptions to;
    to.band = kThickness;
    const TraceVolume narrow = build_trace_volume(s.lines, s.grid, to);
    const std::vector<std::uint16_t> narrow16 = narrow.rgba16f();
    const std::vector<float> gradient = distance_gradient(narrow);
    Raycaster raycaster(*s.context);
    RaycastVolumes v;
    v.grid = s.grid;
    v.trace = narrow16.data();
    v.empty_space = &s.empty;
    v.band = narrow.band;
    v.normals = gradient.data();
    raycaster.set_volumes(v);
    raycaster.set_appearance(make_appearance(Appearance::Strips));
    RaycastView view = base_view();
    view.lighting = true;
    const Image fast = raycaster.render(view);
    view.skip_empty = false;
    const Image slow = raycaster.render(view);
    EXPECT_EQ(fast.rgba, slow.rgba);
    EXPECT_EQ(fast.depth, slow.depth);
}

TEST(Raycaster, NormalsUploadedIsCalledOnceAndTheNormalsAreNotReadAfterIt) {
    // The pipeline frees its normals in the callback (before the other volumes' copies): a
    // callback that overwrites them must leave the lit frame as it is.
    Scene& s = scene();
    std::vector<float> normals = s.gradient;
    Raycaster raycaster(*s.context);
    RaycastVolumes v;
    v.grid = s.grid;
    v.trace = s.trace16.data();
    v.empty_space = &s.empty;
    v.band = float(s.trace.band);
    v.normals = normals.data();
    int calls = 0;
    v.normals_uploaded = [&] {
        ++calls;
        std::fill(normals.begin(), normals.end(), 0.0f);
    };
    raycaster.set_volumes(v);
    EXPECT_EQ(calls, 1);
    raycaster.set_appearance(make_appearance(Appearance::Strips));
    RaycastView view = base_view();
    view.lighting = true;
    const Image with_callback = raycaster.render(view);
    const Image as_built = scene().raycaster->render(view);
    EXPECT_EQ(with_callback.rgba, as_built.rgba);
    // Without normals there is nothing to call back for.
    RaycastVolumes unlit = v;
    unlit.normals = nullptr;
    calls = 0;
    raycaster.set_volumes(unlit);
    EXPECT_EQ(calls, 0);
}

// One straight line from a to b (l from 0 to 1) with a constant up vector, as the tracer gives
// for a uniform flow, in a unit box on an n^3 trace grid with the band render_band() gives.
struct LineScene {
    VoxelGrid grid;
    TraceVolume trace;
    std::vector<std::uint16_t> trace16;
    std::vector<float> gradient;
    EmptySpaceVolume empty;
    std::unique_ptr<Raycaster> raycaster;
};

std::unique_ptr<LineScene> line_scene(Vec3 a, Vec3 b, Vec3 up, double thickness, int n) {
    Streamline line;
    const int points = 65;
    for (int i = 0; i < points; ++i) {
        const double f = double(i) / (points - 1);
        StreamlinePoint p;
        p.position = a + (b - a) * f;
        p.velocity = b - a;
        p.up = normalize(up);
        p.arc_length = f * length(b - a);
        p.l = f;
        line.points.push_back(p);
    }
    line.seed = a;
    auto s = std::make_unique<LineScene>();
    s->grid = VoxelGrid::spanning({{0, 0, 0}, {1, 1, 1}}, {n, n, n});
    TraceVolumeOptions to;
    to.band = render_band(thickness, s->grid);
    s->trace = build_trace_volume({line}, s->grid, to);
    s->trace16 = s->trace.rgba16f();
    s->gradient = distance_gradient(s->trace);
    s->empty = build_empty_space({line}, s->grid);
    s->raycaster = std::make_unique<Raycaster>(*scene().context);
    RaycastVolumes v;
    v.grid = s->grid;
    v.trace = s->trace16.data();
    v.empty_space = &s->empty;
    v.band = s->trace.band;
    v.normals = s->gradient.data();
    s->raycaster->set_volumes(v);
    return s;
}

// Rows where column x of `img` crosses gray level `level` between two opaque pixels (alpha
// >= 0.99) that have `inset` more opaque pixels above and below them, to a fraction of a pixel
// by linear interpolation, top first.
std::vector<double> crossings(const Image& img, int x, float level, int inset = 0) {
    std::vector<double> out;
    auto at = [&](int y, int c) { return img.rgba[4 * (std::size_t(y) * img.width + x) + c]; };
    for (int y = inset; y + 1 + inset < img.height; ++y) {
        if (at(y - inset, 3) < 0.99f || at(y + 1 + inset, 3) < 0.99f) continue;
        const float g0 = at(y, 0) - level, g1 = at(y + 1, 0) - level;
        if ((g0 < 0) != (g1 < 0)) out.push_back(y + g0 / (g0 - g1));
    }
    return out;
}

// How far, in pixels, the edges between the strips' light (0.87) and dark (0.42) gray leave
// straight lines: per column the crossings of the mid level; the columns that see the same
// number of them, matched in order, each fitted by a line. -1 when fewer than two edges cross
// three quarters of the columns. Crossings within `inset` pixels of the silhouette are left out
// (a hard edge leaves the outer strips' edges in its anti-aliased pixels in some columns).
double strip_edge_wiggle(const Image& img, int inset = 0) {
    std::vector<std::vector<double>> edges(img.width);
    std::map<std::size_t, int> counts;
    float lo = 1, hi = 0;
    for (std::size_t i = 0; i < pixel_count(img); ++i) {
        if (img.rgba[4 * i + 3] < 0.99f) continue;
        lo = std::min(lo, img.rgba[4 * i]);
        hi = std::max(hi, img.rgba[4 * i]);
    }
    for (int x = 0; x < img.width; ++x)
        ++counts[(edges[x] = crossings(img, x, 0.5f * (lo + hi), inset)).size()];
    const std::size_t k = std::max_element(counts.begin(), counts.end(), [](auto& p, auto& q) {
                              return p.second < q.second;
                          })->first;
    if (k < 2 || counts[k] < img.width * 3 / 4) return -1;
    double worst = 0;
    for (std::size_t e = 0; e < k; ++e) {
        double sx = 0, sy = 0, sxx = 0, sxy = 0, m = 0;
        for (int x = 0; x < img.width; ++x) {
            if (edges[x].size() != k) continue;
            sx += x, sy += edges[x][e], sxx += double(x) * x, sxy += x * edges[x][e], ++m;
        }
        const double slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
        const double offset = (sy - slope * sx) / m;
        for (int x = 0; x < img.width; ++x)
            if (edges[x].size() == k)
                worst = std::max(worst, std::abs(edges[x][e] - (offset + slope * x)));
    }
    return worst;
}

// The strips on a straight line of thickness 0.05 tilted 0.15 against x on 128^3, U along the
// view, seen from -y with the given fade and ray step: how far their edges leave straight lines.
double tilted_strip_wiggle(double fade, double step_voxels, int inset) {
    const double t = 0.05;
    const Vec3 a{0, 0.5, 0.425}, b{1, 0.5, 0.575};
    auto s = line_scene(a, b, cross(b - a, {0, 1, 0}), t, 128);
    s->raycaster->set_appearance(make_appearance(Appearance::Strips));
    RaycastView v = base_view();
    v.camera = {{0.5, -1.2, 0.5}, {0.5, 0.5, 0.5}, {0, 0, 1}, 8};
    v.step_voxels = step_voxels;
    v.thickness = t;
    v.fade = fade;
    v.background[3] = 0;
    return strip_edge_wiggle(s->raycaster->render(v), inset);
}

TEST(Raycaster, StripEdgesAreStraightOnATiltedLine) {
    // The strips' edges are the images of straight generators of the cylinder, so straight
    // lines in the frame. Where the trilinear cells under the surface mixed in empty voxels
    // (band = T), U was pulled towards 0 in a pattern that steps at every voxel layer the line
    // crosses. A step far below the voxel: what is measured is the volume's values.
    const double worst = tilted_strip_wiggle(0.025, 0.1, 0);
    ASSERT_GE(worst, 0) << "fewer than two strip edges across most columns";
    // Measured: 0.12 px with the band of render_band(), 0.63 px with band = T.
    EXPECT_LT(worst, 0.25) << "an edge leaves its straight line by " << worst << " px";
}

TEST(Raycaster, HardEdgedStripsAreStraightAtTheDefaultStep) {
    // Fade 0 (the default): the first sample inside a tube is nearly opaque, and where it
    // lands between the surface and a step inside it showed as the ray lattice: saw-teeth on
    // the strips' edges. The surface crossing, found on the filtered d, removes them.
    const double worst = tilted_strip_wiggle(0, 0.5, 3);
    ASSERT_GE(worst, 0) << "fewer than two strip edges across most columns";
    // Measured: 0.06 px with the crossing, 0.59 px taking the sample where it lands.
    EXPECT_LT(worst, 0.25) << "an edge leaves its straight line by " << worst << " px";
}

TEST(Raycaster, ATubeIsAsWideAsItsThickness) {
    // A straight line tilted 0.15 against x on a 128^3 trace volume, T = 1.25 voxels (the
    // default), seen from -y: per column, the summed alpha (the pixels the tube covers) times
    // the pixel's width is the tube's width 2T. Two biases made it narrower: trilinear filtering
    // overestimates the distance to a line, by about h^2 / (12 r) on average over where the line
    // lies in its cells (edge_bias; from 0 on a voxel plane to h^2 / (8 r) half-way between), and
    // a hard edge's ramp lay wholly inside the edge, half a pixel off each side. The line at four
    // depths a quarter voxel apart, widths averaged.
    const int n = 128;
    const double h = 1.0 / (n - 1), t = 1.25 * h;
    const double distance = 1.2, fov = 2.4;
    double sum = 0;
    int columns = 0, height = 0;
    for (double offset : {0.0, 0.25, 0.5, 0.75}) {
        const double y = 63 * h + offset * h;
        const Vec3 a{0, y, 0.425}, b{1, y, 0.575};
        auto s = line_scene(a, b, cross(b - a, {0, 1, 0}), t, n);
        s->raycaster->set_appearance(make_appearance(Appearance::Solid));
        RaycastView v = base_view();
        v.camera = {{0.5, y - distance, 0.5}, {0.5, y, 0.5}, {0, 0, 1}, fov};
        v.thickness = t;
        v.fade = 0;
        v.halo = false;
        v.background[3] = 0;
        const Image img = s->raycaster->render(v);
        height = img.height;
        for (int x = img.width / 4; x < 3 * img.width / 4; ++x, ++columns)
            for (int r = 0; r < img.height; ++r)
                sum += img.rgba[4 * (std::size_t(r) * img.width + x) + 3];
    }
    // The frame's height in world units at the line, and the tube's width across it (a vertical
    // cut through the tilted tube is sqrt(1 + 0.15^2) wider).
    const double pixel = 2 * distance * std::tan(fov / 2 * 3.14159265358979 / 180) / height;
    const double expected = 2 * t * std::sqrt(1 + 0.15 * 0.15) / pixel;
    const double width = sum / columns;
    // Measured: half-way between voxel planes (the worst place) 0.90 of the width before, 0.96
    // after; over the four depths 0.976 after, 1.002 with steps of 0.1 voxel: what is left is
    // the ray's lattice, whose samples step over the thin sliver a grazing ray crosses at the
    // silhouette (the minimum of d along the ray lies between two samples).
    EXPECT_NEAR(width / expected, 0.985, 0.02) << width << " px of " << expected;
}

TEST(Raycaster, NothingOnTheSurfaceStaysFixedWhenTheTextureMoves) {
    // A texture that is a pure cosine along l on a straight tube, seen from afar (the eye's
    // perspective moves l across a column by at most 0.3 degree of phase): frames a quarter
    // period apart give the texture's phase at every pixel, which must be the same down each
    // column. A fixed pattern on the surface (the "wood-grain" of band = T, where l mixed with
    // the empty voxels' 0) shows as phase errors that follow the voxels.
    const double t = 0.05;
    auto s = line_scene({0, 0.5, 0.5}, {1, 0.5, 0.5}, {0, 0, 1}, t, 64);
    AppearanceTexture cosine{{2, 2, 64}, {}};
    for (int k = 0; k < 64; ++k) {
        const double g = 0.5 + 0.4 * std::cos(2 * M_PI * (k + 0.5) / 64);
        for (int i = 0; i < 4; ++i) {
            const auto q = std::uint8_t(std::lround(255 * g));
            cosine.rgba.insert(cosine.rgba.end(), {q, q, q, 255});
        }
    }
    s->raycaster->set_appearance(cosine);
    RaycastView v = base_view();
    v.camera = {{0.5, -3.5, 1.1}, {0.5, 0.5, 0.5}, {0, 0, 1}, 3.5};
    v.thickness = t;
    v.fade = t / 2;
    v.l_repeat = 4;
    v.background[3] = 0;
    const Image a = s->raycaster->render(v);
    v.l_offset = 0.25;
    const Image b = s->raycaster->render(v);
    double worst = 0;  // degrees
    int columns = 0;
    for (int x = 0; x < a.width; ++x) {
        std::vector<double> phase;
        for (int y = 0; y < a.height; ++y) {
            const std::size_t i = 4 * (std::size_t(y) * a.width + x);
            if (a.rgba[i + 3] < 0.99f) continue;
            phase.push_back(std::atan2(a.rgba[i] - 0.5, b.rgba[i] - 0.5) * 180 / M_PI);
        }
        if (phase.size() < 20) continue;
        ++columns;
        const double middle = phase[phase.size() / 2];
        for (double& p : phase) p = std::remainder(p - middle, 360.0);
        const auto [lo, hi] = std::minmax_element(phase.begin(), phase.end());
        worst = std::max(worst, *hi - *lo);
    }
    EXPECT_GE(columns, a.width * 3 / 4);
    // Measured: 0.9 degrees with render_band(), 20 with band = T.
    EXPECT_LT(worst, 3.0) << "the texture's phase varies by " << worst << " degrees in a column";
}

TEST(Raycaster, SameBytesEveryTime) {
    const Image a = scene().raycaster->render(base_view());
    const Image b = scene().raycaster->render(base_view());
    EXPECT_EQ(a.rgba, b.rgba);
    EXPECT_EQ(a.depth, b.depth);
}

TEST(Raycaster, BandsGiveTheBytesOfOneDraw) {
    // Fixed bands of 7 and 50 rows (a partial one at the top) and adaptive ones against one
    // draw, in every kind of mode: the scissor changes no fragment's inputs.
    Raycaster& r = *scene().raycaster;
    for (RenderMode mode : {RenderMode::Trace, RenderMode::CoherenceVolume, RenderMode::Blend}) {
        RaycastView v = base_view();
        v.mode = mode;
        v.lighting = mode != RenderMode::CoherenceVolume;
        r.set_band_rows(-1);
        const Image whole = r.render(v);
        for (int rows : {7, 50, 0}) {
            r.set_band_rows(rows);
            const Image banded = r.render(v);
            EXPECT_EQ(banded.rgba, whole.rgba) << rows << " rows, mode " << int(mode);
            EXPECT_EQ(banded.depth, whole.depth) << rows << " rows, mode " << int(mode);
        }
    }
    r.set_band_rows(0);
}

TEST(Raycaster, AFrameStopsBetweenBandsWhenCancelled) {
    std::atomic<bool> cancel{true};
    StageControl control;
    control.cancel = &cancel;
    try {
        scene().raycaster->render(base_view(), control);
        FAIL() << "not cancelled";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
    }
    // The raycaster is fine afterwards (no scissor left on).
    cancel = false;
    EXPECT_EQ(scene().raycaster->render(base_view(), control).rgba,
              scene().raycaster->render(base_view()).rgba);
}

TEST(Raycaster, LRateIsOneOverTheLineLength) {
    // A straight line along x across a unit box: l = x, so |grad l| = 1 per unit length,
    // whatever the distance from the line, to binary16's rounding of l (2^-11 over a voxel of
    // 1/47: under 3%). Voxels of another line beside it keep their own rate.
    const auto analytic = make_analytic_field("uniform", {{"vx", 1}, {"vy", 0}, {"vz", 0}});
    const VectorField field = analytic->sample_grid({16, 16, 16});
    const std::vector<Streamline> lines = trace_streamlines(field, {{0.5, 0.5, 0.5}}, {}, 0);
    const VoxelGrid grid = VoxelGrid::spanning(field.bounds(), {48, 48, 48});
    TraceVolumeOptions to;
    to.band = 0.06;
    const TraceVolume trace = build_trace_volume(lines, grid, to);
    const std::vector<std::uint16_t> rate = l_rate(trace.rgba16f().data(), grid.dims, grid.spacing);
    int inside = 0;
    for (std::size_t i = 0; i < rate.size(); ++i) {
        if (trace.line[i] < 0) {
            EXPECT_EQ(rate[i], 0);
            continue;
        }
        ++inside;
        EXPECT_NEAR(half_to_float(rate[i]), 1.0 / lines[0].length(), 0.03) << i;
    }
    EXPECT_GT(inside, 1000);
}

// One straight line along x through the middle of the unit box in a 48^3 trace volume, tube
// radius 0.05, seen from -y (x to the right), on a transparent background so that alpha is the
// coverage.
struct StraightTube {
    std::vector<Streamline> lines;
    VoxelGrid grid;
    TraceVolume trace;
    std::vector<std::uint16_t> trace16;
    Raycaster raycaster{*scene().context};
    static constexpr double kRadius = 0.05;
    StraightTube() {
        const auto analytic = make_analytic_field("uniform", {{"vx", 1}, {"vy", 0}, {"vz", 0}});
        const VectorField field = analytic->sample_grid({16, 16, 16});
        lines = trace_streamlines(field, {{0.5, 0.5, 0.5}}, {}, 0);
        grid = VoxelGrid::spanning(field.bounds(), {48, 48, 48});
        // A band past T by two voxel diagonals: samples inside the tube then filter (U, V) from
        // voxels that hold the line only, not from empty ones' (0, 0).
        TraceVolumeOptions to;
        to.band = kRadius + 2 * length(grid.spacing);
        trace = build_trace_volume(lines, grid, to);
        trace16 = trace.rgba16f();
        RaycastVolumes v;
        v.grid = grid;
        v.trace = trace16.data();
        raycaster.set_volumes(v);
    }
    RaycastView view(double distance, double fov_deg) const {
        RaycastView v;
        v.width = 160;
        v.height = 120;
        v.camera.eye = {0.5, 0.5 - distance, 0.5};
        v.camera.target = {0.5, 0.5, 0.5};
        v.camera.fov_deg = fov_deg;
        v.thickness = kRadius;
        v.fade = 0;
        v.l_repeat = 1;
        v.background[3] = 0;
        return v;
    }
};

double alpha_at(const Image& img, int x, int y) {
    return img.rgba[4 * (std::size_t(y) * img.width + x) + 3];
}

TEST(Raycaster, TheSurfaceSearchIsCompiledInOnlyWhereTheFadeIsThinnerThanAStep) {
    const VoxelGrid grid = VoxelGrid::spanning({{0, 0, 0}, {1, 1, 1}}, {101, 101, 101});
    RaycastView v;  // step 0.5 voxel: 0.005
    v.fade = 0.004;
    EXPECT_TRUE(shader_variant(v, false, grid, 0).sharp);
    EXPECT_EQ(shader_variant_name(shader_variant(v, false, grid, 0)), "trace sharp");
    v.fade = 0.005;
    EXPECT_FALSE(shader_variant(v, false, grid, 0).sharp);
    v.fade = 0;
    v.step_voxels = 0.25;
    EXPECT_TRUE(shader_variant(v, false, grid, 0.01).sharp);  // the same in any unit
    v.lighting = true;
    v.mode = RenderMode::Blend;
    EXPECT_EQ(shader_variant_name(shader_variant(v, true, grid, 0)), "blend lit sharp");
    v.mode = RenderMode::CoherenceVolume;  // draws no tube: no search, no lighting
    EXPECT_EQ(shader_variant_name(shader_variant(v, true, grid, 0)), "coherence_volume");
}

TEST(Raycaster, LeavingOutTheSurfaceSearchWhereTheFadeIsAStepOrWiderChangesNoByte) {
    // The scene's fade (0.012) is wider than its step (0.0106): render() leaves the search out;
    // drawn with it in, every byte is the same, lit or not, blended, and carved.
    Raycaster& r = *scene().raycaster;
    ASSERT_FALSE(shader_variant(base_view(), false, scene().grid, 0).sharp);
    auto expect_same = [](Raycaster& raycaster, const RaycastView& v, const std::string& what) {
        raycaster.set_surface_search(true);
        const Image with = raycaster.render(v);
        raycaster.set_surface_search(std::nullopt);
        const Image without = raycaster.render(v);
        EXPECT_EQ(with.rgba, without.rgba) << what;
        EXPECT_EQ(with.depth, without.depth) << what;
        EXPECT_GT(*std::max_element(without.rgba.begin(), without.rgba.end()), 0.0f) << what;
    };
    for (RenderMode mode : {RenderMode::Trace, RenderMode::Blend}) {
        for (bool lit : {false, true}) {
            RaycastView v = base_view();
            v.mode = mode;
            v.lighting = lit;
            expect_same(r, v, "mode " + std::to_string(int(mode)) + (lit ? " lit" : ""));
        }
    }
    StraightTube tube;
    tube.raycaster.set_appearance(make_appearance(Appearance::Arrows));
    RaycastView v = tube.view(1.2, 40);
    v.fade = 0.8 * StraightTube::kRadius;  // its step is 0.5 / 47
    v.lighting = false;
    expect_same(tube.raycaster, v, "arrows");
}

TEST(Raycaster, StartingAndEndingEachRaysSearchAtTheDrawableHullChangesNoByte) {
    auto expect_same = [](Raycaster& raycaster, const RaycastView& v, const std::string& what,
                          bool spans) {
        raycaster.set_ray_spans(false);
        const Image whole = raycaster.render(v);
        EXPECT_FALSE(raycaster.last_frame_had_spans()) << what;
        raycaster.set_ray_spans(true);
        const Image spanned = raycaster.render(v);
        EXPECT_EQ(raycaster.last_frame_had_spans(), spans) << what;
        EXPECT_EQ(whole.rgba, spanned.rgba) << what;
        EXPECT_EQ(whole.depth, spanned.depth) << what;
        EXPECT_GT(*std::max_element(whole.rgba.begin(), whole.rgba.end()), 0.0f) << what;
    };
    Raycaster& r = *scene().raycaster;
    // Spans drawn at the frame's size (the default below a megapixel), at half and a third
    // of it (each texel's ray then stands for 2 x 2 or 3 x 3 of the frame's).
    for (int scale : {1, 2, 3}) {
        r.set_span_scale(scale);
        for (bool lit : {false, true}) {
            for (double fade : {kFade, 0.0}) {
                RaycastView v = base_view();
                v.lighting = lit;
                v.fade = fade;
                expect_same(r, v,
                            std::string(lit ? "lit" : "unlit") + " fade " + std::to_string(fade) +
                                " scale " + std::to_string(scale),
                            true);
            }
        }
        RaycastView v = base_view();
        v.width = 161;  // not a multiple of the scale
        v.height = 97;
        expect_same(r, v, "161 x 97, scale " + std::to_string(scale), true);
    }
    r.set_span_scale(0);
    EXPECT_GT(r.hull_faces(), 0);
    RaycastView v = base_view();
    v.halo = true;
    v.thickness = 2 * kThickness;
    expect_same(r, v, "halo, thicker", true);
    v = base_view();
    v.clip_planes = {{{0, 1, 0}, -0.5}};
    v.depth_cue = 0.4;
    expect_same(r, v, "clipped", true);
    // Eyes inside the box: in empty space (spans drawn, no face behind the eye is needed) and
    // on a line (inside the hull: no spans).
    v = base_view();
    v.camera.eye = {0.05, 0.05, 0.95};
    v.camera.fov_deg = 80;
    expect_same(r, v, "eye in the box", true);
    v.camera.eye = scene().lines[1].points[scene().lines[1].points.size() / 2].position;
    expect_same(r, v, "eye on a line", false);
    // Views that draw no trace have no spans.
    v = base_view();
    v.mode = RenderMode::Blend;
    expect_same(r, v, "blend", false);
    // Carved: which samples are found decides where surfaces lie between them.
    StraightTube tube;
    tube.raycaster.set_appearance(make_appearance(Appearance::Arrows));
    for (double fade : {0.0, 0.8 * StraightTube::kRadius}) {
        v = tube.view(1.2, 40);
        v.fade = fade;
        v.lighting = false;
        expect_same(tube.raycaster, v, "arrows fade " + std::to_string(fade), true);
    }
    // An empty view: the hull is off screen, every ray's span is empty.
    v = tube.view(1.2, 40);
    v.camera.target = {0.5, 0.5, 5.0};
    tube.raycaster.set_ray_spans(true);
    const Image none = tube.raycaster.render(v);
    EXPECT_TRUE(tube.raycaster.last_frame_had_spans());
    EXPECT_EQ(*std::max_element(none.rgba.begin(), none.rgba.end()), 0.0f);
}

TEST(Raycaster, ArrowsPointDownstream) {
    // Paper Fig. 4a: seen from the side, each arrow's width shrinks downstream (+x, to the
    // right) over its head, then jumps back up at the next one's base. Per column, the width is
    // the drawn (alpha > 0.5) height; along the tube the columns where it shrinks must far
    // outnumber those where it grows, and the heads must be much wider than the shafts.
    StraightTube tube;
    tube.raycaster.set_appearance(make_appearance(Appearance::Arrows));
    const Image img = tube.raycaster.render(tube.view(1.2, 40));
    std::vector<int> width;
    for (int x = 0; x < img.width; ++x) {
        int w = 0;
        for (int y = 0; y < img.height; ++y) w += alpha_at(img, x, y) > 0.5;
        width.push_back(w);
    }
    // The columns of the middle four arrows (the tube spans about 0.86 of the frame, eight
    // arrows of about 17 columns): a head narrows over about 9 columns, the width grows twice
    // per arrow (tip to shaft, shaft to the next head).
    const int lo = img.width / 4, hi = 3 * img.width / 4;
    int shrinks = 0, grows = 0, widest = 0;
    std::string profile;
    for (int x = lo; x < hi; ++x) {
        shrinks += width[x + 1] < width[x];
        grows += width[x + 1] > width[x];
        widest = std::max(widest, width[x]);
        profile += std::to_string(width[x]) + " ";
    }
    std::vector<int> sorted(width.begin() + lo, width.begin() + hi);
    std::sort(sorted.begin(), sorted.end());
    const int shaft = sorted[sorted.size() / 2];
    EXPECT_GE(shrinks, 16) << profile;
    EXPECT_GE(shrinks, 2 * grows) << "shrinks " << shrinks << ", grows " << grows << ": "
                                  << profile;
    EXPECT_GE(widest, 2.5 * shaft) << profile;
    EXPECT_GT(shaft, 0) << profile;  // the shafts join the arrows into a line
}

TEST(Raycaster, ArrowsOfOverlappingLinesLeaveNoSheetAtTheirSeam) {
    // Two parallel lines 0.06 apart with tubes of radius 0.05: their tubes overlap and the plane
    // between them is a seam where the nearest line changes, l from 0 to 1 on the one and from
    // 0 on the other from x = 0.3 on. Filtering across the seam blended the two l (and U, V)
    // into every phase of the arrows in a thin sheet along it: seen from the side, a band
    // drawn along the seam where both lines' shafts leave it clear. Carved views filter only
    // the nearest corner's line beside a seam.
    const auto analytic = make_analytic_field("uniform", {{"vx", 1}, {"vy", 0}, {"vz", 0}});
    const VectorField field = analytic->sample_grid({16, 16, 16});
    IntegrationOptions both, forward;
    forward.direction = Direction::Forward;
    std::vector<Streamline> lines = trace_streamlines(field, {{0.5, 0.5, 0.47}}, both, 0);
    lines.push_back(trace_streamlines(field, {{0.3, 0.5, 0.53}}, forward, 0)[0]);
    const VoxelGrid grid = VoxelGrid::spanning(field.bounds(), {48, 48, 48});
    TraceVolumeOptions to;
    to.band = 0.05 + 2 * length(grid.spacing);
    const TraceVolume trace = build_trace_volume(lines, grid, to);
    const std::vector<std::uint16_t> trace16 = trace.rgba16f();
    Raycaster raycaster(*scene().context);
    RaycastVolumes volumes;
    volumes.grid = grid;
    volumes.trace = trace16.data();
    volumes.band = trace.band;
    raycaster.set_volumes(volumes);
    raycaster.set_appearance(make_appearance(Appearance::Arrows));
    RaycastView v;
    v.width = 320;
    v.height = 160;
    v.camera.eye = {0.65, -0.3, 0.5};
    v.camera.target = {0.65, 0.5, 0.5};
    v.camera.fov_deg = 16;  // 0.22 of the box across 160 rows: 0.0014 a row
    v.thickness = 0.05;
    v.fade = 0;
    v.l_repeat = 1;
    v.background[3] = 0;
    const Image img = raycaster.render(v);
    // Rows within 0.004 of the seam (z = 0.5), the middle 80% of the columns: drawn there only
    // by the cones wide enough to reach the seam (a fifth of each arrow, on each line, and their
    // sides in projection: 55%); a sheet fills the shafts' stretches too (93%).
    int drawn = 0, total = 0;
    for (int y = img.height / 2 - 3; y < img.height / 2 + 3; ++y)
        for (int x = img.width / 10; x < 9 * img.width / 10; ++x, ++total)
            drawn += alpha_at(img, x, y) > 0.5;
    EXPECT_LT(drawn, 0.7 * total) << drawn << " of " << total;
}

// The spread (standard deviation) of luminance over the pixels the tube covers fully.
double coverage_spread(const Image& img) {
    double sum = 0, sum2 = 0;
    int n = 0;
    for (std::size_t i = 0; i < std::size_t(img.width) * img.height; ++i) {
        if (img.rgba[4 * i + 3] < 0.99) continue;
        const double y = (img.rgba[4 * i] + img.rgba[4 * i + 1] + img.rgba[4 * i + 2]) / 3;
        sum += y, sum2 += y * y, ++n;
    }
    EXPECT_GT(n, 200);
    return n ? std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n))) : 0;
}

TEST(Raycaster, BandsFinerThanAPixelFilterToGray) {
    // 8 x 60 black and white bands along a tube of length 1, seen from 1.2 away at 120 rows of
    // 40 degrees: about 3.5 bands a pixel. Sampled at level 0 they alias into salt-and-pepper
    // noise (a spread near 0.4, as good as random black and white); the footprint's mip level
    // averages them to the mean gray. Bands a pixel wide stay: the same tube with 8 bands.
    StraightTube tube;
    tube.raycaster.set_appearance(make_appearance(Appearance::Bands));
    RaycastView v = tube.view(1.2, 40);
    v.l_repeat = 60;
    EXPECT_LT(coverage_spread(tube.raycaster.render(v)), 0.08);
    v.l_repeat = 1;
    EXPECT_GT(coverage_spread(tube.raycaster.render(v)), 0.3);
}

TEST(Raycaster, FadeZeroIsASharpEdgeAntiAliasedAtThePixelScale) {
    // Fade 0 renders (it is a valid spec) and its edge is anti-aliased: the rows between the
    // tube's inside (alpha 1) and the background (0) take values in between, about one row per
    // column on each side, whatever the distance (a fade in world units would be 20 rows wide
    // close up and nothing far away).
    StraightTube tube;
    tube.raycaster.set_appearance(make_appearance(Appearance::Solid));
    for (double fov : {40.0, 8.0}) {
        const Image img = tube.raycaster.render(tube.view(1.2, fov));
        int partial = 0, edge_columns = 0;
        for (int x = 0; x < img.width; ++x) {
            int full = 0, part = 0;
            for (int y = 0; y < img.height; ++y) {
                const double a = alpha_at(img, x, y);
                full += a > 0.98;
                part += a > 0.02 && a <= 0.98;
            }
            if (full > 0) ++edge_columns, partial += part;
        }
        ASSERT_GT(edge_columns, 100) << fov;
        // Jagged: ~0 in-between rows per column; a soft world-scale fade: many.
        EXPECT_GE(partial, 1.5 * edge_columns) << fov;
        EXPECT_LE(partial, 6.0 * edge_columns) << fov;
    }
}

// Pixels darker by more than `by` than each of their four neighbours, all of them opaque: on
// strips (soft stripes many pixels wide here) a lone dark pixel is a defect, not the texture.
int isolated_dark_pixels(const Image& img, float by) {
    auto at = [&](int x, int y, int c) {
        return img.rgba[4 * (std::size_t(y) * img.width + x) + c];
    };
    int n = 0;
    for (int y = 1; y + 1 < img.height; ++y) {
        for (int x = 1; x + 1 < img.width; ++x) {
            const int nx[4] = {x + 1, x - 1, x, x}, ny[4] = {y, y, y + 1, y - 1};
            bool opaque = at(x, y, 3) >= 0.99f, darker = true;
            for (int k = 0; k < 4 && opaque && darker; ++k) {
                opaque = at(nx[k], ny[k], 3) >= 0.99f;
                darker = at(nx[k], ny[k], 0) - at(x, y, 0) > by;
            }
            n += opaque && darker;
        }
    }
    return n;
}

TEST(Raycaster, HardEdgesLeaveNoIsolatedDarkPixels) {
    // Fade 0 with halos (the default spec's look) on a straight tilted line with strips. The
    // first sample inside a tube moves to the surface crossing unless the sample before it drew;
    // that one was judged by its own footprint, the crossing test by the wider footprint one
    // step further. Where it fell between the two, it drew nothing and the next sample did not
    // move: a sample up to a step inside showed its U, V, a lone pixel of the dark stripe in a
    // light one (1-in-10^4 pixels in a 1280x960 close-up of the tornado).
    const double t = 0.05;
    const Vec3 a{0, 0.5, 0.425}, b{1, 0.5, 0.575};
    struct Case {
        int n;
        double distance, fov;
    };
    // Measured before the fix: 34 and 13.
    for (const Case c : {Case{48, 0.4, 40}, Case{64, 0.7, 20}}) {
        auto s = line_scene(a, b, {0.3, 0.2, 1}, t, c.n);
        s->raycaster->set_appearance(make_appearance(Appearance::Strips));
        RaycastView v = base_view();
        v.width = 640;
        v.height = 480;
        v.camera = {{0.45, 0.5 - c.distance, 0.55}, {0.5, 0.5, 0.5}, {0, 0, 1}, c.fov};
        v.thickness = t;
        v.fade = 0;
        v.halo = true;
        v.background[3] = 0;
        EXPECT_EQ(isolated_dark_pixels(s->raycaster->render(v), 0.2f), 0) << c.n << "^3";
    }
}

TEST(Raycaster, SeamFlagsAreLeftOutUnlessACarvedAppearanceDrawsWithThem) {
    // Volumes set without seam flags (no carved view: a pass over the volume saved) draw
    // strips as before and refuse arrows, which would blend lines at seams without them.
    StraightTube tube;
    RaycastVolumes v;
    v.grid = tube.grid;
    v.trace = tube.trace16.data();
    v.band = tube.trace.band;
    v.seams = false;
    tube.raycaster.set_volumes(v);
    tube.raycaster.set_appearance(make_appearance(Appearance::Strips));
    const Image strips = tube.raycaster.render(tube.view(1.2, 40));
    tube.raycaster.set_appearance(make_appearance(Appearance::Arrows));
    EXPECT_THROW(tube.raycaster.render(tube.view(1.2, 40)), Error);
    v.seams = true;
    tube.raycaster.set_volumes(v);
    tube.raycaster.set_appearance(make_appearance(Appearance::Strips));
    EXPECT_EQ(tube.raycaster.render(tube.view(1.2, 40)).rgba, strips.rgba);
}

TEST(Raycaster, RefusesViewsItCannotDraw) {
    Raycaster bare(*scene().context);
    EXPECT_THROW(bare.render(base_view()), Error);  // no trace volume
    RaycastView v = base_view();
    v.width = 0;
    EXPECT_THROW(scene().raycaster->render(v), Error);
    v = base_view();
    v.clip_planes.resize(9);
    EXPECT_THROW(scene().raycaster->render(v), Error);
    // A texture whose bytes do not fill its dims is refused, never read past its end.
    AppearanceTexture short_texture = make_appearance(Appearance::Strips);
    short_texture.rgba.resize(short_texture.rgba.size() / 2);
    EXPECT_THROW(bare.set_appearance(short_texture), Error);
    MippedAppearance short_levels;
    short_levels.texture = short_texture;
    EXPECT_THROW(bare.set_appearance(short_levels), Error);
}

}  // namespace
}  // namespace tracevol
