#include "core/math/camera.h"

#include <algorithm>
#include <cmath>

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

Camera default_camera(const Box& box) {
    const Vec3 size = box.hi - box.lo;
    const Vec3 centre = (box.lo + box.hi) * 0.5;
    Camera c;
    c.target = centre;
    const double r = length(size);
    c.eye = centre + Vec3{0, -1.6, 0.7} * (r / std::sqrt(3.0) * 1.15);
    c.up = {0, 0, 1};
    // A sheet (a 2-D field's slab) is seen from straight above its plane, as ParaView shows a
    // 2-D dataset, rather than at a grazing angle.
    const double largest = std::max({size.x, size.y, size.z});
    for (int a = 0; a < 3; ++a) {
        if (!(size[a] * 16 <= largest)) continue;
        Vec3 normal{0, 0, 0}, up{0, 0, 0};
        normal[a] = a == 1 ? -1 : 1;
        up[a == 2 ? 1 : 2] = 1;
        c.eye = centre + normal * (r * 1.5);  // the sheet fits a 40 degree field of view
        c.up = up;
        break;
    }
    return c;
}

}  // namespace tracevol
