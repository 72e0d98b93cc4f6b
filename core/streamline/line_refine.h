// Lines as they are drawn: the integrator's points with points added where a step turns, so
// that a trace volume (and the empty-space grid that bounds it) follows the curve between two
// points instead of its chord. The integrator takes steps of up to max_step cells, which in a
// tight spiral (the tornado's core) are 6-8 per loop: drawn straight, the loop is a polygon in a
// close or HD frame. Depends on core/streamline/streamline.h.
#pragma once

#include <vector>

#include "core/streamline/streamline.h"

namespace tracevol {

// Each step of `line` whose unit tangents (the points' velocities) turn by more than
// `max_turn_deg` is cut into ceil(turn / max_turn_deg) pieces (at most 32), each turning by
// about that much, at equal steps of the parameter of the cubic Hermite curve through its ends
// with the tangents scaled by the step's arc length (third-order accurate; every point and
// tangent of the integrator's is kept). The default, 10 degrees, keeps each piece within
// r (1 - cos 5°) = 0.004 r of its chord on a circle of radius r: 0.03 of a voxel for the
// tornado's tightest loops in a 256³ trace volume. Arc length,
// l and pathline times are interpolated along the step; the velocity takes the curve's tangent
// and the ends' interpolated speed; the up vector, the ends' interpolated one made
// perpendicular to it. A step with a zero or invalid tangent at an end is kept straight.
Streamline refine_for_drawing(const Streamline& line, double max_turn_deg = 10);
std::vector<Streamline> refine_for_drawing(const std::vector<Streamline>& lines,
                                           double max_turn_deg = 10);

}  // namespace tracevol
