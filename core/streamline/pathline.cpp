#include "core/streamline/pathline.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/field/time_adapters.h"
#include "core/streamline/line_assembly.h"
#include "core/streamline/runge_kutta.h"
#include "core/streamline/up_vector.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

using rk::Eval;
using rk::StepResult;

// dx/dt = sign v(x, t) with its status; counts samples. A stage at fraction c of the step
// [t, t + sign h] samples the field at its own time, kept inside [lo, hi] (the half-line's
// span) against rounding.
class TimeRhs {
public:
    TimeRhs(const TimeSampler& field, double sign, double critical_speed, bool steady, double lo,
            double hi)
        : field_(field),
          sign_(sign),
          critical_(critical_speed),
          steady_(steady),
          lo_(lo),
          hi_(hi) {}

    // The step about to be taken: from time t, of size h.
    void at(double t, double h) {
        t_ = t;
        h_ = h;
    }
    double time(double c) const { return std::clamp(t_ + sign_ * c * h_, lo_, hi_); }

    Eval operator()(double c, const Vec3& p, Vec3* dir, Vec3* raw) {
        ++evals;
        Vec3 v;
        switch (field_.sample(p, time(c), &v)) {
            case TimeSampleStatus::Ok:
                break;
            case TimeSampleStatus::OutOfDomain:
                return Eval::OutOfDomain;
            case TimeSampleStatus::Invalid:
                return Eval::Invalid;
            case TimeSampleStatus::OutOfTime:
                return Eval::OutOfTime;
            case TimeSampleStatus::NotLoaded:
                // Past what the sampler holds (a series' two steps): the half ends there.
                // trace_pathline(s) refuse such a sampler before tracing.
                return Eval::OutOfTime;
        }
        if (!is_finite(v)) return Eval::Invalid;
        // Only a steady field's zero is a critical point: a time-varying field at rest (a flow
        // started from rest) may carry the particle on later.
        if (steady_ && !(length(v) > critical_)) return Eval::Critical;
        *dir = v * sign_;
        if (raw) *raw = v;
        return Eval::Ok;
    }

    std::int64_t evals = 0;

private:
    const TimeSampler& field_;
    double sign_, critical_;
    bool steady_;
    double lo_, hi_;
    double t_ = 0, h_ = 0;
};

}  // namespace

HalfLine integrate_pathline_half(const TimeSampler& field, const Vec3& seed, double sign,
                                 const PathlineOptions& po, const StageControl* control) {
    const IntegrationOptions& o = po.integration;
    HalfLine out;
    const Box box = field.bounds();
    const Vec3 cell = field.cell_size();
    const double unit = min_component(cell);
    const double max_speed = field.max_speed();
    const TimeRange range = field.time_range();
    const double t0 = po.release_time;
    const bool steady = field.as_steady() != nullptr;

    // Where this half ends in time, and why: the duration asked for, or the field's range.
    const double duration = std::max(0.0, po.duration);
    const double limit = t0 + sign * duration;
    const double bound = sign > 0 ? range.end : range.begin;
    const bool by_duration = sign > 0 ? limit < bound : limit > bound;
    const double t_stop = by_duration ? limit : bound;
    const Termination stop_reason = by_duration ? Termination::MaxTime : Termination::OutOfTime;

    auto finish = [&](Termination t, const TimeRhs* f) {
        out.reason = t;
        if (f) out.evals = f->evals;
        return out;
    };
    if (!range.contains(t0)) return finish(Termination::OutOfTime, nullptr);
    TimeRhs f(field, sign, o.critical_speed * max_speed, steady, std::min(t0, t_stop),
              std::max(t0, t_stop));

    // Steps are times: a length in cells over the fastest speed the field reaches.
    const double to_time = unit / std::max(max_speed, 1e-300);
    const bool adaptive = o.integrator != Integrator::Rk4;
    const bool dp = o.integrator == Integrator::DormandPrince54;
    const rk::StepSize steps(o, to_time);
    const double h_min = steps.min(), h_max = steps.max();
    double h = steps.first();
    const double atol = o.abs_tolerance * unit;
    const double max_len = o.max_length > 0 ? o.max_length : 10 * length(box.size());

    double t = t0;
    f.at(t, 0);
    Vec3 p = seed, k1, v1;
    const Eval first = f(0.0, p, &k1, &v1);
    if (first != Eval::Ok && first != Eval::Critical) return finish(rk::termination_of(first), &f);
    auto push = [&](const Vec3& q, const Vec3& v, double s, double time) {
        out.positions.push_back(q);
        out.velocities.push_back(v);
        out.arc_lengths.push_back(s);
        out.times.push_back(time);
    };
    if (first == Eval::Critical) {
        Vec3 v;
        push(p, field.sample(p, t, &v) == TimeSampleStatus::Ok ? v : Vec3{}, 0, t);
        return finish(Termination::CriticalPoint, &f);
    }
    push(p, v1, 0, t);

    // The loop test is a steady field's, as for streamlines: in a time-varying one a particle
    // may cross its own path, and the time range bounds the work.
    rk::VisitCounter visits(box, cell);
    visits.start(p);
    double len = 0;
    int next_check = 0;  // steps at the next look at `control`
    for (;;) {
        if (t == t_stop) return finish(stop_reason, &f);
        if (out.steps >= o.max_steps) return finish(Termination::MaxSteps, &f);
        if (control && out.steps >= next_check) {
            next_check = out.steps + kControlSteps;
            const std::uint64_t chunk = std::uint64_t(kControlSteps) * kPathHalfBytesPerPoint;
            if (control->cancelled())
                out.status = StageStatus::Cancelled;
            else if (!control->try_charge(chunk))
                out.status = StageStatus::OverBudget;
            if (out.status != StageStatus::Done) return finish(Termination::Seed, &f);
            out.charged += chunk;
        }
        const double remaining = max_len - len;
        if (remaining <= 0.5 * o.min_step * unit) return finish(Termination::MaxLength, &f);
        const double speed = length(k1);
        double h_try = std::min(h, h_max);
        if (speed > 0) h_try = std::min(h_try, std::max(remaining / speed, h_min));
        // The last step ends on t_stop exactly, however short.
        const double time_left = sign * (t_stop - t);
        const bool to_end = h_try >= time_left;
        if (to_end) h_try = time_left;
        f.at(t, h_try);
        const StepResult r = dp ? rk::dp54_step<true>(f, p, k1, h_try, atol, o.rel_tolerance)
                                : rk::rk4_step<true>(f, p, k1, h_try);
        const bool at_min = h_try <= h_min * (1 + 1e-9);

        if (r.status != Eval::Ok) {
            // A stage left the domain or the time range, hit an invalid region or a steady
            // zero: shrink toward it, then stop there.
            if (!at_min) {
                const double exit = r.status == Eval::OutOfDomain && speed > 0
                                        ? ray_exit_distance(box, p, k1 / speed) / speed
                                        : std::numeric_limits<double>::infinity();
                h = steps.after_failure(h_try, exit);
                ++out.rejected;
                continue;
            }
            if (r.status == Eval::OutOfDomain && speed > 0) {
                // Clip the last point onto the boundary along the current direction, at the
                // time the particle gets there.
                const Vec3 d = k1 / speed;
                const Vec3 q =
                    rk::clip_to_box(box, p, d, ray_exit_distance(box, p, d), h_try * speed);
                const double dist = distance(q, p);
                const double tq = f.time(std::min(1.0, dist / (speed * h_try)));
                Vec3 v;
                const bool ok = field.sample(q, tq, &v) == TimeSampleStatus::Ok;
                ++f.evals;
                if (dist > 0) {
                    push(q, ok ? v : out.velocities.back(), len + dist, tq);
                    ++out.steps;
                }
            }
            return finish(rk::termination_of(r.status), &f);
        }

        const double turn = dot(normalize(k1), normalize(r.k));
        // In a steady field a reversal across one step straddles a zero of the field; in a
        // time-varying one the flow may simply turn around.
        const bool folded = steady && turn < 0;
        if (dp && r.err > 1) {
            if (at_min) {
                return finish(folded ? Termination::CriticalPoint : Termination::StepUnderflow, &f);
            }
            h = steps.after_error(h_try, r.err);
            ++out.rejected;
            continue;
        }
        if (folded ||
            (o.integrator == Integrator::Rk4AngleAdaptive && turn < steps.cos_max_angle())) {
            if (adaptive && !at_min) {
                h = steps.halved(h_try);
                ++out.rejected;
                continue;
            }
            if (folded) return finish(Termination::CriticalPoint, &f);
        }

        const double t_new = to_end ? t_stop : t + sign * h_try;
        if (steady && visits.walk(p, r.p) > o.loop_visits) {
            // Keep the step that closed the loop: the line ends where it met itself.
            push(r.p, r.v, len + r.ds, t_new);
            ++out.steps;
            return finish(Termination::Loop, &f);
        }
        len += r.ds;
        p = r.p;
        k1 = r.k;
        t = t_new;
        push(p, r.v, len, t);
        ++out.steps;

        h = steps.after_accept(h, h_try, r.err, turn, to_end);
    }
}

namespace {

// Pathlines run to the ends of the field's time range: a sampler that holds only part of it
// (a series reads two steps at a time) would cut them short there.
void require_whole_range(const TimeSampler& field) {
    const TimeRange range = field.time_range(), loaded = field.loaded_range();
    if (loaded.begin <= range.begin && loaded.end >= range.end) return;
    throw Error(ErrorKind::InvalidArgument, "pathlines",
                "the field holds only part of its time range at a time (a series reads two "
                "steps at a time); pathlines need all of it");
}

Streamline trace_controlled(const TimeSampler& field, const Vec3& seed, const PathlineOptions& o,
                            const StageControl* control, StageStatus* status) {
    return assembly::trace_one(
        seed, o.integration.direction, control, status,
        [&](double sign, const StageControl* c) {
            return integrate_pathline_half(field, seed, sign, o, c);
        },
        [&](Streamline& line) {
            if (!o.integration.compute_up) return;
            // The twist is the flow's rotation at each point's own time.
            std::vector<double> rates(line.points.size());
            for (std::size_t i = 0; i < rates.size(); ++i) {
                const StreamlinePoint& p = line.points[i];
                rates[i] = twist_rate(FieldAtTime(field, line.times[i]), p.position, p.velocity);
            }
            compute_up_vectors(line.points, line.seed_index, rates);
        });
}

}  // namespace

Streamline trace_pathline(const TimeSampler& field, const Vec3& seed, const PathlineOptions& o) {
    require_whole_range(field);
    StageStatus status;
    return trace_controlled(field, seed, o, nullptr, &status);
}

std::vector<Streamline> trace_pathlines(const TimeSampler& field, const std::vector<Vec3>& seeds,
                                        const PathlineOptions& options, int threads) {
    require_whole_range(field);
    return assembly::trace_all(seeds, threads,
                               [&](const Vec3& seed, const StageControl* c, StageStatus* s) {
                                   return trace_controlled(field, seed, options, c, s);
                               });
}

StageStatus trace_pathlines(const TimeSampler& field, const std::vector<Vec3>& seeds,
                            const PathlineOptions& options, int threads,
                            const StageControl& control, std::vector<Streamline>* lines) {
    require_whole_range(field);
    return assembly::trace_all(seeds, threads, control, lines,
                               [&](const Vec3& seed, const StageControl* c, StageStatus* s) {
                                   return trace_controlled(field, seed, options, c, s);
                               });
}

}  // namespace tracevol
