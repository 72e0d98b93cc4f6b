// Streamlines and the options that make them: integrator choice, tolerances and step limits
// (in cell units), termination limits, and the per-point data the later stages use (position,
// true field vector, arc length, normalised parameter l, up vector). Depends on core/math.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/math/vec3.h"

namespace tracevol {

enum class Integrator {
    DormandPrince54,   // embedded 5(4) pair with local error control
    Rk4,               // classic fourth order, fixed step
    Rk4AngleAdaptive,  // the paper's (OSUFlow) RK4: halve/double the step from the turning angle
};

enum class Direction { Forward, Backward, Both };

// Why one end of a line stopped.
enum class Termination : std::uint8_t {
    Seed = 0,           // that end was not integrated (forward- or backward-only tracing)
    OutOfDomain = 1,    // left the domain; the last point is clipped to the boundary
    CriticalPoint = 2,  // speed fell below the critical threshold (or the direction reversed
                        // within the minimum step: a zero or singularity of the field)
    Loop = 3,           // visited one voxel more often than the loop threshold
    MaxSteps = 4,
    MaxLength = 5,
    InvalidValue = 6,   // reached a NaN/Inf region; the last point is the last valid one
    StepUnderflow = 7,  // the error controller needed a step below the minimum
    // Pathlines only (core/streamline/pathline.h):
    OutOfTime = 8,  // reached the end of the field's time range (no data beyond it)
    MaxTime = 9,    // ran for the duration asked for, inside the field's time range
};
inline constexpr int kTerminationCount = 10;

std::string_view to_string(Integrator i);
std::string_view to_string(Direction d);
std::string_view to_string(Termination t);

struct IntegrationOptions {
    Integrator integrator = Integrator::DormandPrince54;
    Direction direction = Direction::Both;
    // Integrate dx/ds = v/|v| (arc length, the default) or dx/dt = v (time).
    bool normalize = true;

    // Dormand-Prince error control. Absolute tolerance in cell units (multiples of the
    // smallest cell edge); relative tolerance scales with |position|, off by default because
    // positions depend on where the grid's origin happens to be.
    double abs_tolerance = 1e-3;
    double rel_tolerance = 0;
    // Step limits and the first step, in cell units of arc length (in time mode divided by
    // the field's maximum speed to give time steps).
    double initial_step = 0.25;
    double min_step = 1e-4;
    double max_step = 2.0;
    // Dormand-Prince on fields that are smooth only inside cells (trilinear grids): end each
    // step just past the next cell face, so no step straddles a jump of the field's
    // derivative, which caps every Runge-Kutta method at second order there. About an order of
    // magnitude more accurate for 1.4x to 3x the evaluations, and then nearly independent of
    // the tolerance (docs/accuracy.md); off by default.
    bool cell_steps = false;
    // Step of the fixed-step RK4, in cell units.
    double fixed_step = 0.25;
    // Angle-adaptive RK4: halve the step when the direction turns more than max_angle_deg in
    // one step, double it when it turns less than min_angle_deg.
    double max_angle_deg = 8;
    double min_angle_deg = 2;

    // Termination limits, per direction.
    int max_steps = 20000;
    // World units; 0 means ten times the domain diagonal.
    double max_length = 0;
    // Critical point: speed below this fraction of the field's maximum speed.
    double critical_speed = 1e-4;
    // Loop: a line entering the same field voxel more than this many times.
    int loop_visits = 8;

    // Compute the up vector (costs a curl evaluation, six samples, per point).
    bool compute_up = true;
};

struct StreamlinePoint {
    Vec3 position;
    Vec3 velocity;          // the field vector at the point (not normalised)
    Vec3 up;                // unit, perpendicular to the tangent; follows the flow's rotation
    double arc_length = 0;  // from the line's first point; see HalfLine::arc_lengths
    double l = 0;           // arc_length / total length, in [0, 1]
};

struct Streamline {
    Vec3 seed;
    std::size_t seed_index = 0;  // index of the seed in points
    std::vector<StreamlinePoint> points;
    Termination begin_reason = Termination::Seed;  // the backward end
    Termination end_reason = Termination::Seed;    // the forward end
    int steps_backward = 0, steps_forward = 0;     // accepted steps
    int rejected_steps = 0;
    std::int64_t field_evals = 0;  // samples taken by the integrator (not counting the up vector)
    // Pathlines (core/streamline/pathline.h): the time the particle is at points[i], one per
    // point; streamlines: empty (they pay nothing for it).
    std::vector<double> times;

    double length() const { return points.empty() ? 0.0 : points.back().arc_length; }
    bool is_pathline() const { return !times.empty(); }
};

// Adds `by` to every seed and point position: the pipeline and the `trace` and `seed` commands
// integrate relative to the field's box corner and move the lines back to world coordinates
// (and lines read from a file into the box's frame) with it (docs/accuracy.md).
void translate(std::vector<Streamline>* lines, Vec3 by);
void translate(std::vector<Vec3>* points, Vec3 by);

}  // namespace tracevol
