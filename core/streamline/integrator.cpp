#include "core/streamline/integrator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace tracevol {

namespace {

enum class Eval { Ok, OutOfDomain, Invalid, Critical };

// The right-hand side dx/ds (or dx/dt) with its status; counts samples.
class Rhs {
public:
    Rhs(const FieldSampler& field, double sign, bool normalize, double critical_speed)
        : field_(field), sign_(sign), normalize_(normalize), critical_(critical_speed) {}

    Eval operator()(const Vec3& p, Vec3* dir, Vec3* raw) {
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

struct StepResult {
    Eval status = Eval::Ok;
    Vec3 p, k, v;    // new position, derivative there (FSAL) and field vector
    double err = 0;  // scaled error norm (Dormand-Prince only)
};

// Dormand-Prince 5(4) coefficients (Dormand & Prince 1980).
constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561,
                 a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                 a65 = -5103.0 / 18656;
constexpr double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784,
                 b6 = 11.0 / 84;
// b - b*, the embedded fourth-order solution's difference.
constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                 e6 = 22.0 / 525, e7 = -1.0 / 40;
static_assert(c2 > 0 && c3 > 0 && c4 > 0 && c5 > 0);

StepResult dp54_step(Rhs& f, const Vec3& p, const Vec3& k1, double h, double atol, double rtol) {
    StepResult r;
    Vec3 k2, k3, k4, k5, k6;
    if ((r.status = f(p + h * (a21 * k1), &k2, nullptr)) != Eval::Ok) return r;
    if ((r.status = f(p + h * (a31 * k1 + a32 * k2), &k3, nullptr)) != Eval::Ok) return r;
    if ((r.status = f(p + h * (a41 * k1 + a42 * k2 + a43 * k3), &k4, nullptr)) != Eval::Ok)
        return r;
    if ((r.status = f(p + h * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4), &k5, nullptr)) !=
        Eval::Ok)
        return r;
    if ((r.status = f(p + h * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5), &k6,
                      nullptr)) != Eval::Ok)
        return r;
    r.p = p + h * (b1 * k1 + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
    if ((r.status = f(r.p, &r.k, &r.v)) != Eval::Ok) return r;
    const Vec3 e = h * (e1 * k1 + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * r.k);
    double err = 0;
    for (int a = 0; a < 3; ++a) {
        const double scale = atol + rtol * std::max(std::abs(p[a]), std::abs(r.p[a]));
        err = std::max(err, std::abs(e[a]) / scale);
    }
    r.err = err;
    return r;
}

StepResult rk4_step(Rhs& f, const Vec3& p, const Vec3& k1, double h) {
    StepResult r;
    Vec3 k2, k3, k4;
    if ((r.status = f(p + (0.5 * h) * k1, &k2, nullptr)) != Eval::Ok) return r;
    if ((r.status = f(p + (0.5 * h) * k2, &k3, nullptr)) != Eval::Ok) return r;
    if ((r.status = f(p + h * k3, &k4, nullptr)) != Eval::Ok) return r;
    r.p = p + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4);
    r.status = f(r.p, &r.k, &r.v);
    return r;
}

Termination termination_of(Eval e) {
    switch (e) {
        case Eval::OutOfDomain:
            return Termination::OutOfDomain;
        case Eval::Invalid:
            return Termination::InvalidValue;
        case Eval::Critical:
            return Termination::CriticalPoint;
        case Eval::Ok:
            break;
    }
    return Termination::Seed;
}

// Counts how often a line enters each voxel of the field's cell grid (the paper's loop test).
// Every voxel a segment passes through counts (a 3D DDA walk), so the count does not depend
// on where the steps happen to land.
class VisitCounter {
public:
    VisitCounter(const Box& box, const Vec3& cell) : lo_(box.lo), cell_(cell) {}

    // Enters the voxel of the first point.
    void start(const Vec3& p) { count(voxel_of(p)); }

    // Walks the segment a -> b; returns the largest visit count among the voxels it entered.
    int walk(const Vec3& a, const Vec3& b) {
        std::array<std::int64_t, 3> v = voxel_of(a);
        const std::array<std::int64_t, 3> end = voxel_of(b);
        const Vec3 d = b - a;
        std::array<int, 3> step{};
        Vec3 t_max, t_delta;
        for (int i = 0; i < 3; ++i) {
            step[i] = d[i] > 0 ? 1 : (d[i] < 0 ? -1 : 0);
            if (step[i] == 0) {
                t_max[i] = t_delta[i] = std::numeric_limits<double>::infinity();
                continue;
            }
            const double u = (a[i] - lo_[i]) / cell_[i];
            const double boundary = step[i] > 0 ? std::floor(u) + 1 : std::floor(u);
            t_delta[i] = cell_[i] / std::abs(d[i]);
            t_max[i] = (boundary - u) * cell_[i] / d[i];
        }
        int worst = 0;
        // A segment spans a few voxels; the bound only guards against pathological input.
        for (int guard = 0; v != end && guard < 64; ++guard) {
            const int i =
                t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
            if (t_max[i] > 1) break;
            v[i] += step[i];
            t_max[i] += t_delta[i];
            worst = std::max(worst, count(v));
        }
        if (v != end) worst = std::max(worst, count(end));
        return worst;
    }

private:
    std::array<std::int64_t, 3> voxel_of(const Vec3& p) const {
        std::array<std::int64_t, 3> v;
        for (int i = 0; i < 3; ++i) {
            v[i] = static_cast<std::int64_t>(
                std::clamp(std::floor((p[i] - lo_[i]) / cell_[i]), -1.0, 2097150.0));
        }
        return v;
    }
    int count(const std::array<std::int64_t, 3>& v) {
        if (v == current_) return 0;
        current_ = v;
        const std::uint64_t key = std::uint64_t(v[0] + 1) | (std::uint64_t(v[1] + 1) << 21) |
                                  (std::uint64_t(v[2] + 1) << 42);
        return ++visits_[key];
    }

    Vec3 lo_, cell_;
    std::array<std::int64_t, 3> current_{-2, -2, -2};
    std::unordered_map<std::uint64_t, int> visits_;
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
    const double h_min = o.min_step * to_param;
    const double h_max = o.max_step * to_param;
    double h = (adaptive ? o.initial_step : o.fixed_step) * to_param;
    const double atol = o.abs_tolerance * unit;
    const double max_len = o.max_length > 0 ? o.max_length : 10 * length(box.size());
    const double cos_max_angle = std::cos(o.max_angle_deg * M_PI / 180);
    const double cos_min_angle = std::cos(o.min_angle_deg * M_PI / 180);

    Vec3 p = seed, k1, v1;
    const Eval first = f(p, &k1, &v1);
    auto finish = [&](Termination t) {
        out.reason = t;
        out.evals = f.evals;
        return out;
    };
    if (first == Eval::OutOfDomain || first == Eval::Invalid) return finish(termination_of(first));
    out.positions.push_back(p);
    out.arc_lengths.push_back(0.0);
    if (first == Eval::Critical) {
        Vec3 v;
        out.velocities.push_back(field.sample(p, &v) == SampleStatus::Ok ? v : Vec3{});
        return finish(Termination::CriticalPoint);
    }
    out.velocities.push_back(v1);

    VisitCounter visits(box, cell);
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
                           ? dp54_step(f, p, k1, h_try, atol, o.rel_tolerance * 1.0)
                           : rk4_step(f, p, k1, h_try);
        const bool at_min = h_try <= h_min * (1 + 1e-9);

        if (r.status != Eval::Ok) {
            // A stage left the domain, hit an invalid region or a zero: shrink toward it, then
            // stop there.
            if (!at_min) {
                double next = 0.5 * h_try;
                if (r.status == Eval::OutOfDomain) {
                    const Vec3 d = normalize(k1);
                    const double t_exit = ray_exit_distance(box, p, d) / speed_scale;
                    if (t_exit > h_min && t_exit < h_try) next = std::min(next, 0.99 * t_exit);
                }
                h = std::max(h_min, next);
                ++out.rejected;
                continue;
            }
            if (r.status == Eval::OutOfDomain) {
                // Clip the last point onto the boundary along the current direction.
                const Vec3 d = normalize(k1);
                const double t_exit = ray_exit_distance(box, p, d);
                Vec3 q = p + std::min(t_exit, h_try * speed_scale) * d;
                if (t_exit > h_try * speed_scale) {
                    // Curving out sideways: snap to the nearest face (within one minimum step).
                    int axis = 0;
                    double best = std::numeric_limits<double>::infinity();
                    bool high = false;
                    for (int a = 0; a < 3; ++a) {
                        if (q[a] - box.lo[a] < best) {
                            best = q[a] - box.lo[a];
                            axis = a;
                            high = false;
                        }
                        if (box.hi[a] - q[a] < best) {
                            best = box.hi[a] - q[a];
                            axis = a;
                            high = true;
                        }
                    }
                    q[axis] = high ? box.hi[axis] : box.lo[axis];
                }
                for (int a = 0; a < 3; ++a) q[a] = std::clamp(q[a], box.lo[a], box.hi[a]);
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
            return finish(termination_of(r.status));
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
            h = std::max(h_min, h_try * std::max(0.2, 0.9 * std::pow(r.err, -0.2)));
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
        if (folded || (o.integrator == Integrator::Rk4AngleAdaptive && turn < cos_max_angle)) {
            // A reversal across one step straddles a zero of the field; an angle-adaptive step
            // that turns too far is retried at half the size.
            if (adaptive && !at_min) {
                h = std::max(h_min, 0.5 * h_try);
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

        if (o.integrator == Integrator::DormandPrince54) {
            const double grow = r.err > 0 ? 0.9 * std::pow(r.err, -0.2) : 5.0;
            // A step cut short at a face says nothing against the step the controller wanted.
            if (!(to_face && grow >= 1)) h = std::clamp(h_try * std::min(5.0, grow), h_min, h_max);
        } else if (o.integrator == Integrator::Rk4AngleAdaptive) {
            h = turn > cos_min_angle ? std::min(2 * h_try, h_max) : h_try;
        } else {
            h = o.fixed_step * to_param;
        }
    }
}

}  // namespace tracevol
