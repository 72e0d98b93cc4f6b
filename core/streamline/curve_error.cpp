#include "core/streamline/curve_error.h"

#include <algorithm>
#include <cmath>
#include <limits>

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

CurveError pathline_error(const AnalyticTimeField& f, const Streamline& line) {
    CurveError e;
    if (line.points.empty() || line.times.size() != line.points.size()) return e;
    const double t0 = line.times[line.seed_index];
    double sum = 0;
    for (std::size_t i = 0; i < line.points.size(); ++i) {
        const double d =
            distance(f.path_map(line.seed, t0, line.times[i]), line.points[i].position);
        sum += d;
        e.max = std::max(e.max, d);
        ++e.points;
    }
    e.mean = sum / double(e.points);
    return e;
}

CurveError polyline_error(const Streamline& reference, const Streamline& line) {
    CurveError e;
    const auto& ref = reference.points;
    if (line.points.empty() || ref.size() < 2) return e;
    auto segment_distance = [&](std::size_t k, const Vec3& p) {
        const Vec3 a = ref[k].position, ab = ref[k + 1].position - a;
        const double len2 = dot(ab, ab);
        const double t = len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
        return distance(a + t * ab, p);
    };
    // Both lines run from their first point in the same direction, so the nearest reference
    // segment moves forward; search a window around the previous one.
    std::size_t k = 0;
    double sum = 0;
    for (const auto& pt : line.points) {
        const std::size_t lo = k > 64 ? k - 64 : 0;
        const std::size_t hi = std::min(ref.size() - 1, k + 4096);
        double best = std::numeric_limits<double>::infinity();
        for (std::size_t s = lo; s < hi; ++s) {
            const double d = segment_distance(s, pt.position);
            if (d < best) {
                best = d;
                k = s;
            }
        }
        sum += best;
        e.max = std::max(e.max, best);
        ++e.points;
    }
    e.mean = sum / double(e.points);
    return e;
}

}  // namespace tracevol
