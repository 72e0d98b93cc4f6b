// One-directional streamline integration: Dormand-Prince 5(4), fixed-step RK4 and the paper's
// angle-adaptive RK4, with the termination rules of IntegrationOptions. The tracer stitches
// two of these into a Streamline. Depends on core/field (FieldSampler) and streamline.h.
#pragma once

#include <cstdint>
#include <vector>

#include "core/field/field_sampler.h"
#include "core/streamline/streamline.h"

namespace tracevol {

// The points of a line from its seed (index 0) in one direction.
struct HalfLine {
    std::vector<Vec3> positions;
    std::vector<Vec3> velocities;  // field vector at each position
    // Arc length from the seed to each position: the integration parameter in arc-length
    // mode (exact to the integrator's tolerance), the sum of chords in time mode.
    std::vector<double> arc_lengths;
    Termination reason = Termination::Seed;
    int steps = 0;
    int rejected = 0;
    std::int64_t evals = 0;
};

// Integrates from `seed` along the field (sign = +1) or against it (sign = -1). A seed outside
// the domain or in an invalid region yields no points; a seed at a critical point yields one.
HalfLine integrate_half_line(const FieldSampler& field, const Vec3& seed, double sign,
                             const IntegrationOptions& options);

// Distance from p (inside `box`) along unit direction d to the box boundary.
double ray_exit_distance(const Box& box, const Vec3& p, const Vec3& d);

}  // namespace tracevol
