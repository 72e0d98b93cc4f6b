#include "core/streamline/tracer.h"

#include <atomic>

#include "core/streamline/integrator.h"
#include "core/streamline/up_vector.h"
#include "core/util/parallel.h"

namespace tracevol {

namespace {

// trace_streamline under an optional control; *status says whether it was stopped (the line is
// then empty, and nothing stays charged for it).
Streamline trace_controlled(const FieldSampler& field, const Vec3& seed,
                            const IntegrationOptions& o, const StageControl* control,
                            StageStatus* status) {
    Streamline line;
    line.seed = seed;
    HalfLine back, fwd;
    struct Release {  // the half-lines' scratch, once they are gone
        const StageControl* control;
        const HalfLine &back, &fwd;
        ~Release() {
            if (control) control->release(back.charged + fwd.charged);
        }
    } release{control, back, fwd};
    *status = StageStatus::Done;
    if (o.direction != Direction::Forward)
        back = integrate_half_line(field, seed, -1.0, o, control);
    if (back.status == StageStatus::Done && o.direction != Direction::Backward)
        fwd = integrate_half_line(field, seed, +1.0, o, control);
    if (back.status != StageStatus::Done || fwd.status != StageStatus::Done) {
        *status = back.status != StageStatus::Done ? back.status : fwd.status;
        return {};
    }
    // The seed's own status (outside, invalid) is the same for both halves.
    const HalfLine& any = o.direction == Direction::Backward ? back : fwd;
    if (any.positions.empty()) {
        line.begin_reason = line.end_reason = any.reason;
        line.field_evals = back.evals + fwd.evals;
        return line;
    }
    const std::size_t nb = o.direction == Direction::Forward ? 0 : back.positions.size() - 1;
    const std::size_t nf = o.direction == Direction::Backward ? 0 : fwd.positions.size() - 1;
    if (control && !control->try_charge((nb + 1 + nf) * sizeof(StreamlinePoint))) {
        *status = StageStatus::OverBudget;
        return {};
    }
    line.points.resize(nb + 1 + nf);
    // Arc length runs from the backward end: the seed sits at the backward half's length.
    const double seed_arc = nb > 0 ? back.arc_lengths[nb] : 0.0;
    for (std::size_t i = 0; i < nb; ++i) {
        line.points[i].position = back.positions[nb - i];
        line.points[i].velocity = back.velocities[nb - i];
        line.points[i].arc_length = seed_arc - back.arc_lengths[nb - i];
    }
    const HalfLine& at_seed = o.direction == Direction::Backward ? back : fwd;
    line.points[nb].position = at_seed.positions[0];
    line.points[nb].velocity = at_seed.velocities[0];
    line.points[nb].arc_length = seed_arc;
    for (std::size_t i = 1; i <= nf; ++i) {
        line.points[nb + i].position = fwd.positions[i];
        line.points[nb + i].velocity = fwd.velocities[i];
        line.points[nb + i].arc_length = seed_arc + fwd.arc_lengths[i];
    }
    line.seed_index = nb;
    line.begin_reason = o.direction == Direction::Forward ? Termination::Seed : back.reason;
    line.end_reason = o.direction == Direction::Backward ? Termination::Seed : fwd.reason;
    line.steps_backward = back.steps;
    line.steps_forward = fwd.steps;
    line.rejected_steps = back.rejected + fwd.rejected;
    line.field_evals = back.evals + fwd.evals;

    const double s = line.points.back().arc_length;
    for (auto& pt : line.points) pt.l = s > 0 ? pt.arc_length / s : 0.0;
    if (o.compute_up) compute_up_vectors(field, line.points, line.seed_index);
    return line;
}

}  // namespace

Streamline trace_streamline(const FieldSampler& field, const Vec3& seed,
                            const IntegrationOptions& o) {
    StageStatus status;
    return trace_controlled(field, seed, o, nullptr, &status);
}

std::vector<Streamline> trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                                          const IntegrationOptions& options, int threads) {
    std::vector<Streamline> lines(seeds.size());
    parallel_for(seeds.size(), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i)
            lines[i] = trace_streamline(field, seeds[i], options);
    });
    return lines;
}

StageStatus trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                              const IntegrationOptions& options, int threads,
                              const StageControl& control, std::vector<Streamline>* lines) {
    lines->assign(seeds.size(), Streamline{});
    return trace_streamlines(
        field, seeds, options, threads, control,
        [lines](std::size_t i, Streamline&& line) { (*lines)[i] = std::move(line); });
}

StageStatus trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                              const IntegrationOptions& options, int threads,
                              const StageControl& control,
                              const std::function<void(std::size_t i, Streamline&& line)>& take) {
    // The first stop wins; the other threads see it before their next line.
    std::atomic<int> stop{int(StageStatus::Done)};
    parallel_for(seeds.size(), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
            if (stop.load(std::memory_order_relaxed) != int(StageStatus::Done)) return;
            if (control.cancelled()) {
                stop = int(StageStatus::Cancelled);
                return;
            }
            StageStatus s;
            Streamline line = trace_controlled(field, seeds[i], options, &control, &s);
            if (s == StageStatus::Done) take(i, std::move(line));
            if (s != StageStatus::Done) {
                int done = int(StageStatus::Done);
                stop.compare_exchange_strong(done, int(s));
                return;
            }
        }
    });
    return StageStatus(stop.load());
}

}  // namespace tracevol
