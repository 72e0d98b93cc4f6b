// The segments of a streamline set in one flat table (ids in (line, segment) order, so that
// comparing ids breaks distance ties by line, then segment) and a uniform bucket grid over a
// range of them with an exact ring search: the building blocks of the nearest-line field.
// Depends on core/math and core/streamline/streamline.h.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "core/math/vec3.h"
#include "core/streamline/streamline.h"

namespace tracevol {

// Segment from a to a + ab. A zero-length segment (a repeated point, or the one point of a
// single-point line) has inv_len2 = 0 and behaves as the point a.
struct Segment {
    Vec3 a, ab;
    double inv_len2 = 0;
};

// Squared distance from p to the segment and the parameter t in [0, 1] of the nearest point.
// The one distance formula of the nearest-line field: every path (full build, incremental
// update, ring search) calls it, so equal inputs give equal bits.
inline double segment_distance2(const Segment& s, const Vec3& p, double* t_out) {
    const Vec3 w = p - s.a;
    double t = dot(w, s.ab) * s.inv_len2;
    t = t > 0 ? (t < 1 ? t : 1) : 0;  // also maps a NaN product to 0
    const Vec3 d = w - s.ab * t;
    *t_out = t;
    return dot(d, d);
}

inline double segment_distance(const Segment& s, const Vec3& p) {
    double t;
    return std::sqrt(segment_distance2(s, p, &t));
}

struct SegmentTable {
    std::vector<Segment> segments;
    std::vector<std::int32_t> line;   // per segment: its line
    std::vector<std::int32_t> index;  // per segment: its index within the line
    // Unit tangents at the segment's two end points: the normalised field vector there, or the
    // direction of the line where the field vector is zero (eq. 1 interpolates between them).
    std::vector<Vec3> tangent_a, tangent_b;
    std::vector<std::size_t> line_begin{0};  // first segment of each line; one entry per line + 1

    int line_count() const { return static_cast<int>(line_begin.size()) - 1; }
    std::size_t size() const { return segments.size(); }

    // What one segment holds here (segment, line, index, two tangents), and how many a line
    // of n points gives.
    static constexpr std::size_t kBytesPerSegment =
        sizeof(Segment) + 2 * sizeof(std::int32_t) + 2 * sizeof(Vec3);
    static std::size_t segments_of(const Streamline& line) {
        const std::size_t n = line.points.size();
        return n == 0 ? 0 : (n == 1 ? 1 : n - 1);
    }

    // Appends a line's segments: n points give n - 1 segments, one point a zero-length one, none
    // no segment (the line still takes its index).
    void append(const Streamline& line);
    // Drops every line from index `lines` on (undoes appends).
    void truncate(int lines);

    // Unit tangent at parameter t of segment id: eq. (1), the linear interpolation of the end
    // points' unit tangents, normalised; the segment's direction where they cancel.
    Vec3 tangent(std::int32_t id, double t) const;
};

// Uniform buckets over a box, each holding the ids (from one contiguous id range of a
// SegmentTable) of the segments whose bounding box overlaps it, and over them coarse cells of
// kCoarse^3 buckets listing their non-empty buckets, so that a search far from every segment
// steps over empty space a coarse cell at a time.
class SegmentGrid {
public:
    SegmentGrid() = default;
    // `box` must contain every end point of segments [first, last). Buckets are `cell` world
    // units per axis, coarsened when that would make more than about two million.
    SegmentGrid(const std::vector<Segment>& segments, std::int32_t first, std::int32_t last,
                const Box& box, Vec3 cell);

    static constexpr int kCoarse = 4;  // buckets per coarse cell edge

    std::int32_t first() const { return first_; }
    std::int32_t last() const { return last_; }

    // Exact ring search around p: visits coarse cells in Chebyshev rings of growing radius, and
    // in each the non-empty buckets, and calls visit(id) once for every segment within reach()
    // of p (and for some farther ones), where reach() may shrink as segments are found. Cells
    // and buckets wholly beyond reach() are skipped; the search stops when the next ring lies
    // beyond it or the rings have covered the grid. `stamp` holds one slot per id of the
    // range; `stamp_value` must differ from every earlier query's.
    template <typename Visit, typename Reach>
    void ring_search(const Vec3& p, std::vector<std::uint32_t>& stamp, std::uint32_t stamp_value,
                     Visit&& visit, Reach&& reach) const;

private:
    int bucket_of(double x, int axis) const {
        const double f = std::floor((x - lo_[axis]) * inv_cell_[axis]);
        return f < 0 ? 0 : (f >= n_[axis] ? n_[axis] - 1 : static_cast<int>(f));
    }

    std::int32_t first_ = 0, last_ = 0;
    Vec3 lo_, cell_, inv_cell_;
    int n_[3] = {1, 1, 1};
    int m_[3] = {1, 1, 1};  // coarse cells per axis
    double min_cell_ = 0;
    std::vector<std::uint32_t> offsets_;  // CSR: bucket b holds ids_[offsets_[b] .. offsets_[b+1])
    std::vector<std::int32_t> ids_;
    // CSR: coarse cell c holds the non-empty buckets
    // occupied_[coarse_offsets_[c] .. coarse_offsets_[c+1]), ascending.
    std::vector<std::uint32_t> coarse_offsets_, occupied_;
};

template <typename Visit, typename Reach>
void SegmentGrid::ring_search(const Vec3& p, std::vector<std::uint32_t>& stamp,
                              std::uint32_t stamp_value, Visit&& visit, Reach&& reach) const {
    const int b0[3] = {bucket_of(p.x, 0), bucket_of(p.y, 1), bucket_of(p.z, 2)};
    const int c0[3] = {b0[0] / kCoarse, b0[1] / kCoarse, b0[2] / kCoarse};
    int r_max = 0;
    for (int a = 0; a < 3; ++a) r_max = std::max({r_max, c0[a], m_[a] - 1 - c0[a]});
    // Distance from p to the slab [lo, lo + width) along axis a.
    auto gap = [&](double lo, double width, int a) {
        return std::max({lo - p[a], 0.0, p[a] - (lo + width)});
    };
    auto visit_bucket = [&](std::uint32_t b) {
        const int x = static_cast<int>(b % n_[0]), y = static_cast<int>(b / n_[0] % n_[1]),
                  z = static_cast<int>(b / n_[0] / n_[1]);
        const double gx = gap(lo_[0] + x * cell_[0], cell_[0], 0);
        const double gy = gap(lo_[1] + y * cell_[1], cell_[1], 1);
        const double gz = gap(lo_[2] + z * cell_[2], cell_[2], 2);
        const double r = reach();
        if (gx * gx + gy * gy + gz * gz > r * r) return;
        for (std::uint32_t e = offsets_[b]; e < offsets_[b + 1]; ++e) {
            const std::int32_t id = ids_[e];
            std::uint32_t& s = stamp[id - first_];
            if (s == stamp_value) continue;
            s = stamp_value;
            visit(id);
        }
    };
    auto visit_coarse = [&](int x, int y, int z) {
        const std::size_t c = (static_cast<std::size_t>(z) * m_[1] + y) * m_[0] + x;
        const std::uint32_t begin = coarse_offsets_[c], end = coarse_offsets_[c + 1];
        if (begin == end) return;
        const double w[3] = {kCoarse * cell_[0], kCoarse * cell_[1], kCoarse * cell_[2]};
        const double gx = gap(lo_[0] + x * w[0], w[0], 0);
        const double gy = gap(lo_[1] + y * w[1], w[1], 1);
        const double gz = gap(lo_[2] + z * w[2], w[2], 2);
        const double r = reach();
        if (gx * gx + gy * gy + gz * gz > r * r) return;
        for (std::uint32_t e = begin; e < end; ++e) visit_bucket(occupied_[e]);
    };
    // p's own bucket first: where segments are dense it bounds reach() before the rest of its
    // coarse cell is looked at.
    visit_bucket(static_cast<std::uint32_t>(
        (static_cast<std::size_t>(b0[2]) * n_[1] + b0[1]) * n_[0] + b0[0]));
    for (int r = 0; r <= r_max; ++r) {
        const int x_lo = std::max(0, c0[0] - r), x_hi = std::min(m_[0] - 1, c0[0] + r);
        const int y_lo = std::max(0, c0[1] - r), y_hi = std::min(m_[1] - 1, c0[1] + r);
        const int z_lo = std::max(0, c0[2] - r), z_hi = std::min(m_[2] - 1, c0[2] + r);
        for (int z = z_lo; z <= z_hi; ++z) {
            const bool z_face = std::abs(z - c0[2]) == r;
            for (int y = y_lo; y <= y_hi; ++y) {
                if (z_face || std::abs(y - c0[1]) == r) {
                    for (int x = x_lo; x <= x_hi; ++x) visit_coarse(x, y, z);
                } else {
                    if (c0[0] - r >= 0) visit_coarse(c0[0] - r, y, z);
                    if (r > 0 && c0[0] + r < m_[0]) visit_coarse(c0[0] + r, y, z);
                }
            }
        }
        // Every unvisited segment lies wholly in coarse cells at least r + 1 rings out, so at
        // least r whole cells away from p along some axis.
        if (r * kCoarse * min_cell_ > reach()) return;
    }
}

}  // namespace tracevol
