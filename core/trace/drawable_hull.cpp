#include "core/trace/drawable_hull.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"
#include "core/util/parallel.h"

namespace tracevol {

namespace {

// Block b's box along one axis: from its first cell's lower voxel to its last cell's upper.
void block_span(const DistanceBlocks& b, int axis, int index, double& lo, double& hi) {
    const int n = b.fine.dims[axis];
    lo = b.fine.origin[axis] + double(index) * b.factor * b.fine.spacing[axis];
    hi = b.fine.origin[axis] +
         double(std::min((index + 1) * b.factor, n - 1)) * b.fine.spacing[axis];
}

}  // namespace

DistanceBlocks distance_blocks(const float* d, const VoxelGrid& fine, int factor, int threads) {
    if (factor < 1) throw Error(ErrorKind::InvalidArgument, "drawable hull", "factor must be >= 1");
    DistanceBlocks b;
    b.fine = fine;
    b.factor = factor;
    auto blocks = [&](int n) { return std::max(1, (n - 2) / factor + 1); };
    b.dims = {blocks(fine.dims.x), blocks(fine.dims.y), blocks(fine.dims.z)};
    // The least over each block's voxel range, one axis at a time: x, then y, then z.
    const Dims n = fine.dims;
    auto range = [&](int block, int count) {
        return std::pair<int, int>{block * factor, std::min(block * factor + factor, count - 1)};
    };
    std::vector<float> in_x(std::size_t(b.dims.x) * n.y * n.z);
    parallel_for(std::size_t(n.z), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t k = begin; k < end; ++k)
            for (int j = 0; j < n.y; ++j) {
                const float* row = d + fine.index(0, j, int(k));
                for (int bi = 0; bi < b.dims.x; ++bi) {
                    const auto [i0, i1] = range(bi, n.x);
                    float m = row[i0];
                    for (int i = i0 + 1; i <= i1; ++i) m = std::min(m, row[i]);
                    in_x[b.dims.x * (std::size_t(n.y) * k + j) + bi] = m;
                }
            }
    });
    std::vector<float> in_xy(std::size_t(b.dims.x) * b.dims.y * n.z);
    parallel_for(std::size_t(n.z), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t k = begin; k < end; ++k)
            for (int bj = 0; bj < b.dims.y; ++bj) {
                const auto [j0, j1] = range(bj, n.y);
                for (int bi = 0; bi < b.dims.x; ++bi) {
                    float m = in_x[b.dims.x * (std::size_t(n.y) * k + j0) + bi];
                    for (int j = j0 + 1; j <= j1; ++j)
                        m = std::min(m, in_x[b.dims.x * (std::size_t(n.y) * k + j) + bi]);
                    in_xy[b.dims.x * (std::size_t(b.dims.y) * k + bj) + bi] = m;
                }
            }
    });
    b.least.resize(b.dims.count());
    const std::size_t plane = std::size_t(b.dims.x) * b.dims.y;
    for (int bk = 0; bk < b.dims.z; ++bk) {
        const auto [k0, k1] = range(bk, n.z);
        for (std::size_t c = 0; c < plane; ++c) {
            float m = in_xy[plane * k0 + c];
            for (int k = k0 + 1; k <= k1; ++k) m = std::min(m, in_xy[plane * k + c]);
            b.least[plane * bk + c] = m;
        }
    }
    return b;
}

std::optional<std::vector<float>> drawable_hull(const DistanceBlocks& b, double threshold,
                                                double grow, const Vec3& origin, double unit,
                                                std::size_t max_faces) {
    const Dims n = b.dims;
    auto inside = [&](int i, int j, int k) {
        if (i < 0 || j < 0 || k < 0 || i >= n.x || j >= n.y || k >= n.z) return false;
        return b.least[n.x * (std::size_t(n.y) * k + j) + i] < threshold;
    };
    std::vector<float> out;
    for (int k = 0; k < n.z; ++k)
        for (int j = 0; j < n.y; ++j)
            for (int i = 0; i < n.x; ++i) {
                if (!inside(i, j, k)) continue;
                const int ijk[3] = {i, j, k};
                Vec3 lo, hi;
                for (int a = 0; a < 3; ++a) {
                    block_span(b, a, ijk[a], lo[a], hi[a]);
                    lo[a] -= grow;
                    hi[a] += grow;
                }
                for (int axis = 0; axis < 3; ++axis)
                    for (int side = 0; side < 2; ++side) {
                        int m[3] = {i, j, k};
                        m[axis] += side ? 1 : -1;
                        if (inside(m[0], m[1], m[2])) continue;
                        if (out.size() >= 18 * max_faces) return std::nullopt;
                        // The face's corners: `axis` fixed, the other two axes in turn.
                        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
                        Vec3 q[4];
                        for (int r = 0; r < 4; ++r) {
                            Vec3 p;
                            p[axis] = side ? hi[axis] : lo[axis];
                            p[u] = (r == 1 || r == 2) ? hi[u] : lo[u];
                            p[v] = r >= 2 ? hi[v] : lo[v];
                            q[r] = (p - origin) / unit;
                        }
                        for (int r : {0, 1, 2, 0, 2, 3})
                            for (int a = 0; a < 3; ++a) out.push_back(float(q[r][a]));
                    }
            }
    return out;
}

bool in_drawable_hull(const DistanceBlocks& b, double threshold, double grow, const Vec3& p) {
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        // Blocks whose grown span along this axis holds p[a].
        const double cell = b.factor * b.fine.spacing[a];
        const double u = (p[a] - b.fine.origin[a]) / cell;
        const double r = grow / cell;
        lo[a] = std::max(0, int(std::floor(std::clamp(u - r, -1e9, 1e9))) - 1);
        hi[a] = std::min(b.dims[a] - 1, int(std::floor(std::clamp(u + r, -1e9, 1e9))) + 1);
    }
    for (int k = lo[2]; k <= hi[2]; ++k)
        for (int j = lo[1]; j <= hi[1]; ++j)
            for (int i = lo[0]; i <= hi[0]; ++i) {
                if (!(b.least[b.dims.x * (std::size_t(b.dims.y) * k + j) + i] < threshold))
                    continue;
                const int ijk[3] = {i, j, k};
                bool in = true;
                for (int a = 0; a < 3 && in; ++a) {
                    double l, h;
                    block_span(b, a, ijk[a], l, h);
                    in = p[a] >= l - grow && p[a] <= h + grow;
                }
                if (in) return true;
            }
    return false;
}

}  // namespace tracevol
