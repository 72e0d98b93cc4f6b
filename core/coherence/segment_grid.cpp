#include "core/coherence/segment_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "core/util/error.h"

namespace tracevol {

namespace {

// Unit field direction at a point, or the zero vector.
Vec3 unit_velocity(const StreamlinePoint& p) { return normalize(p.velocity); }

bool is_zero(const Vec3& v) { return v.x == 0 && v.y == 0 && v.z == 0; }

}  // namespace

void SegmentTable::append(const Streamline& line) {
    const std::vector<StreamlinePoint>& pts = line.points;
    const std::size_t n = pts.size();
    const std::size_t count = n == 0 ? 0 : (n == 1 ? 1 : n - 1);
    if (segments.size() + count >
        static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
        throw Error(ErrorKind::LimitExceeded, "streamlines",
                    "more than 2^31 - 1 segments in one streamline set");
    }
    for (std::size_t i = 0; i < n; ++i) {
        if (!is_finite(pts[i].position)) {
            throw Error(
                ErrorKind::InvalidArgument,
                "streamline " + std::to_string(line_count()) + ", point " + std::to_string(i),
                "position is not finite");
        }
    }
    const auto line_id = static_cast<std::int32_t>(line_count());
    // Direction of the line at point i where the field gives none (a critical end point): the
    // next non-degenerate segment, else the previous one.
    auto point_tangent = [&](std::size_t i) {
        Vec3 t = unit_velocity(pts[i]);
        if (!is_zero(t)) return t;
        if (i + 1 < n) t = normalize(pts[i + 1].position - pts[i].position);
        if (is_zero(t) && i > 0) t = normalize(pts[i].position - pts[i - 1].position);
        return t;
    };
    Vec3 prev_tangent = n > 0 ? point_tangent(0) : Vec3{};
    for (std::size_t i = 0; i < count; ++i) {
        const Vec3 a = pts[i].position;
        const Vec3 b = n == 1 ? a : pts[i + 1].position;
        Segment s{a, b - a, 0};
        const double len2 = dot(s.ab, s.ab);
        if (len2 > 0 && std::isfinite(1 / len2)) s.inv_len2 = 1 / len2;
        const Vec3 next_tangent = n == 1 ? prev_tangent : point_tangent(i + 1);
        segments.push_back(s);
        this->line.push_back(line_id);
        index.push_back(static_cast<std::int32_t>(i));
        tangent_a.push_back(prev_tangent);
        tangent_b.push_back(next_tangent);
        prev_tangent = next_tangent;
    }
    line_begin.push_back(segments.size());
}

void SegmentTable::truncate(int lines) {
    const std::size_t n = line_begin[lines];
    segments.resize(n);
    line.resize(n);
    index.resize(n);
    tangent_a.resize(n);
    tangent_b.resize(n);
    line_begin.resize(lines + 1);
}

Vec3 SegmentTable::tangent(std::int32_t id, double t) const {
    const Vec3 v = normalize(tangent_a[id] * (1 - t) + tangent_b[id] * t);  // eq. (1)
    return is_zero(v) ? normalize(segments[id].ab) : v;
}

SegmentGrid::SegmentGrid(const std::vector<Segment>& segments, std::int32_t first,
                         std::int32_t last, const Box& box, Vec3 cell)
    : first_(first), last_(last), lo_(box.lo) {
    // About two million buckets at most: beyond that the grid would cost more than it saves.
    constexpr double kMaxBuckets = 2.0 * 1024 * 1024;
    const Vec3 size = box.size();
    for (;;) {
        double total = 1;
        for (int a = 0; a < 3; ++a) {
            n_[a] = std::max(1, static_cast<int>(std::ceil(size[a] / cell[a])));
            total *= n_[a];
        }
        if (total <= kMaxBuckets) break;
        cell = cell * 2;
    }
    cell_ = cell;
    for (int a = 0; a < 3; ++a) inv_cell_[a] = 1 / cell[a];
    min_cell_ = min_component(cell);

    // A segment goes into every bucket that one of its pieces' bounding boxes overlaps; pieces
    // no longer than a bucket keep a long diagonal segment from filling its whole bounding box.
    std::vector<std::pair<std::uint32_t, std::int32_t>> entries;  // (bucket, id)
    std::vector<std::uint32_t> buckets;
    for (std::int32_t id = first; id < last; ++id) {
        const Segment& s = segments[id];
        const int pieces =
            std::max(1, static_cast<int>(std::min(1e6, std::ceil(length(s.ab) / min_cell_))));
        buckets.clear();
        for (int p = 0; p < pieces; ++p) {
            const Vec3 u = s.a + s.ab * (double(p) / pieces);
            const Vec3 v = p + 1 == pieces ? s.a + s.ab : s.a + s.ab * (double(p + 1) / pieces);
            int lo[3], hi[3];
            for (int a = 0; a < 3; ++a) {
                lo[a] = bucket_of(std::min(u[a], v[a]), a);
                hi[a] = bucket_of(std::max(u[a], v[a]), a);
            }
            for (int z = lo[2]; z <= hi[2]; ++z) {
                for (int y = lo[1]; y <= hi[1]; ++y) {
                    for (int x = lo[0]; x <= hi[0]; ++x) {
                        buckets.push_back(static_cast<std::uint32_t>((z * n_[1] + y) * n_[0] + x));
                    }
                }
            }
        }
        std::sort(buckets.begin(), buckets.end());
        buckets.erase(std::unique(buckets.begin(), buckets.end()), buckets.end());
        for (std::uint32_t b : buckets) entries.push_back({b, id});
    }
    const std::size_t bucket_count = static_cast<std::size_t>(n_[0]) * n_[1] * n_[2];
    offsets_.assign(bucket_count + 1, 0);
    for (const auto& e : entries) ++offsets_[e.first + 1];
    for (std::size_t b = 0; b < bucket_count; ++b) offsets_[b + 1] += offsets_[b];
    ids_.resize(entries.size());
    std::vector<std::uint32_t> fill(offsets_.begin(), offsets_.end() - 1);
    for (const auto& e : entries) ids_[fill[e.first]++] = e.second;  // ids ascending per bucket

    for (int a = 0; a < 3; ++a) m_[a] = (n_[a] + kCoarse - 1) / kCoarse;
    const std::size_t coarse_count = static_cast<std::size_t>(m_[0]) * m_[1] * m_[2];
    auto coarse_of = [&](std::size_t b) {
        const std::size_t x = b % n_[0], y = b / n_[0] % n_[1], z = b / n_[0] / n_[1];
        return ((z / kCoarse) * m_[1] + y / kCoarse) * m_[0] + x / kCoarse;
    };
    coarse_offsets_.assign(coarse_count + 1, 0);
    for (std::size_t b = 0; b < bucket_count; ++b) {
        if (offsets_[b] != offsets_[b + 1]) ++coarse_offsets_[coarse_of(b) + 1];
    }
    for (std::size_t c = 0; c < coarse_count; ++c) coarse_offsets_[c + 1] += coarse_offsets_[c];
    occupied_.resize(coarse_offsets_[coarse_count]);
    std::vector<std::uint32_t> next(coarse_offsets_.begin(), coarse_offsets_.end() - 1);
    for (std::size_t b = 0; b < bucket_count; ++b) {
        if (offsets_[b] != offsets_[b + 1]) {
            occupied_[next[coarse_of(b)]++] = static_cast<std::uint32_t>(b);
        }
    }
}

}  // namespace tracevol
