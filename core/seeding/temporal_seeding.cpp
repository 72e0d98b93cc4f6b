#include "core/seeding/temporal_seeding.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "core/streamline/tracer.h"
#include "core/util/stage_control.h"

namespace tracevol {

namespace {

// Points of the kept lines, binned in cubes of the merge distance, for "is any kept point
// within d of p".
class PointBins {
public:
    explicit PointBins(double d) : d_(d) {}
    bool near(const Vec3& p) const {
        const Key k = key(p);
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const auto it = bins_.find(pack({k.x + dx, k.y + dy, k.z + dz}));
                    if (it == bins_.end()) continue;
                    for (const Vec3& q : it->second)
                        if (length(q - p) < d_) return true;
                }
        return false;
    }
    void add(const Vec3& p) { bins_[pack(key(p))].push_back(p); }

private:
    struct Key {
        std::int64_t x, y, z;
    };
    Key key(const Vec3& p) const {
        return {std::int64_t(std::floor(p.x / d_)), std::int64_t(std::floor(p.y / d_)),
                std::int64_t(std::floor(p.z / d_))};
    }
    static std::uint64_t pack(const Key& k) {
        // 21 bits per axis: the grid's extent in bins is far below 2^20.
        const auto b = [](std::int64_t v) { return std::uint64_t(v + (1 << 20)) & 0x1fffff; };
        return b(k.x) | b(k.y) << 21 | b(k.z) << 42;
    }
    double d_;
    std::unordered_map<std::uint64_t, std::vector<Vec3>> bins_;
};

// The line's points every `h` of arc length (and its ends), linearly between its points.
std::vector<Vec3> resampled(const Streamline& l, double h) {
    std::vector<Vec3> out;
    if (l.points.empty()) return out;
    out.push_back(l.points.front().position);
    double next = h;
    for (std::size_t i = 1; i < l.points.size(); ++i) {
        const StreamlinePoint& a = l.points[i - 1];
        const StreamlinePoint& b = l.points[i];
        const double len = b.arc_length - a.arc_length;
        while (len > 0 && next <= b.arc_length) {
            const double u = (next - a.arc_length) / len;
            out.push_back(a.position + (b.position - a.position) * u);
            next += h;
        }
    }
    out.push_back(l.points.back().position);
    return out;
}

}  // namespace

TemporalSeedingResult seed_from_previous(const FieldSampler& field, const VoxelGrid& grid,
                                         const SeedingOptions& options,
                                         const std::vector<Vec3>& previous_seeds) {
    TemporalSeedingResult r;
    if (previous_seeds.empty()) {
        r.seeding = seed_by_coherence(field, grid, options);
        r.added = int(r.seeding.lines.size());
        return r;
    }
    const StageControl& control = options.control;
    std::vector<Streamline> traced;
    throw_if_stopped(trace_streamlines(field, previous_seeds, options.integration, options.threads,
                                       control, &traced),
                     "seeding", control);
    const double voxel = min_component(grid.spacing);
    const double merge = std::max(options.min_spacing_voxels, 0.5) * voxel;
    PointBins bins(merge);
    std::vector<Streamline> kept;
    std::vector<Vec3> seeds;
    for (Streamline& l : traced) {
        bool drop = false;
        if (l.points.size() < 2 || l.length() < options.min_length_voxels * voxel) {
            ++r.died;
            drop = true;
        } else if (options.max_lines > 0 && int(kept.size()) >= options.max_lines) {
            ++r.over_budget;
            drop = true;
        }
        std::vector<Vec3> samples;
        if (!drop) {
            // Half the merge distance apart, so a line running alongside is seen everywhere.
            samples = resampled(l, 0.5 * merge);
            const auto close = std::count_if(samples.begin(), samples.end(),
                                             [&](const Vec3& p) { return bins.near(p); });
            if (2 * std::size_t(close) > samples.size()) {
                ++r.merged;
                drop = true;
            }
        }
        if (drop) {
            control.release(line_bytes(l));
            continue;
        }
        for (const Vec3& p : samples) bins.add(p);
        seeds.push_back(l.seed);
        kept.push_back(std::move(l));
    }
    r.kept = int(kept.size());
    r.dropped = r.died + r.merged + r.over_budget;
    SeedingOptions o = options;
    if (kept.empty()) {
        // Nothing carried over: a fresh start, as at the first time.
        r.seeding = seed_by_coherence(field, grid, o);
    } else {
        o.initial = InitialLines::Seeds;
        o.seeds = seeds;
        o.initial_lines = &kept;
        r.seeding = seed_by_coherence(field, grid, o);
    }
    r.added = int(r.seeding.lines.size()) - r.kept;
    return r;
}

}  // namespace tracevol
