#include "core/streamline/line_refine.h"

#include <algorithm>
#include <cmath>

namespace tracevol {

namespace {

constexpr int kMaxPointsPerStep = 32;

// The point at u in (0, 1) of the step from a to b (arc length ds), unit tangents ta and tb.
StreamlinePoint between(const StreamlinePoint& a, const StreamlinePoint& b, const Vec3& ta,
                        const Vec3& tb, double ds, double u) {
    const double u2 = u * u, u3 = u2 * u;
    // Cubic Hermite basis and its derivative.
    const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2,
                 h11 = u3 - u2;
    const double g00 = 6 * u2 - 6 * u, g10 = 3 * u2 - 4 * u + 1, g01 = -6 * u2 + 6 * u,
                 g11 = 3 * u2 - 2 * u;
    StreamlinePoint p;
    p.position = a.position * h00 + ta * (ds * h10) + b.position * h01 + tb * (ds * h11);
    Vec3 t = normalize(a.position * g00 + ta * (ds * g10) + b.position * g01 + tb * (ds * g11));
    if (t == Vec3{}) t = normalize(ta * (1 - u) + tb * u);
    p.velocity = t * (length(a.velocity) * (1 - u) + length(b.velocity) * u);
    const Vec3 up = a.up * (1 - u) + b.up * u;
    const Vec3 across = normalize(up - t * dot(up, t));
    p.up = across == Vec3{} ? a.up : across;
    p.arc_length = a.arc_length + u * ds;
    p.l = a.l + u * (b.l - a.l);
    return p;
}

}  // namespace

Streamline refine_for_drawing(const Streamline& line, double max_turn_deg) {
    const std::vector<StreamlinePoint>& in = line.points;
    Streamline out = line;
    if (in.size() < 2 || !(max_turn_deg > 0)) return out;
    out.points.clear();
    out.times.clear();
    const bool timed = line.times.size() == in.size();
    const double max_turn = max_turn_deg * M_PI / 180;
    out.points.push_back(in[0]);
    if (timed) out.times.push_back(line.times[0]);
    for (std::size_t i = 0; i + 1 < in.size(); ++i) {
        const StreamlinePoint& a = in[i];
        const StreamlinePoint& b = in[i + 1];
        if (i == line.seed_index) out.seed_index = out.points.size() - 1;
        const Vec3 ta = normalize(a.velocity), tb = normalize(b.velocity);
        const double ds = b.arc_length - a.arc_length;
        int pieces = 1;
        if (ta != Vec3{} && tb != Vec3{} && ds > 0 && std::isfinite(ds)) {
            const double turn = std::acos(std::clamp(dot(ta, tb), -1.0, 1.0));
            pieces = std::clamp(int(std::ceil(turn / max_turn)), 1, kMaxPointsPerStep);
        }
        for (int j = 1; j < pieces; ++j) {
            const double u = double(j) / pieces;
            out.points.push_back(between(a, b, ta, tb, ds, u));
            if (timed) out.times.push_back(line.times[i] + u * (line.times[i + 1] - line.times[i]));
        }
        out.points.push_back(b);
        if (timed) out.times.push_back(line.times[i + 1]);
    }
    if (line.seed_index + 1 >= in.size()) out.seed_index = out.points.size() - 1;
    return out;
}

std::vector<Streamline> refine_for_drawing(const std::vector<Streamline>& lines,
                                           double max_turn_deg) {
    std::vector<Streamline> out;
    out.reserve(lines.size());
    for (const Streamline& l : lines) out.push_back(refine_for_drawing(l, max_turn_deg));
    return out;
}

}  // namespace tracevol
