#include "core/math/camera.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/util/error.h"

namespace tracevol {

Mat4 look_at(const Vec3& eye, const Vec3& target, const Vec3& up) {
    const Vec3 f = normalize(target - eye);
    const Vec3 s = normalize(cross(f, up));
    const Vec3 u = cross(s, f);
    Mat4 m{};
    m[0] = s.x, m[4] = s.y, m[8] = s.z;
    m[1] = u.x, m[5] = u.y, m[9] = u.z;
    m[2] = -f.x, m[6] = -f.y, m[10] = -f.z;
    m[12] = -dot(s, eye), m[13] = -dot(u, eye), m[14] = dot(f, eye);
    m[15] = 1;
    return m;
}

Mat4 perspective(double fov_y_deg, double aspect, double n, double f) {
    const double t = 1 / std::tan(fov_y_deg * M_PI / 360);
    Mat4 m{};
    m[0] = t / aspect;
    m[5] = t;
    m[10] = (f + n) / (n - f);
    m[11] = -1;
    m[14] = 2 * f * n / (n - f);
    return m;
}

Mat4 multiply(const Mat4& a, const Mat4& b) {
    Mat4 r{};
    for (int c = 0; c < 4; ++c)
        for (int row = 0; row < 4; ++row) {
            double s = 0;
            for (int k = 0; k < 4; ++k) s += a[k * 4 + row] * b[c * 4 + k];
            r[c * 4 + row] = s;
        }
    return r;
}

Mat4 inverse(const Mat4& m) {
    // Gauss-Jordan with partial pivoting on [m | I].
    double a[4][8];
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) {
            a[r][c] = m[c * 4 + r];
            a[r][c + 4] = r == c ? 1 : 0;
        }
    for (int c = 0; c < 4; ++c) {
        int p = c;
        for (int r = c + 1; r < 4; ++r)
            if (std::abs(a[r][c]) > std::abs(a[p][c])) p = r;
        if (!(std::abs(a[p][c]) > 1e-300)) {
            throw Error(ErrorKind::InvalidArgument, "camera", "the view matrix is singular");
        }
        if (p != c)
            for (int k = 0; k < 8; ++k) std::swap(a[p][k], a[c][k]);
        const double inv = 1 / a[c][c];
        for (int k = 0; k < 8; ++k) a[c][k] *= inv;
        for (int r = 0; r < 4; ++r) {
            if (r == c) continue;
            const double f = a[r][c];
            for (int k = 0; k < 8; ++k) a[r][k] -= f * a[c][k];
        }
    }
    Mat4 out{};
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) out[c * 4 + r] = a[r][c + 4];
    return out;
}

Vec3 transform_point(const Mat4& m, const Vec3& p) {
    double v[4];
    for (int r = 0; r < 4; ++r) v[r] = m[r] * p.x + m[4 + r] * p.y + m[8 + r] * p.z + m[12 + r];
    return Vec3{v[0], v[1], v[2]} / v[3];
}

Mat4 view_projection(const Camera& c, double aspect, const Box& box) {
    const Vec3 view = c.target - c.eye;
    if (!(length(view) > 0) || !is_finite(c.eye) || !is_finite(c.target)) {
        throw Error(ErrorKind::InvalidArgument, "camera", "the eye must differ from the target");
    }
    if (!(length(cross(normalize(view), normalize(c.up))) > 1e-9)) {
        throw Error(ErrorKind::InvalidArgument, "camera", "up must not be parallel to the view");
    }
    if (!(c.fov_deg > 0 && c.fov_deg < 180)) {
        throw Error(ErrorKind::InvalidArgument, "camera", "fov must be in (0, 180) degrees");
    }
    // Near and far from the box's bounding sphere, the near plane kept in front of the eye.
    const Vec3 centre = (box.lo + box.hi) * 0.5;
    const double radius = 0.5 * length(box.hi - box.lo);
    const double along = dot(centre - c.eye, normalize(view));
    const double far_plane = std::max(along + radius, 1e-3);
    const double near_plane = std::max(along - radius, far_plane * 1e-4);
    return multiply(perspective(c.fov_deg, aspect, near_plane, far_plane),
                    look_at(c.eye, c.target, c.up));
}

Camera orbit(const Camera& c, double angle_deg, const Vec3& axis) {
    // Rodrigues' rotation of eye - target (and of up) about the unit axis.
    const Vec3 k = normalize(axis);
    const double a = angle_deg * M_PI / 180, cs = std::cos(a), sn = std::sin(a);
    auto rotate = [&](const Vec3& v) {
        return v * cs + cross(k, v) * sn + k * (dot(k, v) * (1 - cs));
    };
    Camera out = c;
    out.eye = c.target + rotate(c.eye - c.target);
    out.up = rotate(c.up);
    return out;
}

namespace {

constexpr double kHuge = 1e300;

// The eye distance and the target's offset (along right, true up) that fit `points`, each
// grown to a sphere of `radius`, seen along `forward` with `up`, into half-angles whose tangents
// are tan_h, tan_v. A point at (x, y) across the view and z along it, from `centre`, lies inside
// the right side when (x - sx) cos θ - (z + D) sin θ <= -radius (tan θ = tan_h): each side gives
// D >= a - sx / tan_h for the largest a of that side, and the smallest D takes both sides'
// bounds equal: D = (A + B) / 2, sx = tan_h (A - B) / 2.
struct Fit {
    double distance;
    double shift_right, shift_up;
    double unshifted;  // the distance that fits with the target at `centre`
};

struct ViewCoordinates {
    std::vector<double> x, y, z;
};

// The shift s that centres coordinates x (across the view) at depths z + distance between the
// frame's sides: max (x - s) / (z + D) = -min (x - s) / (z + D) (the spheres' radius left
// out: it only widens both sides alike). Their sum falls as s grows, so bisection finds it.
double centring_shift(const std::vector<double>& x, const std::vector<double>& z, double distance) {
    auto unevenness = [&](double s) {
        double lo = kHuge, hi = -kHuge;
        for (std::size_t i = 0; i < x.size(); ++i) {
            const double q = (x[i] - s) / (z[i] + distance);
            lo = std::min(lo, q);
            hi = std::max(hi, q);
        }
        return lo + hi;
    };
    double a = *std::min_element(x.begin(), x.end()), b = *std::max_element(x.begin(), x.end());
    for (int k = 0; k < 100 && a < b; ++k) {
        const double m = 0.5 * (a + b);
        (unevenness(m) > 0 ? a : b) = m;
    }
    return 0.5 * (a + b);
}

Fit fit_points(const std::vector<Vec3>& points, double radius, const Vec3& centre,
               const Vec3& forward, const Vec3& up, double tan_h, double tan_v) {
    const Vec3 right = normalize(cross(forward, up));
    const Vec3 true_up = cross(right, forward);
    const double grow_h = radius * std::sqrt(1 + 1 / (tan_h * tan_h));  // radius / sin θ
    const double grow_v = radius * std::sqrt(1 + 1 / (tan_v * tan_v));
    ViewCoordinates c;
    double a_r = -kHuge, a_l = -kHuge, a_u = -kHuge, a_d = -kHuge;
    for (const Vec3& p : points) {
        const Vec3 q = p - centre;
        const double x = dot(q, right), y = dot(q, true_up), z = dot(q, forward);
        c.x.push_back(x);
        c.y.push_back(y);
        c.z.push_back(z);
        a_r = std::max(a_r, x / tan_h - z + grow_h);
        a_l = std::max(a_l, -x / tan_h - z + grow_h);
        a_u = std::max(a_u, y / tan_v - z + grow_v);
        a_d = std::max(a_d, -y / tan_v - z + grow_v);
    }
    const double d_h = 0.5 * (a_r + a_l), d_v = 0.5 * (a_u + a_d);
    Fit f{std::max(d_h, d_v), 0.5 * tan_h * (a_r - a_l), 0.5 * tan_v * (a_u - a_d),
          std::max({a_r, a_l, a_u, a_d})};
    // The axis with room to spare is centred again at the distance the other one needs (its
    // own shift centres it only at its own, smaller distance); it stays inside, as centring
    // makes the larger of its two extents as small as it can be.
    if (d_h < d_v) f.shift_right = centring_shift(c.x, c.z, f.distance);
    if (d_v < d_h) f.shift_up = centring_shift(c.y, c.z, f.distance);
    return f;
}

}  // namespace

Camera frame_points(const std::vector<Vec3>& points, double radius, const Framing& framing) {
    if (points.empty()) return Camera{};
    Box bounds{points[0], points[0]};
    for (const Vec3& p : points) {
        bounds.lo = min(bounds.lo, p);
        bounds.hi = max(bounds.hi, p);
    }
    const Vec3 size = bounds.size() + Vec3{2 * radius, 2 * radius, 2 * radius};
    const Vec3 centre = bounds.center();
    Vec3 back = normalize(Vec3{0, -1.6, 0.7});  // from the target towards the eye
    Vec3 up{0, 0, 1};
    // A sheet (a 2-D field's slab) is seen from straight above its plane, as ParaView shows a
    // 2-D dataset, rather than at a grazing angle.
    const double largest = std::max({size.x, size.y, size.z});
    for (int a = 0; a < 3; ++a) {
        if (!(size[a] * 16 <= largest)) continue;
        back = up = Vec3{0, 0, 0};
        back[a] = a == 1 ? -1 : 1;
        up[a == 2 ? 1 : 2] = 1;
        break;
    }
    const double tan_v = std::tan(framing.fov_deg * M_PI / 360) * (1 - framing.margin);
    const double tan_h = tan_v * framing.aspect;
    Camera c;
    c.fov_deg = framing.fov_deg;
    c.up = up;
    const bool orbits = framing.orbit_frames > 1 && framing.orbit_step_deg != 0;
    if (!orbits) {
        const Fit f = fit_points(points, radius, centre, -back, up, tan_h, tan_v);
        const Vec3 right = normalize(cross(-back, up));
        const Vec3 true_up = cross(right, -back);
        c.target = centre + right * f.shift_right + true_up * f.shift_up;
        c.eye = c.target + back * f.distance;
        return c;
    }
    // Every frame of the orbit, about the centre of the points' bounds: the farthest any of
    // them needs.
    c.target = centre;
    double distance = 0;
    for (int f = 0; f < framing.orbit_frames; ++f) {
        const Camera turned = orbit(Camera{centre + back, centre, up, framing.fov_deg},
                                    f * framing.orbit_step_deg, framing.orbit_axis);
        const Vec3 forward = normalize(turned.target - turned.eye);
        distance = std::max(
            distance,
            fit_points(points, radius, centre, forward, turned.up, tan_h, tan_v).unshifted);
    }
    c.eye = centre + back * distance;
    return c;
}

Camera default_camera(const Box& box, const Framing& framing) {
    std::vector<Vec3> corners;
    for (int i = 0; i < 8; ++i) {
        corners.push_back({i & 1 ? box.hi.x : box.lo.x, i & 2 ? box.hi.y : box.lo.y,
                           i & 4 ? box.hi.z : box.lo.z});
    }
    return frame_points(corners, 0, framing);
}

}  // namespace tracevol
