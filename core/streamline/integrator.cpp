#include "core/streamline/integrator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/streamline/runge_kutta.h"

namespace tracevol {

namespace {

using rk::Eval;
using rk::StepResult;

// The right-hand side dx/ds (or dx/dt) with its status; counts samples. A steady field: the
// stage's fraction of the step does not matter.
class Rhs {
public:
    Rhs(const FieldSampler& field, double sign, bool normalize, double critical_speed)
        : field_(field), sign_(sign), normalize_(normalize), critical_(critical_speed) {}

    Eval operator()(double /*stage*/, const Vec3& p, Vec3* dir, Vec3* raw) {
        ++evals;
        Vec3 v;
        const SampleStatus s = field_.sample(p, &v);
        if (s == SampleStatus::OutOfDomain) return Eval::OutOfDomain;
        if (s == SampleStatus::Invalid || !is_finite(v)) return Eval::Invalid;
        const double speed = length(v);
        if (!(speed > critical_)) return Eval::Critical;
        *dir = normalize_ ? v * (sign_ / speed) : v * sign_;
        if (raw) *raw = v;
        return Eval::Ok;
    }

    std::int64_t evals = 0;

private:
    const FieldSampler& field_;
    double sign_;
    bool normalize_;
    double critical_;
};

}  // namespace

double ray_exit_distance(const Box& box, const Vec3& p, const Vec3& d) {
    double t = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
        if (d[a] > 0) t = std::min(t, (box.hi[a] - p[a]) / d[a]);
        if (d[a] < 0) t = std::min(t, (box.lo[a] - p[a]) / d[a]);
    }
    return std::max(0.0, t);
}

namespace {

// World distance from p along unit d to the next cell face of a field that is smooth only
// inside cells; near an edge or a corner, where that face is very close, to the one after.
double face_ahead(const FieldSampler& field, const Vec3& p, const Vec3& d, double unit) {
    double t = field.distance_to_cell_face(p, d);
    if (t < 0.1 * unit) t += field.distance_to_cell_face(p + (t + 1e-9 * unit) * d, d);
    return t;
}

}  // namespace

HalfLine integrate_half_line(const FieldSampler& field, const Vec3& seed, double sign,
                             const IntegrationOptions& o, const StageControl* control) {
    HalfLine out;
    const Box box = field.bounds();
    const Vec3 cell = field.cell_size();
    const double unit = min_component(cell);  // one "cell" of arc length
    const double max_speed = field.max_speed();
    Rhs f(field, sign, o.normalize, o.critical_speed * max_speed);

    // Step sizes are lengths in cell units; in time mode convert with the maximum speed.
    const double to_param = o.normalize ? unit : unit / std::max(max_speed, 1e-300);
    const bool adaptive = o.integrator != Integrator::Rk4;
    const rk::StepSize steps(o, to_param);
    const double h_min = steps.min(), h_max = steps.max();
    double h = steps.first();
    const double atol = o.abs_tolerance * unit;
    const double max_len = o.max_length > 0 ? o.max_length : 10 * length(box.size());

    Vec3 p = seed, k1, v1;
    const Eval first = f(0.0, p, &k1, &v1);
    auto finish = [&](Termination t) {
        out.reason = t;
        out.evals = f.evals;
        return out;
    };
    if (first == Eval::OutOfDomain || first == Eval::Invalid)
        return finish(rk::termination_of(first));
    out.positions.push_back(p);
    out.arc_lengths.push_back(0.0);
    if (first == Eval::Critical) {
        Vec3 v;
        out.velocities.push_back(field.sample(p, &v) == SampleStatus::Ok ? v : Vec3{});
        return finish(Termination::CriticalPoint);
    }
    out.velocities.push_back(v1);

    rk::VisitCounter visits(box, cell);
    double face_cap = std::numeric_limits<double>::infinity();  // see cell_steps
    int face_retries = 0;
    visits.start(p);
    double len = 0;
    int next_check = 0;  // steps at the next look at `control`
    for (;;) {
        if (out.steps >= o.max_steps) return finish(Termination::MaxSteps);
        if (control && out.steps >= next_check) {
            next_check = out.steps + kControlSteps;
            const std::uint64_t chunk = std::uint64_t(kControlSteps) * kHalfLineBytesPerPoint;
            if (control->cancelled())
                out.status = StageStatus::Cancelled;
            else if (!control->try_charge(chunk))
                out.status = StageStatus::OverBudget;
            if (out.status != StageStatus::Done) return finish(Termination::Seed);
            out.charged += chunk;
        }
        const double remaining = max_len - len;
        if (remaining <= 0.5 * o.min_step * unit) return finish(Termination::MaxLength);
        const double speed_scale = o.normalize ? 1.0 : length(k1);
        double h_try = std::min(h, h_max);
        h_try = std::min(h_try, std::max(remaining / speed_scale, h_min));
        // Cell-aligned steps: the first face ahead along the direction, or the cap left by a
        // step that crossed a face before its end.
        bool to_face = false;
        const bool cell_steps = o.cell_steps && o.integrator == Integrator::DormandPrince54;
        if (cell_steps) {
            const double t_face =
                (face_ahead(field, p, normalize(k1), unit) + 1e-6 * unit) / speed_scale;
            const double cap = std::min(t_face, face_cap);
            if (cap < h_try) {
                h_try = std::max(cap, h_min);
                to_face = true;
            }
        }
        StepResult r = adaptive && o.integrator == Integrator::DormandPrince54
                           ? rk::dp54_step(f, p, k1, h_try, atol, o.rel_tolerance * 1.0)
                           : rk::rk4_step(f, p, k1, h_try);
        const bool at_min = h_try <= h_min * (1 + 1e-9);

        if (r.status != Eval::Ok) {
            // A stage left the domain, hit an invalid region or a zero: shrink toward it, then
            // stop there.
            if (!at_min) {
                const double exit = r.status == Eval::OutOfDomain
                                        ? ray_exit_distance(box, p, normalize(k1)) / speed_scale
                                        : std::numeric_limits<double>::infinity();
                h = steps.after_failure(h_try, exit);
                ++out.rejected;
                continue;
            }
            if (r.status == Eval::OutOfDomain) {
                // Clip the last point onto the boundary along the current direction.
                const Vec3 d = normalize(k1);
                const Vec3 q =
                    rk::clip_to_box(box, p, d, ray_exit_distance(box, p, d), h_try * speed_scale);
                Vec3 v;
                const bool ok = field.sample(q, &v) == SampleStatus::Ok;
                ++f.evals;
                if (distance(q, p) > 0) {
                    out.positions.push_back(q);
                    out.arc_lengths.push_back(len + distance(q, p));
                    out.velocities.push_back(ok ? v : out.velocities.back());
                    ++out.steps;
                }
            }
            return finish(rk::termination_of(r.status));
        }

        const double turn = dot(normalize(k1), normalize(r.k));
        // In arc length a step of size h moves about h; much less means the line folded back
        // on itself inside the step, which happens only across a zero of the field.
        const bool folded = turn < 0 || (o.normalize && distance(p, r.p) < 0.5 * h_try);
        if (o.integrator == Integrator::DormandPrince54 && r.err > 1) {
            if (at_min) {
                // The direction reversing within the minimum step means a zero (or a
                // singularity) of the field lies inside it.
                return finish(turn < 0 ? Termination::CriticalPoint : Termination::StepUnderflow);
            }
            h = steps.after_error(h_try, r.err);
            ++out.rejected;
            continue;
        }
        if (cell_steps && !at_min && face_retries < 3) {
            // The line curved across a face before the step's end: retry up to where the chord
            // meets that face (overshooting it by a sliver is harmless: the error it brings
            // grows with the square of the overshoot).
            const Vec3 chord = r.p - p;
            const double len_chord = length(chord);
            const double cross = len_chord > 0 ? face_ahead(field, p, chord / len_chord, unit) : 0;
            if (len_chord - cross > 1e-3 * unit) {
                face_cap = h_try * (cross + 1e-6 * unit) / len_chord;
                ++face_retries;
                ++out.rejected;
                continue;
            }
        }
        if (folded ||
            (o.integrator == Integrator::Rk4AngleAdaptive && turn < steps.cos_max_angle())) {
            // A reversal across one step straddles a zero of the field; an angle-adaptive step
            // that turns too far is retried at half the size.
            if (adaptive && !at_min) {
                h = steps.halved(h_try);
                ++out.rejected;
                continue;
            }
            if (folded) return finish(Termination::CriticalPoint);
        }

        // In arc-length mode the parameter step is the arc length travelled; chords would
        // undercount it by about h^2 * curvature^2 / 24 per step.
        const double step_len = o.normalize ? h_try : distance(p, r.p);
        if (visits.walk(p, r.p) > o.loop_visits) {
            // Keep the step that closed the loop: the line ends where it met itself.
            out.positions.push_back(r.p);
            out.arc_lengths.push_back(len + step_len);
            out.velocities.push_back(r.v);
            ++out.steps;
            return finish(Termination::Loop);
        }
        len += step_len;
        face_cap = std::numeric_limits<double>::infinity();
        face_retries = 0;
        p = r.p;
        k1 = r.k;
        out.positions.push_back(p);
        out.arc_lengths.push_back(len);
        out.velocities.push_back(r.v);
        ++out.steps;

        h = steps.after_accept(h, h_try, r.err, turn, to_face);
    }
}

}  // namespace tracevol
