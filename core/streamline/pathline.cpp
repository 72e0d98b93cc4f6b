#include "core/streamline/pathline.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <optional>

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
// span within the interval being traced) against rounding.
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
                // The batch loads each interval before sampling it and keeps the stages' times
                // inside it: not reached, but a half would end here rather than guess.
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

namespace {

// What every half-line of a batch shares: the field, the options and what follows from them.
struct PathSetup {
    PathSetup(const TimeSampler& f, const PathlineOptions& o)
        : field(f),
          po(o),
          box(f.bounds()),
          cell(f.cell_size()),
          unit(min_component(cell)),
          max_speed(f.max_speed()),
          range(f.time_range()),
          steady(f.as_steady() != nullptr),
          // Steps are times: a length in cells over the fastest speed the field reaches.
          steps(o.integration, unit / std::max(max_speed, 1e-300)),
          adaptive(o.integration.integrator != Integrator::Rk4),
          dp(o.integration.integrator == Integrator::DormandPrince54),
          atol(o.integration.abs_tolerance * unit),
          max_len(o.integration.max_length > 0 ? o.integration.max_length
                                               : 10 * length(box.size())) {}

    // Where a half in direction `sign` ends in time, and why: the duration asked for, or the
    // field's range.
    void stop_of(double sign, double* t_stop, Termination* reason) const {
        const double duration = std::max(0.0, po.duration);
        const double limit = po.release_time + sign * duration;
        const double bound = sign > 0 ? range.end : range.begin;
        const bool by_duration = sign > 0 ? limit < bound : limit > bound;
        *t_stop = by_duration ? limit : bound;
        *reason = by_duration ? Termination::MaxTime : Termination::OutOfTime;
    }

    const TimeSampler& field;
    const PathlineOptions& po;
    Box box;
    Vec3 cell;
    double unit, max_speed;
    TimeRange range;
    bool steady;
    rk::StepSize steps;
    bool adaptive, dp;
    double atol, max_len;
};

// One direction of one pathline between the intervals of a batch: its points so far and the
// integrator's state where the last interval left it.
struct PathHalf {
    HalfLine out;
    std::vector<double> rates;  // twist rate at each point, taken while its time is held
    double sign = 1;
    double t_stop = 0;
    Termination stop_reason = Termination::OutOfTime;
    double lo = 0, hi = 0;  // the span of times it may sample
    Vec3 p, k1;             // position and derivative there
    double t = 0, h = 0, len = 0;
    std::optional<rk::VisitCounter> visits;
    int next_check = 0;  // steps at the next look at the control
    bool started = false, done = false;
};

// Prepares a half from `seed` at the release time; a release outside the range ends it there.
void start_half(const PathSetup& s, const Vec3& seed, double sign, PathHalf* half) {
    PathHalf& a = *half;
    a.sign = sign;
    s.stop_of(sign, &a.t_stop, &a.stop_reason);
    const double t0 = s.po.release_time;
    a.t = t0;
    a.p = seed;
    a.h = s.steps.first();
    a.lo = std::min(t0, a.t_stop);
    a.hi = std::max(t0, a.t_stop);
    if (!s.range.contains(t0)) {
        a.out.reason = Termination::OutOfTime;
        a.done = true;
    }
}

// Integrates `half` through the interval [iv_lo, iv_hi] (its stages' times kept inside it and
// inside the half's span), up to the interval's end in its direction or until it terminates.
// The field must hold the interval.
void advance_half(const PathSetup& s, double iv_lo, double iv_hi, const StageControl* control,
                  PathHalf* half) {
    PathHalf& a = *half;
    const IntegrationOptions& o = s.po.integration;
    const double sign = a.sign;
    TimeRhs f(s.field, sign, o.critical_speed * s.max_speed, s.steady, std::max(a.lo, iv_lo),
              std::min(a.hi, iv_hi));
    f.evals = a.out.evals;
    HalfLine& out = a.out;
    auto push = [&](const Vec3& q, const Vec3& v, double len, double time) {
        out.positions.push_back(q);
        out.velocities.push_back(v);
        out.arc_lengths.push_back(len);
        out.times.push_back(time);
    };
    // Bytes a point holds here: the half-line's, and its twist rate.
    const std::uint64_t point_bytes = kPathHalfBytesPerPoint + (o.compute_up ? sizeof(double) : 0);
    // On leaving the interval: the twist at the points it added, while their times are held.
    auto leave = [&] {
        out.evals = f.evals;
        if (o.compute_up) {
            for (std::size_t i = a.rates.size(); i < out.positions.size(); ++i) {
                a.rates.push_back(twist_rate(FieldAtTime(s.field, out.times[i]), out.positions[i],
                                             out.velocities[i]));
            }
        }
        // Between intervals a half holds only its points' charge, not the steps charged ahead:
        // every line of a batch waits there at once. The next interval charges ahead anew.
        const std::uint64_t held = std::uint64_t(out.positions.size()) * point_bytes;
        if (control && out.charged > held) {
            control->release(out.charged - held);
            out.charged = held;
        }
        a.next_check = out.steps;
    };
    auto finish = [&](Termination t) {
        out.reason = t;
        a.done = true;
        leave();
    };

    const double h_min = s.steps.min(), h_max = s.steps.max();
    Vec3& p = a.p;
    Vec3& k1 = a.k1;
    double& t = a.t;
    double& h = a.h;
    double& len = a.len;
    if (!a.started) {
        a.started = true;
        f.at(t, 0);
        Vec3 v1;
        const Eval first = f(0.0, p, &k1, &v1);
        if (first != Eval::Ok && first != Eval::Critical) return finish(rk::termination_of(first));
        if (first == Eval::Critical) {
            Vec3 v;
            push(p, s.field.sample(p, t, &v) == TimeSampleStatus::Ok ? v : Vec3{}, 0, t);
            return finish(Termination::CriticalPoint);
        }
        push(p, v1, 0, t);
        // The loop test is a steady field's, as for streamlines: in a time-varying one a
        // particle may cross its own path, and the time range bounds the work.
        if (s.steady) {
            a.visits.emplace(s.box, s.cell);
            a.visits->start(p);
        }
    }
    // Where this interval ends for the half: its own end, or the interval's in its direction.
    const double target = sign > 0 ? std::min(a.t_stop, iv_hi) : std::max(a.t_stop, iv_lo);
    for (;;) {
        if (t == a.t_stop) return finish(a.stop_reason);
        if (t == target) return leave();  // on to the next interval
        if (out.steps >= o.max_steps) return finish(Termination::MaxSteps);
        if (control && out.steps >= a.next_check) {
            a.next_check = out.steps + kControlSteps;
            const std::uint64_t chunk = std::uint64_t(kControlSteps) * point_bytes;
            if (control->cancelled())
                out.status = StageStatus::Cancelled;
            else if (!control->try_charge(chunk))
                out.status = StageStatus::OverBudget;
            if (out.status != StageStatus::Done) return finish(Termination::Seed);
            out.charged += chunk;
        }
        const double remaining = s.max_len - len;
        if (remaining <= 0.5 * o.min_step * s.unit) return finish(Termination::MaxLength);
        const double speed = length(k1);
        double h_try = std::min(h, h_max);
        if (speed > 0) h_try = std::min(h_try, std::max(remaining / speed, h_min));
        // The last step of the interval ends on its end exactly, however short.
        const double time_left = sign * (target - t);
        const bool to_end = h_try >= time_left;
        if (to_end) h_try = time_left;
        f.at(t, h_try);
        const StepResult r = s.dp ? rk::dp54_step<true>(f, p, k1, h_try, s.atol, o.rel_tolerance)
                                  : rk::rk4_step<true>(f, p, k1, h_try);
        const bool at_min = h_try <= h_min * (1 + 1e-9);

        if (r.status != Eval::Ok) {
            // A stage left the domain or the time range, hit an invalid region or a steady
            // zero: shrink toward it, then stop there.
            if (!at_min) {
                const double exit = r.status == Eval::OutOfDomain && speed > 0
                                        ? ray_exit_distance(s.box, p, k1 / speed) / speed
                                        : std::numeric_limits<double>::infinity();
                h = s.steps.after_failure(h_try, exit);
                ++out.rejected;
                continue;
            }
            if (r.status == Eval::OutOfDomain && speed > 0) {
                // Clip the last point onto the boundary along the current direction, at the
                // time the particle gets there.
                const Vec3 d = k1 / speed;
                const Vec3 q =
                    rk::clip_to_box(s.box, p, d, ray_exit_distance(s.box, p, d), h_try * speed);
                const double dist = distance(q, p);
                const double tq = f.time(std::min(1.0, dist / (speed * h_try)));
                Vec3 v;
                const bool ok = s.field.sample(q, tq, &v) == TimeSampleStatus::Ok;
                ++f.evals;
                if (dist > 0) {
                    push(q, ok ? v : out.velocities.back(), len + dist, tq);
                    ++out.steps;
                }
            }
            return finish(rk::termination_of(r.status));
        }

        const double turn = dot(normalize(k1), normalize(r.k));
        // In a steady field a reversal across one step straddles a zero of the field; in a
        // time-varying one the flow may simply turn around.
        const bool folded = s.steady && turn < 0;
        if (s.dp && r.err > 1) {
            if (at_min)
                return finish(folded ? Termination::CriticalPoint : Termination::StepUnderflow);
            h = s.steps.after_error(h_try, r.err);
            ++out.rejected;
            continue;
        }
        if (folded ||
            (o.integrator == Integrator::Rk4AngleAdaptive && turn < s.steps.cos_max_angle())) {
            if (s.adaptive && !at_min) {
                h = s.steps.halved(h_try);
                ++out.rejected;
                continue;
            }
            if (folded) return finish(Termination::CriticalPoint);
        }

        const double t_new = to_end ? target : t + sign * h_try;
        if (s.steady && a.visits->walk(p, r.p) > o.loop_visits) {
            // Keep the step that closed the loop: the line ends where it met itself.
            push(r.p, r.v, len + r.ds, t_new);
            ++out.steps;
            return finish(Termination::Loop);
        }
        len += r.ds;
        p = r.p;
        k1 = r.k;
        t = t_new;
        push(p, r.v, len, t);
        ++out.steps;

        h = s.steps.after_accept(h, h_try, r.err, turn, to_end);
    }
}

// The intervals time_knots() cut the range into, as their bounds, ascending: [b_i, b_i+1].
std::vector<double> interval_bounds(const TimeSampler& field) {
    const TimeRange range = field.time_range();
    std::vector<double> b{range.begin};
    for (double k : field.time_knots())
        if (k > b.back() && k < range.end) b.push_back(k);
    b.push_back(range.end);
    return b;
}

// The interval a half starts in: forward, the one whose start is the last at or before the
// release (the last interval at the range's end); backward, the one whose end is the first at
// or after it (the first at the range's start).
std::size_t first_interval(const std::vector<double>& b, double t0, double sign) {
    const std::size_t n = b.size() - 1;
    if (sign > 0) {
        const auto it = std::upper_bound(b.begin(), b.end(), t0);
        const std::size_t i = it == b.begin() ? 0 : std::size_t(it - b.begin()) - 1;
        return std::min(i, n - 1);
    }
    const auto it = std::lower_bound(b.begin(), b.end(), t0);
    const std::size_t i = it == b.begin() ? 0 : std::size_t(it - b.begin()) - 1;
    return std::min(i, n - 1);
}

bool holds(const TimeSampler& field, double lo, double hi) {
    const TimeRange loaded = field.loaded_range();
    return loaded.begin <= lo && loaded.end >= hi;
}

// The times the halves of `direction` may sample, from the release to their stops.
TimeRange needed_span(const PathSetup& s, Direction direction) {
    const double t0 = s.po.release_time;
    TimeRange need{t0, t0};
    Termination why;
    if (direction != Direction::Forward) s.stop_of(-1, &need.begin, &why);
    if (direction != Direction::Backward) s.stop_of(+1, &need.end, &why);
    return need;
}

// One line from its halves (as assembly::trace_one does), the up vectors from the halves'
// twist rates. False when the control refuses the line's bytes.
bool assemble(const PathHalf& back, const PathHalf& fwd, Direction direction, bool compute_up,
              const StageControl* control, Streamline* line) {
    if (!assembly::stitch(back.out, fwd.out, direction, control, line)) return false;
    if (line->points.empty() || !compute_up) return true;
    const std::size_t nb = line->seed_index;
    const PathHalf& any = direction == Direction::Backward ? back : fwd;
    std::vector<double> rates(line->points.size());
    for (std::size_t i = 0; i < nb; ++i) rates[i] = back.rates[nb - i];
    rates[nb] = any.rates[0];
    for (std::size_t i = nb + 1; i < rates.size(); ++i) rates[i] = fwd.rates[i - nb];
    compute_up_vectors(line->points, line->seed_index, rates);
    return true;
}

// The batch: every line interval by interval (see pathline.h). `loader` is the field when the
// tracer may load it, else null (then the field must hold what the lines need).
StageStatus trace_batch(const TimeSampler& field, TimeSampler* loader,
                        const std::vector<Vec3>& seeds, const PathlineOptions& po, int threads,
                        const StageControl* control, const PathlineProgress& progress,
                        std::vector<Streamline>* lines) {
    const PathSetup s(field, po);
    const Direction direction = po.integration.direction;
    const double t0 = po.release_time;
    const bool released = s.range.contains(t0);
    if (!loader && released) {
        const TimeRange need = needed_span(s, direction);
        if (!holds(field, need.begin, need.end)) {
            throw Error(ErrorKind::InvalidArgument, "pathlines",
                        "the field does not hold the times the lines need (a series holds two "
                        "steps at a time): pass it to the tracer non-const, so that it can load "
                        "them");
        }
    }
    const std::size_t n = seeds.size();
    lines->assign(n, Streamline{});
    const bool wants[2] = {direction != Direction::Forward, direction != Direction::Backward};
    // halves[0][i]: line i backward, halves[1][i]: forward; a direction not traced has none.
    // What they hold between intervals is charged up front.
    const std::uint64_t state_bytes =
        std::uint64_t(n) * (int(wants[0]) + int(wants[1])) * sizeof(PathHalf);
    if (control && !control->try_charge(state_bytes)) return StageStatus::OverBudget;
    std::vector<PathHalf> halves[2];
    struct Release {  // what the halves still hold when the batch ends, however it ends
        const StageControl* control;
        std::vector<PathHalf> (&halves)[2];
        std::uint64_t state;
        ~Release() {
            if (!control) return;
            control->release(state);
            for (const auto& v : halves)
                for (const PathHalf& h : v) control->release(h.out.charged);
        }
    } release{control, halves, state_bytes};
    for (int d = 0; d < 2; ++d) {
        if (!wants[d]) continue;
        halves[d].resize(n);
        for (std::size_t i = 0; i < n; ++i)
            start_half(s, seeds[i], d == 0 ? -1.0 : 1.0, &halves[d][i]);
    }
    std::vector<char> assembled(n, 0);
    const PathHalf none;  // the half of a direction not traced

    std::atomic<int> stop{int(StageStatus::Done)};
    // Line i once none of its halves runs: stitched, its halves' points freed.
    auto finish_line = [&](std::size_t i) {
        const PathHalf& back = wants[0] ? halves[0][i] : none;
        const PathHalf& fwd = wants[1] ? halves[1][i] : none;
        if (assembled[i] || (wants[0] && !back.done) || (wants[1] && !fwd.done)) return;
        (*lines)[i].seed = seeds[i];
        if (!assemble(back, fwd, direction, po.integration.compute_up, control, &(*lines)[i])) {
            int done = int(StageStatus::Done);
            stop.compare_exchange_strong(done, int(StageStatus::OverBudget));
            return;
        }
        assembled[i] = 1;
        for (int d = 0; d < 2; ++d) {
            if (!wants[d]) continue;
            PathHalf& h = halves[d][i];
            if (control) control->release(h.out.charged);
            h = PathHalf{};
            h.done = true;
        }
    };
    auto stopped = [&] { return StageStatus(stop.load()) != StageStatus::Done; };

    const std::vector<double> b = interval_bounds(field);
    // The intervals each direction walks: up from the release to the forward stop (a stop on
    // a knot ends the interval below it), down to the backward one.
    std::size_t first[2] = {0, 0}, count[2] = {0, 0};
    for (int d = 0; d < 2 && released; ++d) {
        if (!wants[d]) continue;
        const double sign = d == 0 ? -1.0 : 1.0;
        double t_stop;
        Termination why;
        s.stop_of(sign, &t_stop, &why);
        first[d] = first_interval(b, t0, sign);
        const std::size_t last = first_interval(b, t_stop, -sign);
        count[d] = sign > 0 ? std::max(last, first[d]) - first[d] + 1
                            : first[d] - std::min(last, first[d]) + 1;
    }
    const std::size_t total = count[0] + count[1];
    std::size_t walked = 0;
    for (int d = 0; d < 2 && released; ++d) {
        for (std::size_t k = 0; k < count[d]; ++k) {
            const std::size_t iv = d == 0 ? first[d] - k : first[d] + k;
            const bool live = std::any_of(halves[d].begin(), halves[d].end(),
                                          [](const PathHalf& h) { return !h.done; });
            if (!live) break;  // no step beyond is read
            if (control && control->cancelled()) return StageStatus::Cancelled;
            const double lo = b[iv], hi = b[iv + 1];
            if (!holds(field, lo, hi)) {
                // Only a sampler that holds part of its range (a series) gets here; loading
                // the interval's middle reads its two steps.
                const TimeRange got = loader->load(0.5 * (lo + hi));
                if (!(got.begin <= lo && got.end >= hi)) {
                    throw Error(ErrorKind::Internal, "pathlines",
                                "the field did not load the interval it was asked for");
                }
            }
            parallel_for(n, threads, [&](std::size_t begin, std::size_t end) {
                for (std::size_t i = begin; i < end; ++i) {
                    if (stopped()) return;
                    PathHalf& h = halves[d][i];
                    if (h.done) continue;
                    advance_half(s, lo, hi, control, &h);
                    if (h.out.status != StageStatus::Done) {
                        int done = int(StageStatus::Done);
                        stop.compare_exchange_strong(done, int(h.out.status));
                        return;
                    }
                    if (h.done) finish_line(i);
                }
            });
            if (stopped()) return StageStatus(stop.load());
            ++walked;
            if (progress) progress(double(walked) / double(total));
        }
    }
    if (progress && walked < total) progress(1.0);
    // Lines never released, and any whose halves ended before a pass reached them.
    parallel_for(n, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
            if (stopped()) return;
            finish_line(i);
        }
    });
    return StageStatus(stop.load());
}

}  // namespace

Streamline trace_pathline(TimeSampler& field, const Vec3& seed, const PathlineOptions& o) {
    std::vector<Streamline> lines;
    trace_batch(field, &field, {seed}, o, 1, nullptr, {}, &lines);
    return std::move(lines[0]);
}

std::vector<Streamline> trace_pathlines(TimeSampler& field, const std::vector<Vec3>& seeds,
                                        const PathlineOptions& options, int threads) {
    std::vector<Streamline> lines;
    trace_batch(field, &field, seeds, options, threads, nullptr, {}, &lines);
    return lines;
}

StageStatus trace_pathlines(TimeSampler& field, const std::vector<Vec3>& seeds,
                            const PathlineOptions& options, int threads,
                            const StageControl& control, std::vector<Streamline>* lines,
                            const PathlineProgress& progress) {
    return trace_batch(field, &field, seeds, options, threads, &control, progress, lines);
}

Streamline trace_pathline(const TimeSampler& field, const Vec3& seed, const PathlineOptions& o) {
    std::vector<Streamline> lines;
    trace_batch(field, nullptr, {seed}, o, 1, nullptr, {}, &lines);
    return std::move(lines[0]);
}

std::vector<Streamline> trace_pathlines(const TimeSampler& field, const std::vector<Vec3>& seeds,
                                        const PathlineOptions& options, int threads) {
    std::vector<Streamline> lines;
    trace_batch(field, nullptr, seeds, options, threads, nullptr, {}, &lines);
    return lines;
}

StageStatus trace_pathlines(const TimeSampler& field, const std::vector<Vec3>& seeds,
                            const PathlineOptions& options, int threads,
                            const StageControl& control, std::vector<Streamline>* lines) {
    return trace_batch(field, nullptr, seeds, options, threads, &control, {}, lines);
}

namespace {

// The point a fraction w of the way from a to b (in time): every quantity linear, the up vector
// normalised (the earlier one where the blend cancels).
StreamlinePoint between(const StreamlinePoint& a, const StreamlinePoint& b, double w) {
    StreamlinePoint p;
    p.position = a.position + (b.position - a.position) * w;
    p.velocity = a.velocity + (b.velocity - a.velocity) * w;
    p.arc_length = a.arc_length + (b.arc_length - a.arc_length) * w;
    p.l = a.l + (b.l - a.l) * w;
    const Vec3 up = a.up * (1 - w) + b.up * w;
    const double n = length(up);
    p.up = n > 1e-12 ? up / n : a.up;
    return p;
}

}  // namespace

Streamline cut_pathline(const Streamline& line, double release_time, double t) {
    if (!line.is_pathline()) return line;
    Streamline out;
    out.seed = line.seed;
    out.rejected_steps = line.rejected_steps;
    out.field_evals = line.field_evals;
    const std::vector<double>& times = line.times;
    const std::size_t n = times.size(), s = line.seed_index;
    if (n == 0 || s >= n) return out;
    // The half on t's side of the release, if the line has one.
    const bool forward = t > release_time, backward = t < release_time;
    if ((forward && line.end_reason == Termination::Seed) ||
        (backward && line.begin_reason == Termination::Seed))
        return out;
    std::size_t first = s, last = s;  // the sampled points kept, [first, last]
    bool cut = false;                 // a point at t ends the kept points
    StreamlinePoint at_t;
    if (forward) {
        // The last point at or before t; past it the line runs on (or ended).
        last = std::size_t(std::upper_bound(times.begin() + s, times.end(), t) - times.begin()) - 1;
        if (last + 1 < n && times[last] < t) {
            cut = true;
            at_t = between(line.points[last], line.points[last + 1],
                           (t - times[last]) / (times[last + 1] - times[last]));
        }
        out.end_reason = last + 1 < n ? Termination::MaxTime : line.end_reason;
    } else if (backward) {
        first =
            std::size_t(std::lower_bound(times.begin(), times.begin() + s + 1, t) - times.begin());
        if (first > 0 && times[first] > t) {
            cut = true;
            at_t = between(line.points[first], line.points[first - 1],
                           (times[first] - t) / (times[first] - times[first - 1]));
        }
        out.begin_reason = first > 0 ? Termination::MaxTime : line.begin_reason;
    }
    out.points.reserve(last - first + 1 + cut);
    out.times.reserve(last - first + 1 + cut);
    if (cut && backward) {
        out.points.push_back(at_t);
        out.times.push_back(t);
    }
    out.points.insert(out.points.end(), line.points.begin() + std::ptrdiff_t(first),
                      line.points.begin() + std::ptrdiff_t(last) + 1);
    out.times.insert(out.times.end(), times.begin() + std::ptrdiff_t(first),
                     times.begin() + std::ptrdiff_t(last) + 1);
    if (cut && forward) {
        out.points.push_back(at_t);
        out.times.push_back(t);
    }
    out.seed_index = s - first + (cut && backward);
    out.steps_forward = int(out.points.size() - 1 - out.seed_index);
    out.steps_backward = int(out.seed_index);
    // Arc length from the kept part's first point, as for any line.
    const double base = out.points.front().arc_length;
    for (StreamlinePoint& p : out.points) p.arc_length -= base;
    return out;
}

}  // namespace tracevol
