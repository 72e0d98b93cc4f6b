// A look-at pinhole camera and the 4x4 matrices the raycaster needs (column-major, as GL
// expects), plus orbit paths for animations. Depends on core/math/vec3.h.
#pragma once

#include <array>
#include <vector>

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

// How default_camera frames a box.
struct Framing {
    double aspect = 4.0 / 3;  // of the image, width / height
    double fov_deg = 40;      // vertical
    // Of the half-frame left free on the tighter axis: 0.08 leaves 4% of the frame's width (or
    // height) on either side.
    double margin = 0.08;
    // Turns of the camera about `orbit_axis` through its target that must frame the box too
    // (an orbit animation: its frame f turns by f x orbit_step_deg); the target then stays at
    // the box's centre, so that the orbit turns about it.
    int orbit_frames = 1;
    double orbit_step_deg = 0;
    Vec3 orbit_axis{0, 0, 1};
};

// A default view of `box`, like ParaView's Reset Camera but fitted to the box's corners rather
// than its bounding sphere: from the front-low side (a sheet, one axis under 1/16 of the
// largest, from straight above its plane), +z up, at the distance where every corner lies inside
// the frame with `framing.margin` to spare, and the target moved across the view so that the
// margins on opposite sides are equal (without an orbit).
Camera default_camera(const Box& box, const Framing& framing = {});

// The same framing for `points`, each grown to a sphere of `radius` (a tube's half thickness):
// a trace view's default camera frames its lines' points. The default Camera for no points.
Camera frame_points(const std::vector<Vec3>& points, double radius, const Framing& framing = {});

}  // namespace tracevol
