// Raycaster: renders trace and coherence volumes (paper §4) with shaders/raycast.frag into an
// offscreen float framebuffer and reads the frame back as a tracevol::Image (straight alpha,
// first-hit depth). Volumes are uploaded once and rendered from any number of views; a frame
// is drawn in bands of rows, so that a cancel is seen within one band's time. Depends on
// gl_context.h, shaders/embedded_shaders.h, core/image, core/appearance and
// core/util/stage_control.h.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/appearance/appearance_texture.h"
#include "core/coherence/voxel_grid.h"
#include "core/image/image.h"
#include "core/math/camera.h"
#include "core/render/framebuffer.h"
#include "core/render/gl_context.h"
#include "core/render/shader_program.h"
#include "core/trace/drawable_hull.h"
#include "core/trace/empty_space.h"
#include "core/util/stage_control.h"

namespace tracevol {

enum class RenderMode { Trace, CoherenceSlice, CoherenceVolume, Blend };

// What the views draw from; every pointer addresses grid.count() voxels (x fastest) and must
// stay valid during set_volumes(). Only what a mode needs has to be given.
struct RaycastVolumes {
    VoxelGrid grid;
    const std::uint16_t* trace = nullptr;  // binary16 RGBA (d, l, U, V): Trace and Blend
    // Optional: where trace views may jump over empty space (the image stays the same bit
    // for bit, only faster).
    const EmptySpaceVolume* empty_space = nullptr;
    // The trace volume's band (TraceVolume::band), 0 if unknown. When it reaches T + 0.55 of a
    // voxel diagonal, the empty-space grid's margin for filtering is cut to that 0.55
    // (EmptySpaceVolume::radius assumes any band >= T and keeps a whole diagonal).
    float band = 0;
    const float* normals = nullptr;             // 3 floats, the gradient of d (eq. 6): lighting
    // Called once GL holds the normals, before the other volumes are staged and copied (the
    // upload's peak), so that their owner can free its copy; may be empty.
    std::function<void()> normals_uploaded;
    const float* coherence = nullptr;           // c in [-1, 1]: the coherence modes
    const float* coherence_distance = nullptr;  // d of the nearest line, for B = Scale(d)
    // 0: trace's d, U, V, `band`, the empty-space radius and coherence_distance are in world
    // units and GL works in world coordinates. > 0: trace's d, U, V and `band` are in units
    // of `unit` (the others are still world and are scaled on upload), and every position,
    // length and the camera go to GL in the frame q = (p - grid.origin) / unit, so that
    // float32 and binary16 lose nothing to the field's origin or scale (docs/accuracy.md).
    double unit = 0;
    // The seam flags (line_seams) that carved appearances (appearance_carved) draw with: a
    // pass over the volume and 1 byte a voxel, left out where no view draws one. A carved
    // appearance over volumes set without them is refused by render().
    bool seams = true;
    // For the rate at which l changes per voxel (the appearance's footprint along the line),
    // estimated from `trace` on upload; 0 = all hardware threads. The bytes do not depend on it.
    int threads = 0;
};

// |grad l| per unit length of `spacing` (the voxel spacing) at every voxel of a binary16
// (d, l, U, V) volume, as binary16: per axis the smaller one-sided difference to a neighbour
// that holds a line (not the empty (l, U, V) = 0), so that a voxel beside another line's
// voxels keeps its own line's rate; 0 along an axis with no such neighbour.
std::vector<std::uint16_t> l_rate(const std::uint16_t* trace, const Dims& dims, const Vec3& spacing,
                                  int threads = 0);

// 255 at every voxel of such a volume beside a seam, 0 elsewhere: a voxel whose l differs from a
// neighbour's (of 26, holding a line) by more than three times its own line's change over the
// step (l_rate `rate`): the neighbour carries another line, or another pass of the same one.
// Filtering across a seam blends two lines' l (the carved raycaster variant then sweeps through
// every phase of the appearance in a thin sheet): there it filters only the corners of the
// nearest one's line.
std::vector<std::uint8_t> line_seams(const std::uint16_t* trace, const std::uint16_t* rate,
                                     const Dims& dims, const Vec3& spacing, int threads = 0);

// Whether the appearance has alpha both above and below 1/2: shapes carved out of the tube
// (arrows), whose surfaces the carved shader variant finds and lights (raycast.frag).
bool appearance_carved(const AppearanceTexture& texture);

struct ClipPlane {
    Vec3 normal{0, 0, 1};
    double offset = 0;  // keeps points with dot(normal, p) + offset >= 0
};

struct RaycastView {
    int width = 640, height = 480;
    Camera camera;
    RenderMode mode = RenderMode::Trace;
    double step_voxels = 0.5;  // ray step in voxels of the smallest spacing
    bool skip_empty =
        true;  // trace mode: jump over empty space (needs RaycastVolumes::empty_space)
    // Trace: thickness T and fade t in world units (eq. 5); halo darkens the colour by alpha.
    double thickness = 0.01, fade = 0.005;
    bool halo = false;
    double l_offset = 0;  // animation: added to l, the appearance texture repeats along l
    double l_repeat = 4;  // appearance texture repeats along a whole line
    bool lighting = false;
    Vec3 light_dir{-0.4, -0.6, 0.7};                                         // towards the light
    double ambient = 0.35, diffuse = 0.65, specular = 0.35, shininess = 24;  // eq. (7)
    std::vector<ClipPlane> clip_planes;                                      // at most 8
    double depth_cue = 0;                 // fraction of brightness lost across the box
    double background[4] = {1, 1, 1, 1};  // straight alpha
    // Coherence views.
    int slice_axis = 2;
    double slice_position = 0.5;  // world coordinate along slice_axis
    double coherence_k = 0.2;     // alpha = k (1 - c) / 2; 0.8 made well-represented regions a fog
    double distance_scale = 0.1;  // B = clamp(d / scale, 0, 1)
};

// The shader variant a view draws with: one program per set of raycast.frag's defines, code for
// nothing the view does not use (CPU drivers run both sides of every branch).
struct ShaderVariant {
    RenderMode mode = RenderMode::Trace;
    bool lighting = false;  // trace and blend views
    bool carved = false;    // trace views of a carved appearance (appearance_carved)
    // Trace and blend views whose fade is thinner than a ray step: the surface search of hard
    // edges (at_surface in raycast.frag), which never moves a sample where the fade is wider.
    bool sharp = false;
    bool operator==(const ShaderVariant&) const = default;
};

// The variant that view v draws with over volumes on `grid` set with RaycastVolumes::unit
// `unit` (0: world units), an appearance that is carved or not: what render() picks, so that a
// job can compile it before its volumes exist.
ShaderVariant shader_variant(const RaycastView& v, bool carved, const VoxelGrid& grid, double unit);

// E.g. "trace lit carved", "trace sharp", "coherence_slice": what a report names each compile by.
std::string shader_variant_name(const ShaderVariant& variant);

class Raycaster {
public:
    // Makes `context` current on this thread; compiles nothing: render() compiles the program
    // a view needs on first use, or compile() ahead of it.
    explicit Raycaster(GlContext& context);
    ~Raycaster();
    Raycaster(const Raycaster&) = delete;
    Raycaster& operator=(const Raycaster&) = delete;

    // Compiles (once) the program of a variant (shader_variant); throws Error with the
    // compiler's log. A job that knows its views compiles only their variants, and says how
    // long each took.
    // A trace variant compiles the spans pass's program too (set_ray_spans).
    void compile(const ShaderVariant& variant);
    // Whether that variant's program is compiled already.
    bool compiled(const ShaderVariant& variant) const;

    void set_volumes(const RaycastVolumes& volumes);
    void set_appearance(const AppearanceTexture& texture);
    // The same with its mip levels made already (appearance_mip_levels' of the texture).
    void set_appearance(const MippedAppearance& appearance);
    // Throws Error(InvalidArgument) when the view needs a volume that was not given, and
    // Error(Cancelled, "frame") when control's flag is set between two bands. The bands, each
    // drawn and finished on its own, give the bytes of one draw.
    Image render(const RaycastView& view, const StageControl& control = {});
    // Rows per band: 0 (the default) sizes each band from the last one's time to take about
    // kBandSeconds, so that a cancel waits about that long however costly a pixel is; n > 0
    // fixes n rows; -1 draws the frame at once. For the test that bands change nothing.
    void set_band_rows(int rows) { band_rows_ = rows; }
    static constexpr double kBandSeconds = 0.1;
    // Draws trace and blend views with the surface search in (true) or out (false) whatever
    // shader_variant says; nullopt (the default) follows it. For the test that leaving it out
    // where the fade is a step or wider changes no byte.
    void set_surface_search(std::optional<bool> in) { surface_search_ = in; }
    // Trace views start and end each ray's search where it meets the drawable hull
    // (core/trace/drawable_hull.h), rasterised in a pass of its own before the frame (the
    // default); false searches the whole box. For the test that the spans change no byte.
    void set_ray_spans(bool on) { ray_spans_ = on; }
    // Frame pixels per spans texel along each axis: 0 (the default) takes 2 from a megapixel
    // up, else 1. For the test that either changes no byte.
    void set_span_scale(int scale) { span_scale_ = scale; }
    // Whether the last render() drew its spans pass, and the faces of the hull it drew.
    bool last_frame_had_spans() const { return last_spans_; }
    int hull_faces() const { return hull_vertices_ / 6; }

private:
    ShaderProgram& program(const ShaderVariant& variant);
    // The texel formats the volumes and the appearance go to GL in.
    enum class Texels { R8, R16F, RGBA16F, R32F, RG32F, RGB32F, RGBA8 };
    // One level of a 3D texture, filtered linearly (or nearest), clamped (or repeated along r).
    void upload(unsigned& texture, Texels format, const void* data, const Dims& dims,
                bool linear = true, bool wrap_r = false);
    // set_appearance's work; `levels` null: made here from t (after t's size is checked).
    void upload_appearance(const AppearanceTexture& t,
                           const std::vector<AppearanceTexture>* levels);
    // The spans pass: draws the hull of what may be drawn (edge, fade, reach_max and
    // pixel_angle: the view's u_edge, u_fade, u_reach_max and u_pixel_angle, lengths in frame
    // units) into spans_ for view v through `camera`
    // (frame) and leaves spans_ bound; false (nothing drawn) where the eye is inside the hull
    // or the hull is too large. Sets last_span_scale_.
    bool draw_ray_spans(const RaycastView& v, const Camera& camera, const Box& box, double edge,
                        double fade, double reach_max, double pixel_angle);
    // shaders/ray_interval.*, compiled on first use.
    ShaderProgram& spans_program();

    GlContext& context_;
    const GlFunctions& gl_;
    // One program per variant, compiled on first use (shaders/raycast.frag).
    std::deque<std::pair<ShaderVariant, ShaderProgram>> programs_;  // stable references
    unsigned vao_ = 0;
    unsigned trace_tex_ = 0, normals_tex_ = 0, coherence_tex_ = 0, appearance_tex_ = 0;
    unsigned distance_tex_ = 0;  // the trace volume's d alone, widened to R32F: +4 bytes/voxel
    unsigned l_rate_tex_ = 0;    // l_rate() as R16F: +2 bytes/voxel
    unsigned seam_tex_ = 0;      // line_seams() as R8: +1 byte/voxel
    Dims appearance_dims_;
    int appearance_levels_ = 1;
    // The appearance has alpha both above and below 1/2: shapes carved out of the tube (arrows),
    // whose surfaces the carved shader variant finds and lights (raycast.frag).
    bool appearance_carved_ = false;
    bool has_seams_ = false;  // set_volumes uploaded line_seams
    unsigned skip_tex_ = 0;   // EmptySpaceVolume::radius (R32F)
    VoxelGrid skip_grid_;
    // The trace volume's d in blocks, for the drawable hull of each view's threshold.
    DistanceBlocks blocks_;
    bool ray_spans_ = true;
    std::optional<ShaderProgram> spans_program_;  // shaders/ray_interval.*
    std::optional<Framebuffer> spans_;  // RGBA32F: red the nearest face, alpha the farthest
    unsigned hull_vao_ = 0, hull_buffer_ = 0;
    int hull_vertices_ = 0;
    double hull_threshold_ = -1;  // the threshold and growth the buffer's hull has; < 0 none
    double hull_grow_ = -1;
    bool hull_too_large_ = false;
    bool last_spans_ = false;
    int span_scale_ = 0;
    int last_span_scale_ = 1;  // what the last spans pass drew at
    float band_ = 0;
    int band_rows_ = 0;
    std::optional<bool> surface_search_;
    std::optional<Framebuffer> target_;  // float colour + first-hit depth, resized on demand
    VoxelGrid grid_;
    double unit_ = 1;  // the frame GL works in: q = (p - origin_) / unit_
    Vec3 origin_{0, 0, 0};
    bool has_trace_ = false, has_normals_ = false, has_coherence_ = false, has_appearance_ = false;
};

}  // namespace tracevol
