// Tests of the trace volume against a brute-force reference written from the definitions of
// §3.3 (every voxel against every segment, the textbook distance formula, eq. 4's frame built
// here from the line's points), against closed forms for a straight line, and for the empty
// encoding, thread-count independence, the half-float layout, the eq. (6) gradient and errors.
#include "core/trace/trace_volume.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/field/builtin/analytic_field.h"
#include "core/streamline/tracer.h"
#include "core/testing/scratch_dir.h"
#include "core/trace/half_float.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

// A line through `pts` with l from the arc length, velocity the line's own direction and a
// constant up vector (zero: none).
Streamline polyline(const std::vector<Vec3>& pts, Vec3 up = {}) {
    Streamline s;
    double arc = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        StreamlinePoint p;
        p.position = pts[i];
        if (pts.size() > 1) {
            p.velocity = i + 1 < pts.size() ? pts[i + 1] - pts[i] : pts[i] - pts[i - 1];
        }
        if (i > 0) arc += distance(pts[i], pts[i - 1]);
        p.arc_length = arc;
        p.up = up;
        s.points.push_back(p);
    }
    for (auto& p : s.points) p.l = arc > 0 ? p.arc_length / arc : 0;
    return s;
}

std::vector<Streamline> tornado_lines(int n, int count, int max_steps) {
    const auto field = make_analytic_field("tornado", {});
    const VectorField grid = field->sample_grid({n, n, n}, 2);
    std::vector<Vec3> seeds;
    for (int i = 0; i < count; ++i) {
        seeds.push_back({0.15 + 0.7 * std::fmod(0.37 * i + 0.11, 1.0),
                         0.15 + 0.7 * std::fmod(0.61 * i + 0.53, 1.0),
                         0.15 + 0.7 * std::fmod(0.23 * i + 0.29, 1.0)});
    }
    IntegrationOptions o;
    o.max_steps = max_steps;
    return trace_streamlines(grid, seeds, o, 2);  // with up vectors
}

VoxelGrid unit_grid(int n) { return VoxelGrid::spanning({{0, 0, 0}, {1, 1, 1}}, {n, n, n}); }

TraceVolume build(const std::vector<Streamline>& lines, const VoxelGrid& g, double band,
                  int threads = 2) {
    TraceVolumeOptions o;
    o.band = band;
    o.threads = threads;
    return build_trace_volume(lines, g, o);
}

// (d, l, U, V) of voxel p against one segment, from the definitions: the nearest point by the
// textbook projection (a division), eq. (1)'s tangent, the interpolated up vector made
// perpendicular to it (or the documented fallback axis), x = u × t, eq. (4).
struct Reference {
    double d = std::numeric_limits<double>::infinity();
    double l = 0, u = 0, v = 0;
    bool frame = true;  // false where the line gives no tangent at all
};

Reference reference(const Streamline& line, std::size_t s, const Vec3& p) {
    const auto& pts = line.points;
    const StreamlinePoint& pa = pts[s];
    const StreamlinePoint& pb = pts.size() == 1 ? pts[s] : pts[s + 1];
    const Vec3 ab = pb.position - pa.position;
    const double len2 = dot(ab, ab);
    const double t = len2 > 0 ? std::clamp(dot(p - pa.position, ab) / len2, 0.0, 1.0) : 0.0;
    const Vec3 q = pa.position + ab * t;
    Reference r;
    r.d = distance(p, q);
    r.l = pa.l + t * (pb.l - pa.l);
    Vec3 tangent = normalize(normalize(pa.velocity) * (1 - t) + normalize(pb.velocity) * t);
    if (length(tangent) == 0) tangent = normalize(ab);
    if (length(tangent) == 0) {
        r.frame = false;
        return r;
    }
    Vec3 up = pa.up * (1 - t) + pb.up * t;
    up = up - tangent * dot(up, tangent);
    if (length(up) > 1e-6) {
        up = normalize(up);
    } else {
        const double c[3] = {std::abs(tangent.x), std::abs(tangent.y), std::abs(tangent.z)};
        const int axis = c[0] <= c[1] && c[0] <= c[2] ? 0 : (c[1] <= c[2] ? 1 : 2);
        Vec3 e;
        e[axis] = 1;
        up = normalize(e - tangent * dot(e, tangent));
    }
    const Vec3 x = cross(up, tangent);
    r.u = dot(p - q, x);
    r.v = dot(p - q, up);
    // (U, V) has the length d, but past the line's two ends (the round caps).
    const std::size_t last = pts.size() < 2 ? 0 : pts.size() - 2;
    const bool end = (t <= 0 && s == 0) || (t >= 1 && s == last);
    const double rho = std::hypot(r.u, r.v);
    if (!end && rho > 1e-6 * r.d) {
        r.u *= r.d / rho;
        r.v *= r.d / rho;
    }
    return r;
}

struct Counts {
    std::size_t inside = 0, empty = 0, frames = 0;
};

// Every voxel against every segment. d must be the least distance to float rounding; the
// line, l, U and V those of one of the segments within 1e-9 voxel of it (a voxel nearest a
// shared vertex is equally near both segments, with the same l, U, V); voxels nearer than
// the band (by 1e-9 of it) inside, farther empty, with the empty encoding.
void expect_matches_brute_force(const TraceVolume& tv, const std::vector<Streamline>& lines,
                                double band, Counts* counts = nullptr) {
    const VoxelGrid& g = tv.grid;
    const double voxel = min_component(g.spacing);
    Counts local;
    Counts& c = counts ? *counts : local;
    struct Seg {
        Vec3 a, ab;
        std::size_t line, index;
    };
    std::vector<Seg> segs;
    for (std::size_t li = 0; li < lines.size(); ++li) {
        const auto& pts = lines[li].points;
        for (std::size_t s = 0; s < (pts.size() < 2 ? pts.size() : pts.size() - 1); ++s) {
            const Vec3 a = pts[s].position;
            segs.push_back({a, (pts.size() == 1 ? a : pts[s + 1].position) - a, li, s});
        }
    }
    auto dist = [](const Seg& s, const Vec3& p) {
        const double len2 = dot(s.ab, s.ab);
        const double t = len2 > 0 ? std::clamp(dot(p - s.a, s.ab) / len2, 0.0, 1.0) : 0.0;
        return distance(p, s.a + s.ab * t);
    };
    for (int k = 0; k < g.dims.z; ++k) {
        for (int j = 0; j < g.dims.y; ++j) {
            for (int i = 0; i < g.dims.x; ++i) {
                const std::size_t v = g.index(i, j, k);
                const Vec3 p = g.position(i, j, k);
                double best = std::numeric_limits<double>::infinity();
                for (const Seg& s : segs) best = std::min(best, dist(s, p));
                if (best >= band * (1 + 1e-9)) {
                    ++c.empty;
                    ASSERT_EQ(tv.line[v], -1) << i << " " << j << " " << k << " d " << best;
                    ASSERT_EQ(tv.d[v], tv.band);
                    ASSERT_EQ(tv.l[v], 0.0f);
                    ASSERT_EQ(tv.u[v], 0.0f);
                    ASSERT_EQ(tv.v[v], 0.0f);
                    continue;
                }
                if (best > band * (1 - 1e-9)) continue;  // at the band's edge: either way
                ++c.inside;
                ASSERT_GE(tv.line[v], 0) << i << " " << j << " " << k << " d " << best;
                ASSERT_NEAR(tv.d[v], best, 1.2e-7 * best + 1e-9 * voxel)
                    << i << " " << j << " " << k;
                bool matched = false, frame = false;
                for (const Seg& s : segs) {
                    if (tv.line[v] != int(s.line) || dist(s, p) > best + 1e-9 * voxel) continue;
                    const Reference r = reference(lines[s.line], s.index, p);
                    frame = r.frame;
                    matched = std::abs(tv.l[v] - r.l) <= 1e-6 &&
                              (!r.frame || (std::abs(tv.u[v] - r.u) <= 1e-6 * voxel &&
                                            std::abs(tv.v[v] - r.v) <= 1e-6 * voxel));
                    if (matched) break;
                }
                ASSERT_TRUE(matched) << i << " " << j << " " << k << " line " << tv.line[v] << " l "
                                     << tv.l[v] << " U " << tv.u[v] << " V " << tv.v[v];
                c.frames += frame;
            }
        }
    }
}

TEST(TraceVolume, MatchesBruteForceOnTornadoLines) {
    const std::vector<Streamline> lines = tornado_lines(24, 6, 150);
    const VoxelGrid g = unit_grid(24);
    const double band = 3.0 / 23;
    const TraceVolume tv = build(lines, g, band);
    Counts c;
    expect_matches_brute_force(tv, lines, band, &c);
    // Both kinds of voxel occur in numbers, and every inside voxel had a frame.
    EXPECT_GT(c.inside, g.count() / 10);
    EXPECT_GT(c.empty, g.count() / 10);
    EXPECT_EQ(c.frames, c.inside);
    std::size_t inside = 0;
    for (std::int32_t l : tv.line) inside += l >= 0;
    EXPECT_EQ(tv.inside, inside);
    EXPECT_GT(tv.segments, 200u);
}

TEST(TraceVolume, RenderBandHoldsEveryCellARaycasterDrawsFromExactly) {
    // Wherever a trilinear cell has a corner whose binary16 d is below draw_reach(T) (the only
    // cells that can draw), all eight corners and the neighbours eq. (6) differences them with are inside
    // the band: no empty voxel's (T, 0, 0, 0) enters a drawn sample, its normal or its l, U, V.
    const std::vector<Streamline> lines = tornado_lines(24, 6, 150);
    const VoxelGrid g = unit_grid(40);
    const double t = 1.5 / 39;  // a thin tube: the margin is most of the band
    const TraceVolume tv = build(lines, g, render_band(t, g));
    const std::vector<std::uint16_t> half = tv.rgba16f();
    const Dims n = g.dims;
    std::size_t cells = 0;
    for (int k = 0; k + 1 < n.z; ++k) {
        for (int j = 0; j + 1 < n.y; ++j) {
            for (int i = 0; i + 1 < n.x; ++i) {
                bool draws = false;
                for (int c = 0; c < 8; ++c) {
                    const std::size_t v = g.index(i + (c & 1), j + (c >> 1 & 1), k + (c >> 2));
                    draws = draws || half_to_float(half[4 * v]) < float(draw_reach(t, g));
                }
                if (!draws) continue;
                ++cells;
                for (int c = 0; c < 8; ++c) {
                    for (int a = -1; a <= 1; ++a) {
                        for (int axis = 0; axis < 3; ++axis) {
                            int at[3] = {i + (c & 1), j + (c >> 1 & 1), k + (c >> 2)};
                            at[axis] = std::clamp(at[axis] + a, 0, n[axis] - 1);
                            ASSERT_GE(tv.line[g.index(at[0], at[1], at[2])], 0)
                                << "cell " << i << " " << j << " " << k;
                        }
                    }
                }
            }
        }
    }
    EXPECT_GT(cells, 1000u);
    // With a band of T the outer corners are empty (what made the strips step, issue 16).
    const TraceVolume narrow = build(lines, g, t);
    std::size_t empty_corners = 0;
    for (int k = 0; k + 1 < n.z; ++k)
        for (int j = 0; j + 1 < n.y; ++j)
            for (int i = 0; i + 1 < n.x; ++i) {
                int inside = 0;
                for (int c = 0; c < 8; ++c)
                    inside +=
                        narrow.line[g.index(i + (c & 1), j + (c >> 1 & 1), k + (c >> 2))] >= 0;
                if (inside > 0 && inside < 8) ++empty_corners;
            }
    EXPECT_GT(empty_corners, cells / 4);
}

// Crossing lines, lines on and beyond the grid's faces, zero-length segments, a single-point
// line, an empty line, one long diagonal and an exact duplicate, on an anisotropic grid that is
// not at the origin; the lines carry no up vector (the fallback frame) except line 1.
VoxelGrid edge_case_grid() { return {{28, 24, 20}, {-0.05, 0.02, 0.1}, {0.04, 0.045, 0.05}}; }

std::vector<Streamline> edge_case_lines() {
    const VoxelGrid g = edge_case_grid();
    return {
        polyline({{0.1, 0.5, 0.5}, {0.5, 0.5, 0.5}, {0.9, 0.5, 0.5}}),
        polyline({{0.5, 0.1, 0.5}, {0.5, 0.5, 0.5}, {0.5, 0.9, 0.5}}, {0, 0, 1}),  // crosses 0
        polyline({{0.2, 0.2, 0.8}, {0.8, 0.8, 0.2}}),
        polyline({g.position(0, 0, 0), g.position(27, 0, 0), g.position(27, 23, 0)}),  // edges
        polyline({{-0.5, 0.3, 0.3}, {0.3, 0.3, 1.4}}),  // partly outside
        polyline({{0.3, 0.7, 0.2}, {0.3, 0.7, 0.2}, {0.35, 0.75, 0.25}, {0.35, 0.75, 0.25}}),
        polyline({{0.7, 0.2, 0.3}}),                         // a single point
        polyline({}),                                        // no point: takes index 7, no segment
        polyline({{0.05, 0.95, 0.05}, {0.95, 0.05, 0.95}}),  // one long diagonal
        polyline({{0.2, 0.2, 0.8}, {0.8, 0.8, 0.2}}),        // duplicate of line 2
        polyline({{2, 2, 2}, {3, 2, 2}}),                    // far outside: no voxel
        polyline({{-0.2, 0.6, 0.6}, {-0.14, 0.6, 0.6}}),     // outside, band reaches in
    };
}

TEST(TraceVolume, MatchesBruteForceOnEdgeCases) {
    const std::vector<Streamline> lines = edge_case_lines();
    for (double band : {0.12, 0.031}) {
        const TraceVolume tv = build(lines, edge_case_grid(), band);
        Counts c;
        expect_matches_brute_force(tv, lines, band, &c);
        EXPECT_GT(c.inside, band > 0.1 ? 2000u : 200u);
        EXPECT_EQ(tv.segments, 2u + 2 + 1 + 2 + 1 + 3 + 1 + 0 + 1 + 1 + 1 + 1);
        // Exact ties go to the lower line: the duplicate never wins.
        for (std::int32_t l : tv.line) ASSERT_NE(l, 9);
        const std::int32_t far = 10, near_outside = 11;
        EXPECT_EQ(std::count(tv.line.begin(), tv.line.end(), far), 0);
        if (band > 0.1) {
            EXPECT_GT(std::count(tv.line.begin(), tv.line.end(), near_outside), 0);
        }
    }
}

// Short segments in every direction, nearly parallel to the rows, degenerate (one of length
// 1e-160, whose square underflows) and grazing voxels: the rasterisation's capsule sections
// must never lose a voxel within the band.
TEST(TraceVolume, MatchesBruteForceOnRandomSegments) {
    std::uint64_t state = 0x9e3779b97f4a7c15ull;
    auto next = [&] {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        return double(state >> 11) * 0x1p-53;
    };
    std::vector<Streamline> lines;
    for (int i = 0; i < 40; ++i) {
        const Vec3 a{next(), next(), next()};
        Vec3 d{next() - 0.5, next() - 0.5, next() - 0.5};
        if (i % 5 == 1) d = {d.x, 1e-9 * d.y, 1e-12 * d.z};  // nearly along x
        if (i % 5 == 2) d = {1e-10 * d.x, d.y, 0};           // nearly along y, in a plane
        if (i % 7 == 3) d = d * 1e-160;
        lines.push_back(polyline({a, a + d * 0.4, a + d * 0.5}, {0, 1, 0}));
    }
    // Rows through voxel centres exactly one band from an axis-parallel segment.
    lines.push_back(polyline({{0.2, 0.5, 0.5}, {0.8, 0.5, 0.5}}));
    const VoxelGrid g = unit_grid(20);
    for (double band : {0.05, 0.5 / 19 + 1e-14, 2.0 / 19}) {
        const TraceVolume tv = build(lines, g, band);
        expect_matches_brute_force(tv, lines, band);
    }
}

TEST(TraceVolume, StraightLineHasClosedForm) {
    // A line along +z at (x0, y0) from z = 0.2 to 0.8: d is the distance to the axis (or the
    // nearer end), l = (z - 0.2) / 0.6 clamped, and with up = +y the frame is (x, y, z), so
    // U = x - x0, V = y - y0; with up = +x it is (-y, x, z): U = -(y - y0), V = x - x0.
    const double x0 = 0.4537, y0 = 0.5121, band = 0.2;
    const VoxelGrid g = unit_grid(21);
    for (int variant = 0; variant < 2; ++variant) {
        const Vec3 up = variant == 0 ? Vec3{0, 1, 0} : Vec3{1, 0, 0};
        const std::vector<Streamline> lines = {
            polyline({{x0, y0, 0.2}, {x0, y0, 0.35}, {x0, y0, 0.5}, {x0, y0, 0.8}}, up)};
        const TraceVolume tv = build(lines, g, band);
        std::size_t checked = 0;
        for (int k = 0; k < g.dims.z; ++k) {
            for (int j = 0; j < g.dims.y; ++j) {
                for (int i = 0; i < g.dims.x; ++i) {
                    const Vec3 p = g.position(i, j, k);
                    const double dx = p.x - x0, dy = p.y - y0;
                    const double zc = std::clamp(p.z, 0.2, 0.8);
                    const double d = std::sqrt(dx * dx + dy * dy + (p.z - zc) * (p.z - zc));
                    const std::size_t v = g.index(i, j, k);
                    if (d >= band) {
                        ASSERT_EQ(tv.line[v], -1);
                        continue;
                    }
                    ASSERT_EQ(tv.line[v], 0);
                    ASSERT_NEAR(tv.d[v], d, 1e-7);
                    ASSERT_NEAR(tv.l[v], (zc - 0.2) / 0.6, 1e-6);
                    ASSERT_NEAR(tv.u[v], variant == 0 ? dx : -dy, 1e-7);
                    ASSERT_NEAR(tv.v[v], variant == 0 ? dy : dx, 1e-7);
                    ++checked;
                }
            }
        }
        EXPECT_GT(checked, 800u);
    }
}

template <typename T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(TraceVolume, SameBytesForAnyThreadCount) {
    std::vector<Streamline> lines = tornado_lines(32, 8, 300);
    for (const Streamline& l : edge_case_lines()) lines.push_back(l);  // ties included
    const VoxelGrid g = unit_grid(40);
    const TraceVolume one = build(lines, g, 0.06, 1);
    ASSERT_GT(one.inside, 0u);
    for (int threads : {2, 5}) {
        const TraceVolume tv = build(lines, g, 0.06, threads);
        EXPECT_TRUE(same_bytes(one.d, tv.d));
        EXPECT_TRUE(same_bytes(one.l, tv.l));
        EXPECT_TRUE(same_bytes(one.u, tv.u));
        EXPECT_TRUE(same_bytes(one.v, tv.v));
        EXPECT_TRUE(same_bytes(one.line, tv.line));
        EXPECT_EQ(one.inside, tv.inside);
        EXPECT_TRUE(same_bytes(one.rgba16f(1), tv.rgba16f(threads)));
        EXPECT_TRUE(same_bytes(distance_gradient(one, 1), distance_gradient(tv, threads)));
    }
}

TEST(TraceVolume, EmptyEncodingAndHalfLayout) {
    const double band = 3.0 / 127;  // not a half: the empty d rounds up
    const VoxelGrid g = unit_grid(16);
    // No line at all: every voxel empty.
    const TraceVolume none = build({}, g, band);
    EXPECT_EQ(none.inside, 0u);
    for (std::size_t v = 0; v < g.count(); ++v) {
        ASSERT_EQ(none.line[v], -1);
        ASSERT_EQ(none.d[v], float(band));
    }
    const double x0 = 7.0 / 15 + 0.01;  // a voxel column 0.15 voxel off the line
    const TraceVolume tv = build({polyline({{x0, x0, 0.1}, {x0, x0, 0.9}}, {0, 1, 0})}, g, band);
    EXPECT_GT(tv.inside, 0u);
    EXPECT_LT(tv.inside, g.count());
    EXPECT_EQ(tv.memory_bytes(), g.count() * TraceVolume::kBytesPerVoxel);
    const std::vector<std::uint16_t> h = tv.rgba16f();
    ASSERT_EQ(h.size() * 2, g.count() * TraceVolume::kHalfBytesPerVoxel);
    for (std::size_t v = 0; v < g.count(); ++v) {
        const float d = half_to_float(h[4 * v]);
        if (tv.line[v] < 0) {
            // The renderer's outside test d >= band holds for the uploaded value.
            ASSERT_GE(d, tv.band);
            ASSERT_EQ(h[4 * v], float_to_half_up(tv.band));
            ASSERT_EQ(h[4 * v + 1] | h[4 * v + 2] | h[4 * v + 3], 0);
        } else {
            ASSERT_LT(d, tv.band);  // none of these sit within a half ulp of the band
            ASSERT_EQ(h[4 * v], float_to_half(tv.d[v]));
            ASSERT_EQ(h[4 * v + 1], float_to_half(tv.l[v]));
            ASSERT_EQ(h[4 * v + 2], float_to_half(tv.u[v]));
            ASSERT_EQ(h[4 * v + 3], float_to_half(tv.v[v]));
        }
    }
}

TEST(TraceVolume, GradientOfALineAlongZIsRadial) {
    // d = r from the z axis through (x0, y0): eq. (6)'s central differences approximate the
    // radial unit vector; their error is h^2/6 times the third derivatives of r, together
    // (h^2 / (2 r^2)) |sin θ cos θ| <= h^2 / (4 r^2), so 0.3 (h/r)^2 allows for the next order.
    // On the line itself and where a difference reaches past the band's clamp they are not a
    // gradient of r, so voxels with r < 2h or r > band - 2h are left out.
    const double x0 = 0.4611, y0 = 0.5237, band = 0.3;
    const VoxelGrid g = unit_grid(33);
    const double h = g.spacing.x;
    const TraceVolume tv =
        build({polyline({{x0, y0, -0.5}, {x0, y0, 0.3}, {x0, y0, 1.5}}, {1, 0, 0})}, g, band);
    const std::vector<float> grad = distance_gradient(tv);
    ASSERT_EQ(grad.size(), 3 * g.count());
    std::size_t checked = 0;
    double worst = 0;
    for (int k = 1; k + 1 < g.dims.z; ++k) {
        for (int j = 1; j + 1 < g.dims.y; ++j) {
            for (int i = 1; i + 1 < g.dims.x; ++i) {
                const Vec3 p = g.position(i, j, k);
                const double r = std::hypot(p.x - x0, p.y - y0);
                if (r < 2 * h || r > band - 2 * h) continue;
                const std::size_t v = g.index(i, j, k);
                const Vec3 want{(p.x - x0) / r, (p.y - y0) / r, 0};
                const Vec3 got{grad[3 * v], grad[3 * v + 1], grad[3 * v + 2]};
                worst = std::max(worst, distance(got, want) / (0.3 * h * h / (r * r) + 1e-5));
                ++checked;
            }
        }
    }
    EXPECT_GT(checked, 5000u);
    EXPECT_LE(worst, 1.0);  // the error over its bound, at the worst voxel
    EXPECT_GT(worst, 0.3);  // and the bound is not loose
    // Beyond the band d is flat: zero gradient.
    const std::size_t corner = g.index(0, 0, 16);
    EXPECT_EQ(tv.line[corner], -1);
    EXPECT_EQ(grad[3 * corner] + grad[3 * corner + 1] + grad[3 * corner + 2], 0.0f);
}

TEST(TraceVolume, RejectsBadInput) {
    auto kind_of = [](auto&& f) {
        try {
            f();
        } catch (const Error& e) {
            return e.kind();
        }
        return ErrorKind::Internal;  // no error
    };
    const std::vector<Streamline> good = {polyline({{0, 0, 0}, {1, 0, 0}})};
    EXPECT_EQ(kind_of([&] { build(good, unit_grid(4), 0); }), ErrorKind::InvalidArgument);
    EXPECT_EQ(kind_of([&] { build(good, unit_grid(4), -1); }), ErrorKind::InvalidArgument);
    EXPECT_EQ(kind_of([&] { build(good, unit_grid(4), NAN); }), ErrorKind::InvalidArgument);
    EXPECT_EQ(kind_of([&] { build(good, unit_grid(4), 1e300); }), ErrorKind::InvalidArgument);
    EXPECT_EQ(kind_of([&] {
                  build(good, {{4, 4, 4}, {0, 0, 0}, {1, 0, 1}}, 0.1);
              }),
              ErrorKind::InvalidArgument);
    // Refused before allocating: 10^15 voxels.
    EXPECT_EQ(kind_of([&] {
                  build(good, {{100000, 100000, 100000}, {}, {1, 1, 1}}, 0.1);
              }),
              ErrorKind::LimitExceeded);
    TraceVolumeOptions small;
    small.band = 0.1;
    small.memory_limit = 1000;
    EXPECT_EQ(kind_of([&] { build_trace_volume(good, unit_grid(16), small); }),
              ErrorKind::LimitExceeded);
    std::vector<Streamline> bad = {good[0], polyline({{0, 0, 0}, {NAN, 0, 0}})};
    EXPECT_EQ(kind_of([&] { build(bad, unit_grid(4), 0.1); }), ErrorKind::InvalidArgument);
    bad[1] = polyline({{0, 0, 0}, {0.5, 0, 0}});
    bad[1].points[1].l = INFINITY;
    EXPECT_EQ(kind_of([&] { build(bad, unit_grid(4), 0.1); }), ErrorKind::InvalidArgument);
    // A non-finite up vector is no error: the fallback frame takes over.
    bad[1].points[1].l = 1;
    bad[1].points[1].up = {NAN, 0, 0};
    EXPECT_EQ(kind_of([&] { build(bad, unit_grid(4), 0.1); }), ErrorKind::Internal);
}

TEST(TraceVolume, ChargesTheVolumeAndReleasesItsScratch) {
    const std::vector<Streamline> lines = tornado_lines(24, 6, 150);
    const VoxelGrid g = unit_grid(32);
    MemoryBudget budget(std::uint64_t(1) << 30);
    TraceVolumeOptions o;
    o.band = 0.1;
    o.control.budget = &budget;
    const TraceVolume tv = build_trace_volume(lines, g, o);
    EXPECT_EQ(budget.used(), g.count() * TraceVolume::kBytesPerVoxel);
    EXPECT_GT(budget.peak(), budget.used());  // the segment table and the binning
    // The same volume as without a control.
    EXPECT_EQ(tv.d, build(lines, g, 0.1).d);
    // A budget without room for the volume stops the build before it is allocated.
    MemoryBudget small(g.count() * TraceVolume::kBytesPerVoxel / 2);
    o.control.budget = &small;
    try {
        build_trace_volume(lines, g, o);
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded);
        EXPECT_EQ(e.context(), "trace volume");
    }
}

TEST(TraceVolume, ABuildAndTheGradientStopWhenCancelled) {
    const std::vector<Streamline> lines = tornado_lines(24, 6, 150);
    std::atomic<bool> cancel{true};
    TraceVolumeOptions o;
    o.band = 0.1;
    o.control.cancel = &cancel;
    auto kind_of = [](auto&& f) {
        try {
            f();
        } catch (const Error& e) {
            return e.kind();
        }
        return ErrorKind::Internal;  // no error
    };
    EXPECT_EQ(kind_of([&] { build_trace_volume(lines, unit_grid(32), o); }), ErrorKind::Cancelled);
    const TraceVolume tv = build(lines, unit_grid(32), 0.1);
    EXPECT_EQ(kind_of([&] { distance_gradient(tv, 2, o.control); }), ErrorKind::Cancelled);
}

using TraceVolumeVti = test_support::ScratchDirTest;

TEST_F(TraceVolumeVti, WritesEveryArray) {
    const TraceVolume tv =
        build({polyline({{0.5, 0.5, 0.1}, {0.5, 0.5, 0.9}}, {0, 1, 0})}, unit_grid(8), 0.2);
    const std::vector<float> grad = distance_gradient(tv);
    const std::string path = (dir_ / "trace.vti").string();
    write_trace_volume_vti(path, tv, &grad);
    std::ifstream in(path, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    const std::string s = text.str();
    for (const char* name : {"\"d\"", "\"l\"", "\"U\"", "\"V\"", "\"line\"", "\"gradient\""}) {
        EXPECT_NE(s.find(std::string("Name=") + name), std::string::npos) << name;
    }
    // Five scalar arrays of 4-byte values and one 3-vector, each with an 8-byte size header.
    EXPECT_GT(s.size(), 8u * 8 * 8 * 4 * 8);
}

}  // namespace
}  // namespace tracevol
