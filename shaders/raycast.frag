#version 450 core
// Volume raycaster for trace and coherence volumes (paper §4). Front-to-back compositing with
// early termination; every lookup is textureLod, at level 0 or (the appearance) at a level
// computed from the pixel's footprint, so results do not depend on derivative estimates. Outputs premultiplied colour and the depth of the first sample that
// contributed (distance along the ray in world units; 3e38 where nothing was hit).
//
// The raycaster compiles one variant per mode and lighting (TRACEVOL_MODE, TRACEVOL_LIGHTING,
// inserted after the #version line): CPU drivers such as llvmpipe run both sides of every
// branch, uniform or not, so code for another mode would cost on every sample.
#ifndef TRACEVOL_MODE
#define TRACEVOL_MODE 0  // 0 trace, 1 coherence slice, 2 coherence volume, 3 blend
#endif
#ifndef TRACEVOL_LIGHTING
#define TRACEVOL_LIGHTING 0
#endif
// 1 where the view's fade is thinner than a ray step, so that an edge's ramp can fall between
// two samples (at_surface's search); with 0 the search is left out: it would never move a
// sample there, and llvmpipe runs its fetches for every drawn sample all the same (about a sixth
// of a 1080p frame, docs/performance.md).
#ifndef TRACEVOL_SURFACE_SEARCH
#define TRACEVOL_SURFACE_SEARCH 1
#endif
in vec2 v_ndc;
layout(location = 0) out vec4 o_color;
layout(location = 1) out float o_depth;

// Volumes: the trace volume (d, l, U, V), the distance gradient for lighting (eq. 6), the
// appearance texture, and coherence (c, d-scale) for the coherence views.
uniform sampler3D u_trace;
uniform sampler3D u_distance;  // u_trace's d alone: the same binary16 values, as floats
uniform sampler3D u_normals;
uniform sampler3D u_appearance;  // mipmapped: the level follows the pixel's footprint
uniform vec3 u_appearance_size;    // texels per axis at level 0
uniform float u_appearance_max_lod;
uniform sampler3D u_l_rate;  // |grad l| per unit length (raycaster.cpp), for the footprint in l
uniform sampler3D u_seam;    // 1 beside a seam between lines (line_seams in raycaster.cpp)
uniform sampler3D u_coherence;
// Empty-space skipping for trace views (core/trace/empty_space.h): at the coarse node nearest
// to a sample, R such that nothing within R - T of the sample can be drawn.
uniform sampler3D u_skip;
uniform bool u_skip_empty;
uniform ivec3 u_skip_dims;
uniform vec3 u_skip_spacing;
uniform float u_skip_half_diagonal;  // h_coarse of core/trace/empty_space.h
uniform float u_skip_margin_back;    // what R's h_fine holds back beyond need (raycaster.cpp)
uniform float u_voxel_diagonal;  // of the trace volume's voxels: the reach of trilinear filtering
// Trace views: each pixel's span through the drawable hull (ray_interval.frag), red the
// nearest face's t and alpha the farthest (red > alpha where the ray crosses none): no sample
// outside it can be drawn, so the search starts and ends there.
uniform bool u_interval;
uniform sampler2D u_interval_t;
uniform int u_span_scale;  // frame pixels per spans texel along each axis

uniform mat4 u_inv_view_proj;  // clip space to world
uniform vec3 u_eye;
uniform vec3 u_box_lo;  // world box of the volumes (voxel centres at the corners)
uniform vec3 u_box_hi;
uniform vec3 u_dims;    // voxels per axis
uniform float u_step;   // world units per ray step
uniform float u_pixel_angle;  // a pixel's width per unit of distance from the eye

uniform float u_thickness;  // T: the appearance's scale across the tube
uniform float u_edge;       // where filtered d draws: T + what the filter takes off (edge_bias)
uniform float u_reach_max;  // the most d that may draw: the band (empty voxels hold d >= band)
uniform float u_fade;       // t, eq. (5)
uniform bool u_halo;
uniform float u_l_offset;   // animation: l + offset, the texture repeats in l
uniform float u_l_scale;    // repeats of the appearance texture along a line

uniform vec3 u_light_dir;  // towards the light, unit
uniform vec4 u_phong;      // ka, kd, ks, shininess

uniform int u_clip_count;
uniform vec4 u_clip[8];  // keep points with dot(n, p) + w >= 0

uniform float u_depth_cue;  // 0 = off; fraction of brightness lost at the far end of the box
uniform vec4 u_background;  // straight alpha

uniform int u_slice_axis;       // coherence slice: 0 x, 1 y, 2 z
uniform float u_slice_position; // world coordinate along that axis
uniform float u_coherence_k;    // alpha = k (1 - c) / 2
uniform float u_distance_scale; // B = clamp(d / scale, 0, 1)

vec3 to_texture(vec3 p) {
    // Voxel centres sit at the box corners: map them to texel centres.
    vec3 f = (p - u_box_lo) / max(u_box_hi - u_box_lo, vec3(1e-30));
    return (f * (u_dims - 1.0) + 0.5) / u_dims;
}

// The texture coordinate along this pixel's ray, tc(t) = g_tc0 + t g_tcd: to_texture of
// origin + t dir, affine in t, set once per ray by main (one multiply-add per coordinate at a
// step instead of a subtraction and two divisions).
vec3 g_tc0, g_tcd;
vec3 ray_texture(float t) { return g_tc0 + t * g_tcd; }

bool clipped(vec3 p) {
    for (int i = 0; i < u_clip_count; ++i)
        if (dot(u_clip[i].xyz, p) + u_clip[i].w < 0.0) return true;
    return false;
}

// The coherence transfer function of §4.2: R = (1 - c)/2, G = (c + 1)/2, B = Scale(d).
vec4 coherence_color(vec3 tc) {
    vec2 cd = textureLod(u_coherence, tc, 0.0).rg;
    float c = cd.r;
    vec3 rgb = vec3(0.5 * (1.0 - c), 0.5 * (c + 1.0), clamp(cd.g / max(u_distance_scale, 1e-30), 0.0, 1.0));
    return vec4(rgb, clamp(u_coherence_k * 0.5 * (1.0 - c), 0.0, 1.0));
}

// The largest d that draws where a pixel is `footprint` wide. Alpha falls from 1 to 0 over
// w = max(fade, footprint): over [edge - fade, edge] for a fade wider than the footprint (eq. 5),
// and centred on the edge for a hard one, [edge - w/2, edge + w/2] (coverage anti-aliasing: a
// ramp wholly inside would take half a pixel off every silhouette); never past the band.
float reach(float footprint) {
    return min(u_edge + 0.5 * max(footprint - u_fade, 0.0), u_reach_max);
}

// Alpha from eq. (5) at filtered distance d where a pixel is `footprint` wide. Anti-aliasing at
// the pixel scale: alpha falls to 0 over at least a pixel's footprint, so a fade of 0 (or one
// thinner than a pixel) gives a sharp edge that is not jagged.
float edge_alpha(float d, float footprint) {
    float r = reach(footprint);
    if (d >= r) return 0.0;
    return clamp((r - d) / max(max(u_fade, footprint), 1e-6), 0.0, 1.0);
}

// The appearance texture's coordinates for trace sample t = (d, l, U, V): U and V across the
// tube scaled by 2T, l along it, repeating.
vec3 appearance_coord(vec4 t) {
    vec2 uv = t.ba;
#if TRACEVOL_CARVED
    // Where two lines' cross-sections meet (the nearest line changes between voxels), filtering
    // blends their U, V into a vector shorter than the distance d to either (d itself is the
    // minimum, continuous there): carved shapes would show as sheets along that boundary. Where
    // |(U, V)| falls short of d by more than filtering can (half a voxel diagonal), it is given
    // d's length; past a line's end, too, so a carved shape ends with its line.
    float rho = length(uv);
    if (rho > 1e-12 && rho < t.r - 0.5 * u_voxel_diagonal) uv *= t.r / rho;
#endif
    return vec3(uv / (2.0 * u_thickness) + 0.5, t.g * u_l_scale + u_l_offset);
}

// The appearance's mip level where a pixel is `footprint` wide, from the texels the footprint
// covers: across, 2T spans the texture's x and y; along, l changes by |grad l| per unit length.
// Isotropic: the larger one wins. Computed, not taken from derivatives (textureLod everywhere).
float appearance_lod(vec3 tc, float footprint) {
    float across = max(u_appearance_size.x, u_appearance_size.y) / (2.0 * u_thickness);
    float along = textureLod(u_l_rate, tc, 0.0).r * u_l_scale * u_appearance_size.z;
    return clamp(log2(max(footprint * max(across, along), 1e-30)), 0.0, u_appearance_max_lod);
}

// Eq. (7): Phong lighting of colour rgb with the unit normal n, two-sided.
vec3 shade(vec3 rgb, vec3 n, vec3 ray_dir) {
    vec3 l = u_light_dir;
    vec3 v = -ray_dir;
    if (dot(n, v) < 0.0) n = -n;  // the surface faces the viewer
    vec3 r = -l - 2.0 * n * dot(-l, n);  // ref(i, n) = i - 2 n (i . n)
    float diffuse = max(dot(n, l), 0.0);
    float specular = pow(max(dot(r, v), 0.0), u_phong.w);
    return rgb * (u_phong.x + u_phong.y * diffuse) + vec3(u_phong.z * specular);
}

// The tube's normal at tc: the distance gradient of eq. (6); zero where it vanishes.
vec3 tube_normal(vec3 tc) {
    vec3 g = textureLod(u_normals, tc, 0.0).rgb;
    float len = length(g);
    return len > 1e-12 ? g / len : vec3(0.0);
}

// Appearance texel a drawn with edge alpha `alpha` from eq. (5): alpha times a's (at least
// alpha_floor), lit by eq. (7) with the unit normal n (none where n is zero).
vec4 shade_texel(vec4 a, float alpha, vec3 ray_dir, vec3 n, float alpha_floor) {
    vec3 rgb = a.rgb;
    alpha = max(alpha * a.a, alpha_floor);
    if (u_halo) rgb *= alpha;  // halo: the colour darkens with alpha towards the edge
#if TRACEVOL_LIGHTING
    if (n != vec3(0.0)) rgb = shade(rgb, n, ray_dir);
#endif
    return vec4(rgb, alpha);
}

// The trace volume sample t = (d, l, U, V) where a pixel is `footprint` wide, drawn so with the
// appearance's mip level lod and the unit normal n (none where zero).
vec4 trace_color_lit(vec4 t, float lod, vec3 ray_dir, float footprint, vec3 n, float alpha_floor) {
    float alpha = edge_alpha(t.r, footprint);
    if (alpha <= 0.0) return vec4(0.0);
    return shade_texel(textureLod(u_appearance, appearance_coord(t), lod), alpha, ray_dir, n,
                       alpha_floor);
}

// The same at texture coordinate tc.
vec4 trace_color(vec4 t, vec3 tc, vec3 ray_dir, float footprint) {
    if (edge_alpha(t.r, footprint) <= 0.0) return vec4(0.0);
#if TRACEVOL_LIGHTING
    vec3 n = tube_normal(tc);
#else
    vec3 n = vec3(0.0);
#endif
    return trace_color_lit(t, appearance_lod(tc, footprint), ray_dir, footprint, n, 0.0);
}

#if TRACEVOL_CARVED
// Carved appearances (arrows) draw shapes inside the tube where the texture's alpha is high;
// their surfaces lie where it crosses 1/2, not at the tube's d = T, and eq. (6)'s normal is
// the tube's: deep inside, near the axis, the filtered distance is a blunt cone whose gradient
// changes direction voxel by voxel (a checkerboard of light and dark on thin shafts).

// The trace sample at tc, tv filtered there, without blending lines: beside a seam (another
// line, or another pass of the same one, in the filter's cell) l, U and V are filtered over the
// corners whose l is the nearest corner's line's (within three times its change across the cell),
// weights renormalised; d, continuous across seams, stays.
vec4 one_line(vec3 tc, vec4 tv) {
    vec3 g = tc * u_dims - 0.5;  // voxel coordinates, corners at integers
    ivec3 base = ivec3(floor(g));
    vec3 f = g - vec3(base);
    ivec3 top = ivec3(u_dims) - 1;
    ivec3 nearest = clamp(base + ivec3(greaterThanEqual(f, vec3(0.5))), ivec3(0), top);
    if (texelFetch(u_seam, nearest, 0).r < 0.5) return tv;
    vec4 n = texelFetch(u_trace, nearest, 0);
    float tol = 3.0 * textureLod(u_l_rate, tc, 0.0).r * u_voxel_diagonal + 1.0 / 1024.0;
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (int c = 0; c < 8; ++c) {
        ivec3 o = ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
        vec4 v = texelFetch(u_trace, clamp(base + o, ivec3(0), top), 0);
        vec3 w3 = mix(1.0 - f, f, vec3(o));
        float w = w3.x * w3.y * w3.z;
        if (v.gba != vec3(0.0) && abs(v.g - n.g) <= tol) {
            sum += w * v.gba;
            weight += w;
        }
    }
    return weight > 0.0 ? vec4(tv.r, sum / weight) : tv;
}

// Total alpha (edge times texture) of trace sample tv at mip level lod; the texel in a.
float sample_alpha(vec4 tv, float lod, float footprint, out vec4 a) {
    a = vec4(0.0);
    float alpha = edge_alpha(tv.r, footprint);
    if (alpha <= 0.0) return 0.0;
    a = textureLod(u_appearance, appearance_coord(tv), lod);
    return alpha * a.a;
}

// The same at ray distance t; its trace values and texture coordinate in tv, tc.
float carved_alpha(vec3 origin, vec3 dir, float t, float footprint, float lod, out vec4 tv,
                   out vec3 tc) {
    tc = to_texture(origin + t * dir);
    tv = one_line(tc, textureLod(u_trace, tc, 0.0));
    vec4 a;
    return sample_alpha(tv, lod, footprint, a);
}

// The gradient of the texture's alpha (at mip level lod) in world units at world point p, trace
// sample tv there, by the chain rule
// through the texture coordinates (U, V and l are smooth, linear across a straight piece of line:
// central differences over half a voxel are exact there) and central differences of the
// texture one texel of its mip level apart. Minus it is the carved surface's outward normal.
vec3 carved_gradient(vec3 p, vec4 tv, float lod) {
    vec3 h = 0.5 * (u_box_hi - u_box_lo) / max(u_dims - 1.0, vec3(1.0));
    vec3 c = appearance_coord(tv);
    vec3 texel = exp2(floor(lod + 0.5)) / u_appearance_size;
    vec3 ga;  // d alpha / d texture coordinate
    for (int k = 0; k < 3; ++k) {
        vec3 e = vec3(0.0);
        e[k] = texel[k];
        ga[k] = (textureLod(u_appearance, c + e, lod).a - textureLod(u_appearance, c - e, lod).a) /
                (2.0 * texel[k]);
    }
    vec3 g = vec3(0.0);  // d alpha / d world
    for (int j = 0; j < 3; ++j) {
        vec3 e = vec3(0.0);
        e[j] = h[j];
        vec3 cp = appearance_coord(textureLod(u_trace, to_texture(p + e), 0.0));
        vec3 cm = appearance_coord(textureLod(u_trace, to_texture(p - e), 0.0));
        g[j] = dot(ga, (cp - cm) / (2.0 * h[j]));
    }
    return g;
}

// The normal that lights a carved sample with alpha gradient g: the shape's; the tube's where
// alpha is flat or so shallow (changing by less than 1/2 across T) that the shape's side is not
// what is seen; none unlit.
vec3 surface_normal(vec3 g, vec3 tc) {
#if TRACEVOL_LIGHTING
    float len = length(g);
    return len * u_thickness > 0.5 ? -g / len : tube_normal(tc);
#else
    return vec3(0.0);
#endif
}

// A sample on a carved shape's soft side at ray distance t: lit by the shape's normal.
vec4 soft_side(vec3 origin, vec3 dir, float t, vec4 tv, vec3 tc) {
    float footprint = t * u_pixel_angle;
    float lod = appearance_lod(tc, footprint);
#if TRACEVOL_LIGHTING
    vec3 n = surface_normal(carved_gradient(origin + t * dir, tv, lod), tc);
#else
    vec3 n = vec3(0.0);
#endif
    return trace_color_lit(tv, lod, dir, footprint, n, 0.0);
}
#endif

// Hard edges: where the edge's alpha ramp is thinner than a step, the first sample inside a
// tube is nearly opaque, and where it lands between the surface d = T and one step inside it
// would show as the ray lattice (rings and saw-teeth in the texture and the lighting). Where
// the previous sample was outside, moves the sample's t, its texture coordinate tc and the
// trace values l, U, V in tv to the surface crossing (two secant steps on the filtered d).
// "Outside" as the search judged it, by that sample's own footprint: the level here is a step's
// footprint wider, and a sample between the two drew nothing yet kept this one unmoved (a lone
// pixel of U, V from up to a step inside); such a crossing lies at the previous sample. Its
// d becomes the lower one of this sample and the next: where the ray goes on into the tube the
// crossing covers the pixel (the next sample, one step deeper and not moved, would show through
// one barely inside); where the ray grazes the edge, alpha stays the footprint's ramp.
// d is the filtered d at t (the search's). Returns the trace sample tv, fetched once: at the
// crossing, or at t. (Keeping the search's d of the sample before, to save a fetch here, put
// bookkeeping in every step of the search's loop and gained nothing measurable:
// docs/performance.md.) Without TRACEVOL_SURFACE_SEARCH (the fade is a step or wider) it only
// fetches tv at t.
bool at_surface(vec3 origin, vec3 dir, float footprint, inout float t, float d, out vec4 tv,
                inout vec3 tc) {
    // One fetch of the trace sample, after the branches: a CPU driver runs every fetch in a
    // branch for the whole SIMD group, taken or not (docs/performance.md).
    bool moved = false;
    float d_drawn = d;
#if TRACEVOL_SURFACE_SEARCH
    float level = reach(footprint);
    float ta = t - u_step;
    if (max(u_fade, footprint) < u_step && d < level) {
        float da = textureLod(u_distance, ray_texture(ta), 0.0).r;
        if (da >= reach(ta * u_pixel_angle)) {
            float tb = t, db = d;
            for (int k = 0; k < 2; ++k) {
                float tm = mix(ta, tb, clamp((da - level) / max(da - db, 1e-12), 0.0, 1.0));
                float dm = textureLod(u_distance, ray_texture(tm), 0.0).r;
                if (dm >= level) {
                    ta = tm;
                    da = dm;
                } else {
                    tb = tm;
                    db = dm;
                }
            }
            float ts = mix(ta, tb, clamp((da - level) / max(da - db, 1e-12), 0.0, 1.0));
            float dn = textureLod(u_distance, ray_texture(t + u_step), 0.0).r;
            tc = ray_texture(ts);
            d_drawn = min(d, dn);
            t = ts;
            moved = true;
        }
    }
#endif
    tv = textureLod(u_trace, tc, 0.0);
    if (moved) tv.r = d_drawn;
    return moved;
}

// Skipping (trace views only): the lattice index of the last sample within r of t; the caller
// sets i to it and the loop's ++i takes the first sample past it. Samples are never moved, only
// left out. Float rounding here is far inside the margins of the bounds that give r.
int last_within(float t, float r, float enter) {
    return int(min(floor((t + r - enter) / u_step - 0.5), 1.0e6));
}

// Front-to-back "over" of sample s at ray distance t, with the opacity correction `exponent`.
void composite(vec4 s, float t, float enter, float box_depth, float exponent, inout vec4 acc,
               inout float first_hit) {
    if (u_depth_cue > 0.0) s.rgb *= 1.0 - u_depth_cue * clamp((t - enter) / box_depth, 0.0, 1.0);
    float a = 1.0 - pow(1.0 - clamp(s.a, 0.0, 1.0), exponent);
    if (first_hit == 3.0e38) first_hit = t;
    acc.rgb += (1.0 - acc.a) * a * s.rgb;
    acc.a += (1.0 - acc.a) * a;
}

void main() {
    vec4 near = u_inv_view_proj * vec4(v_ndc, -1.0, 1.0);
    vec4 far = u_inv_view_proj * vec4(v_ndc, 1.0, 1.0);
    vec3 origin = u_eye;
    vec3 dir = normalize(far.xyz / far.w - near.xyz / near.w);
    vec3 texels_per_unit = (u_dims - 1.0) / (max(u_box_hi - u_box_lo, vec3(1e-30)) * u_dims);
    g_tc0 = to_texture(origin);
    g_tcd = dir * texels_per_unit;

    // Slab test against the box.
    vec3 inv = 1.0 / dir;
    vec3 t0 = (u_box_lo - origin) * inv, t1 = (u_box_hi - origin) * inv;
    vec3 tmin = min(t0, t1), tmax = max(t0, t1);
    float enter = max(max(tmin.x, tmin.y), max(tmin.z, 0.0));
    float leave = min(min(tmax.x, tmax.y), tmax.z);

    vec4 acc = vec4(0.0);
    const float kNoHit = 3.0e38;  // read back as +inf
    float first_hit = kNoHit;
    float box_depth = length(u_box_hi - u_box_lo);
    // Opacity correction: alpha is defined per voxel, the step may be finer or coarser.
    float voxel = length((u_box_hi - u_box_lo) / max(u_dims - 1.0, vec3(1.0))) / sqrt(3.0);
    float exponent = u_step / voxel;

#if TRACEVOL_MODE == 1
    // An opaque axis slice through the coherence volume.
    float denom = dir[u_slice_axis];
    if (abs(denom) > 1e-12) {
        float t = (u_slice_position - origin[u_slice_axis]) / denom;
        vec3 p = origin + t * dir;
        if (t > 0.0 && t >= enter - 1e-6 && t <= leave + 1e-6 && !clipped(p)) {
            acc = vec4(coherence_color(to_texture(p)).rgb, 1.0);
            first_hit = t;
        }
    }
#elif TRACEVOL_MODE == 0
    // Samples sit on a fixed lattice along the ray, t_i = enter + (i + 1/2) step, computed from
    // i (not accumulated), so skipping samples cannot move the others. The inner loop walks the
    // lattice past every sample that provably draws nothing, fetching only the coarse skip grid
    // and d; the trace sample, appearance (and normals) are fetched once every lane of a SIMD
    // group has found a sample to draw or left the box, so the expensive part runs at full
    // width. Every skip keeps the picture bit for bit.
    // Skip-grid coordinates along the ray, c(t) = c0 + t cd; a rounding-level difference from
    // (p - lo) / spacing can only pick a neighbour at a tie, which the margins cover.
    vec3 c0 = (origin - u_box_lo) / u_skip_spacing, cd = dir / u_skip_spacing;
    int i = 0;
    float stop = leave;
    if (u_interval) {
        // Two samples before the nearest face, one step past the farthest: the rounding of t
        // here and in the hull's pass is far inside that.
        vec4 span = texelFetch(u_interval_t, ivec2(gl_FragCoord.xy) / u_span_scale, 0);
        if (span.r > span.a) {
            stop = enter;
        } else {
            i = max(0, int(floor(clamp((span.r - enter) / u_step, -1.0, 1.0e6))) - 2);
            stop = min(leave, span.a + u_step);
        }
    }
#if TRACEVOL_CARVED
    int prev_i = -2;  // the last sample drawn and its alpha: where a carved surface lies between
    float prev_alpha = 0.0;
    bool pending = false;  // a soft-side sample not yet composited (see below)
    float pending_t = 0.0;
    vec4 pending_tv = vec4(0.0);
    vec3 pending_tc = vec3(0.0);
#endif
    for (;;) {
        bool found = false;
        float t = 0.0, d_found = 0.0;
        vec3 tc = vec3(0.0);
        for (; i < 1000000; ++i) {
            t = enter + (float(i) + 0.5) * u_step;
            if (t >= stop) break;
            if (u_skip_empty && u_skip_dims.x > 0) {
                // The coarse node c nearest to the sample p holds R = D - h_coarse - h_fine:
                // nothing within R - T of c's farthest point is drawn, and p is |p - c| <=
                // h_coarse from c. (Even given back, h_fine keeps 0.05 of a diagonal for
                // rounding.)
                vec3 f = c0 + t * cd;
                ivec3 c = clamp(ivec3(f + 0.5), ivec3(0), u_skip_dims - 1);
                float r = texelFetch(u_skip, c, 0).r - reach(t * u_pixel_angle) + u_skip_margin_back +
                          (u_skip_half_diagonal - length((f - vec3(c)) * u_skip_spacing));
                if (r > u_step) {
                    i = max(i, last_within(t, r, enter));
                    continue;
                }
            }
            tc = ray_texture(t);
            float d = textureLod(u_distance, tc, 0.0).r;
            // Nothing within r of here is drawn (filtered d stays >= T there), by either of two
            // bounds. Inside the band d is the exact distance to the nearest line, trilinear
            // filtering of a 1-Lipschitz distance is off by at most half a voxel diagonal:
            // r = d - T - one diagonal. And the filtered d itself changes by at most sqrt(3)
            // per unit length (each partial derivative of a trilinear cell is a mean of edge
            // slopes, at most 1): r = (d - T) / 1.75, which allows for binary16 rounding and
            // is the larger one within four voxels of T, where rays spend their samples.
            float reach_t = reach(t * u_pixel_angle);
            float r = max(d - reach_t - u_voxel_diagonal, (d - reach_t) / 1.75);
            if (u_skip_empty && r > u_step) {
                i = max(i, last_within(t, r, enter));
                continue;
            }
            if (d >= reach_t) continue;  // alpha 0 by eq. (5)
            d_found = d;
            found = true;
            break;
        }
        if (!found) break;
        // Clipping here, not in the search: even with no planes the test costs a loop per sample.
        if (clipped(origin + t * dir)) {
            ++i;
            continue;
        }
        int si = i++;
        float footprint = t * u_pixel_angle;
        vec4 tv;
        bool moved = at_surface(origin, dir, footprint, t, d_found, tv, tc);
#if TRACEVOL_CARVED
        tv = one_line(tc, tv);
        vec4 s;
        float lod = appearance_lod(tc, footprint);
        vec4 texel;
        float here = sample_alpha(tv, lod, footprint, texel);
        float tex_alpha = texel.a;
        if (!moved && prev_i == si - 1 && prev_alpha < 0.5 && here >= 0.5) {
            // The ray entered a carved shape since the previous sample: the sample moves to
            // where alpha crosses 1/2, lit by the shape's normal, and takes the alpha 1/rise
            // further in (rise: alpha's rate along the ray, from the gradient; a smooth step
            // at its steepest would be at 1 there): a ray that goes in covers the pixel
            // whatever the lattice's phase (else the next sample, lit by the tube's normal,
            // showed through in rings), one that grazes the side keeps a part (the soft side
            // anti-aliases). The soft-side sample before it, pending, is dropped: the surface
            // stands for it. Two steps of false position (the Illinois rule halves the excess
            // of the side that stays) put it within the soft side, whose gradient is the
            // normal's direction throughout.
            float ta = t - u_step, aa = prev_alpha - 0.5, tb = t, ab = here - 0.5;
            vec4 tvm;
            vec3 tcm;
            int side = 0;
            for (int k = 0; k < 2; ++k) {
                float tm = mix(ta, tb, -aa / max(ab - aa, 1e-6));
                float am = carved_alpha(origin, dir, tm, footprint, lod, tvm, tcm) - 0.5;
                if (am < 0.0) {
                    ta = tm;
                    aa = am;
                    if (side == -1) ab *= 0.5;
                    side = -1;
                } else {
                    tb = tm;
                    ab = am;
                    if (side == 1) aa *= 0.5;
                    side = 1;
                }
            }
            float ts = mix(ta, tb, -aa / max(ab - aa, 1e-6));
            tcm = to_texture(origin + ts * dir);
            tvm = one_line(tcm, textureLod(u_trace, tcm, 0.0));
            vec4 texel_s = textureLod(u_appearance, appearance_coord(tvm), lod);
            vec3 g = carved_gradient(origin + ts * dir, tvm, lod);
            // alpha's rate along the ray, at least that of a ray at 1/20 of the normal's slope
            float rise = max(abs(dot(g, dir)), 0.05 * length(g));
            vec4 tvi;
            vec3 tci;
            float inner = carved_alpha(origin, dir, ts + min(1.0 / max(rise, 1e-30), 2.0 * u_step),
                                       footprint, lod, tvi, tci);
            s = shade_texel(texel_s, edge_alpha(tvm.r, footprint), dir, surface_normal(g, tcm),
                            max(here, inner));
            t = ts;
            pending = false;
        } else {
            // A sample on a shape's soft side, outside its surface, waits one sample: if the
            // next finds the surface it stands for this one (above); else the ray grazes the
            // shape and this is what it gets.
            if (pending) {
                composite(soft_side(origin, dir, pending_t, pending_tv, pending_tc), pending_t,
                          enter, box_depth, exponent, acc, first_hit);
                pending = false;
                if (acc.a >= 0.995) break;
            }
            if (tex_alpha > 0.0 && tex_alpha < 1.0 && here < 0.5) {
                pending = true;
                pending_t = t;
                pending_tv = tv;
                pending_tc = tc;
                s = vec4(0.0);
            } else if (tex_alpha > 0.0 && tex_alpha < 1.0) {
                s = soft_side(origin, dir, t, tv, tc);
            } else if (here > 0.0) {
#if TRACEVOL_LIGHTING
                s = shade_texel(texel, edge_alpha(tv.r, footprint), dir, tube_normal(tc), 0.0);
#else
                s = shade_texel(texel, edge_alpha(tv.r, footprint), dir, vec3(0.0), 0.0);
#endif
            } else {
                s = vec4(0.0);
            }
        }
        prev_i = si;
        prev_alpha = here;
#else
        vec4 s = trace_color(tv, tc, dir, footprint);
#endif
        if (s.a <= 0.0) continue;
        composite(s, t, enter, box_depth, exponent, acc, first_hit);
        if (acc.a >= 0.995) break;  // early termination
    }
#if TRACEVOL_CARVED
    if (pending && acc.a < 0.995)
        composite(soft_side(origin, dir, pending_t, pending_tv, pending_tc), pending_t, enter,
                  box_depth, exponent, acc, first_hit);
#endif
#else
    if (enter < leave) {
        for (int i = 0; i < 1000000; ++i) {
            float t = enter + (float(i) + 0.5) * u_step;
            if (t >= leave) break;
            vec3 p = origin + t * dir;
            if (clipped(p)) continue;
            vec3 tc = to_texture(p);
#if TRACEVOL_MODE == 2
            vec4 s = coherence_color(tc);
#else
            // §4.2's blend, C over T: rgb = C.a C.rgb + (1 - C.a) T.rgb where the tube is
            // opaque, weighted by T's alpha elsewhere so empty space keeps C's colour.
            vec4 c = coherence_color(tc);
            float footprint = t * u_pixel_angle, ts = t;
            vec4 tv;
            vec3 tcs = tc;
            at_surface(origin, dir, footprint, ts, textureLod(u_distance, tc, 0.0).r, tv, tcs);
            vec4 tr = trace_color(tv, tcs, dir, footprint);
            float a = c.a + (1.0 - c.a) * tr.a;
            vec3 rgb = c.a * c.rgb + (1.0 - c.a) * tr.a * tr.rgb;
            vec4 s = vec4(a > 0.0 ? rgb / a : vec3(0.0), a);
#endif
            if (s.a <= 0.0) continue;
            composite(s, t, enter, box_depth, exponent, acc, first_hit);
            if (acc.a >= 0.995) break;  // early termination
        }
    }
#endif
    // Composite over the background (straight alpha in, premultiplied out).
    vec3 bg = u_background.rgb * u_background.a;
    o_color = vec4(acc.rgb + (1.0 - acc.a) * bg, acc.a + (1.0 - acc.a) * u_background.a);
    o_depth = first_hit;
}
