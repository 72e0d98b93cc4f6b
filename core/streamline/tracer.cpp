#include "core/streamline/tracer.h"

#include "core/streamline/integrator.h"
#include "core/streamline/line_assembly.h"
#include "core/streamline/up_vector.h"

namespace tracevol {

bool assembly::stitch(const HalfLine& back, const HalfLine& fwd, Direction direction,
                      const StageControl* control, Streamline* out) {
    Streamline& line = *out;
    // The seed's own status (outside, invalid) is the same for both halves.
    const HalfLine& any = direction == Direction::Backward ? back : fwd;
    if (any.positions.empty()) {
        line.begin_reason = line.end_reason = any.reason;
        line.field_evals = back.evals + fwd.evals;
        return true;
    }
    const std::size_t nb = direction == Direction::Forward ? 0 : back.positions.size() - 1;
    const std::size_t nf = direction == Direction::Backward ? 0 : fwd.positions.size() - 1;
    const bool timed = !any.times.empty();
    const std::size_t n = nb + 1 + nf;
    if (control &&
        !control->try_charge(n * (sizeof(StreamlinePoint) + (timed ? sizeof(double) : 0))))
        return false;
    line.points.resize(n);
    if (timed) line.times.resize(n);
    // Arc length runs from the backward end: the seed sits at the backward half's length.
    const double seed_arc = nb > 0 ? back.arc_lengths[nb] : 0.0;
    for (std::size_t i = 0; i < nb; ++i) {
        StreamlinePoint& p = line.points[i];
        p.position = back.positions[nb - i];
        p.velocity = back.velocities[nb - i];
        p.arc_length = seed_arc - back.arc_lengths[nb - i];
        if (timed) line.times[i] = back.times[nb - i];
    }
    line.points[nb].position = any.positions[0];
    line.points[nb].velocity = any.velocities[0];
    line.points[nb].arc_length = seed_arc;
    if (timed) line.times[nb] = any.times[0];
    for (std::size_t i = 1; i <= nf; ++i) {
        StreamlinePoint& p = line.points[nb + i];
        p.position = fwd.positions[i];
        p.velocity = fwd.velocities[i];
        p.arc_length = seed_arc + fwd.arc_lengths[i];
        if (timed) line.times[nb + i] = fwd.times[i];
    }
    line.seed_index = nb;
    line.begin_reason = direction == Direction::Forward ? Termination::Seed : back.reason;
    line.end_reason = direction == Direction::Backward ? Termination::Seed : fwd.reason;
    line.steps_backward = back.steps;
    line.steps_forward = fwd.steps;
    line.rejected_steps = back.rejected + fwd.rejected;
    line.field_evals = back.evals + fwd.evals;

    const double s = line.points.back().arc_length;
    for (auto& pt : line.points) pt.l = s > 0 ? pt.arc_length / s : 0.0;
    return true;
}

namespace {

// trace_streamline under an optional control (see assembly::trace_one).
Streamline trace_controlled(const FieldSampler& field, const Vec3& seed,
                            const IntegrationOptions& o, const StageControl* control,
                            StageStatus* status) {
    return assembly::trace_one(
        seed, o.direction, control, status,
        [&](double sign, const StageControl* c) {
            return integrate_half_line(field, seed, sign, o, c);
        },
        [&](Streamline& line) {
            if (o.compute_up) compute_up_vectors(field, line.points, line.seed_index);
        });
}

}  // namespace

Streamline trace_streamline(const FieldSampler& field, const Vec3& seed,
                            const IntegrationOptions& o) {
    StageStatus status;
    return trace_controlled(field, seed, o, nullptr, &status);
}

namespace {

// One line per call, as line_assembly's batches take it.
auto line_tracer(const FieldSampler& field, const IntegrationOptions& options) {
    return [&field, &options](const Vec3& seed, const StageControl* c, StageStatus* s) {
        return trace_controlled(field, seed, options, c, s);
    };
}

}  // namespace

std::vector<Streamline> trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                                          const IntegrationOptions& options, int threads) {
    return assembly::trace_all(seeds, threads, line_tracer(field, options));
}

StageStatus trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                              const IntegrationOptions& options, int threads,
                              const StageControl& control, std::vector<Streamline>* lines) {
    return assembly::trace_all(seeds, threads, control, lines, line_tracer(field, options));
}

StageStatus trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                              const IntegrationOptions& options, int threads,
                              const StageControl& control,
                              const std::function<void(std::size_t i, Streamline&& line)>& take) {
    return assembly::trace_each(seeds, threads, control, line_tracer(field, options), take);
}

}  // namespace tracevol
