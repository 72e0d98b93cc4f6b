// A look-at pinhole camera and the 4x4 matrices the raycaster needs (column-major, as GL
// expects), plus orbit paths for animations. Depends on core/math/vec3.h.
#pragma once

#include <array>

#include "core/math/vec3.h"

namespace tracevol {

using Mat4 = std::array<double, 16>;  // column-major: m[col * 4 + row]

struct Camera {
    Vec3 eye{0.5, -1.6, 1.1};
    Vec3 target{0.5, 0.5, 0.45};
    Vec3 up{0, 0, 1};
    double fov_deg = 40;  // vertical field of view
};

Mat4 look_at(const Vec3& eye, const Vec3& target, const Vec3& up);
Mat4 perspective(double fov_y_deg, double aspect, double near_plane, double far_plane);
Mat4 multiply(const Mat4& a, const Mat4& b);
// Throws Error(InvalidArgument) for a singular matrix.
Mat4 inverse(const Mat4& m);
// (x, y, z, 1) through m, divided by w.
Vec3 transform_point(const Mat4& m, const Vec3& p);

// The camera's view-projection matrix for an image of the given aspect (width / height), with
// near and far planes that enclose `box`. Throws Error(InvalidArgument) for a degenerate camera
// (eye at the target, up parallel to the view direction, fov outside (0, 180)).
Mat4 view_projection(const Camera& camera, double aspect, const Box& box);

// The camera moved by `angle_deg` about the axis through its target along `axis` (right-handed).
Camera orbit(const Camera& camera, double angle_deg, const Vec3& axis);

// A default view of `box`: from the front-low side, looking at its centre, +z up.
Camera default_camera(const Box& box);

}  // namespace tracevol
