// Pathlines: the trajectories dx/dt = v(x, t) of particles released at one time into a
// time-varying field (a TimeSampler), with the integrators, step control and termination rules
// of streamlines, and two reasons of their own: out_of_time (the field's time range ended) and
// max_time (the duration asked for ran out). Time is the independent variable; Dormand-Prince
// controls the error in x, sampling the field at each stage's own time. The output is a
// Streamline with the time at each point, the arc length integrated along the path (so l and
// the up vector are as for streamlines; the twist uses the curl at each point's time).
// Depends on core/field/time_sampler.h, integrator.h, up_vector.h, core/util/stage_control.h.
#pragma once

#include <limits>
#include <vector>

#include "core/field/time_sampler.h"
#include "core/streamline/integrator.h"
#include "core/streamline/streamline.h"
#include "core/util/stage_control.h"

namespace tracevol {

struct PathlineOptions {
    // Integrator, tolerances, step limits, max_steps, max_length, loop_visits, critical_speed,
    // direction (backward: back in time from the release) and compute_up, as for streamlines.
    // Steps are in time: the limits in cells are divided by the field's maximum speed (over
    // its whole time range), so that no particle moves more than max_step cells in one step
    // and the slowest ones take no more steps than the fastest. `normalize` and `cell_steps`
    // do not apply.
    IntegrationOptions integration;
    double release_time = 0;  // when every seed is released
    // How long each direction runs, from release_time; infinity: to the end of the field's
    // time range (out_of_time there), as far as the other limits let it.
    double duration = std::numeric_limits<double>::infinity();
};

// Bytes a pathline half-line holds per point (a streamline's, and the time).
inline constexpr std::size_t kPathHalfBytesPerPoint = kHalfLineBytesPerPoint + sizeof(double);

// One direction from `seed` at release_time, forward in time (sign +1) or backward (-1). A
// seed outside the domain, in an invalid region or released outside the time range yields no
// points (reason out_of_domain, invalid_value or out_of_time). Control as for
// integrate_half_line.
HalfLine integrate_pathline_half(const TimeSampler& field, const Vec3& seed, double sign,
                                 const PathlineOptions& options,
                                 const StageControl* control = nullptr);

// The field must answer over its whole time range at once (loaded_range() covers
// time_range(), as every sampler but a series of more than two steps does): trace_pathline
// and trace_pathlines throw InvalidArgument before tracing otherwise. On such a sampler
// integrate_pathline_half ends a half out_of_time where what it holds ends.
Streamline trace_pathline(const TimeSampler& field, const Vec3& seed,
                          const PathlineOptions& options);

// One pathline per seed, in seed order, the same for any thread count (0: all hardware
// threads).
std::vector<Streamline> trace_pathlines(const TimeSampler& field, const std::vector<Vec3>& seeds,
                                        const PathlineOptions& options, int threads = 0);

// The same under `control`, as trace_streamlines' controlled form.
StageStatus trace_pathlines(const TimeSampler& field, const std::vector<Vec3>& seeds,
                            const PathlineOptions& options, int threads,
                            const StageControl& control, std::vector<Streamline>* lines);

}  // namespace tracevol
