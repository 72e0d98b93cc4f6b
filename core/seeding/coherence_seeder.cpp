#include "core/seeding/coherence_seeder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "core/seeding/candidate_cache.h"
#include "core/streamline/tracer.h"
#include "core/streamline/up_vector.h"
#include "core/util/error.h"
#include "core/util/large_array.h"
#include "core/util/parallel.h"

namespace tracevol {

std::string_view to_string(LineScore score) {
    return score == LineScore::Mean ? "mean" : "accumulated";
}

std::string_view to_string(SeedingStop stop) {
    switch (stop) {
        case SeedingStop::Target:
            return "target";
        case SeedingStop::LineBudget:
            return "line_budget";
        case SeedingStop::Iterations:
            return "iterations";
        case SeedingStop::WallTime:
            return "wall_time";
        case SeedingStop::Exhausted:
            return "exhausted";
    }
    return "?";
}

namespace {

// Calls visit(p) at points spaced `step` apart in arc length along a line of n points (from
// its start, and its end point), interpolating linearly between the points, which
// position(i) and arc(i) give.
template <typename Position, typename Arc, typename Visit>
void walk_points(std::size_t n, Position&& position, Arc&& arc, double step, Visit&& visit) {
    if (n == 0) return;
    if (n == 1) {
        visit(position(0));
        return;
    }
    const double start = arc(0);
    const double total = arc(n - 1) - start;
    std::size_t i = 0;
    for (double s = 0; s < total; s += step) {
        const double at = start + s;
        while (i + 2 < n && arc(i + 1) < at) ++i;
        const double a = arc(i), b = arc(i + 1);
        const double t = b > a ? std::clamp((at - a) / (b - a), 0.0, 1.0) : 0.0;
        visit(position(i) + (position(i + 1) - position(i)) * t);
    }
    visit(position(n - 1));
}

template <typename Visit>
void walk_line(const Streamline& line, double step, Visit&& visit) {
    const auto& pts = line.points;
    walk_points(
        pts.size(), [&](std::size_t i) { return pts[i].position; },
        [&](std::size_t i) { return pts[i].arc_length; }, step, visit);
}

template <typename Visit>
void walk_line(const CandidatePath& line, double step, Visit&& visit) {
    walk_points(
        line.size(), [&](std::size_t i) { return line.positions[i]; },
        [&](std::size_t i) { return line.arc_lengths[i]; }, step, visit);
}

// Index of the voxel nearest to p, clamped into the grid.
std::size_t nearest_voxel(const VoxelGrid& g, const Vec3& p) {
    int ijk[3];
    for (int a = 0; a < 3; ++a) {
        const double u = std::round((p[a] - g.origin[a]) / g.spacing[a]);
        ijk[a] = static_cast<int>(std::clamp(u, 0.0, double(g.dims[a] - 1)));
    }
    return g.index(ijk[0], ijk[1], ijk[2]);
}

Vec3 voxel_position(const VoxelGrid& g, std::size_t v) {
    const std::size_t nx = g.dims.x, ny = g.dims.y;
    return g.position(int(v % nx), int(v / nx % ny), int(v / (nx * ny)));
}

// Lower is a better candidate. Mean: eq. (2), the mean of (c + 1) / 2 over points spaced one
// voxel apart. Accumulated: minus the sum of the incoherence (1 - c) / 2 over the same points.
double line_score(const CandidatePath& line, const CoherenceVolume& coh, double voxel,
                  LineScore score) {
    double sum = 0;
    std::size_t n = 0;
    walk_line(line, voxel, [&](const Vec3& p) {
        sum += 0.5 * (coh.coherence()[nearest_voxel(coh.grid(), p)] + 1.0);
        ++n;
    });
    if (score == LineScore::Accumulated) return -(double(n) - sum);
    return n ? sum / double(n) : 1.0;
}

// Marks the voxels within one voxel (the 3x3x3 block) of every point of the line.
void mark_line(const Streamline& line, const VoxelGrid& g, double voxel,
               std::vector<std::uint8_t>& taken) {
    walk_line(line, 0.5 * voxel, [&](const Vec3& p) {
        const std::size_t c = nearest_voxel(g, p);
        const int nx = g.dims.x, ny = g.dims.y;
        const int i = int(c % nx), j = int(c / nx % ny), k = int(c / (std::size_t(nx) * ny));
        for (int dk = -1; dk <= 1; ++dk)
            for (int dj = -1; dj <= 1; ++dj)
                for (int di = -1; di <= 1; ++di) {
                    const int x = i + di, y = j + dj, z = k + dk;
                    if (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= g.dims.z) continue;
                    taken[g.index(x, y, z)] = 1;
                }
    });
}

// The k valid, unmarked voxels farthest from every line, farthest first (ties by index, so the
// same for any thread count).
std::vector<std::uint32_t> farthest_voxels(const NearestLineField& nearest,
                                           const CoherenceVolume& coh, std::size_t k,
                                           const std::vector<std::uint8_t>& taken) {
    using Entry = std::pair<float, std::uint32_t>;
    std::vector<Entry> all;
    const auto& d = nearest.distance();
    for (std::size_t v = 0; v < d.size(); ++v) {
        if (coh.state()[v] != VoxelState::Valid || taken[v]) continue;
        all.push_back({-d[v], std::uint32_t(v)});
    }
    const std::size_t n = std::min(k, all.size());
    std::partial_sort(all.begin(), all.begin() + n, all.end());
    std::vector<std::uint32_t> out(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = all[i].second;
    return out;
}

// Candidates are traced this many voxels at a time, and a voxel that a line of an earlier batch
// passes through is left out. A constant, not a multiple of the thread count, so that the same
// voxels are left out for any thread count. On the 64^3 tornado batches of 32 traced 1765
// candidates, of 256 3138, all K at once 5334; 32 still keeps two cores busy.
constexpr std::size_t kCandidateBatch = 32;

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

SeedingResult seed_by_coherence(const FieldSampler& field, const VoxelGrid& grid,
                                const SeedingOptions& o) {
    if (!(o.theta_deg > 0 && o.theta_deg < 90)) {
        throw Error(ErrorKind::InvalidArgument, "theta_deg", "must be in (0, 90) degrees");
    }
    if (o.k_min < 1 || o.k_max < o.k_min || o.insert_per_iteration < 1 || !(o.k_factor > 1)) {
        throw Error(ErrorKind::InvalidArgument, "k_min",
                    "need 1 <= k_min <= k_max, k_factor > 1 and insert_per_iteration >= 1");
    }
    const auto t0 = std::chrono::steady_clock::now();
    SeedingResult res;
    res.target = std::cos(o.theta_deg * M_PI / 180);

    const StageControl& control = o.control;
    NearestLineOptions nearest_options;
    nearest_options.threads = o.threads;
    nearest_options.memory_limit = o.memory_limit;
    nearest_options.control = control;
    res.nearest = std::make_unique<NearestLineField>(grid, nearest_options);
    NearestLineField& nearest = *res.nearest;
    CoherenceOptions coherence_options;
    coherence_options.threads = o.threads;
    coherence_options.memory_limit = o.memory_limit;
    coherence_options.control = control;
    res.coherence = std::make_unique<CoherenceVolume>(field, grid, coherence_options);
    CoherenceVolume& coh = *res.coherence;

    const double voxel = min_component(grid.spacing);
    IntegrationOptions trace_options = o.integration;
    trace_options.compute_up = false;         // only the inserted lines need it
    control.charge("seeding", grid.count());  // taken
    std::vector<std::uint8_t> taken;
    assign_large(taken, grid.count(), std::uint8_t(0));
    std::vector<std::uint8_t> crossed;
    if (o.skip_crossed) {
        control.charge("seeding", grid.count());
        assign_large(crossed, grid.count(), std::uint8_t(0));
    }
    CandidateCache cache(0.5 * voxel);
    // A candidate's points are released when the cache drops them.
    auto drop = [&](long id) {
        control.release(cache.line(id).bytes());
        cache.remove(id);
    };
    auto trace = [&](const std::vector<Vec3>& seeds, const IntegrationOptions& io) {
        std::vector<Streamline> lines;
        throw_if_stopped(trace_streamlines(field, seeds, io, o.threads, control, &lines), "seeding",
                         control);
        return lines;
    };
    // Candidates are kept as paths: each line gives back what it holds beyond its path as soon
    // as it is traced, so that a batch of K never exists as whole Streamlines.
    auto trace_paths = [&](const std::vector<Vec3>& seeds) {
        std::vector<CandidatePath> paths(seeds.size());
        const StageStatus s = trace_streamlines(
            field, seeds, trace_options, o.threads, control, [&](std::size_t i, Streamline&& line) {
                paths[i] = CandidatePath::of(line);
                control.release(line_bytes(line) - paths[i].bytes());
            });
        if (s != StageStatus::Done) {
            for (const CandidatePath& p : paths) control.release(p.bytes());
        }
        throw_if_stopped(s, "seeding", control);
        return paths;
    };
    double update_seconds = 0;  // of the last insertion
    double trace_seconds = 0;   // of the last iteration's candidates
    auto insert = [&](std::vector<Streamline> lines) {
        if (o.integration.compute_up) {
            for (auto& l : lines) compute_up_vectors(field, l.points, l.seed_index);
        }
        const auto u0 = std::chrono::steady_clock::now();
        const NearestLineUpdate update = coh.add_lines(nearest, lines);
        update_seconds = seconds_since(u0);
        for (const auto& l : lines) mark_line(l, grid, voxel, taken);
        for (auto& l : lines) res.lines.push_back(std::move(l));
        return update.changed_count(grid.count());
    };
    auto record = [&](int k, std::size_t traced, std::size_t reused, std::size_t crossed_out,
                      std::size_t changed) {
        const CoherenceStats s = coh.stats(res.target);
        SeedingIteration it;
        it.lines = int(res.lines.size());
        it.k = k;
        it.mean_coherence = s.mean;
        it.fraction_below = s.fraction_below;
        it.seconds = seconds_since(t0);
        it.traced = traced;
        it.reused = reused;
        it.crossed = crossed_out;
        it.changed_voxels = changed;
        it.update_seconds = update_seconds;
        it.trace_seconds = trace_seconds;
        res.iterations.push_back(it);
        res.traced += traced;
        res.reused += reused;
        res.crossed += crossed_out;
    };

    // The initial set.
    std::vector<Vec3> initial;
    if (o.initial == InitialLines::Centre) {
        const Box b = field.bounds();
        initial.push_back((b.lo + b.hi) * 0.5);
    } else if (o.initial == InitialLines::Seeds) {
        initial = o.seeds;
    }
    std::size_t changed = 0;
    if (!initial.empty()) {
        // Lines moved in (temporal seeding) were traced by the caller: nothing to time here.
        const auto trace_start = std::chrono::steady_clock::now();
        std::vector<Streamline> lines;
        if (o.initial == InitialLines::Seeds && o.initial_lines)
            lines = std::move(*o.initial_lines);
        else
            lines = trace(initial, o.integration);
        trace_seconds = seconds_since(trace_start);
        std::vector<Streamline> kept;
        for (auto& l : lines) {
            if (l.points.size() >= 2)
                kept.push_back(std::move(l));
            else
                control.release(line_bytes(l));
        }
        // compute_up was already honoured by the trace.
        const auto u0 = std::chrono::steady_clock::now();
        const NearestLineUpdate update = coh.add_lines(nearest, kept);
        update_seconds = seconds_since(u0);
        changed = update.changed_count(grid.count());
        for (const auto& l : kept) mark_line(l, grid, voxel, taken);
        for (auto& l : kept) res.lines.push_back(std::move(l));
    }
    record(0, initial.size(), 0, 0, changed);

    int k = std::clamp(o.k_initial, o.k_min, o.k_max);
    std::vector<long> live;  // cache ids kept from the previous iteration
    for (int iteration = 1;; ++iteration) {
        control.throw_if_cancelled("seeding");
        const SeedingIteration& last = res.iterations.back();
        const bool met = !res.lines.empty() && last.mean_coherence >= res.target;
        if (met && int(res.lines.size()) >= o.min_lines) {
            res.stop = SeedingStop::Target;
            break;
        }
        const bool coverage = met;  // below min_lines: seed where the lines are farthest
        if (o.max_lines > 0 && int(res.lines.size()) >= o.max_lines) {
            res.stop = SeedingStop::LineBudget;
            break;
        }
        if (o.max_iterations > 0 && iteration > o.max_iterations) {
            res.stop = SeedingStop::Iterations;
            break;
        }
        if (o.max_seconds > 0 && seconds_since(t0) >= o.max_seconds) {
            res.stop = SeedingStop::WallTime;
            break;
        }

        // Candidate voxels: the K worst below the target; with no line yet, K valid voxels
        // spread evenly over the grid.
        std::vector<std::uint32_t> voxels;
        if (coverage) {
            voxels = farthest_voxels(nearest, coh, std::size_t(k), taken);
        } else if (!res.lines.empty()) {
            voxels = coh.lowest(std::size_t(k), res.target, taken);
        } else {
            std::vector<std::uint32_t> open;
            for (std::size_t v = 0; v < grid.count(); ++v)
                if (coh.state()[v] == VoxelState::NoLine && !taken[v])
                    open.push_back(std::uint32_t(v));
            const std::size_t n = std::min<std::size_t>(std::size_t(k), open.size());
            for (std::size_t i = 0; i < n; ++i) voxels.push_back(open[i * open.size() / n]);
        }
        if (voxels.empty()) {
            res.stop = SeedingStop::Exhausted;
            break;
        }

        // Reuse cached candidates and trace the rest, kCandidateBatch voxels at a time in their
        // order. A voxel that a line of an earlier batch passes through is left out this time:
        // its line would be nearly that one (a cached line of it stays cached).
        std::vector<long> ids(voxels.size(), -1);
        std::vector<long> found(voxels.size(), -1);  // -2: too close to an inserted line
        std::vector<long> kept;                      // cached, left out, still cached
        std::size_t reused = 0, traced_count = 0, crossed_count = 0;
        {
            std::vector<long> asked;
            for (std::size_t i = 0; i < voxels.size(); ++i) {
                const std::uint32_t v = voxels[i];
                if (!res.lines.empty() && nearest.distance()[v] < o.min_spacing_voxels * voxel) {
                    taken[v] = 1;  // too close to a line already there
                    found[i] = -2;
                    continue;
                }
                found[i] = cache.find(voxel_position(grid, v));
                if (found[i] >= 0) asked.push_back(found[i]);
            }
            // Cached candidates no voxel asked for again go before the new ones are traced, so
            // that the cache holds at most k lines (the ones the next K worst voxels mostly ask
            // for again are kept).
            std::sort(asked.begin(), asked.end());
            for (long id : live)
                if (!std::binary_search(asked.begin(), asked.end(), id)) drop(id);
        }
        trace_seconds = 0;
        // The voxels nearest to a line's points every half voxel: marked here, cleared by the
        // same walk after the batches (no list of them, which could hold the whole grid).
        auto walk_voxels = [&](const CandidatePath& line, std::uint8_t value) {
            walk_line(line, 0.5 * voxel,
                      [&](const Vec3& p) { crossed[nearest_voxel(grid, p)] = value; });
        };
        const std::size_t batch = o.skip_crossed ? kCandidateBatch : voxels.size();
        for (std::size_t b0 = 0; b0 < voxels.size(); b0 += batch) {
            const std::size_t b1 = std::min(voxels.size(), b0 + batch);
            std::vector<Vec3> to_trace;
            std::vector<std::size_t> slot_of;  // to_trace[j] fills ids[slot_of[j]]
            for (std::size_t i = b0; i < b1; ++i) {
                if (found[i] == -2) continue;
                if (o.skip_crossed && crossed[voxels[i]]) {
                    if (found[i] >= 0) kept.push_back(found[i]);
                    ++crossed_count;
                } else if (found[i] >= 0) {
                    ids[i] = found[i];
                    ++reused;
                } else {
                    slot_of.push_back(i);
                    to_trace.push_back(voxel_position(grid, voxels[i]));
                }
            }
            const auto trace_start = std::chrono::steady_clock::now();
            std::vector<CandidatePath> traced = trace_paths(to_trace);
            trace_seconds += seconds_since(trace_start);
            traced_count += traced.size();
            for (std::size_t j = 0; j < traced.size(); ++j)
                ids[slot_of[j]] = cache.add(std::move(traced[j]));
            if (!o.skip_crossed) continue;
            for (std::size_t i = b0; i < b1; ++i)
                if (ids[i] >= 0) walk_voxels(cache.line(ids[i]), 1);
        }
        if (o.skip_crossed)
            for (long id : ids)
                if (id >= 0) walk_voxels(cache.line(id), 0);

        // Too short a line never qualifies; its voxel is not offered again.
        std::vector<std::size_t> usable;
        for (std::size_t i = 0; i < ids.size(); ++i) {
            if (ids[i] < 0) continue;
            if (cache.line(ids[i]).length() < o.min_length_voxels * voxel) {
                taken[voxels[i]] = 1;
                drop(ids[i]);
                ids[i] = -1;
                continue;
            }
            usable.push_back(i);
        }
        // Only this iteration's candidates stay cached: the next K worst voxels are mostly the
        // same ones.
        std::vector<long> now = kept;
        for (std::size_t i : usable) now.push_back(ids[i]);
        std::sort(now.begin(), now.end());
        live = now;
        if (usable.empty()) {
            update_seconds = 0;
            record(k, traced_count, reused, crossed_count, 0);
            continue;
        }

        // Score (eq. 2; with no line yet, the longest first) and insert the m lowest.
        std::vector<double> score(usable.size());
        const bool empty = res.lines.empty();
        parallel_for(usable.size(), o.threads, [&](std::size_t begin, std::size_t end) {
            for (std::size_t u = begin; u < end; ++u) {
                const CandidatePath& l = cache.line(ids[usable[u]]);
                score[u] = empty      ? -l.length()
                           : coverage ? -double(nearest.distance()[voxels[usable[u]]])
                                      : line_score(l, coh, voxel, o.score);
            }
        });
        std::vector<std::size_t> order(usable.size());
        std::iota(order.begin(), order.end(), 0);
        std::stable_sort(order.begin(), order.end(),
                         [&](std::size_t a, std::size_t b) { return score[a] < score[b]; });
        const std::size_t m =
            std::min<std::size_t>(std::size_t(o.insert_per_iteration), order.size());
        // The chosen are traced again, whole: the same seeds and options give the same points.
        std::vector<Vec3> chosen_seeds;
        for (std::size_t r = 0; r < m; ++r) {
            const long id = ids[usable[order[r]]];
            chosen_seeds.push_back(cache.line(id).seed);
            drop(id);
        }
        const auto retrace_start = std::chrono::steady_clock::now();
        std::vector<Streamline> chosen = trace(chosen_seeds, trace_options);
        trace_seconds += seconds_since(retrace_start);
        const double before = last.mean_coherence;
        changed = insert(std::move(chosen));
        record(k, traced_count, reused, crossed_count, changed);
        res.iterations.back().coverage = coverage;
        const double gain = res.iterations.back().mean_coherence - before;
        k = gain < o.k_improvement ? std::min(o.k_max, int(std::ceil(k * o.k_factor)))
                                   : std::max(o.k_min, int(std::floor(k / o.k_factor)));
    }
    for (long id : live) drop(id);  // the cache and `taken` go with this frame
    control.release(grid.count() * (o.skip_crossed ? 2 : 1));
    return res;
}

std::vector<Vec3> random_seeds(const Box& box, int count, std::uint64_t rng_seed) {
    // SplitMix64: small, fast, and the same numbers on every platform.
    std::uint64_t state = rng_seed;
    auto next = [&] {
        std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return double((z ^ (z >> 31)) >> 11) / double(1ull << 53);
    };
    std::vector<Vec3> seeds(std::size_t(std::max(count, 0)));
    for (auto& p : seeds)
        for (int a = 0; a < 3; ++a) p[a] = box.lo[a] + (box.hi[a] - box.lo[a]) * next();
    return seeds;
}

std::vector<Vec3> grid_seeds(const Box& box, int count) {
    std::vector<Vec3> seeds;
    if (count <= 0) return seeds;
    // The most balanced a * b * c = count (a >= b >= c); a prime count gives a row.
    int best[3] = {count, 1, 1};
    for (int c = 1; c * c * c <= count; ++c) {
        if (count % c) continue;
        for (int b = c; b * b <= count / c; ++b) {
            if ((count / c) % b) continue;
            const int a = count / c / b;
            if (a + b + c < best[0] + best[1] + best[2]) best[0] = a, best[1] = b, best[2] = c;
        }
    }
    // The most seeds along the longest side of the box.
    int axis[3] = {0, 1, 2};
    const Vec3 size = box.hi - box.lo;
    std::stable_sort(axis, axis + 3, [&](int p, int q) { return size[p] > size[q]; });
    int n[3];
    for (int r = 0; r < 3; ++r) n[axis[r]] = best[r];
    for (int k = 0; k < n[2]; ++k)
        for (int j = 0; j < n[1]; ++j)
            for (int i = 0; i < n[0]; ++i) {
                const int idx[3] = {i, j, k};
                Vec3 p;
                for (int a = 0; a < 3; ++a) p[a] = box.lo[a] + size[a] * (idx[a] + 0.5) / n[a];
                seeds.push_back(p);
            }
    return seeds;
}

SeedingResult seed_baseline(const FieldSampler& field, const VoxelGrid& grid,
                            const SeedingOptions& o, BaselineSeeding method, int count) {
    const auto t0 = std::chrono::steady_clock::now();
    SeedingResult r;
    r.target = std::cos(o.theta_deg * M_PI / 180);
    const std::vector<Vec3> seeds = method == BaselineSeeding::Random
                                        ? random_seeds(field.bounds(), count, o.rng_seed)
                                        : grid_seeds(field.bounds(), count);
    r.lines = trace_streamlines(field, seeds, o.integration, o.threads);
    NearestLineOptions no;
    no.threads = o.threads;
    no.memory_limit = o.memory_limit;
    r.nearest = std::make_unique<NearestLineField>(grid, no);
    CoherenceOptions co;
    co.threads = o.threads;
    co.memory_limit = o.memory_limit;
    r.coherence = std::make_unique<CoherenceVolume>(field, grid, co);
    const auto u0 = std::chrono::steady_clock::now();
    const NearestLineUpdate update = r.coherence->add_lines(*r.nearest, r.lines);
    const CoherenceStats s = r.coherence->stats(r.target);
    SeedingIteration it;
    it.lines = int(r.lines.size());
    it.mean_coherence = s.mean;
    it.fraction_below = s.fraction_below;
    it.traced = seeds.size();
    it.changed_voxels = update.changed_count(grid.count());
    it.update_seconds = seconds_since(u0);
    it.seconds = seconds_since(t0);
    r.iterations.push_back(it);
    r.traced = seeds.size();
    r.stop = s.mean >= r.target ? SeedingStop::Target : SeedingStop::LineBudget;
    return r;
}

double mean_coherence_of(const FieldSampler& field, const VoxelGrid& grid,
                         const std::vector<Streamline>& lines, int threads) {
    NearestLineOptions no;
    no.threads = threads;
    NearestLineField nearest(grid, no);
    CoherenceOptions co;
    co.threads = threads;
    CoherenceVolume coh(field, grid, co);
    coh.add_lines(nearest, lines);
    return coh.stats(0).mean;
}

}  // namespace tracevol
