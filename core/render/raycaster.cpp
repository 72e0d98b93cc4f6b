#include "core/render/raycaster.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "core/trace/half_float.h"
#include "core/trace/trace_volume.h"
#include "core/util/error.h"
#include "core/util/large_array.h"
#include "core/util/parallel.h"
#include "shaders/embedded_shaders.h"

namespace tracevol {

namespace {

// Voxels per drawable-hull block along each axis (core/trace/drawable_hull.h): blocks of 2 or 3
// hold the hull closer to the tubes but have more faces to draw, 8 fewer faces but more space
// inside; 4 drew fastest (docs/performance.md, "Each ray's span").
constexpr int kHullBlock = 4;

std::string_view embedded(const char* name) {
    const std::string_view source = shader_source(name);
    if (source.empty())
        throw Error(ErrorKind::Internal, name, "shader is not embedded in this binary");
    return source;
}

// Whether voxel i of a binary16 (d, l, U, V) volume holds a line (empty ones hold l = U = V = 0).
bool holds_line(const std::uint16_t* trace, std::size_t i) {
    return trace[4 * i + 1] != 0 || trace[4 * i + 2] != 0 || trace[4 * i + 3] != 0;
}

// f(i, j, k, v) at every voxel that holds a line, z slabs in parallel; v the voxel's index.
template <typename F>
void for_each_line_voxel(const std::uint16_t* trace, const Dims& dims, int threads, F&& f) {
    parallel_for(std::size_t(dims.z), threads, [&](std::size_t z0, std::size_t z1) {
        for (std::size_t k = z0; k < z1; ++k)
            for (int j = 0; j < dims.y; ++j)
                for (int i = 0; i < dims.x; ++i) {
                    const std::size_t v = (k * dims.y + j) * dims.x + i;
                    if (holds_line(trace, v)) f(i, j, int(k), v);
                }
    });
}

}  // namespace

std::vector<std::uint16_t> l_rate(const std::uint16_t* trace, const Dims& dims, const Vec3& spacing,
                                  int threads) {
    std::vector<std::uint16_t> rate;
    assign_large(rate, dims.count(), std::uint16_t(0));
    const std::size_t stride[3] = {1, std::size_t(dims.x), std::size_t(dims.x) * dims.y};
    const int n[3] = {dims.x, dims.y, dims.z};
    const double h[3] = {spacing.x, spacing.y, spacing.z};
    for_each_line_voxel(trace, dims, threads, [&](int i, int j, int k, std::size_t v) {
        const int at[3] = {i, j, k};
        const double l = half_to_float(trace[4 * v + 1]);
        double sum = 0;
        for (int a = 0; a < 3; ++a) {
            double best = -1;
            for (int side : {-1, 1}) {
                if (at[a] + side < 0 || at[a] + side >= n[a]) continue;
                const std::size_t w = side < 0 ? v - stride[a] : v + stride[a];
                if (!holds_line(trace, w)) continue;
                const double g = std::abs(half_to_float(trace[4 * w + 1]) - l) / h[a];
                if (best < 0 || g < best) best = g;
            }
            if (best > 0) sum += best * best;
        }
        rate[v] = float_to_half(float(std::sqrt(sum)));
    });
    return rate;
}

std::vector<std::uint8_t> line_seams(const std::uint16_t* trace, const std::uint16_t* rate,
                                     const Dims& dims, const Vec3& spacing, int threads) {
    std::vector<std::uint8_t> seam;
    assign_large(seam, dims.count(), std::uint8_t(0));
    const std::ptrdiff_t sy = dims.x, sz = std::ptrdiff_t(dims.x) * dims.y;
    for_each_line_voxel(trace, dims, threads, [&](int i, int j, int k, std::size_t v) {
        const double l = half_to_float(trace[4 * v + 1]);
        const double r = half_to_float(rate[v]);
        bool found = false;
        for (int c = 0; c < 27 && !found; ++c) {
            const int di = c % 3 - 1, dj = c / 3 % 3 - 1, dk = c / 9 - 1;
            if (c == 13 || i + di < 0 || i + di >= dims.x || j + dj < 0 || j + dj >= dims.y ||
                k + dk < 0 || k + dk >= dims.z)
                continue;
            const std::size_t w = v + di + dj * sy + dk * sz;
            if (!holds_line(trace, w)) continue;
            const double step = length(Vec3{di * spacing.x, dj * spacing.y, dk * spacing.z});
            // Three times the line's own change over the step, plus binary16's rounding of l
            // near 1 (2^-11) twice over.
            found = std::abs(half_to_float(trace[4 * w + 1]) - l) > 3 * r * step + 1.0 / 1024;
        }
        seam[v] = found ? 255 : 0;
    });
    return seam;
}

Raycaster::Raycaster(GlContext& context)
    : context_((context.make_current(), context)), gl_(context.gl()) {
    gl_.glGenVertexArrays(1, &vao_);
    gl_.glGenVertexArrays(1, &hull_vao_);
    gl_.glGenBuffers(1, &hull_buffer_);
    gl_.glBindVertexArray(hull_vao_);
    gl_.glBindBuffer(GL_ARRAY_BUFFER, hull_buffer_);
    gl_.glEnableVertexAttribArray(0);
    gl_.glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
    gl_.glBindVertexArray(0);
    gl_.glBindBuffer(GL_ARRAY_BUFFER, 0);
    check_gl_error(gl_, "raycaster set-up");
}

Raycaster::~Raycaster() {
    context_.make_current();
    for (GLuint* t : {&trace_tex_, &distance_tex_, &l_rate_tex_, &seam_tex_, &normals_tex_,
                      &coherence_tex_, &appearance_tex_, &skip_tex_})
        if (*t) gl_.glDeleteTextures(1, t);
    target_.reset();
    spans_.reset();
    spans_program_.reset();
    if (vao_) gl_.glDeleteVertexArrays(1, &vao_);
    if (hull_vao_) gl_.glDeleteVertexArrays(1, &hull_vao_);
    if (hull_buffer_) gl_.glDeleteBuffers(1, &hull_buffer_);
}

ShaderVariant shader_variant(const RaycastView& v, bool carved, const VoxelGrid& grid,
                             double unit) {
    ShaderVariant s;
    s.mode = v.mode;
    // Lighting only changes the views that draw the trace volume; carved surfaces are found in
    // trace views.
    const bool draws_trace = v.mode == RenderMode::Trace || v.mode == RenderMode::Blend;
    s.lighting = v.lighting && draws_trace;
    s.carved = carved && v.mode == RenderMode::Trace;
    // As render() hands u_fade and u_step to the shader, whose search runs only where
    // max(u_fade, footprint) < u_step.
    const double u = unit > 0 ? unit : 1;
    s.sharp =
        draws_trace && float(v.fade / u) < float(v.step_voxels * min_component(grid.spacing) / u);
    return s;
}

bool appearance_carved(const AppearanceTexture& t) {
    bool opaque = false, clear = false;
    for (std::size_t i = 3; i < t.rgba.size(); i += 4) (t.rgba[i] >= 128 ? opaque : clear) = true;
    return opaque && clear;
}

std::string shader_variant_name(const ShaderVariant& v) {
    static constexpr const char* kModes[] = {"trace", "coherence_slice", "coherence_volume",
                                             "blend"};
    std::string name = kModes[int(v.mode)];
    if (v.lighting) name += " lit";
    if (v.carved) name += " carved";
    if (v.sharp) name += " sharp";
    return name;
}

void Raycaster::compile(const ShaderVariant& v) {
    program(v);
    if (v.mode == RenderMode::Trace) spans_program();
}

ShaderProgram& Raycaster::spans_program() {
    if (!spans_program_) {
        spans_program_.emplace(gl_, "ray spans", embedded("ray_interval.vert"),
                               embedded("ray_interval.frag"));
    }
    return *spans_program_;
}

bool Raycaster::compiled(const ShaderVariant& v) const {
    return std::any_of(programs_.begin(), programs_.end(),
                       [&](const auto& p) { return p.first == v; });
}

ShaderProgram& Raycaster::program(const ShaderVariant& v) {
    for (auto& [variant, program] : programs_)
        if (variant == v) return program;
    // The variant's defines go right after the #version line, which must come first.
    const std::string_view source = embedded("raycast.frag");
    const std::size_t eol = source.find('\n') + 1;
    std::string text(source.substr(0, eol));
    auto define = [&](const char* name, int value) {
        text += std::string("#define ") + name + " " + std::to_string(value) + "\n";
    };
    define("TRACEVOL_MODE", int(v.mode));
    define("TRACEVOL_LIGHTING", v.lighting);
    define("TRACEVOL_CARVED", v.carved);
    define("TRACEVOL_SURFACE_SEARCH", v.sharp);
    text += source.substr(eol);
    ShaderProgram program(gl_, "raycast", embedded("fullscreen.vert"), text);
    return programs_.emplace_back(v, std::move(program)).second;
}

void Raycaster::upload(unsigned& texture, Texels format, const void* data, const Dims& dims,
                       bool linear, bool wrap_r) {
    struct Gl {
        GLenum internal, format, type;
    };
    static constexpr Gl kGl[] = {{GL_R8, GL_RED, GL_UNSIGNED_BYTE},
                                 {GL_R16F, GL_RED, GL_HALF_FLOAT},
                                 {GL_RGBA16F, GL_RGBA, GL_HALF_FLOAT},
                                 {GL_R32F, GL_RED, GL_FLOAT},
                                 {GL_RG32F, GL_RG, GL_FLOAT},
                                 {GL_RGB32F, GL_RGB, GL_FLOAT},
                                 {GL_RGBA8, GL_RGBA, GL_UNSIGNED_BYTE}};
    const Gl& g = kGl[int(format)];
    if (!texture) gl_.glGenTextures(1, &texture);
    gl_.glBindTexture(GL_TEXTURE_3D, texture);
    gl_.glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    gl_.glTexImage3D(GL_TEXTURE_3D, 0, GLint(g.internal), dims.x, dims.y, dims.z, 0, g.format,
                     g.type, data);
    for (GLenum f : {GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER})
        gl_.glTexParameteri(GL_TEXTURE_3D, f, linear ? GL_LINEAR : GL_NEAREST);
    gl_.glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    gl_.glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    gl_.glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_R, wrap_r ? GL_REPEAT : GL_CLAMP_TO_EDGE);
    gl_.glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAX_LEVEL, 0);
    check_gl_error(gl_, "3D texture upload");
}

void Raycaster::set_volumes(const RaycastVolumes& v) {
    context_.make_current();
    if (v.grid.dims.x < 2 || v.grid.dims.y < 2 || v.grid.dims.z < 2) {
        throw Error(ErrorKind::InvalidArgument, "raycaster",
                    "volumes need at least 2 voxels per axis");
    }
    grid_ = v.grid;
    has_trace_ = v.trace != nullptr;
    blocks_ = {};
    has_seams_ = has_trace_ && v.seams;
    has_normals_ = v.normals != nullptr;
    has_coherence_ = v.coherence != nullptr;
    // The normals first, so that their owner can free its copy (normals_uploaded) before the
    // other volumes are staged and copied: the upload's peak.
    if (has_normals_) {
        upload(normals_tex_, Texels::RGB32F, v.normals, grid_.dims);
        if (v.normals_uploaded) v.normals_uploaded();
    }
    if (has_trace_) {
        upload(trace_tex_, Texels::RGBA16F, v.trace, grid_.dims);
        // d alone, the same binary16 values widened to float (exactly): what the ray's search
        // for the next sample that may draw fetches. One float channel filters about a third
        // faster than four binary16 ones on llvmpipe, and than one binary16 channel.
        std::vector<float> d;
        assign_large(d, grid_.count(), 0.0f);
        parallel_for(
            d.size(), v.threads,
            [&](std::size_t b, std::size_t e) {
                for (std::size_t i = b; i < e; ++i) d[i] = half_to_float(v.trace[4 * i]);
            },
            1 << 16);
        upload(distance_tex_, Texels::R32F, d.data(), grid_.dims);
        blocks_ = distance_blocks(d.data(), grid_, kHullBlock, v.threads);
        release(d);  // each staged copy goes once GL holds its own and nothing reads it
        // In the frame GL works in (below), as binary16: the rate only chooses a mip level.
        const Vec3 spacing = v.unit > 0 ? v.grid.spacing / v.unit : v.grid.spacing;
        std::vector<std::uint16_t> rate = l_rate(v.trace, grid_.dims, spacing, v.threads);
        upload(l_rate_tex_, Texels::R16F, rate.data(), grid_.dims);
        if (has_seams_) {
            std::vector<std::uint8_t> seam =
                line_seams(v.trace, rate.data(), grid_.dims, spacing, v.threads);
            release(rate);
            upload(seam_tex_, Texels::R8, seam.data(), grid_.dims, /*linear=*/false);
        }
    }
    skip_grid_ = {};
    hull_threshold_ = -1;
    band_ = v.band;  // in the frame's units already
    unit_ = v.unit > 0 ? v.unit : 1;
    origin_ = v.unit > 0 ? v.grid.origin : Vec3{0, 0, 0};
    const float to_frame = float(1 / unit_);
    if (has_trace_ && v.empty_space) {
        const EmptySpaceVolume& e = *v.empty_space;
        if (e.radius.size() != e.grid.count() || !(e.grid.bounds().lo == grid_.bounds().lo)) {
            throw Error(ErrorKind::InvalidArgument, "raycaster",
                        "the empty-space volume does not match the grid");
        }
        skip_grid_ = e.grid;
        if (v.unit > 0) {
            std::vector<float> r(e.radius);
            for (float& x : r) x *= to_frame;
            upload(skip_tex_, Texels::R32F, r.data(), e.grid.dims, /*linear=*/false);
        } else {
            upload(skip_tex_, Texels::R32F, e.radius.data(), e.grid.dims, /*linear=*/false);
        }
    }
    if (has_coherence_) {
        // c and d interleaved for one RG texture.
        std::vector<float> cd(2 * grid_.count());
        for (std::size_t i = 0; i < grid_.count(); ++i) {
            cd[2 * i] = v.coherence[i];
            cd[2 * i + 1] = v.coherence_distance ? (v.unit > 0 ? v.coherence_distance[i] * to_frame
                                                               : v.coherence_distance[i])
                                                 : 0.0f;
        }
        upload(coherence_tex_, Texels::RG32F, cd.data(), grid_.dims);
    }
}

void Raycaster::set_appearance(const AppearanceTexture& t) { upload_appearance(t, nullptr); }

void Raycaster::set_appearance(const MippedAppearance& m) {
    upload_appearance(m.texture, &m.levels);
}

void Raycaster::upload_appearance(const AppearanceTexture& t,
                                  const std::vector<AppearanceTexture>* made) {
    context_.make_current();
    if (t.rgba.size() != t.dims.count() * 4 || t.dims.count() == 0) {
        throw Error(ErrorKind::InvalidArgument, "appearance",
                    "texture size does not match its dims");
    }
    upload(appearance_tex_, Texels::RGBA8, t.rgba.data(), t.dims, /*linear=*/true, /*wrap_r=*/true);
    // The mip levels, made by appearance_mip_levels (not by glGenerateMipmap) so that every
    // driver samples the same texels; trilinear between them.
    std::vector<AppearanceTexture> own;
    if (made == nullptr) own = appearance_mip_levels(t);
    const std::vector<AppearanceTexture>& levels = made ? *made : own;
    for (std::size_t i = 0; i < levels.size(); ++i) {
        gl_.glTexImage3D(GL_TEXTURE_3D, GLint(i + 1), GL_RGBA8, levels[i].dims.x, levels[i].dims.y,
                         levels[i].dims.z, 0, GL_RGBA, GL_UNSIGNED_BYTE, levels[i].rgba.data());
    }
    gl_.glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_LINEAR_MIPMAP_LINEAR);
    gl_.glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAX_LEVEL, GLint(levels.size()));
    check_gl_error(gl_, "appearance mip levels");
    appearance_dims_ = t.dims;
    appearance_levels_ = int(levels.size()) + 1;
    appearance_carved_ = appearance_carved(t);
    has_appearance_ = true;
}

Image Raycaster::render(const RaycastView& v, const StageControl& control) {
    context_.make_current();
    if (v.width < 1 || v.height < 1 || v.width > 16384 || v.height > 16384) {
        throw Error(ErrorKind::InvalidArgument, "size", "width and height must be in [1, 16384]");
    }
    const bool needs_trace = v.mode == RenderMode::Trace || v.mode == RenderMode::Blend;
    const bool needs_coherence = v.mode != RenderMode::Trace;
    if (needs_trace && (!has_trace_ || !has_appearance_)) {
        throw Error(ErrorKind::InvalidArgument, "raycaster",
                    "this view needs a trace volume and an appearance texture");
    }
    if (needs_trace && v.lighting && !has_normals_) {
        throw Error(ErrorKind::InvalidArgument, "raycaster",
                    "lighting needs the distance gradient volume");
    }
    if (needs_coherence && !has_coherence_) {
        throw Error(ErrorKind::InvalidArgument, "raycaster",
                    "this view needs the coherence volume");
    }
    if (v.clip_planes.size() > 8)
        throw Error(ErrorKind::InvalidArgument, "clip_planes", "at most 8");
    // Fade 0 is a hard edge, anti-aliased at the pixel scale like every edge (raycast.frag).
    if (!(v.thickness > 0) || !(v.fade >= 0) || !(v.step_voxels > 0)) {
        throw Error(ErrorKind::InvalidArgument, "raycaster",
                    "thickness and step must be positive, fade at least 0");
    }

    if (!target_ || target_->width() != v.width || target_->height() != v.height) {
        FramebufferOptions fo;
        fo.width = v.width;
        fo.height = v.height;
        fo.color = ColorFormat::Rgba32f;  // premultiplied float: no quantisation before output
        fo.first_hit = true;
        target_.reset();
        target_.emplace(gl_, fo);
    }
    target_->bind();
    gl_.glDisable(GL_BLEND);
    gl_.glDisable(GL_DEPTH_TEST);
    if (needs_trace && appearance_carved_ && !has_seams_) {
        throw Error(ErrorKind::InvalidArgument, "raycaster",
                    "a carved appearance needs the volumes' seam flags (RaycastVolumes::seams)");
    }
    ShaderVariant variant = shader_variant(v, appearance_carved_, grid_, unit_);
    if (surface_search_ && needs_trace) variant.sharp = *surface_search_;
    const ShaderProgram& program = this->program(variant);
    program.use();

    // Everything GL sees is in the frame q = (p - origin_) / unit_ (the identity unless
    // set_volumes was given a unit): positions P, lengths L.
    const double s = unit_;
    auto P = [&](const Vec3& p) { return (p - origin_) / s; };
    auto L = [&](double x) { return x / s; };
    const Box world_box = grid_.bounds();
    const Box box{P(world_box.lo), P(world_box.hi)};
    Camera camera = v.camera;
    camera.eye = P(v.camera.eye);
    camera.target = P(v.camera.target);
    const Mat4 inv = inverse(view_projection(camera, double(v.width) / v.height, box));
    float m[16];
    for (int i = 0; i < 16; ++i) m[i] = float(inv[i]);
    auto loc = [&](const char* name) { return program.uniform_location(name); };
    gl_.glUniformMatrix4fv(loc("u_inv_view_proj"), 1, GL_FALSE, m);
    gl_.glUniform3f(loc("u_eye"), float(camera.eye.x), float(camera.eye.y), float(camera.eye.z));
    gl_.glUniform3f(loc("u_box_lo"), float(box.lo.x), float(box.lo.y), float(box.lo.z));
    gl_.glUniform3f(loc("u_box_hi"), float(box.hi.x), float(box.hi.y), float(box.hi.z));
    gl_.glUniform3f(loc("u_dims"), float(grid_.dims.x), float(grid_.dims.y), float(grid_.dims.z));
    gl_.glUniform1f(loc("u_step"), float(L(v.step_voxels * min_component(grid_.spacing))));
    gl_.glUniform1f(loc("u_thickness"), float(L(v.thickness)));
    // The edge: T plus what trilinear filtering takes off it (edge_bias), within the band, so
    // that an empty voxel (d = band) is never inside; T where the band is not known.
    const double edge =
        band_ > 0 ? std::min(L(v.thickness + edge_bias(v.thickness, grid_)), double(band_))
                  : L(v.thickness);
    gl_.glUniform1f(loc("u_edge"), float(edge));
    // A hard edge's ramp reaches half a footprint past it, within the band (an empty voxel
    // holds d >= band); without a known band, not past the edge.
    const float reach_max =
        band_ > 0 ? float(std::min(double(band_), L(draw_reach(v.thickness, grid_)))) : float(edge);
    gl_.glUniform1f(loc("u_reach_max"), reach_max);
    gl_.glUniform1f(loc("u_fade"), float(L(v.fade)));
    // A pixel's width at unit distance, on the image's vertical (pinhole: the same across).
    const double pixel_angle = 2 * std::tan(v.camera.fov_deg * M_PI / 360) / v.height;
    gl_.glUniform1f(loc("u_pixel_angle"), float(pixel_angle));
    gl_.glUniform3f(loc("u_appearance_size"), float(appearance_dims_.x), float(appearance_dims_.y),
                    float(appearance_dims_.z));
    gl_.glUniform1f(loc("u_appearance_max_lod"), float(appearance_levels_ - 1));
    gl_.glUniform1i(loc("u_halo"), v.halo ? 1 : 0);
    gl_.glUniform1f(loc("u_l_offset"), float(v.l_offset));
    gl_.glUniform1f(loc("u_l_scale"), float(v.l_repeat));
    const Vec3 light = normalize(v.light_dir);
    gl_.glUniform3f(loc("u_light_dir"), float(light.x), float(light.y), float(light.z));
    gl_.glUniform4f(loc("u_phong"), float(v.ambient), float(v.diffuse), float(v.specular),
                    float(v.shininess));
    float planes[32] = {};
    for (std::size_t i = 0; i < v.clip_planes.size(); ++i) {
        const Vec3 n = normalize(v.clip_planes[i].normal);
        planes[4 * i] = float(n.x), planes[4 * i + 1] = float(n.y), planes[4 * i + 2] = float(n.z);
        // n.p + w >= 0 with p = origin + s q: n.q + (w + n.origin) / s >= 0.
        planes[4 * i + 3] = float(L(v.clip_planes[i].offset + dot(n, origin_)));
    }
    gl_.glUniform1i(loc("u_clip_count"), int(v.clip_planes.size()));
    gl_.glUniform4fv(loc("u_clip"), 8, planes);
    gl_.glUniform1f(loc("u_depth_cue"), float(v.depth_cue));
    gl_.glUniform4f(loc("u_background"), float(v.background[0]), float(v.background[1]),
                    float(v.background[2]), float(v.background[3]));
    gl_.glUniform1i(loc("u_slice_axis"), std::clamp(v.slice_axis, 0, 2));
    const int slice_axis = std::clamp(v.slice_axis, 0, 2);
    gl_.glUniform1f(loc("u_slice_position"), float(L(v.slice_position - origin_[slice_axis])));
    gl_.glUniform1f(loc("u_coherence_k"), float(v.coherence_k));
    gl_.glUniform1f(loc("u_distance_scale"), float(L(v.distance_scale)));
    // Skipping by the trace volume's own d needs no extra volume; the coarse empty-space
    // volume, when given, adds long jumps far from every line.
    const bool skip = v.skip_empty && v.mode == RenderMode::Trace;
    gl_.glUniform1i(loc("u_skip_empty"), skip ? 1 : 0);
    gl_.glUniform1f(loc("u_voxel_diagonal"), float(L(length(grid_.spacing))));
    gl_.glUniform3i(loc("u_skip_dims"), skip_grid_.dims.x, skip_grid_.dims.y, skip_grid_.dims.z);
    gl_.glUniform3f(loc("u_skip_spacing"), float(L(skip_grid_.spacing.x)),
                    float(L(skip_grid_.spacing.y)), float(L(skip_grid_.spacing.z)));
    gl_.glUniform1f(loc("u_skip_half_diagonal"), float(L(0.5 * length(skip_grid_.spacing))));
    // EmptySpaceVolume::radius holds back a whole fine diagonal for trilinear filtering, which
    // errs by at most half of it; with the band at least T + 0.55 diagonal, a point whose true
    // distance is T + 0.55 diagonal has filtered d >= T, so 0.45 of it can be given back.
    const double diagonal = L(length(grid_.spacing));
    gl_.glUniform1f(loc("u_skip_margin_back"),
                    band_ >= L(draw_reach(v.thickness, grid_)) + 0.55 * diagonal
                        ? float(0.45 * diagonal)
                        : 0.0f);
    gl_.glActiveTexture(GL_TEXTURE4);
    gl_.glBindTexture(GL_TEXTURE_3D, skip_tex_);
    gl_.glUniform1i(loc("u_skip"), 4);
    gl_.glActiveTexture(GL_TEXTURE5);
    gl_.glBindTexture(GL_TEXTURE_3D, distance_tex_);
    gl_.glUniform1i(loc("u_distance"), 5);
    gl_.glActiveTexture(GL_TEXTURE6);
    gl_.glBindTexture(GL_TEXTURE_3D, l_rate_tex_);
    gl_.glUniform1i(loc("u_l_rate"), 6);
    gl_.glActiveTexture(GL_TEXTURE7);
    gl_.glBindTexture(GL_TEXTURE_3D, seam_tex_);
    gl_.glUniform1i(loc("u_seam"), 7);
    const std::pair<const char*, GLuint> units[] = {{"u_trace", trace_tex_},
                                                    {"u_normals", normals_tex_},
                                                    {"u_appearance", appearance_tex_},
                                                    {"u_coherence", coherence_tex_}};
    for (int u = 0; u < 4; ++u) {
        gl_.glActiveTexture(GL_TEXTURE0 + u);
        gl_.glBindTexture(GL_TEXTURE_3D, units[u].second);
        gl_.glUniform1i(loc(units[u].first), u);
    }
    // The spans pass draws into a target of its own, then the frame's target and program again.
    bool spans = false;
    if (skip && ray_spans_ && !blocks_.least.empty()) {
        spans = draw_ray_spans(v, camera, box, edge, L(v.fade), reach_max, pixel_angle);
        target_->bind();
        program.use();
    }
    last_spans_ = spans;
    gl_.glUniform1i(loc("u_interval"), spans ? 1 : 0);
    // Always a unit of its own: samplers of two types on one unit fail the draw.
    gl_.glActiveTexture(GL_TEXTURE8);
    gl_.glBindTexture(GL_TEXTURE_2D, spans ? spans_->color_texture() : 0);
    gl_.glUniform1i(loc("u_interval_t"), 8);
    gl_.glUniform1i(loc("u_span_scale"), last_span_scale_);
    gl_.glActiveTexture(GL_TEXTURE0);
    gl_.glBindVertexArray(vao_);
    // One 1920x1080 frame can take tens of seconds on llvmpipe: drawn in bands of rows, each
    // finished before the next, a cancel waits one band. Adaptive bands start at 8 rows and
    // then aim at kBandSeconds from the last band's time (growing at most 4x a band). The
    // scissor leaves the viewport, and so every fragment's inputs, as they were: the bands give
    // the bytes of one full draw.
    gl_.glEnable(GL_SCISSOR_TEST);
    int rows = band_rows_ > 0 ? band_rows_ : band_rows_ < 0 ? v.height : 8;
    for (int y = 0; y < v.height;) {
        if (control.cancelled()) {
            gl_.glDisable(GL_SCISSOR_TEST);
            throw Error(ErrorKind::Cancelled, "frame", "cancelled");
        }
        const int h = std::min(rows, v.height - y);
        const auto t0 = std::chrono::steady_clock::now();
        gl_.glScissor(0, y, v.width, h);
        gl_.glDrawArrays(GL_TRIANGLES, 0, 3);
        gl_.glFinish();
        y += h;
        if (band_rows_ == 0) {
            const double s =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            const double fit = s > 0 ? h * kBandSeconds / s : 4.0 * h;
            rows = int(std::clamp(fit, 1.0, 4.0 * h));
        }
    }
    gl_.glDisable(GL_SCISSOR_TEST);
    check_gl_error(gl_, "raycast draw");

    std::vector<float> depth = target_->read_first_hit();  // both top row first
    for (float& d : depth)
        d = d >= 1e38f ? std::numeric_limits<float>::infinity() : float(d * s);  // world again
    return from_premultiplied(v.width, v.height, target_->read_rgba_f32(), std::move(depth));
}

bool Raycaster::draw_ray_spans(const RaycastView& v, const Camera& camera, const Box& box,
                               double edge, double fade, double reach_max, double pixel_angle) {
    // Drawn at 1/scale of the frame's size, each texel's ray stands for scale x scale of the
    // frame's: theirs pass within (scale - 1) / sqrt(2) pixels of it, so at ray distance t
    // within that many times t * pixel angle; grown by as much (at the box's farthest
    // corner), the hull holds a point at the same t on the texel's ray for every drawable
    // sample of theirs, so the texel's span holds their spans.
    const int scale = span_scale_ > 0 ? span_scale_ : (double(v.width) * v.height >= 1e6 ? 2 : 1);
    const int sw = (v.width + scale - 1) / scale, sh = (v.height + scale - 1) / scale;
    double far = 0;
    for (int c = 0; c < 8; ++c) {
        const Vec3 corner{c & 1 ? box.hi.x : box.lo.x, c & 2 ? box.hi.y : box.lo.y,
                          c & 4 ? box.hi.z : box.lo.z};
        far = std::max(far, length(corner - camera.eye));
    }
    // The most filtered d that draws in this view: raycast.frag's reach() at the widest
    // footprint a sample inside the box has, t * pixel angle with t at the farthest corner.
    const double threshold =
        std::min(reach_max, edge + 0.5 * std::max(far * pixel_angle - fade, 0.0));
    const double lateral = (scale - 1) * M_SQRT1_2 * pixel_angle * far * unit_;  // world
    // d is in the frame's units, the blocks' boxes in world units. The threshold allows for
    // float rounding in trilinear weights; the blocks grow by a fiftieth of a block, far more
    // than a texel's ray in this pass and the frame's ray differ by in float, plus the
    // lateral reach rounded up to a sixteenth of a block (so that nearby views share a hull).
    const double at = threshold * (1 + 1e-4);
    const double block = blocks_.factor * min_component(blocks_.fine.spacing);
    const double grow = block * (0.02 + std::ceil(16 * lateral / block) / 16);
    // The faces behind an eye inside it are not drawn: its rays start inside.
    if (in_drawable_hull(blocks_, at, grow, v.camera.eye)) return false;
    if (at != hull_threshold_ || grow != hull_grow_) {
        const std::optional<std::vector<float>> hull =
            drawable_hull(blocks_, at, grow, origin_, unit_, blocks_.least.size());
        hull_threshold_ = at;
        hull_grow_ = grow;
        hull_too_large_ = !hull;
        hull_vertices_ = hull ? int(hull->size() / 3) : 0;
        gl_.glBindBuffer(GL_ARRAY_BUFFER, hull_buffer_);
        gl_.glBufferData(GL_ARRAY_BUFFER, GLsizeiptr(hull ? hull->size() * sizeof(float) : 0),
                         hull ? hull->data() : nullptr, GL_STATIC_DRAW);
        gl_.glBindBuffer(GL_ARRAY_BUFFER, 0);
        check_gl_error(gl_, "drawable hull upload");
    }
    if (hull_too_large_) return false;
    last_span_scale_ = scale;
    if (!spans_ || spans_->width() != sw || spans_->height() != sh) {
        FramebufferOptions fo;
        fo.width = sw;
        fo.height = sh;
        fo.color = ColorFormat::Rgba32f;
        spans_.reset();
        spans_.emplace(gl_, fo);
    }
    spans_->clear({3.0e38f, 0.0f, 0.0f, 0.0f});  // no face: red > alpha
    if (hull_vertices_ == 0) return true;
    const ShaderProgram& program = spans_program();
    program.use();
    // The frame's projection, its window scaled onto the smaller target: the texel (X, Y)'s
    // centre is the frame's window point (scale X + scale / 2, scale Y + scale / 2).
    Mat4 fit{};
    const double sx = double(v.width) / (scale * sw), sy = double(v.height) / (scale * sh);
    fit[0] = sx;
    fit[5] = sy;
    fit[10] = fit[15] = 1;
    fit[12] = sx - 1;
    fit[13] = sy - 1;
    const Mat4 vp = multiply(fit, view_projection(camera, double(v.width) / v.height, box));
    float m[16];
    for (int i = 0; i < 16; ++i) m[i] = float(vp[i]);
    gl_.glUniformMatrix4fv(program.uniform_location("u_view_proj"), 1, GL_FALSE, m);
    gl_.glUniform3f(program.uniform_location("u_eye"), float(camera.eye.x), float(camera.eye.y),
                    float(camera.eye.z));
    // MIN into red, MAX into alpha; no near or far plane cuts a face off (depth clamp).
    gl_.glEnable(GL_BLEND);
    gl_.glBlendEquationSeparate(GL_MIN, GL_MAX);
    gl_.glBlendFunc(GL_ONE, GL_ONE);
    gl_.glEnable(GL_DEPTH_CLAMP);
    gl_.glBindVertexArray(hull_vao_);
    gl_.glDrawArrays(GL_TRIANGLES, 0, hull_vertices_);
    gl_.glDisable(GL_DEPTH_CLAMP);
    gl_.glDisable(GL_BLEND);
    gl_.glBlendEquation(GL_FUNC_ADD);
    check_gl_error(gl_, "ray spans");
    return true;
}

}  // namespace tracevol
