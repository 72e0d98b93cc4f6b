// Private to core/streamline: the Runge-Kutta steps (Dormand-Prince 5(4) with its error norm,
// classic RK4) and the loop test's voxel counter, shared by the streamline integrator
// (integrator.cpp, dx/ds = v/|v| or dx/dt = v) and the pathline integrator (pathline.cpp,
// dx/dt = v(x, t)). A right-hand side is called as f(c, p, &dir, &raw) with c the stage's
// fraction of the step (a steady field ignores it). Depends on core/math and streamline.h.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/math/vec3.h"
#include "core/streamline/streamline.h"

namespace tracevol::rk {

enum class Eval { Ok, OutOfDomain, Invalid, Critical, OutOfTime };

struct StepResult {
    Eval status = Eval::Ok;
    Vec3 p, k, v;    // new position, derivative there (FSAL) and field vector
    double err = 0;  // scaled error norm (Dormand-Prince only)
    double ds = 0;   // arc length of the step, integrated (only where asked for)
};

// Why a line ends when an evaluation fails.
inline Termination termination_of(Eval e) {
    switch (e) {
        case Eval::OutOfDomain:
            return Termination::OutOfDomain;
        case Eval::Invalid:
            return Termination::InvalidValue;
        case Eval::Critical:
            return Termination::CriticalPoint;
        case Eval::OutOfTime:
            return Termination::OutOfTime;
        case Eval::Ok:
            break;
    }
    return Termination::Seed;
}

// Dormand-Prince 5(4) coefficients (Dormand & Prince 1980).
inline constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
inline constexpr double a21 = 1.0 / 5;
inline constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
inline constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
inline constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561,
                        a54 = -212.0 / 729;
inline constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247,
                        a64 = 49.0 / 176, a65 = -5103.0 / 18656;
inline constexpr double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784,
                        b6 = 11.0 / 84;
// b - b*, the embedded fourth-order solution's difference.
inline constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920,
                        e5 = -17253.0 / 339200, e6 = 22.0 / 525, e7 = -1.0 / 40;
static_assert(c2 > 0 && c3 > 0 && c4 > 0 && c5 > 0);

// One step of size h from p (derivative k1 there). With kArc the step's arc length, the
// integral of |dx/dt|, comes out to the method's order in ds (a chord undercounts it by
// h^2 curvature^2 / 24).
template <bool kArc = false, class F>
StepResult dp54_step(F& f, const Vec3& p, const Vec3& k1, double h, double atol, double rtol) {
    StepResult r;
    Vec3 k2, k3, k4, k5, k6;
    if ((r.status = f(c2, p + h * (a21 * k1), &k2, nullptr)) != Eval::Ok) return r;
    if ((r.status = f(c3, p + h * (a31 * k1 + a32 * k2), &k3, nullptr)) != Eval::Ok) return r;
    if ((r.status = f(c4, p + h * (a41 * k1 + a42 * k2 + a43 * k3), &k4, nullptr)) != Eval::Ok)
        return r;
    if ((r.status = f(c5, p + h * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4), &k5, nullptr)) !=
        Eval::Ok)
        return r;
    if ((r.status = f(1.0, p + h * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5), &k6,
                      nullptr)) != Eval::Ok)
        return r;
    r.p = p + h * (b1 * k1 + b3 * k3 + b4 * k4 + b5 * k5 + b6 * k6);
    if ((r.status = f(1.0, r.p, &r.k, &r.v)) != Eval::Ok) return r;
    const Vec3 e = h * (e1 * k1 + e3 * k3 + e4 * k4 + e5 * k5 + e6 * k6 + e7 * r.k);
    double err = 0;
    for (int a = 0; a < 3; ++a) {
        const double scale = atol + rtol * std::max(std::abs(p[a]), std::abs(r.p[a]));
        err = std::max(err, std::abs(e[a]) / scale);
    }
    r.err = err;
    if constexpr (kArc) {
        r.ds = h * (b1 * length(k1) + b3 * length(k3) + b4 * length(k4) + b5 * length(k5) +
                    b6 * length(k6));
    }
    return r;
}

template <bool kArc = false, class F>
StepResult rk4_step(F& f, const Vec3& p, const Vec3& k1, double h) {
    StepResult r;
    Vec3 k2, k3, k4;
    if ((r.status = f(0.5, p + (0.5 * h) * k1, &k2, nullptr)) != Eval::Ok) return r;
    if ((r.status = f(0.5, p + (0.5 * h) * k2, &k3, nullptr)) != Eval::Ok) return r;
    if ((r.status = f(1.0, p + h * k3, &k4, nullptr)) != Eval::Ok) return r;
    r.p = p + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4);
    r.status = f(1.0, r.p, &r.k, &r.v);
    if constexpr (kArc) {
        r.ds = (h / 6) * (length(k1) + 2 * length(k2) + 2 * length(k3) + length(k4));
    }
    return r;
}

// The step limits and size rules both integrators follow, in the parameter's units (arc
// length or time): the options' cells times `to_param`.
class StepSize {
public:
    StepSize(const IntegrationOptions& o, double to_param)
        : integrator_(o.integrator),
          h_min_(o.min_step * to_param),
          h_max_(o.max_step * to_param),
          fixed_(o.fixed_step * to_param),
          first_((o.integrator != Integrator::Rk4 ? o.initial_step : o.fixed_step) * to_param),
          cos_min_angle_(std::cos(o.min_angle_deg * M_PI / 180)),
          cos_max_angle_(std::cos(o.max_angle_deg * M_PI / 180)) {}

    double min() const { return h_min_; }
    double max() const { return h_max_; }
    double first() const { return first_; }
    // Angle-adaptive RK4 retries a step whose turn's cosine is below this.
    double cos_max_angle() const { return cos_max_angle_; }

    // After an evaluation failed (the domain's end, an invalid value, a zero): half the step,
    // or just short of where the current direction leaves the box (`exit`, in parameter units;
    // infinity when that is not why).
    double after_failure(double h_try, double exit) const {
        double next = 0.5 * h_try;
        if (exit > h_min_ && exit < h_try) next = std::min(next, 0.99 * exit);
        return std::max(h_min_, next);
    }
    // After DP5(4) rejected a step with error norm err > 1.
    double after_error(double h_try, double err) const {
        return std::max(h_min_, h_try * std::max(0.2, 0.9 * std::pow(err, -0.2)));
    }
    // After a reversal, or an angle-adaptive step that turned too far.
    double halved(double h_try) const { return std::max(h_min_, 0.5 * h_try); }
    // After an accepted step of h_try (h: the step wanted before it): DP5(4) grows with its
    // error, at most 5x, but a step cut short (at a cell face, at the end of the time) says
    // nothing against the step wanted; angle-adaptive RK4 doubles below the smaller angle
    // (`turn`: the cosine of the step's turn); RK4 keeps its step.
    double after_accept(double h, double h_try, double err, double turn, bool cut_short) const {
        switch (integrator_) {
            case Integrator::DormandPrince54: {
                // Below kGrowsFivefold, 0.9 err^-0.2 exceeds 5.004: the cap of 5 applies, and the
                // power (a tenth of a smooth line's integration time) need not be taken.
                constexpr double kGrowsFivefold = 1.88e-4;
                const double grow = err > kGrowsFivefold ? 0.9 * std::pow(err, -0.2) : 5.0;
                if (cut_short && grow >= 1) return h;
                return std::clamp(h_try * std::min(5.0, grow), h_min_, h_max_);
            }
            case Integrator::Rk4AngleAdaptive:
                return turn > cos_min_angle_ ? std::min(2 * h_try, h_max_) : h_try;
            case Integrator::Rk4:
                break;
        }
        return fixed_;
    }

private:
    Integrator integrator_;
    double h_min_, h_max_, fixed_, first_, cos_min_angle_, cos_max_angle_;
};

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
        for (int guard = 0; !same(v, end) && guard < 64; ++guard) {
            const int i =
                t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
            if (t_max[i] > 1) break;
            v[i] += step[i];
            t_max[i] += t_delta[i];
            worst = std::max(worst, count(v));
        }
        if (!same(v, end)) worst = std::max(worst, count(end));
        return worst;
    }

private:
    // std::array's == compiles to a call of memcmp here.
    static bool same(const std::array<std::int64_t, 3>& a, const std::array<std::int64_t, 3>& b) {
        return a[0] == b[0] && a[1] == b[1] && a[2] == b[2];
    }
    std::array<std::int64_t, 3> voxel_of(const Vec3& p) const {
        std::array<std::int64_t, 3> v;
        for (int i = 0; i < 3; ++i) {
            v[i] = static_cast<std::int64_t>(
                std::clamp(std::floor((p[i] - lo_[i]) / cell_[i]), -1.0, 2097150.0));
        }
        return v;
    }
    int count(const std::array<std::int64_t, 3>& v) {
        if (same(v, current_)) return 0;
        current_ = v;
        const std::uint64_t key = std::uint64_t(v[0] + 1) | (std::uint64_t(v[1] + 1) << 21) |
                                  (std::uint64_t(v[2] + 1) << 42);
        return ++slot(key).count;
    }

    // The counts in an open-addressing table (linear probing, at most half full): a line
    // enters millions of voxels in a large grid, and a node-based map paid an allocation for
    // each of them (a fifth of the candidates' tracing time in the seeding loop).
    struct Entry {
        std::uint64_t key;  // kEmpty or a voxel's key (below 2^63)
        int count;
    };
    static constexpr std::uint64_t kEmpty = ~std::uint64_t(0);
    Entry& slot(std::uint64_t key) {
        if (2 * (used_ + 1) > table_.size()) grow();
        const std::size_t mask = table_.size() - 1;
        for (std::size_t i = hash(key) & mask;; i = (i + 1) & mask) {
            Entry& e = table_[i];
            if (e.key == key) return e;
            if (e.key == kEmpty) {
                ++used_;
                e = {key, 0};
                return e;
            }
        }
    }
    static std::size_t hash(std::uint64_t key) {
        return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> 24);
    }
    void grow() {
        std::vector<Entry> old(std::max<std::size_t>(256, 2 * table_.size()), Entry{kEmpty, 0});
        old.swap(table_);
        const std::size_t mask = table_.size() - 1;
        for (const Entry& e : old) {
            if (e.key == kEmpty) continue;
            std::size_t i = hash(e.key) & mask;
            while (table_[i].key != kEmpty) i = (i + 1) & mask;
            table_[i] = e;
        }
    }

    Vec3 lo_, cell_;
    std::array<std::int64_t, 3> current_{-2, -2, -2};
    std::vector<Entry> table_;  // a power of two entries (none until the first count)
    std::size_t used_ = 0;
};

// The last point of a line that leaves `box`: from p (inside) along unit d by at most `reach`
// (the step's length), onto the boundary; a line curving out sideways, which would not meet
// the boundary within the step along d, snaps to the nearest face (within one minimum step).
inline Vec3 clip_to_box(const Box& box, const Vec3& p, const Vec3& d, double exit, double reach) {
    Vec3 q = p + std::min(exit, reach) * d;
    if (exit > reach) {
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
    return q;
}

}  // namespace tracevol::rk
