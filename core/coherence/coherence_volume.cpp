#include "core/coherence/coherence_volume.h"

#include <algorithm>
#include <cmath>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/field/vector_field.h"
#include "core/io/file_bytes.h"
#include "core/io/vti_writer.h"
#include "core/util/error.h"
#include "core/util/large_array.h"
#include "core/util/parallel.h"

namespace tracevol {

namespace {

// sqrt(x2) <= z, the square root taken only where x2 lies within rounding of z^2: the one
// square root per voxel was most of the volume's set-up.
bool length_at_most(double x2, double z) {
    const double z2 = z * z;
    if (!(z2 > 1e-290 && z2 < 1e290)) return std::sqrt(x2) <= z;  // z^2 under- or overflows
    if (x2 <= z2 * (1 - 1e-15)) return true;
    if (x2 >= z2 * (1 + 1e-15)) return false;
    return std::sqrt(x2) <= z;
}

}  // namespace

CoherenceVolume::CoherenceVolume(const FieldSampler& field, const VoxelGrid& grid,
                                 const CoherenceOptions& options)
    : grid_(grid), options_(options), charged_(options.control) {
    validate_voxel_grid(grid, "coherence grid");
    const std::uint64_t n = grid.count();
    const auto* own = dynamic_cast<const VectorField*>(&field);
    if (own && VoxelGrid::of(*own) != grid) own = nullptr;
    own_ = own;
    checked_product("coherence grid", options.memory_limit, {n, bytes_per_voxel(own)});
    charged_.charge("coherence volume", n * bytes_per_voxel(own));
    if (!own) assign_large(direction_, 3 * n, 0.0f);
    assign_large(coherence_, n, 1.0f);
    assign_large(state_, n, VoxelState::NoLine);

    const double zero = options.zero_speed * field.max_speed();
    parallel_for(static_cast<std::size_t>(grid.dims.z), options.threads,
                 [&](std::size_t k0, std::size_t k1) {
                     for (int k = int(k0); k < int(k1); ++k) {
                         if (options.control.cancelled()) return;
                         for (int j = 0; j < grid.dims.y; ++j) {
                             for (int i = 0; i < grid.dims.x; ++i) {
                                 const std::size_t v = grid.index(i, j, k);
                                 Vec3 u;
                                 if (own) {
                                     if (!own->valid(i, j, k)) {
                                         state_[v] = VoxelState::InvalidValue;
                                         continue;
                                     }
                                     u = own->at(i, j, k);
                                 } else {
                                     const SampleStatus s =
                                         field.sample(grid.position(i, j, k), &u);
                                     if (s != SampleStatus::Ok) {
                                         state_[v] = s == SampleStatus::OutOfDomain
                                                         ? VoxelState::OutOfDomain
                                                         : VoxelState::InvalidValue;
                                         continue;
                                     }
                                 }
                                 if (!is_finite(u)) {
                                     state_[v] = VoxelState::InvalidValue;
                                     continue;
                                 }
                                 // "<=" so that an all-zero field (max speed 0) is all ZeroVector.
                                 if (length_at_most(dot(u, u), zero)) {
                                     state_[v] = VoxelState::ZeroVector;
                                     continue;
                                 }
                                 if (own) continue;  // direction() reads the field
                                 const Vec3 d = normalize(u);
                                 for (int a = 0; a < 3; ++a) direction_[3 * v + a] = float(d[a]);
                             }
                         }
                     }
                 });
    options.control.throw_if_cancelled("coherence volume");
}

namespace {

// double(float(x)), kept from the optimiser: GCC 12.2's SLP vectorizer (-O2 and up) drops the
// rounding from a vectorised double -> float -> double round trip in registers, which would
// make the directions read from the field differ from the cached ones in the last bits.
inline double rounded_to_float(double x) {
    float f = static_cast<float>(x);
#if defined(__GNUC__)
    asm("" : "+m"(f));
#endif
    return f;
}

}  // namespace

// The unit field vector at a voxel that is neither masked nor zero, rounded to float: the cached
// value, or the same expression on the field's own sample.
Vec3 CoherenceVolume::direction(std::size_t v) const {
    if (own_) {
        const float* u = &own_->data()[3 * v];
        const Vec3 d = normalize(Vec3{u[0], u[1], u[2]});
        return {rounded_to_float(d.x), rounded_to_float(d.y), rounded_to_float(d.z)};
    }
    return {direction_[3 * v], direction_[3 * v + 1], direction_[3 * v + 2]};
}

void CoherenceVolume::compute(const NearestLineField& nearest, std::size_t v) {
    const VoxelState s = state_[v];
    if (s != VoxelState::Valid && s != VoxelState::NoLine) return;
    if (nearest.segment_id()[v] < 0) {
        state_[v] = VoxelState::NoLine;
        coherence_[v] = 1.0f;
        return;
    }
    const Vec3 vp = direction(v);
    const double c = dot(vp, nearest.tangent(v));  // eq. (1): both unit vectors
    coherence_[v] = static_cast<float>(std::clamp(c, -1.0, 1.0));
    state_[v] = VoxelState::Valid;
}

void CoherenceVolume::update(const NearestLineField& nearest,
                             std::span<const std::uint32_t> changed) {
    if (!(nearest.grid() == grid_)) {
        throw Error(ErrorKind::InvalidArgument, "coherence volume",
                    "the nearest-line field is on a different grid");
    }
    parallel_for(
        changed.size(), options_.threads,
        [&](std::size_t b, std::size_t e) {
            if (options_.control.cancelled()) return;
            for (std::size_t i = b; i < e; ++i) compute(nearest, changed[i]);
        },
        1 << 14);
    options_.control.throw_if_cancelled("coherence volume");
}

void CoherenceVolume::update(const NearestLineField& nearest, const NearestLineUpdate& update) {
    if (update.all_changed) {
        update_all(nearest);
        return;
    }
    if (!(nearest.grid() == grid_)) {
        throw Error(ErrorKind::InvalidArgument, "coherence volume",
                    "the nearest-line field is on a different grid");
    }
    // The blocks' lists as they are (of at most 512 voxels each), 64 blocks a chunk.
    const auto& lists = update.changed;
    parallel_for(
        lists.size(), options_.threads,
        [&](std::size_t b, std::size_t e) {
            if (options_.control.cancelled()) return;
            for (std::size_t i = b; i < e; ++i) {
                for (std::uint32_t v : lists[i]) compute(nearest, v);
            }
        },
        64);
    options_.control.throw_if_cancelled("coherence volume");
}

#if defined(__SSE2__)
namespace {

// Lane by lane, the scalar expressions of direction(), SegmentTable::tangent() and compute():
// IEEE operations on two voxels at once give the same bits (the two square roots and six
// divisions of a voxel, one after the other, were most of its time).
struct Lanes {
    __m128d x, y, z;
};

inline Lanes load(const Vec3& a, const Vec3& b) {
    return {_mm_set_pd(b.x, a.x), _mm_set_pd(b.y, a.y), _mm_set_pd(b.z, a.z)};
}
inline __m128d dot(const Lanes& a, const Lanes& b) {
    return _mm_add_pd(_mm_add_pd(_mm_mul_pd(a.x, b.x), _mm_mul_pd(a.y, b.y)), _mm_mul_pd(a.z, b.z));
}
// normalize(), where both lanes have a positive, finite length; false otherwise.
inline bool normalized(Lanes& a) {
    const __m128d n = _mm_sqrt_pd(dot(a, a));
    const __m128d ok =
        _mm_and_pd(_mm_cmpgt_pd(n, _mm_setzero_pd()), _mm_cmplt_pd(n, _mm_set1_pd(HUGE_VAL)));
    if (_mm_movemask_pd(ok) != 3) return false;
    a = {_mm_div_pd(a.x, n), _mm_div_pd(a.y, n), _mm_div_pd(a.z, n)};
    return true;
}
inline __m128d rounded_to_float(__m128d x) { return _mm_cvtps_pd(_mm_cvtpd_ps(x)); }

}  // namespace
#endif

void CoherenceVolume::update_voxels(const NearestLineField& nearest,
                                    std::span<const std::uint32_t> voxels) {
    const std::size_t n = voxels.size();
    std::size_t i = 0;
#if defined(__SSE2__)
    const float* field = own_ ? own_->data().data() : direction_.data();
    const std::int32_t* segment = nearest.segment_id().data();
    const float* ts = nearest.t().data();
    const SegmentTable& table = nearest.segments();
    auto plain = [&](std::uint32_t v) {
        const VoxelState s = state_[v];
        return (s == VoxelState::Valid || s == VoxelState::NoLine) && segment[v] >= 0;
    };
    for (; i + 2 <= n; i += 2) {
        const std::uint32_t v0 = voxels[i], v1 = voxels[i + 1];
        if (plain(v0) && plain(v1)) {
            const float* a = field + 3 * std::size_t(v0);
            const float* b = field + 3 * std::size_t(v1);
            Lanes vp{_mm_set_pd(b[0], a[0]), _mm_set_pd(b[1], a[1]), _mm_set_pd(b[2], a[2])};
            bool ok = true;
            if (own_) {
                ok = normalized(vp);
                vp = {rounded_to_float(vp.x), rounded_to_float(vp.y), rounded_to_float(vp.z)};
            }
            const std::int32_t s0 = segment[v0], s1 = segment[v1];
            const __m128d t = _mm_set_pd(ts[v1], ts[v0]);
            const __m128d u = _mm_sub_pd(_mm_set1_pd(1.0), t);
            const Lanes ta = load(table.tangent_a[s0], table.tangent_a[s1]);
            const Lanes tb = load(table.tangent_b[s0], table.tangent_b[s1]);
            Lanes tangent{_mm_add_pd(_mm_mul_pd(ta.x, u), _mm_mul_pd(tb.x, t)),
                          _mm_add_pd(_mm_mul_pd(ta.y, u), _mm_mul_pd(tb.y, t)),
                          _mm_add_pd(_mm_mul_pd(ta.z, u), _mm_mul_pd(tb.z, t))};
            if (ok && normalized(tangent)) {
                // std::clamp(c, -1, 1)
                __m128d c = dot(vp, tangent);
                const __m128d lo = _mm_set1_pd(-1.0), hi = _mm_set1_pd(1.0);
                const __m128d below = _mm_cmplt_pd(c, lo), above = _mm_cmplt_pd(hi, c);
                c = _mm_or_pd(_mm_and_pd(below, lo), _mm_andnot_pd(below, c));
                c = _mm_or_pd(_mm_and_pd(above, hi), _mm_andnot_pd(above, c));
                alignas(16) float out[4];
                _mm_store_ps(out, _mm_cvtpd_ps(c));
                coherence_[v0] = out[0];
                coherence_[v1] = out[1];
                state_[v0] = state_[v1] = VoxelState::Valid;
                continue;
            }
        }
        compute(nearest, v0);  // masked, without a line, or a zero vector: one at a time
        compute(nearest, v1);
    }
#endif
    for (; i < n; ++i) compute(nearest, voxels[i]);
}

NearestLineUpdate CoherenceVolume::add_lines(NearestLineField& nearest,
                                             std::span<const Streamline> lines) {
    return nearest.add_lines(
        lines, [&](std::span<const std::uint32_t> voxels) { update_voxels(nearest, voxels); });
}

void CoherenceVolume::update_all(const NearestLineField& nearest) {
    if (!(nearest.grid() == grid_)) {
        throw Error(ErrorKind::InvalidArgument, "coherence volume",
                    "the nearest-line field is on a different grid");
    }
    parallel_for(
        coherence_.size(), options_.threads,
        [&](std::size_t b, std::size_t e) {
            if (options_.control.cancelled()) return;
            for (std::size_t v = b; v < e; ++v) compute(nearest, v);
        },
        1 << 14);
    options_.control.throw_if_cancelled("coherence volume");
}

CoherenceStats CoherenceVolume::stats(double threshold) const {
    // One partial sum per z slice, added in slice order: the same bits for any thread count.
    struct Partial {
        double sum = 0;
        std::size_t valid = 0, below = 0;
    };
    const std::size_t slice = static_cast<std::size_t>(grid_.dims.x) * grid_.dims.y;
    std::vector<Partial> partial(grid_.dims.z);
    parallel_for(partial.size(), options_.threads, [&](std::size_t k0, std::size_t k1) {
        for (std::size_t k = k0; k < k1; ++k) {
            Partial p;
            for (std::size_t v = k * slice; v < (k + 1) * slice; ++v) {
                if (state_[v] != VoxelState::Valid) continue;
                p.sum += coherence_[v];
                ++p.valid;
                p.below += coherence_[v] < threshold;
            }
            partial[k] = p;
        }
    });
    CoherenceStats s;
    double sum = 0;
    for (const Partial& p : partial) {
        sum += p.sum;
        s.valid += p.valid;
        s.below += p.below;
    }
    if (s.valid > 0) {
        s.mean = sum / double(s.valid);
        s.fraction_below = double(s.below) / double(s.valid);
    }
    return s;
}

std::vector<std::uint32_t> CoherenceVolume::lowest(std::size_t k, double threshold,
                                                   std::span<const std::uint8_t> taken) const {
    if (!taken.empty() && taken.size() != coherence_.size()) {
        throw Error(ErrorKind::InvalidArgument, "lowest coherence",
                    "taken mask has " + std::to_string(taken.size()) + " entries, expected " +
                        std::to_string(coherence_.size()));
    }
    if (k == 0) return {};
    using Entry = std::pair<float, std::uint32_t>;  // (c, voxel): a total order
    // Each chunk of the volume keeps its k lowest in one pass: once it holds 2k entries it
    // keeps the k lowest, and from then on takes only voxels below the k-th of them (a later
    // voxel with an equal c has a larger index, so it sorts after). Where every voxel below the
    // threshold was collected (a quarter to a half of the grid), the pass now mostly compares.
    const std::size_t n = coherence_.size();
    const std::size_t chunks = std::min<std::size_t>(32, n);
    const VoxelState* state = state_.data();
    const float* coherence = coherence_.data();
    const std::uint8_t* mask = taken.empty() ? nullptr : taken.data();
    std::vector<std::vector<Entry>> per_chunk(chunks);
    parallel_for(chunks, options_.threads, [&](std::size_t c0, std::size_t c1) {
        for (std::size_t c = c0; c < c1; ++c) {
            std::vector<Entry>& out = per_chunk[c];
            double below = threshold;
            auto keep_k = [&] {
                std::nth_element(out.begin(), out.begin() + (k - 1), out.end());
                out.resize(k);
                below = out[k - 1].first;
            };
            auto consider = [&](std::size_t v) {
                if (!(coherence[v] < below) || state[v] != VoxelState::Valid) return;
                if (mask && mask[v]) return;
                out.push_back({coherence[v], static_cast<std::uint32_t>(v)});
                if (out.size() >= 2 * k) keep_k();
            };
            std::size_t v = c * n / chunks;
            const std::size_t end = (c + 1) * n / chunks;
#if defined(__SSE2__)
            // Four voxels at a time against the float that stands for `below` (c < below for a
            // float c exactly when c < the least float >= below): most groups hold none.
            auto float_cut = [](double x) {
                float f = static_cast<float>(x);
                if (double(f) < x) f = std::nextafter(f, HUGE_VALF);
                return f;
            };
            double cut_for = below;
            __m128 cut = _mm_set1_ps(float_cut(below));
            for (; v + 4 <= end; v += 4) {
                if (below != cut_for) {
                    cut_for = below;
                    cut = _mm_set1_ps(float_cut(below));
                }
                if (_mm_movemask_ps(_mm_cmplt_ps(_mm_loadu_ps(coherence + v), cut)) == 0) continue;
                for (std::size_t w = v; w < v + 4; ++w) consider(w);
            }
#endif
            for (; v < end; ++v) consider(v);
            if (out.size() > k) keep_k();
        }
    });
    std::vector<Entry> all;
    for (const auto& e : per_chunk) all.insert(all.end(), e.begin(), e.end());
    const std::size_t m = std::min(k, all.size());
    std::partial_sort(all.begin(), all.begin() + m, all.end());
    std::vector<std::uint32_t> out(m);
    for (std::size_t i = 0; i < m; ++i) out[i] = all[i].second;
    return out;
}

std::size_t CoherenceVolume::memory_bytes() const {
    return direction_.size() * sizeof(float) + coherence_.size() * sizeof(float) + state_.size();
}

namespace {

// A VtiArray::Generate for N values per voxel: value(v, out) writes voxel v's, in parallel.
template <typename T, int N, typename Value>
VtiArray::Generate voxel_values(int threads, Value value) {
    return [threads, value](std::size_t begin, std::size_t end, std::byte* out) {
        T* o = reinterpret_cast<T*>(out);
        const std::size_t first = begin / N;
        parallel_for((end - begin) / N, threads,
                     [&](std::size_t b, std::size_t e) {
                         for (std::size_t i = b; i < e; ++i) value(first + i, o + N * i);
                     },
                     1 << 14);
    };
}

}  // namespace

void write_coherence_vti(const std::string& path, const NearestLineField& nearest,
                         const CoherenceVolume& coherence, Vec3 shift) {
    if (!(nearest.grid() == coherence.grid())) {
        throw Error(ErrorKind::InvalidArgument, path,
                    "the nearest-line field and the coherence volume are on different grids");
    }
    const auto* state = reinterpret_cast<const std::uint8_t*>(coherence.state().data());
    const VoxelGrid& g = nearest.grid();
    const int threads = coherence.threads();
    // The derived arrays (line, segment, tangent: 20 bytes per voxel) are computed a chunk at a
    // time while the file is written, not as whole volumes beside the others.
    VtiImage image{g.dims, g.origin + shift, g.spacing, {}, "coherence", "tangent"};
    image.arrays.push_back(VtiArray::of("coherence", coherence.coherence()));
    image.arrays.push_back(VtiArray::of("distance", nearest.distance()));
    image.arrays.push_back(VtiArray::of("t", nearest.t()));
    image.arrays.push_back(VtiArray::generated(
        "line", VtiType::Int32, 1, g.count(),
        voxel_values<std::int32_t, 1>(
            threads, [&](std::size_t v, std::int32_t* out) { out[0] = nearest.line_of(v); })));
    image.arrays.push_back(VtiArray::generated(
        "segment", VtiType::Int32, 1, g.count(),
        voxel_values<std::int32_t, 1>(
            threads, [&](std::size_t v, std::int32_t* out) { out[0] = nearest.segment_of(v); })));
    image.arrays.push_back(
        VtiArray::of("state", std::span<const std::uint8_t>(state, coherence.state().size())));
    image.arrays.push_back(
        VtiArray::generated("tangent", VtiType::Float32, 3, 3 * g.count(),
                            voxel_values<float, 3>(threads, [&](std::size_t v, float* out) {
                                const Vec3 t = nearest.tangent(v);
                                for (int a = 0; a < 3; ++a) out[a] = static_cast<float>(t[a]);
                            })));
    write_vti(path, image);
}

}  // namespace tracevol
