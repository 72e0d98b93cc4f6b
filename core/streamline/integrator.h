// One-directional streamline integration: Dormand-Prince 5(4), fixed-step RK4 and the paper's
// angle-adaptive RK4, with the termination rules of IntegrationOptions. The tracer stitches
// two of these into a Streamline. Depends on core/field (FieldSampler), streamline.h and
// core/util/stage_control.h.
#pragma once

#include <cstdint>
#include <vector>

#include "core/field/field_sampler.h"
#include "core/streamline/streamline.h"
#include "core/util/stage_control.h"

namespace tracevol {

// The points of a line from its seed (index 0) in one direction.
struct HalfLine {
    std::vector<Vec3> positions;
    std::vector<Vec3> velocities;  // field vector at each position
    // Arc length from the seed to each position: the integration parameter in arc-length
    // mode (exact to the integrator's tolerance), the sum of chords in time mode.
    std::vector<double> arc_lengths;
    std::vector<double> times;  // pathlines: the time at each position; streamlines: empty
    Termination reason = Termination::Seed;
    int steps = 0;
    int rejected = 0;
    std::int64_t evals = 0;
    // Not Done when `control` stopped the line early (its points are then incomplete).
    StageStatus status = StageStatus::Done;
    std::uint64_t charged = 0;  // bytes charged to control's budget for the points; see below
};

// Bytes a HalfLine holds per point (position, velocity, arc length).
inline constexpr std::size_t kHalfLineBytesPerPoint = 2 * sizeof(Vec3) + sizeof(double);
// Steps between two looks at a StageControl: a line of max_steps 10^8 stops within
// milliseconds, and the look costs nothing next to the steps.
inline constexpr int kControlSteps = 1024;

// Integrates from `seed` along the field (sign = +1) or against it (sign = -1). A seed outside
// the domain or in an invalid region yields no points; a seed at a critical point yields one.
// With a control, every kControlSteps steps the line stops (status Cancelled) when the flag is
// set, and charges the budget ahead for the next kControlSteps points, stopping (OverBudget)
// when it refuses; `charged` says how much the caller has to release once the line is freed.
HalfLine integrate_half_line(const FieldSampler& field, const Vec3& seed, double sign,
                             const IntegrationOptions& options,
                             const StageControl* control = nullptr);

// Distance from p (inside `box`) along unit direction d to the box boundary.
double ray_exit_distance(const Box& box, const Vec3& p, const Vec3& d);

}  // namespace tracevol
