// Pathlines: the trajectories dx/dt = v(x, t) of particles released at one time into a
// time-varying field (a TimeSampler), with the integrators, step control and termination rules
// of streamlines, and two reasons of their own: out_of_time (the field's time range ended) and
// max_time (the duration asked for ran out). Time is the independent variable; Dormand-Prince
// controls the error in x, sampling the field at each stage's own time. The output is a
// Streamline with the time at each point, the arc length integrated along the path (so l and
// the up vector are as for streamlines; the twist uses the curl at each point's time).
// Depends on core/field/time_sampler.h, integrator.h, up_vector.h, core/util/stage_control.h.
#pragma once

#include <functional>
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

// How the tracer walks time: the field's time_knots() inside its range cut the range into
// intervals (a series' step intervals; the whole range for a field smooth in time). Every line
// of a batch is traced through one interval, in parallel, before the next: its steps end on
// the interval's end (never across a kink of a series' piecewise-linear time dependence), and
// its state (position, time, step size, arc length, twist rates, visits) carries over. Between
// intervals, on the calling thread and with no sampling in flight, the tracer load()s the next
// interval where the field does not hold it: a series then holds two steps at a time. Forward
// halves walk the intervals upwards from the release, backward ones downwards. The batch stops
// as soon as no line is left running: later steps are never read.
//
// A seed outside the domain, in an invalid region or released outside the time range yields a
// line without points (reason out_of_domain, invalid_value or out_of_time). Lines come back in
// seed order, the same for any thread count (0: all hardware threads). `progress(f)`, if
// given, is called on the calling thread after each interval with the fraction of the
// intervals done.
using PathlineProgress = std::function<void(double)>;

// These load the intervals they need into `field` (TimeSampler::load) and leave it holding
// the last one they traced. Errors reading a step propagate.
Streamline trace_pathline(TimeSampler& field, const Vec3& seed, const PathlineOptions& options);
std::vector<Streamline> trace_pathlines(TimeSampler& field, const std::vector<Vec3>& seeds,
                                        const PathlineOptions& options, int threads = 0);
// The same under `control`: cancellation is looked at between intervals and, within one,
// every kControlSteps steps of each line, as is the budget for the points; *lines is complete
// only when Done is returned.
StageStatus trace_pathlines(TimeSampler& field, const std::vector<Vec3>& seeds,
                            const PathlineOptions& options, int threads,
                            const StageControl& control, std::vector<Streamline>* lines,
                            const PathlineProgress& progress = {});

// A field that cannot be loaded from here: it must already hold every interval the lines may
// need (loaded_range() covering the release time to the end of each direction's duration or
// time range, as an analytic or steady field always does); else InvalidArgument before
// tracing, saying to pass it non-const.
Streamline trace_pathline(const TimeSampler& field, const Vec3& seed,
                          const PathlineOptions& options);
std::vector<Streamline> trace_pathlines(const TimeSampler& field, const std::vector<Vec3>& seeds,
                                        const PathlineOptions& options, int threads = 0);
StageStatus trace_pathlines(const TimeSampler& field, const std::vector<Vec3>& seeds,
                            const PathlineOptions& options, int threads,
                            const StageControl& control, std::vector<Streamline>* lines);

// A particle path as a time animation shows it at time t (ParaView's particle paths): the part
// of `line` (a pathline: times ascending along its points) swept between the release time and
// t, the points whose times lie in [min(release, t), max(release, t)], ended where the line
// runs past t by a point at t exactly, interpolated linearly in time between the two points
// around it: position, velocity, arc length and l (the line's own l, so the texture stays on
// the particle's path as the line grows), the up vector blended and normalised. The result is
// a prefix (forward) or suffix (backward) of the polyline the whole line draws. A line that
// ended before t keeps its end and its reason; an end cut at t has reason max_time (the frame's
// time is, for it, the end of the run). Before its release (t on the other side of the release
// from all of its points) the line has no points; at the release it is its seed alone. The
// counts are those of the steps kept (the interpolated point counts as one); evaluations and
// rejected steps stay the whole line's. A streamline (no times) comes back unchanged.
Streamline cut_pathline(const Streamline& line, double release_time, double t);

}  // namespace tracevol
