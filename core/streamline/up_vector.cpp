#include "core/streamline/up_vector.h"

#include <cmath>

namespace tracevol {

namespace {

// Unit tangent at point i: the field direction, or the chord direction where the field is zero.
Vec3 tangent_at(const std::vector<StreamlinePoint>& pts, std::size_t i) {
    Vec3 t = normalize(pts[i].velocity);
    if (dot(t, t) > 0) return t;
    const std::size_t a = i > 0 ? i - 1 : i;
    const std::size_t b = i + 1 < pts.size() ? i + 1 : i;
    t = normalize(pts[b].position - pts[a].position);
    return dot(t, t) > 0 ? t : Vec3{1, 0, 0};
}

// A unit vector perpendicular to t, from world z (or x when t is close to z).
Vec3 initial_up(const Vec3& t) {
    Vec3 ref{0, 0, 1};
    if (length(cross(t, ref)) < 0.1) ref = {1, 0, 0};
    return normalize(ref - t * dot(t, ref));
}

Vec3 rotate_about(const Vec3& r, const Vec3& axis, double angle) {
    const double c = std::cos(angle), s = std::sin(angle);
    return r * c + cross(axis, r) * s + axis * (dot(axis, r) * (1 - c));
}

// Double-reflection transport of frame vector r from (x0, t0) to (x1, t1).
Vec3 transport(const Vec3& x0, const Vec3& t0, const Vec3& r, const Vec3& x1, const Vec3& t1) {
    const Vec3 v1 = x1 - x0;
    const double c1 = dot(v1, v1);
    Vec3 r_l = r, t_l = t0;
    if (c1 > 0) {
        r_l = r - v1 * (2 / c1 * dot(v1, r));
        t_l = t0 - v1 * (2 / c1 * dot(v1, t0));
    }
    const Vec3 v2 = t1 - t_l;
    const double c2 = dot(v2, v2);
    return c2 > 0 ? r_l - v2 * (2 / c2 * dot(v2, r_l)) : r_l;
}

}  // namespace

double twist_rate(const FieldSampler& field, const Vec3& p, const Vec3& v) {
    const double v2 = dot(v, v);
    if (!(v2 > 0)) return 0;
    Vec3 c;
    if (field.curl(p, &c) != SampleStatus::Ok || !is_finite(c)) return 0;
    const double w = 0.5 * dot(c, v) / v2;
    return std::isfinite(w) ? w : 0;
}

void compute_up_vectors(const FieldSampler& field, std::vector<StreamlinePoint>& pts,
                        std::size_t seed_index, bool twist) {
    std::vector<double> rate(pts.size(), 0.0);
    if (twist)
        for (std::size_t i = 0; i < pts.size(); ++i)
            rate[i] = twist_rate(field, pts[i].position, pts[i].velocity);
    compute_up_vectors(pts, seed_index, rate);
}

void compute_up_vectors(std::vector<StreamlinePoint>& pts, std::size_t seed_index,
                        const std::vector<double>& rate) {
    const std::size_t n = pts.size();
    if (n == 0) return;
    std::vector<Vec3> tangent(n);
    for (std::size_t i = 0; i < n; ++i) tangent[i] = tangent_at(pts, i);
    pts[seed_index].up = initial_up(tangent[seed_index]);
    // step from i to j (j = i +/- 1); the turn angle's sign follows the direction of travel.
    auto step = [&](std::size_t i, std::size_t j, double sign) {
        Vec3 r = transport(pts[i].position, tangent[i], pts[i].up, pts[j].position, tangent[j]);
        const double ds = std::abs(pts[j].arc_length - pts[i].arc_length);
        const double dtheta = sign * 0.5 * (rate[i] + rate[j]) * ds;  // trapezoid rule
        if (dtheta != 0) r = rotate_about(r, tangent[j], dtheta);
        r = normalize(r - tangent[j] * dot(tangent[j], r));
        pts[j].up = dot(r, r) > 0 ? r : initial_up(tangent[j]);
    };
    for (std::size_t j = seed_index + 1; j < n; ++j) step(j - 1, j, +1);
    for (std::size_t j = seed_index; j-- > 0;) step(j + 1, j, -1);
}

}  // namespace tracevol
