#include "core/trace/trace_volume.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "core/coherence/segment_grid.h"
#include "core/io/vti_writer.h"
#include "core/trace/half_float.h"
#include "core/util/large_array.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace tracevol {

namespace {

// Voxels per block edge. A block's scratch (16^3 voxels, 20 bytes each) stays in L2, and a
// segment's band usually covers one to eight blocks.
constexpr int kBlock = 16;
constexpr double kInf = std::numeric_limits<double>::infinity();

// What eq. (4) and the l interpolation need from a segment's end points.
struct SegmentEnds {
    Vec3 up_a, up_b;
    double l_a = 0, l_b = 0;
};

// Inclusive voxel index range along one axis of the world interval [lo, hi], clipped to
// [first, last]; false when empty. Clamping in double keeps far-away segments from
// overflowing the cast.
bool index_range(const VoxelGrid& g, int axis, double lo, double hi, int first, int last, int* i0,
                 int* i1) {
    const double a = std::ceil((lo - g.origin[axis]) / g.spacing[axis]);
    const double b = std::floor((hi - g.origin[axis]) / g.spacing[axis]);
    if (!(a <= last) || !(b >= first) || a > b) return false;
    *i0 = a < first ? first : static_cast<int>(a);
    *i1 = b > last ? last : static_cast<int>(b);
    return true;
}

// The world x-range where the row {(x, y, z)} comes within r of the segment. The capsule (all
// points within r of the segment) is the union of the spheres about its ends and the infinite
// cylinder cut by the two end planes, and its section with a row is an interval: the hull of
// the three pieces' sections. Written relative to the segment's start, and with the cylinder's
// terms in cancellation-free form (Lagrange's identity), so that a slightly inflated r covers
// the rounding. False when the row misses the capsule.
bool row_interval(const Segment& s, double y, double z, double r, double* x_lo, double* x_hi) {
    const double wy = y - s.a.y, wz = z - s.a.z;
    const double r2 = r * r;
    double lo = kInf, hi = -kInf;
    auto add = [&](double a, double b) {
        lo = std::min(lo, a);
        hi = std::max(hi, b);
    };
    const Vec3& ab = s.ab;
    double q = r2 - wy * wy - wz * wz;  // sphere about a, in x' = x - a.x
    if (q >= 0) add(-std::sqrt(q), std::sqrt(q));
    const double by = wy - ab.y, bz = wz - ab.z;
    q = r2 - by * by - bz * bz;  // sphere about b = a + ab
    if (q >= 0) add(ab.x - std::sqrt(q), ab.x + std::sqrt(q));
    if (s.inv_len2 > 0) {
        const double len2 = dot(ab, ab);
        // Between the end planes: 0 <= (x', wy, wz)·ab <= len2.
        const double e = wy * ab.y + wz * ab.z;
        double s_lo = -kInf, s_hi = kInf;
        bool slab = true;
        if (ab.x > 0) {
            s_lo = -e / ab.x;
            s_hi = (len2 - e) / ab.x;
        } else if (ab.x < 0) {
            s_lo = (len2 - e) / ab.x;
            s_hi = -e / ab.x;
        } else {
            slab = e >= 0 && e <= len2;
        }
        // Inside the cylinder: |w × ab|^2 <= r^2 len2, i.e. a x'^2 + 2 b x' + c <= 0.
        const double a = ab.y * ab.y + ab.z * ab.z;
        const double b = -ab.x * e;
        const double cr = wy * ab.z - wz * ab.y;
        const double c = (wy * wy + wz * wz) * ab.x * ab.x + cr * cr - r2 * len2;
        if (slab && a > 0) {
            const double disc = b * b - a * c;
            if (disc >= 0) {
                const double qq = -(b + std::copysign(std::sqrt(disc), b));
                const double x1 = qq != 0 ? qq / a : 0, x2 = qq != 0 ? c / qq : 0;
                const double c_lo = std::max(std::min(x1, x2), s_lo);
                const double c_hi = std::min(std::max(x1, x2), s_hi);
                if (c_lo <= c_hi) add(c_lo, c_hi);
            }
        }
        // a = 0: the row runs parallel to the segment, and the hull of the spheres' sections is
        // already the whole section.
    }
    if (!(lo <= hi)) return false;
    *x_lo = s.a.x + lo;
    *x_hi = s.a.x + hi;
    return true;
}

class TraceBuilder {
public:
    TraceBuilder(const std::vector<Streamline>& lines, const VoxelGrid& grid,
                 const TraceVolumeOptions& options)
        : grid_(grid), options_(options) {
        std::uint64_t segments = 0;
        for (const Streamline& l : lines) segments += SegmentTable::segments_of(l);
        charge(segments * (SegmentTable::kBytesPerSegment + sizeof(SegmentEnds)));
        for (const Streamline& l : lines) table_.append(l);  // throws on a non-finite position
        ends_.resize(table_.size());
        for (std::size_t id = 0; id < table_.size(); ++id) {
            const auto& pts = lines[table_.line[id]].points;
            const std::size_t i = table_.index[id];
            const std::size_t j = pts.size() == 1 ? i : i + 1;
            for (std::size_t p : {i, j}) {
                if (!std::isfinite(pts[p].l)) {
                    throw Error(ErrorKind::InvalidArgument,
                                "streamline " + std::to_string(table_.line[id]) + ", point " +
                                    std::to_string(p),
                                "l is not finite");
                }
            }
            // A non-finite up vector counts as none (the frame's fallback takes over).
            ends_[id] = {is_finite(pts[i].up) ? pts[i].up : Vec3{},
                         is_finite(pts[j].up) ? pts[j].up : Vec3{}, pts[i].l, pts[j].l};
        }
        band_ = options.band;
        band2_ = band_ * band_;
        const Box bounds = grid.bounds();
        double m = 0;
        for (int a = 0; a < 3; ++a) {
            m = std::max({m, std::abs(bounds.lo[a]), std::abs(bounds.hi[a])});
        }
        coordinate_scale_ = m;
        for (int a = 0; a < 3; ++a) blocks_[a] = (grid.dims[a] + kBlock - 1) / kBlock;
        block_count_ = static_cast<std::size_t>(blocks_[0]) * blocks_[1] * blocks_[2];
    }

    void bin(std::uint64_t volume_bytes) {
        const std::size_t n = table_.size();
        std::vector<std::uint64_t> offset(n + 1, 0);
        const std::size_t grain = std::max<std::size_t>(64, n / 64);
        parallel_for(
            n, options_.threads,
            [&](std::size_t b, std::size_t e) {
                if (options_.control.cancelled()) return;
                for (std::size_t id = b; id < e; ++id) {
                    std::uint64_t count = 0;
                    for_each_block(static_cast<std::int32_t>(id), [&](std::uint32_t) { ++count; });
                    offset[id + 1] = count;
                }
            },
            grain);
        options_.control.throw_if_cancelled("trace volume");
        for (std::size_t id = 0; id < n; ++id) offset[id + 1] += offset[id];
        const std::uint64_t pairs = offset[n];
        // The volume plus this binning's tables: 8 bytes per (segment, block) pair, 8 per
        // segment, 16 per block.
        check_memory_limit("trace volume", volume_bytes + pairs * 8 + n * 8 + block_count_ * 16,
                           options_.memory_limit);
        charge(pairs * 8 + n * 8 + block_count_ * 16);
        std::vector<std::uint32_t> pair_block(pairs);
        parallel_for(
            n, options_.threads,
            [&](std::size_t b, std::size_t e) {
                for (std::size_t id = b; id < e; ++id) {
                    std::uint64_t k = offset[id];
                    for_each_block(static_cast<std::int32_t>(id),
                                   [&](std::uint32_t block) { pair_block[k++] = block; });
                }
            },
            grain);
        // Counting sort by block, in segment order: each block's list ascends, which is what
        // makes the strict < of the scan keep the lowest (line, segment) among equal distances.
        block_begin_.assign(block_count_ + 1, 0);
        for (std::uint32_t block : pair_block) ++block_begin_[block + 1];
        for (std::size_t b = 0; b < block_count_; ++b) block_begin_[b + 1] += block_begin_[b];
        block_ids_.resize(pairs);
        std::vector<std::uint64_t> fill(block_begin_.begin(), block_begin_.end() - 1);
        for (std::size_t id = 0; id < n; ++id) {
            for (std::uint64_t k = offset[id]; k < offset[id + 1]; ++k) {
                block_ids_[fill[pair_block[k]]++] = static_cast<std::int32_t>(id);
            }
        }
    }

    void run(TraceVolume& out) {
        std::vector<std::size_t> inside(block_count_, 0);
        const int threads = resolve_threads(options_.threads);
        // Several chunks per thread balance blocks of very different cost.
        const std::size_t grain =
            std::max<std::size_t>(1, block_count_ / (8 * std::size_t(threads)));
        parallel_for(
            block_count_, threads,
            [&](std::size_t b, std::size_t e) {
                Scratch scratch;
                for (std::size_t block = b; block < e; ++block) {
                    // A block (16^3 voxels) takes at most milliseconds unless the band is huge.
                    if (options_.control.cancelled()) return;
                    inside[block] = run_block(block, scratch, out);
                }
            },
            grain);
        options_.control.throw_if_cancelled("trace volume");
        out.inside = 0;
        for (std::size_t c : inside) out.inside += c;
    }

    std::size_t segments() const { return table_.size(); }

private:
    struct Scratch {
        std::vector<double> d2 = std::vector<double>(kBlock * kBlock * kBlock);
        std::vector<double> t = std::vector<double>(kBlock * kBlock * kBlock);
        std::vector<std::int32_t> id = std::vector<std::int32_t>(kBlock * kBlock * kBlock);
    };

    // Rasterisation radius: the band inflated past the rounding of row_interval and of the index
    // conversion, so that no voxel closer than the band is skipped; the exact test decides.
    double reach(const Segment& s) const {
        return band_ + 1e-6 * (band_ + length(s.ab)) + 1e-12 * coordinate_scale_;
    }

    void block_range(std::size_t block, int lo[3], int hi[3]) const {
        const std::size_t b[3] = {block % blocks_[0], block / blocks_[0] % blocks_[1],
                                  block / blocks_[0] / blocks_[1]};
        for (int a = 0; a < 3; ++a) {
            lo[a] = static_cast<int>(b[a]) * kBlock;
            hi[a] = std::min(lo[a] + kBlock, grid_.dims[a]) - 1;  // inclusive
        }
    }

    // Calls fn(block) for every block that may hold a voxel within the band of segment id: its
    // voxel box's centre lies within reach + half its diagonal (triangle inequality), tested
    // over the blocks the segment's bounding box (grown by reach) touches.
    template <typename Fn>
    void for_each_block(std::int32_t id, Fn&& fn) const {
        const Segment& s = table_.segments[id];
        const double r = reach(s);
        const Vec3 b = s.a + s.ab;
        int i0[3], i1[3];
        for (int a = 0; a < 3; ++a) {
            if (!index_range(grid_, a, std::min(s.a[a], b[a]) - r, std::max(s.a[a], b[a]) + r, 0,
                             grid_.dims[a] - 1, &i0[a], &i1[a])) {
                return;
            }
            i0[a] /= kBlock;
            i1[a] /= kBlock;
        }
        for (int z = i0[2]; z <= i1[2]; ++z) {
            for (int y = i0[1]; y <= i1[1]; ++y) {
                for (int x = i0[0]; x <= i1[0]; ++x) {
                    const std::size_t block =
                        (static_cast<std::size_t>(z) * blocks_[1] + y) * blocks_[0] + x;
                    int lo[3], hi[3];
                    block_range(block, lo, hi);
                    const Vec3 p0 = grid_.position(lo[0], lo[1], lo[2]);
                    const Vec3 p1 = grid_.position(hi[0], hi[1], hi[2]);
                    const Vec3 c = (p0 + p1) * 0.5;
                    const double h = 0.5 * distance(p0, p1);
                    double t;
                    const double reach_h = r + h;
                    if (segment_distance2(s, c, &t) < reach_h * reach_h) {
                        fn(static_cast<std::uint32_t>(block));
                    }
                }
            }
        }
    }

    // Scans the block's segments over the voxels of their capsules, keeping per voxel the
    // least (distance, id); then derives (d, l, U, V) for the inside voxels. Returns how many.
    std::size_t run_block(std::size_t block, Scratch& sc, TraceVolume& out) const {
        const std::uint64_t first = block_begin_[block], last = block_begin_[block + 1];
        if (first == last) return 0;  // all empty: the arrays start out holding the empty value
        int lo[3], hi[3];
        block_range(block, lo, hi);
        const int nx = hi[0] - lo[0] + 1, ny = hi[1] - lo[1] + 1, nz = hi[2] - lo[2] + 1;
        const std::size_t n = static_cast<std::size_t>(nx) * ny * nz;
        std::fill_n(sc.d2.begin(), n, band2_);  // strict <: a voxel at exactly band is empty
        std::fill_n(sc.id.begin(), n, -1);
        for (std::uint64_t e = first; e < last; ++e) {
            const std::int32_t id = block_ids_[e];
            const Segment& s = table_.segments[id];
            const double r = reach(s);
            const Vec3 b = s.a + s.ab;
            int j0, j1, k0, k1;
            if (!index_range(grid_, 1, std::min(s.a.y, b.y) - r, std::max(s.a.y, b.y) + r, lo[1],
                             hi[1], &j0, &j1) ||
                !index_range(grid_, 2, std::min(s.a.z, b.z) - r, std::max(s.a.z, b.z) + r, lo[2],
                             hi[2], &k0, &k1)) {
                continue;
            }
            for (int k = k0; k <= k1; ++k) {
                const double z = grid_.origin.z + k * grid_.spacing.z;
                for (int j = j0; j <= j1; ++j) {
                    const double y = grid_.origin.y + j * grid_.spacing.y;
                    double x_lo, x_hi;
                    int i0, i1;
                    if (!row_interval(s, y, z, r, &x_lo, &x_hi) ||
                        !index_range(grid_, 0, x_lo, x_hi, lo[0], hi[0], &i0, &i1)) {
                        continue;
                    }
                    const std::size_t row =
                        (static_cast<std::size_t>(k - lo[2]) * ny + (j - lo[1])) * nx;
                    for (int i = i0; i <= i1; ++i) {
                        double t;
                        const double d2 = segment_distance2(s, grid_.position(i, j, k), &t);
                        const std::size_t v = row + (i - lo[0]);
                        if (d2 < sc.d2[v]) {
                            sc.d2[v] = d2;
                            sc.t[v] = t;
                            sc.id[v] = id;
                        }
                    }
                }
            }
        }
        std::size_t inside = 0;
        for (int k = 0; k < nz; ++k) {
            for (int j = 0; j < ny; ++j) {
                for (int i = 0; i < nx; ++i) {
                    const std::size_t v = (static_cast<std::size_t>(k) * ny + j) * nx + i;
                    if (sc.id[v] < 0) continue;
                    ++inside;
                    finish_voxel(lo[0] + i, lo[1] + j, lo[2] + k, sc.id[v], sc.t[v], out);
                }
            }
        }
        return inside;
    }

    // (d, l, U, V) at voxel (i, j, k) from its nearest segment and the parameter t there.
    void finish_voxel(int i, int j, int k, std::int32_t id, double t, TraceVolume& out) const {
        const Segment& s = table_.segments[id];
        const SegmentEnds& ends = ends_[id];
        // The same expression as segment_distance2, so that |w| is the distance it found.
        const Vec3 w = (grid_.position(i, j, k) - s.a) - s.ab * t;
        Vec3 tangent = table_.tangent(id, t);        // eq. (1)
        if (tangent == Vec3{}) tangent = {0, 0, 1};  // a point with no direction at all
        Vec3 up = ends.up_a * (1 - t) + ends.up_b * t;
        up = up - tangent * dot(up, tangent);
        const double up_len = length(up);
        if (up_len > 1e-6 && std::isfinite(up_len)) {
            up = up / up_len;
        } else {
            // No usable up vector: the world axis least aligned with the tangent.
            int axis = 0;
            for (int a = 1; a < 3; ++a) {
                if (std::abs(tangent[a]) < std::abs(tangent[axis])) axis = a;
            }
            Vec3 e;
            e[axis] = 1;
            up = normalize(e - tangent * dot(e, tangent));
        }
        const Vec3 x = cross(up, tangent);  // (x, up, tangent) right-handed
        const std::size_t v = grid_.index(i, j, k);
        const double d = length(w);
        double u = dot(w, x), vv = dot(w, up);  // eq. (4)
        // The frame's tangent is eq. (1)'s, not the segment's direction, and beside a joint the
        // nearest point is the joint itself: there w leans along the line and |(U, V)| falls
        // short of d, by more the more the line bends (a bulge on a carved shape at every joint
        // on the outside of a bend). (U, V) keeps its direction and gets d's length; not past
        // a line's ends, where the projection draws the appearance onto the round cap.
        const bool line_end =
            (t <= 0 && table_.index[id] == 0) ||
            (t >= 1 && std::size_t(id) + 1 == table_.line_begin[std::size_t(table_.line[id]) + 1]);
        const double rho = std::sqrt(u * u + vv * vv);
        if (!line_end && rho > 1e-6 * d) {
            u *= d / rho;
            vv *= d / rho;
        }
        out.d[v] = static_cast<float>(d);
        out.l[v] = static_cast<float>(ends.l_a + t * (ends.l_b - ends.l_a));
        out.u[v] = static_cast<float>(u);
        out.v[v] = static_cast<float>(vv);
        out.line[v] = table_.line[id];
    }

    // The scratch above, released when the builder goes.
    void charge(std::uint64_t bytes) { charged_.charge("trace volume", bytes); }

    const VoxelGrid& grid_;
    const TraceVolumeOptions& options_;
    HeldCharge charged_{options_.control};
    SegmentTable table_;
    std::vector<SegmentEnds> ends_;
    double band_ = 0, band2_ = 0, coordinate_scale_ = 0;
    int blocks_[3] = {1, 1, 1};
    std::size_t block_count_ = 0;
    std::vector<std::uint64_t> block_begin_;  // CSR: block b's segments are
    std::vector<std::int32_t> block_ids_;     // block_ids_[block_begin_[b] .. block_begin_[b+1])
};

}  // namespace

void build_trace_volume(const std::vector<Streamline>& lines, const VoxelGrid& grid,
                        const TraceVolumeOptions& options, TraceVolume& out) {
    validate_voxel_grid(grid, "trace volume grid");
    if (!(options.band > 0) || !std::isfinite(options.band) ||
        !std::isfinite(static_cast<float>(options.band))) {
        throw Error(ErrorKind::InvalidArgument, "trace volume band",
                    "must be positive and finite, got " + std::to_string(options.band));
    }
    const std::uint64_t volume_bytes = checked_product("trace volume grid", options.memory_limit,
                                                       {grid.count(), TraceVolume::kBytesPerVoxel});

    TraceBuilder builder(lines, grid, options);
    builder.bin(volume_bytes);

    out.grid = grid;
    out.band = static_cast<float>(options.band);
    out.segments = builder.segments();
    const std::size_t n = grid.count();
    options.control.charge("trace volume", volume_bytes);
    assign_large(out.d, n, out.band);
    assign_large(out.l, n, 0.0f);
    assign_large(out.u, n, 0.0f);
    assign_large(out.v, n, 0.0f);
    assign_large(out.line, n, std::int32_t(-1));
    builder.run(out);
}

double edge_bias(double thickness, const VoxelGrid& grid) {
    const Vec3 h = grid.spacing;
    const double h2 = (h.x * h.x + h.y * h.y + h.z * h.z) / 3;
    if (!(thickness > 0) || !(h2 > 0)) return 0;
    return std::min(h2 / (12 * thickness), std::sqrt(h2) / 4);
}

double draw_reach(double thickness, const VoxelGrid& grid) {
    return thickness + edge_bias(thickness, grid) + 0.5 * length(grid.spacing);
}

double render_band(double thickness, const VoxelGrid& grid) {
    // binary16 rounds d by at most 2^-11 of it, so a corner just beyond the reach may read as
    // inside.
    return draw_reach(thickness, grid) * (1 + 0x1p-10) + length(grid.spacing) +
           std::max({grid.spacing.x, grid.spacing.y, grid.spacing.z});
}

VoxelGrid render_grid(const VoxelGrid& grid, double band) {
    VoxelGrid out = grid;
    for (int a = 0; a < 3; ++a) {
        if (grid.dims[a] <= 1 || !(band > 0)) continue;
        // ceil() of a finite ratio; validate_voxel_grid() later refuses what does not fit.
        const double extra = std::ceil(band / grid.spacing[a]);
        const int n = extra < 1e6 ? int(extra) : 1000000;
        int& dims = a == 0 ? out.dims.x : (a == 1 ? out.dims.y : out.dims.z);
        dims = grid.dims[a] + 2 * n;
        out.origin[a] = grid.origin[a] - n * grid.spacing[a];
    }
    return out;
}

TraceVolume build_trace_volume(const std::vector<Streamline>& lines, const VoxelGrid& grid,
                               const TraceVolumeOptions& options) {
    TraceVolume out;
    build_trace_volume(lines, grid, options, out);
    return out;
}

std::vector<std::uint16_t> TraceVolume::rgba16f(int threads, double unit) const {
    const std::size_t n = d.size();
    std::vector<std::uint16_t> out;
    assign_large(out, 4 * n, std::uint16_t(0));
    // unit 1 divides nothing, so the world-unit texture stays the same bits.
    const bool scaled = unit != 1;
    const float inv = float(1 / unit);
    const std::uint16_t empty_d = float_to_half_up(scaled ? float(band / unit) : band);
    const float s = scaled ? inv : 1.0f;
    parallel_for(
        n, threads,
        [&](std::size_t b, std::size_t e) {
            // Each channel converted in runs (eight at a time where the CPU can), then
            // interleaved.
            constexpr std::size_t kRun = 512;
            std::uint16_t hd[kRun], hl[kRun], hu[kRun], hv[kRun];
            for (std::size_t r = b; r < e; r += kRun) {
                const std::size_t m = std::min(kRun, e - r);
                floats_to_half(d.data() + r, m, s, hd);
                floats_to_half(l.data() + r, m, 1.0f, hl);
                floats_to_half(u.data() + r, m, s, hu);
                floats_to_half(v.data() + r, m, s, hv);
                std::uint16_t* o = out.data() + 4 * r;
                for (std::size_t i = 0; i < m; ++i) {
                    o[4 * i + 0] = line[r + i] < 0 ? empty_d : hd[i];
                    o[4 * i + 1] = hl[i];
                    o[4 * i + 2] = hu[i];
                    o[4 * i + 3] = hv[i];
                }
            }
        },
        1 << 15);
    return out;
}

std::size_t TraceVolume::memory_bytes() const {
    return (d.capacity() + l.capacity() + u.capacity() + v.capacity()) * sizeof(float) +
           line.capacity() * sizeof(std::int32_t);
}

std::vector<float> distance_gradient(const TraceVolume& volume, int threads,
                                     const StageControl& control) {
    const VoxelGrid& g = volume.grid;
    const std::vector<float>& d = volume.d;
    control.charge("normals", std::uint64_t(3) * g.count() * sizeof(float));
    std::vector<float> out;
    assign_large(out, 3 * g.count(), 0.0f);
    const std::size_t stride[3] = {1, static_cast<std::size_t>(g.dims.x),
                                   static_cast<std::size_t>(g.dims.x) * g.dims.y};
    parallel_for(
        static_cast<std::size_t>(g.dims.z), threads,
        [&](std::size_t k0, std::size_t k1) {
            for (int k = static_cast<int>(k0); k < static_cast<int>(k1); ++k) {
                if (control.cancelled()) return;
                for (int j = 0; j < g.dims.y; ++j) {
                    for (int i = 0; i < g.dims.x; ++i) {
                        const int at[3] = {i, j, k};
                        const std::size_t v = g.index(i, j, k);
                        for (int a = 0; a < 3; ++a) {
                            // eq. (6): central differences, one-sided on the faces.
                            const int n = g.dims[a];
                            const std::size_t lo = at[a] > 0 ? v - stride[a] : v;
                            const std::size_t hi = at[a] + 1 < n ? v + stride[a] : v;
                            const int steps = (at[a] > 0) + (at[a] + 1 < n);
                            out[3 * v + a] =
                                steps == 0 ? 0.0f
                                           : static_cast<float>((double(d[hi]) - double(d[lo])) /
                                                                (steps * g.spacing[a]));
                        }
                    }
                }
            }
        },
        1);
    control.throw_if_cancelled("normals");
    return out;
}

void write_trace_volume_vti(const std::string& path, const TraceVolume& volume,
                            const std::vector<float>* gradient, Vec3 shift) {
    VtiImage image;
    image.dims = volume.grid.dims;
    image.origin = volume.grid.origin + shift;
    image.spacing = volume.grid.spacing;
    image.arrays = {VtiArray::of("d", volume.d), VtiArray::of("l", volume.l),
                    VtiArray::of("U", volume.u), VtiArray::of("V", volume.v),
                    VtiArray::of("line", volume.line)};
    if (gradient) image.arrays.push_back(VtiArray::of("gradient", *gradient, 3));
    image.active_scalars = "d";
    if (gradient) image.active_vectors = "gradient";
    write_vti(path, image);
}

}  // namespace tracevol
