#include "core/coherence/display_coherence.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "core/coherence/nearest_line_field.h"
#include "core/coherence/segment_grid.h"
#include "core/util/parallel.h"

namespace tracevol {

namespace {

constexpr int kSub = 3;                // sub-points per axis of a filtered voxel
constexpr float kVisibleJump = 0.02f;  // of c: 1% of the transfer function's red and green

// Whether a voxel whose nearest segment is neither voxel (i, j, k)'s nor one next to it on its
// line (another line, or another pass of the same line: the tornado's spirals), with a
// coherence that differs visibly, lies among its 26 neighbours. Sets `candidates` to the
// nearest segments of the neighbourhood and each one's neighbours on its line, sorted, once each.
bool near_a_boundary(const NearestLineField& nearest, const std::vector<float>& c,
                     const VoxelGrid& g, int i, int j, int k,
                     std::vector<std::int32_t>* candidates) {
    const std::size_t v = g.index(i, j, k);
    const std::int32_t own = nearest.segment_id()[v];
    if (own < 0) return false;
    bool boundary = false;
    candidates->clear();
    const SegmentTable& table = nearest.segments();
    for (int z = std::max(k - 1, 0); z <= std::min(k + 1, g.dims.z - 1); ++z)
        for (int y = std::max(j - 1, 0); y <= std::min(j + 1, g.dims.y - 1); ++y)
            for (int x = std::max(i - 1, 0); x <= std::min(i + 1, g.dims.x - 1); ++x) {
                const std::size_t n = g.index(x, y, z);
                const std::int32_t id = nearest.segment_id()[n];
                if (id < 0) continue;
                const bool apart = table.line[id] != table.line[own] || std::abs(id - own) > 1;
                if (apart && std::abs(c[n] - c[v]) > kVisibleJump) boundary = true;
                for (std::int32_t e = id - 1; e <= id + 1; ++e)
                    if (e >= 0 && std::size_t(e) < table.size() && table.line[e] == table.line[id])
                        candidates->push_back(e);
            }
    if (!boundary) return false;
    std::sort(candidates->begin(), candidates->end());
    candidates->erase(std::unique(candidates->begin(), candidates->end()), candidates->end());
    return true;
}

}  // namespace

std::vector<float> display_coherence(const FieldSampler& field, const NearestLineField& nearest,
                                     const CoherenceVolume& coherence,
                                     const CoherenceOptions& options) {
    const VoxelGrid& grid = nearest.grid();
    const std::vector<float>& exact = coherence.coherence();
    std::vector<float> out = exact;
    const SegmentTable& table = nearest.segments();
    if (table.size() == 0) return out;
    // The voxels near a visible boundary, and per voxel the segments that can be nearest to its
    // sub-points: those nearest to its neighbours and their neighbours on their lines (a point
    // of the cell lies among voxels whose nearest segments surround its own). The nearest found
    // is exact among them and all but exact overall: what a picture needs (seeding keeps the
    // exact per-voxel values).
    std::vector<std::uint32_t> filtered;
    std::vector<std::size_t> first_candidate{0};
    std::vector<std::int32_t> candidates, scratch;
    for (int k = 0; k < grid.dims.z; ++k) {
        options.control.throw_if_cancelled("display coherence");
        for (int j = 0; j < grid.dims.y; ++j)
            for (int i = 0; i < grid.dims.x; ++i)
                if (near_a_boundary(nearest, exact, grid, i, j, k, &scratch)) {
                    filtered.push_back(std::uint32_t(grid.index(i, j, k)));
                    candidates.insert(candidates.end(), scratch.begin(), scratch.end());
                    first_candidate.push_back(candidates.size());
                }
    }
    const double zero = options.zero_speed * field.max_speed();
    // Sub-point offsets in spacings: the centres of a 3 x 3 x 3 split of the voxel's cell (the
    // box the voxel stands for), along axes with more than one voxel.
    double offset[3][kSub];
    int subs[3];
    for (int a = 0; a < 3; ++a) {
        subs[a] = grid.dims[a] > 1 ? kSub : 1;
        for (int m = 0; m < subs[a]; ++m) offset[a][m] = subs[a] == 1 ? 0 : (m + 0.5) / kSub - 0.5;
    }
    parallel_for(
        filtered.size(), options.threads,
        [&](std::size_t begin, std::size_t end) {
            if (options.control.cancelled()) return;
            for (std::size_t f = begin; f < end; ++f) {
                const std::size_t v = filtered[f];
                const int i = int(v % grid.dims.x), j = int(v / grid.dims.x % grid.dims.y),
                          k = int(v / grid.dims.x / grid.dims.y);
                const Vec3 centre = grid.position(i, j, k);
                double sum = 0;
                int valid = 0;
                for (int mz = 0; mz < subs[2]; ++mz)
                    for (int my = 0; my < subs[1]; ++my)
                        for (int mx = 0; mx < subs[0]; ++mx) {
                            const Vec3 p = centre + Vec3{offset[0][mx] * grid.spacing.x,
                                                         offset[1][my] * grid.spacing.y,
                                                         offset[2][mz] * grid.spacing.z};
                            Vec3 u;
                            if (field.sample(p, &u) != SampleStatus::Ok || !is_finite(u) ||
                                length(u) <= zero)
                                continue;
                            // Ties go to the lowest id: the candidates are sorted.
                            double best = std::numeric_limits<double>::infinity(), best_t = 0;
                            std::int32_t best_id = -1;
                            for (std::size_t q = first_candidate[f]; q < first_candidate[f + 1];
                                 ++q) {
                                double t;
                                const std::int32_t id = candidates[q];
                                const double d2 = segment_distance2(table.segments[id], p, &t);
                                if (d2 < best) {
                                    best = d2;
                                    best_t = t;
                                    best_id = id;
                                }
                            }
                            if (best_id < 0) continue;
                            sum += dot(normalize(u), table.tangent(best_id, best_t));
                            ++valid;
                        }
                if (valid > 0) out[v] = float(sum / valid);
            }
        },
        64);
    options.control.throw_if_cancelled("display coherence");
    return out;
}

std::vector<float> resample_trilinear(const std::vector<float>& values, const VoxelGrid& from,
                                      const VoxelGrid& to, float outside,
                                      const StageControl& control) {
    std::vector<float> out(to.count(), outside);
    for (int k = 0; k < to.dims.z; ++k) {
        control.throw_if_cancelled("coherence resampling");
        for (int j = 0; j < to.dims.y; ++j)
            for (int i = 0; i < to.dims.x; ++i) {
                const Vec3 p = to.position(i, j, k);
                int c0[3];
                double w[3];
                bool inside = true;
                for (int a = 0; a < 3; ++a) {
                    const double f = (p[a] - from.origin[a]) / from.spacing[a];
                    const int last = from.dims[a] - 1;
                    if (f < -1e-6 || f > last + 1e-6) inside = false;
                    const double g = std::clamp(f, 0.0, double(last));
                    c0[a] = std::min(int(g), std::max(last - 1, 0));
                    w[a] = last > 0 ? g - c0[a] : 0;
                }
                if (!inside) continue;
                double sum = 0;
                for (int dz = 0; dz < 2; ++dz)
                    for (int dy = 0; dy < 2; ++dy)
                        for (int dx = 0; dx < 2; ++dx) {
                            const double weight = (dx ? w[0] : 1 - w[0]) * (dy ? w[1] : 1 - w[1]) *
                                                  (dz ? w[2] : 1 - w[2]);
                            if (weight == 0) continue;
                            sum +=
                                weight * values[from.index(std::min(c0[0] + dx, from.dims.x - 1),
                                                           std::min(c0[1] + dy, from.dims.y - 1),
                                                           std::min(c0[2] + dz, from.dims.z - 1))];
                        }
                out[to.index(i, j, k)] = float(sum);
            }
    }
    return out;
}

}  // namespace tracevol
