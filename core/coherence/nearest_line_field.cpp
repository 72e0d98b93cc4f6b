#include "core/coherence/nearest_line_field.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/util/error.h"
#include "core/util/large_array.h"
#include "core/util/parallel.h"

namespace tracevol {

// How it stays exact without costing voxels x segments. The grid is cut into blocks of
// kBlock^3 voxels. Take a block (or any part of one) with centre c and half-extents e, h = |e|,
// and for a segment s let q_s be its point nearest to c, d_s = |c - q_s| and n_s the unit
// vector from q_s to c. A segment is convex, so it lies wholly in the half-space
// (x - q_s)·n_s <= 0, and every voxel p = c + δ of the block has
//   d_s + δ·n_s <= D(p, s) <= |c + δ - q_s|.                                        (*)
// With s* the candidate of least d_s, a segment s can be nearest to some voxel only if
//   d_s - d* <= sum_a e_a |n*_a - n_s,a| + h^2 / (2 (d* - h))   (when d* > h)  and
//   d_s - d* <= sum_a e_a |n_s,a| + h,
// and, when updating, only if d_s - sum_a e_a |n_s,a| <= the largest current distance in the
// block (all from (*), the first with sqrt(a^2 + b) <= a + b / 2a). Where d_s is so small
// that rounding leaves n_s untrustworthy, (*) falls back to d_s - |δ| <= D(p, s).
// A ring search in a bucket grid of the new segments finds every segment within d* + 2h of
// the block centre (no farther one can pass), stepping over empty space a coarse cell of 4^3
// buckets at a time (a block far from every line would otherwise look at thousands of empty
// buckets). The block is then halved down to kLeaf^3 voxels, each part keeping
// the candidates that pass the tests at its own centre, and the voxels of the last level take
// the exact minimum over what is left (each of them against every candidate left, two voxels
// per instruction). Every test has eps of slack, far above the rounding of any distance, so
// the minimum is the brute-force one.
// Each voxel belongs to one block and is written by one worker: the bytes do not depend on the
// thread count. An update sees only the new segments, whose ids exceed every old one, so a new
// segment replaces the current one only if strictly nearer: exactly the full rebuild's choice.

namespace {

constexpr int kBlock = NearestLineField::kBlock;
constexpr int kLeaf = 2;    // voxels per edge of the parts that evaluate voxels
constexpr int kBucket = 8;  // voxels per bucket edge in the ring search's grid

struct Node {
    int lo[3], hi[3];  // half-open voxel ranges
};

// A candidate segment seen from the centre of the node being refined.
struct Candidate {
    std::int32_t id;
    double d;  // distance from the centre
    Vec3 n;    // unit vector from the nearest point to the centre, or zero (see iso)
    // 1 where d is too small for n to be trusted (rounding could turn it any way): the bound
    // (*) then falls back to d - |δ| >= d - h, written d + δ·n - iso h with n = 0.
    double iso;
};

struct UpdateContext {
    const VoxelGrid& grid;
    const std::vector<Segment>& segments;
    const SegmentGrid& buckets;
    Box new_bounds;    // of the new segments
    bool incremental;  // voxels already hold a nearest segment
    double eps;        // slack on every pruning test, far above the rounding of any distance
    // Below this distance the direction n is not trusted: its rounding error, about 1e-15 of
    // the box over d, times |δ| must stay below eps.
    double d_direction;
    int blocks[3];
    std::int32_t* segment_id;
    float* t;
    float* distance;
};

double distance_to_box(const Vec3& p, const Box& b) {
    Vec3 d;
    for (int a = 0; a < 3; ++a) d[a] = std::max({b.lo[a] - p[a], 0.0, p[a] - b.hi[a]});
    return length(d);
}

Candidate candidate(const Segment& s, std::int32_t id, const Vec3& c, double d_direction) {
    double t;
    segment_distance2(s, c, &t);
    const Vec3 v = (c - s.a) - s.ab * t;
    const double d = length(v);
    if (d < d_direction) return {id, d, Vec3{}, 1};
    return {id, d, v * (1 / d), 0};  // n only bounds (with eps of slack): one division
}

double abs_dot(const Vec3& e, const Vec3& n) {
    return e.x * std::abs(n.x) + e.y * std::abs(n.y) + e.z * std::abs(n.z);
}

class BlockWorker {
public:
    explicit BlockWorker(const UpdateContext& ctx)
        : ctx_(ctx), stamp_(ctx.buckets.last() - ctx.buckets.first(), 0), levels_(8) {}

    // Updates one block and returns its changed voxels (valid until the next call); with
    // `changed`, also sets it to them (exactly sized: the lists of a large update add up to one
    // entry per changed voxel, no slack).
    std::span<const std::uint32_t> run(std::size_t block, std::vector<std::uint32_t>* changed) {
        scratch_.clear();
        update(block);
        if (changed) changed->assign(scratch_.begin(), scratch_.end());
        return scratch_;
    }

private:
    void update(std::size_t block) {
        const int b[3] = {static_cast<int>(block % ctx_.blocks[0]),
                          static_cast<int>(block / ctx_.blocks[0] % ctx_.blocks[1]),
                          static_cast<int>(block / ctx_.blocks[0] / ctx_.blocks[1])};
        Node node;
        for (int a = 0; a < 3; ++a) {
            node.lo[a] = b[a] * kBlock;
            node.hi[a] = std::min(node.lo[a] + kBlock, ctx_.grid.dims[a]);
        }
        const Vec3 c = centre(node);
        const Vec3 e = half_extent(node);
        const double h = length(e);
        const double current = current_bound(node);
        if (distance_to_box(c, ctx_.new_bounds) - h > current + ctx_.eps) return;

        std::vector<Candidate>& cands = levels_[0];
        cands.clear();
        double d_min = std::numeric_limits<double>::infinity();
        ctx_.buckets.ring_search(
            c, stamp_, ++stamp_value_,
            [&](std::int32_t id) {
                const Candidate k = candidate(ctx_.segments[id], id, c, ctx_.d_direction);
                cands.push_back(k);
                d_min = std::min(d_min, k.d);
            },
            [&] { return std::min(d_min + 2 * h, current + h) + ctx_.eps; });
        refine(node, e, current, 0);
    }

    Vec3 centre(const Node& n) const {
        const VoxelGrid& g = ctx_.grid;
        return {g.origin.x + 0.5 * (n.lo[0] + n.hi[0] - 1) * g.spacing.x,
                g.origin.y + 0.5 * (n.lo[1] + n.hi[1] - 1) * g.spacing.y,
                g.origin.z + 0.5 * (n.lo[2] + n.hi[2] - 1) * g.spacing.z};
    }
    Vec3 half_extent(const Node& n) const {
        const VoxelGrid& g = ctx_.grid;
        return {0.5 * (n.hi[0] - 1 - n.lo[0]) * g.spacing.x,
                0.5 * (n.hi[1] - 1 - n.lo[1]) * g.spacing.y,
                0.5 * (n.hi[2] - 1 - n.lo[2]) * g.spacing.z};
    }
    // The largest current distance in the node, rounded up past the float storage's rounding;
    // infinite on the first build (no voxel has a segment yet).
    double current_bound(const Node& n) const {
        if (!ctx_.incremental) return std::numeric_limits<double>::infinity();
        float m = 0;
        for (int k = n.lo[2]; k < n.hi[2]; ++k) {
            for (int j = n.lo[1]; j < n.hi[1]; ++j) {
                const float* d = ctx_.distance + ctx_.grid.index(n.lo[0], j, k);
                for (int i = 0; i < n.hi[0] - n.lo[0]; ++i) m = std::max(m, d[i]);
            }
        }
        return double(m) * (1 + 1e-6);
    }

    // levels_[depth] holds the candidates seen from the node's centre; e is its half-extent.
    void refine(const Node& node, const Vec3& e, double current, int depth) {
        std::vector<Candidate>& cands = levels_[depth];
        if (cands.empty()) return;
        const double h = length(e);
        const Candidate* best = &cands[0];
        for (const Candidate& k : cands) {
            if (k.d < best->d) best = &k;
        }
        const double d_best = best->d;
        const Vec3 n_best = best->n;
        const bool far = d_best > h && best->iso == 0;
        const double curvature = far ? h * h / (2 * (d_best - h)) : 0;
        const double eps = ctx_.eps;
        cands.erase(std::remove_if(cands.begin(), cands.end(),
                                   [&](const Candidate& k) {
                                       const double spread = abs_dot(e, k.n) + k.iso * h;
                                       if (k.d - spread > current + eps) return true;
                                       double bound = spread + h;
                                       if (far) {
                                           bound = std::min(bound, abs_dot(e, n_best - k.n) +
                                                                       k.iso * h + curvature);
                                       }
                                       return k.d - d_best > bound + eps;
                                   }),
                    cands.end());
        if (cands.empty()) return;

        int mid[3];
        bool split = false;
        for (int a = 0; a < 3; ++a) {
            const int n = node.hi[a] - node.lo[a];
            mid[a] = n > kLeaf ? node.lo[a] + (n + 1) / 2 : node.hi[a];
            split = split || n > kLeaf;
        }
        if (!split) {
            leaf(node, cands);
            return;
        }
        std::vector<Candidate>& next = levels_[depth + 1];
        for (int oz = 0; oz < 2; ++oz) {
            for (int oy = 0; oy < 2; ++oy) {
                for (int ox = 0; ox < 2; ++ox) {
                    const int o[3] = {ox, oy, oz};
                    Node child;
                    bool empty = false;
                    for (int a = 0; a < 3; ++a) {
                        child.lo[a] = o[a] == 0 ? node.lo[a] : mid[a];
                        child.hi[a] = o[a] == 0 ? mid[a] : node.hi[a];
                        empty = empty || child.lo[a] >= child.hi[a];
                    }
                    if (empty) continue;
                    const Vec3 cc = centre(child);
                    next.clear();
                    for (const Candidate& k : cands) {
                        next.push_back(candidate(ctx_.segments[k.id], k.id, cc, ctx_.d_direction));
                    }
                    refine(child, half_extent(child), current_bound(child), depth + 1);
                }
            }
        }
    }

    // The exact minimum per voxel over the leaf's candidates, every candidate at all (up to 8)
    // voxels: the same expression as segment_distance2, lane by lane, so the same bits, two
    // voxels per instruction with SSE2 (always there on x86-64; elsewhere one at a time). With
    // the ids ascending and strict comparisons, a tie goes to the lowest id, as in the full
    // rebuild. The current segment (a lower id than any
    // new one) is looked up only where the best candidate's distance comes within the float
    // rounding of the stored distance; elsewhere that distance decides.
    void leaf(const Node& node, std::vector<Candidate>& cands) {
        std::sort(cands.begin(), cands.end(),
                  [](const Candidate& a, const Candidate& b) { return a.id < b.id; });
        constexpr int kLanes = kLeaf * kLeaf * kLeaf;
        alignas(16) double px[kLanes], py[kLanes], pz[kLanes];
        // Ids held as doubles (exact below 2^53), so that one mask picks all three.
        alignas(16) double best_d2[kLanes], best_t[kLanes], best_id[kLanes];
        std::size_t voxel[kLanes];
        int lanes = 0;
        for (int k = node.lo[2]; k < node.hi[2]; ++k) {
            for (int j = node.lo[1]; j < node.hi[1]; ++j) {
                for (int i = node.lo[0]; i < node.hi[0]; ++i) {
                    const Vec3 p = ctx_.grid.position(i, j, k);
                    px[lanes] = p.x;
                    py[lanes] = p.y;
                    pz[lanes] = p.z;
                    voxel[lanes++] = ctx_.grid.index(i, j, k);
                }
            }
        }
        for (int l = lanes; l < kLanes; ++l) px[l] = px[0], py[l] = py[0], pz[l] = pz[0];
        for (int l = 0; l < kLanes; ++l) {
            best_d2[l] = std::numeric_limits<double>::infinity();
            best_t[l] = 0;
            best_id[l] = -1;
        }
        for (const Candidate& cand : cands) {
            const Segment& s = ctx_.segments[cand.id];
#if defined(__SSE2__)
            // Two voxels per instruction: IEEE operations lane by lane, the same bits.
            const __m128d ax = _mm_set1_pd(s.a.x), ay = _mm_set1_pd(s.a.y), az = _mm_set1_pd(s.a.z);
            const __m128d bx = _mm_set1_pd(s.ab.x), by = _mm_set1_pd(s.ab.y),
                          bz = _mm_set1_pd(s.ab.z);
            const __m128d inv = _mm_set1_pd(s.inv_len2), zero = _mm_setzero_pd(),
                          one = _mm_set1_pd(1.0), id = _mm_set1_pd(double(cand.id));
            for (int l = 0; l < kLanes; l += 2) {
                const __m128d wx = _mm_sub_pd(_mm_load_pd(px + l), ax);
                const __m128d wy = _mm_sub_pd(_mm_load_pd(py + l), ay);
                const __m128d wz = _mm_sub_pd(_mm_load_pd(pz + l), az);
                const __m128d raw =
                    _mm_mul_pd(_mm_add_pd(_mm_add_pd(_mm_mul_pd(wx, bx), _mm_mul_pd(wy, by)),
                                          _mm_mul_pd(wz, bz)),
                               inv);
                // t > 0 ? (t < 1 ? t : 1) : 0, a NaN giving 0
                const __m128d below_one = _mm_cmplt_pd(raw, one);
                const __m128d t = _mm_and_pd(
                    _mm_cmpgt_pd(raw, zero),
                    _mm_or_pd(_mm_and_pd(below_one, raw), _mm_andnot_pd(below_one, one)));
                const __m128d dx = _mm_sub_pd(wx, _mm_mul_pd(bx, t));
                const __m128d dy = _mm_sub_pd(wy, _mm_mul_pd(by, t));
                const __m128d dz = _mm_sub_pd(wz, _mm_mul_pd(bz, t));
                const __m128d d2 = _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)),
                                              _mm_mul_pd(dz, dz));
                const __m128d old = _mm_load_pd(best_d2 + l);
                const __m128d nearer = _mm_cmplt_pd(d2, old);
                auto pick = [&](__m128d a, __m128d b) {
                    return _mm_or_pd(_mm_and_pd(nearer, a), _mm_andnot_pd(nearer, b));
                };
                _mm_store_pd(best_d2 + l, pick(d2, old));
                _mm_store_pd(best_t + l, pick(t, _mm_load_pd(best_t + l)));
                _mm_store_pd(best_id + l, pick(id, _mm_load_pd(best_id + l)));
            }
#else
            for (int l = 0; l < kLanes; ++l) {
                const double wx = px[l] - s.a.x, wy = py[l] - s.a.y, wz = pz[l] - s.a.z;
                double t = (wx * s.ab.x + wy * s.ab.y + wz * s.ab.z) * s.inv_len2;
                t = t > 0 ? (t < 1 ? t : 1) : 0;
                const double dx = wx - s.ab.x * t, dy = wy - s.ab.y * t, dz = wz - s.ab.z * t;
                const double d2 = dx * dx + dy * dy + dz * dz;
                if (d2 < best_d2[l]) {
                    best_d2[l] = d2;
                    best_t[l] = t;
                    best_id[l] = double(cand.id);
                }
            }
#endif
        }
        for (int l = 0; l < lanes; ++l) {
            const std::size_t v = voxel[l];
            const std::int32_t current = ctx_.segment_id[v];
            const auto best = static_cast<std::int32_t>(best_id[l]);
            if (best < 0) continue;
            if (current >= 0) {
                // The stored distance is the exact one rounded to float (relative error below
                // 6e-8, absolute below 1e-45 among subnormals).
                const double f = ctx_.distance[v];
                const double below = f * (1 - 1e-6) - 1e-45, above = f * (1 + 1e-6) + 1e-45;
                if (!(below > 0 && best_d2[l] < below * below)) {
                    if (best_d2[l] > above * above) continue;
                    double t;
                    const double exact =
                        segment_distance2(ctx_.segments[current], {px[l], py[l], pz[l]}, &t);
                    if (!(best_d2[l] < exact)) continue;
                }
            }
            ctx_.segment_id[v] = best;
            ctx_.t[v] = static_cast<float>(best_t[l]);
            ctx_.distance[v] = static_cast<float>(std::sqrt(best_d2[l]));
            scratch_.push_back(static_cast<std::uint32_t>(v));
        }
    }

    const UpdateContext& ctx_;
    std::vector<std::uint32_t> stamp_;
    std::uint32_t stamp_value_ = 0;
    std::vector<std::vector<Candidate>> levels_;  // one candidate list per refinement depth
    std::vector<std::uint32_t> scratch_;          // the block's changed voxels
};

Box bounds_of(const std::vector<Segment>& segments, std::size_t first, std::size_t last) {
    constexpr double inf = std::numeric_limits<double>::infinity();
    Box b{{inf, inf, inf}, {-inf, -inf, -inf}};
    for (std::size_t s = first; s < last; ++s) {
        for (const Vec3& p : {segments[s].a, segments[s].a + segments[s].ab}) {
            for (int a = 0; a < 3; ++a) {
                b.lo[a] = std::min(b.lo[a], p[a]);
                b.hi[a] = std::max(b.hi[a], p[a]);
            }
        }
    }
    return b;
}

Box union_of(const Box& a, const Box& b) {
    Box u;
    for (int i = 0; i < 3; ++i) {
        u.lo[i] = std::min(a.lo[i], b.lo[i]);
        u.hi[i] = std::max(a.hi[i], b.hi[i]);
    }
    return u;
}

}  // namespace

NearestLineField::NearestLineField(const VoxelGrid& grid, const NearestLineOptions& options)
    : grid_(grid), options_(options) {
    validate_voxel_grid(grid, "nearest-line grid");
    const std::uint64_t n = grid.count();
    checked_product("nearest-line grid", options.memory_limit,
                    {n, kBytesPerVoxel + kUpdateBytesPerVoxel});
    if (n > std::numeric_limits<std::uint32_t>::max()) {
        throw Error(ErrorKind::LimitExceeded, "nearest-line grid", "more than 2^32 - 1 voxels");
    }
    charged_ = HeldCharge(options.control);
    charged_.charge("nearest-line field", n * kBytesPerVoxel);
    // Huge pages where the kernel allows: at 256^3 these 200 MB cost 50k page faults otherwise.
    assign_large(segment_id_, n, std::int32_t(-1));
    assign_large(t_, n, 0.0f);
    assign_large(distance_, n, kNoDistance);
}

NearestLineUpdate NearestLineField::add_lines(std::span<const Streamline> lines) {
    return add_lines(lines, ChangedVoxels{});
}

NearestLineUpdate NearestLineField::add_lines(std::span<const Streamline> lines,
                                              const ChangedVoxels& visit) {
    const std::size_t first = table_.size();
    const int lines_before = table_.line_count();
    std::uint64_t new_segments = 0;
    for (const Streamline& line : lines) new_segments += SegmentTable::segments_of(line);
    const StageControl& control = options_.control;
    charged_.charge("nearest-line field", new_segments * SegmentTable::kBytesPerSegment);
    try {
        for (const Streamline& line : lines) table_.append(line);
    } catch (...) {
        table_.truncate(lines_before);  // a bad line leaves the set as it was
        charged_.release(new_segments * SegmentTable::kBytesPerSegment);
        throw;
    }
    NearestLineUpdate update;
    update.segments_added = table_.size() - first;
    if (update.segments_added == 0) return update;

    const Box new_bounds = bounds_of(table_.segments, first, table_.size());
    const Box box = union_of(new_bounds, grid_.bounds());
    const SegmentGrid buckets(table_.segments, static_cast<std::int32_t>(first),
                              static_cast<std::int32_t>(table_.size()), box,
                              grid_.spacing * double(kBucket));
    UpdateContext ctx{grid_,
                      table_.segments,
                      buckets,
                      new_bounds,
                      first > 0,
                      1e-9 * length(box.size()),
                      1e-5 * length(box.size()),
                      {},
                      segment_id_.data(),
                      t_.data(),
                      distance_.data()};
    for (int a = 0; a < 3; ++a) ctx.blocks[a] = (grid_.dims[a] + kBlock - 1) / kBlock;
    const std::size_t block_count =
        static_cast<std::size_t>(ctx.blocks[0]) * ctx.blocks[1] * ctx.blocks[2];
    // The first build changes every voxel: no list to collect.
    update.all_changed = first == 0;
    std::vector<std::vector<std::uint32_t>>& changed = update.changed;
    const bool lists = !update.all_changed && !visit;
    changed.resize(lists ? block_count : 0);
    std::atomic<std::size_t> changed_total{0};
    const int threads = resolve_threads(options_.threads);
    // Several chunks per thread balance blocks of very different cost; each chunk pays for one
    // worker's scratch.
    const std::size_t grain = std::max<std::size_t>(1, block_count / (8 * std::size_t(threads)));
    parallel_for(
        block_count, threads,
        [&](std::size_t begin, std::size_t end) {
            BlockWorker worker(ctx);
            std::size_t count = 0;
            for (std::size_t b = begin; b < end; ++b) {
                if (control.cancelled()) break;  // a block takes microseconds to milliseconds
                const std::span<const std::uint32_t> voxels =
                    worker.run(b, lists ? &changed[b] : nullptr);
                count += voxels.size();
                if (visit && !voxels.empty()) visit(voxels);
            }
            changed_total += count;
        },
        grain);
    control.throw_if_cancelled("nearest-line field");
    update.changed_total = update.all_changed ? 0 : changed_total.load();
    return update;
}

std::size_t NearestLineUpdate::changed_count(std::size_t voxels) const {
    return all_changed ? voxels : changed_total;
}

std::vector<std::uint32_t> NearestLineUpdate::changed_voxels() const {
    std::vector<std::uint32_t> out;
    out.reserve(changed_count(0));
    for (const auto& c : changed) out.insert(out.end(), c.begin(), c.end());
    return out;
}

std::vector<std::int32_t> NearestLineField::line_volume() const {
    std::vector<std::int32_t> out(segment_id_.size());
    parallel_for(
        out.size(), options_.threads,
        [&](std::size_t b, std::size_t e) {
            for (std::size_t v = b; v < e; ++v) out[v] = line_of(v);
        },
        1 << 16);
    return out;
}

std::vector<std::int32_t> NearestLineField::segment_volume() const {
    std::vector<std::int32_t> out(segment_id_.size());
    parallel_for(
        out.size(), options_.threads,
        [&](std::size_t b, std::size_t e) {
            for (std::size_t v = b; v < e; ++v) out[v] = segment_of(v);
        },
        1 << 16);
    return out;
}

std::vector<float> NearestLineField::tangent_volume() const {
    std::vector<float> out(3 * segment_id_.size());
    parallel_for(
        segment_id_.size(), options_.threads,
        [&](std::size_t b, std::size_t e) {
            for (std::size_t v = b; v < e; ++v) {
                const Vec3 t = tangent(v);
                for (int a = 0; a < 3; ++a) out[3 * v + a] = static_cast<float>(t[a]);
            }
        },
        1 << 16);
    return out;
}

std::size_t NearestLineField::memory_bytes() const {
    return segment_id_.size() * kBytesPerVoxel +
           table_.size() * (sizeof(Segment) + 2 * sizeof(std::int32_t) + 2 * sizeof(Vec3));
}

}  // namespace tracevol
