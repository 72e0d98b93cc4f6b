#include "core/streamline/curve_error.h"

#include <algorithm>
#include <cmath>

namespace tracevol {

namespace {

// Nearest parameter of the exact curve to p, from guess t: Newton on g(t) = (x(t) - p) . x'(t),
// with g'(t) ~ |x'(t)|^2 (the curvature term is second order in the distance).
double nearest_parameter(const AnalyticField& f, const Vec3& seed, const Vec3& p, double t) {
    for (int it = 0; it < 20; ++it) {
        const Vec3 x = f.flow_map(seed, t);
        const Vec3 v = f.evaluate(x);
        const double v2 = dot(v, v);
        if (!(v2 > 0)) break;
        const double dt = -dot(x - p, v) / v2;
        t += dt;
        if (std::abs(dt) * std::sqrt(v2) < 1e-15 * (1 + length(p))) break;
    }
    return t;
}

}  // namespace

CurveError flow_curve_error(const AnalyticField& f, const Streamline& line) {
    CurveError e;
    const auto& pts = line.points;
    if (pts.empty()) return e;
    double sum = 0;
    auto visit = [&](std::size_t i, double t_guess) {
        const double t = nearest_parameter(f, line.seed, pts[i].position, t_guess);
        const double d = distance(f.flow_map(line.seed, t), pts[i].position);
        sum += d;
        e.max = std::max(e.max, d);
        ++e.points;
        return t;
    };
    // Walk outward from the seed both ways; each point's time guess advances by ds / speed.
    for (int dir : {+1, -1}) {
        double t = 0;
        std::size_t i = line.seed_index;
        for (;;) {
            const std::size_t j = dir > 0 ? i + 1 : i - 1;
            if ((dir > 0 && j >= pts.size()) || (dir < 0 && i == 0)) break;
            const double ds = distance(pts[i].position, pts[j].position);
            const double speed = length(f.evaluate(f.flow_map(line.seed, t)));
            const double guess = speed > 0 ? t + dir * ds / speed : t;
            t = visit(j, guess);
            i = j;
        }
    }
    ++e.points;  // the seed itself has zero error
    e.mean = sum / double(e.points);
    return e;
}

}  // namespace tracevol
