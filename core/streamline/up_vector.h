// The up vector of a streamline: a rotation-minimising frame (double reflection, Wang et al.
// 2008) turned about the tangent by the flow's rotation, d(theta)/ds = 0.5 (curl v . v)/|v|^2
// (Ueng, Sikorski & Ma 1996), integrated with the trapezoid rule. Started at the seed from a
// fixed world reference and carried both ways, so the frame at the seed does not depend on how
// far the line runs. Depends on core/field and streamline.h.
#pragma once

#include <vector>

#include "core/field/field_sampler.h"
#include "core/streamline/streamline.h"

namespace tracevol {

// Twist rate 0.5 (curl v . v) / |v|^2 at p, radians per unit arc length (0 where undefined).
double twist_rate(const FieldSampler& field, const Vec3& p, const Vec3& v);

// Fills points[i].up for all points from their positions, velocities and arc lengths (the twist
// is integrated over arc_length). With twist = false
// the frame is the bare rotation-minimising frame (used by tests to isolate the twist).
void compute_up_vectors(const FieldSampler& field, std::vector<StreamlinePoint>& points,
                        std::size_t seed_index, bool twist = true);

// The same with the twist rate at each point given (pathlines: the curl at the point's time).
void compute_up_vectors(std::vector<StreamlinePoint>& points, std::size_t seed_index,
                        const std::vector<double>& rates);

}  // namespace tracevol
