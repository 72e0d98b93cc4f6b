// Golden images of every raycaster mode and feature (paper §4), rendered on llvmpipe at
// 160 x 120 and compared with core/image's metric (a pixel is bad above 2/255 on any
// premultiplied channel; at most 0.1% bad pixels). TRACEVOL_UPDATE_GOLDEN=1 rewrites them;
// a failure leaves <name>_rendered.png and <name>_diff.png in the build tree's golden_out/.
#include "core/render/raycaster.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <memory>

#include "core/coherence/coherence_volume.h"
#include "core/coherence/nearest_line_field.h"
#include "core/field/builtin/analytic_field.h"
#include "core/image/image_compare.h"
#include "core/streamline/tracer.h"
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
    to.band = kThickness;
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

TEST(Raycaster, EmptySpaceSkippingWithAWideBandLeavesTheImageUnchanged) {
    // A band of 2T lets the raycaster use the tighter filtering margin (RaycastVolumes::band).
    Scene& s = scene();
    TraceVolumeOptions to;
    to.band = 2 * kThickness;
    const TraceVolume wide = build_trace_volume(s.lines, s.grid, to);
    const std::vector<std::uint16_t> wide16 = wide.rgba16f();
    const std::vector<float> gradient = distance_gradient(wide);
    Raycaster raycaster(*s.context);
    RaycastVolumes v;
    v.grid = s.grid;
    v.trace = wide16.data();
    v.empty_space = &s.empty;
    v.band = wide.band;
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

TEST(Raycaster, RefusesViewsItCannotDraw) {
    Raycaster bare(*scene().context);
    EXPECT_THROW(bare.render(base_view()), Error);  // no trace volume
    RaycastView v = base_view();
    v.width = 0;
    EXPECT_THROW(scene().raycaster->render(v), Error);
    v = base_view();
    v.clip_planes.resize(9);
    EXPECT_THROW(scene().raycaster->render(v), Error);
}

}  // namespace
}  // namespace tracevol
