// Tracing whole streamlines: backward and forward half-lines stitched at the seed, with arc
// length, the normalised parameter l and the up vector per point. trace_streamlines() runs
// seeds in parallel and returns the same lines for any thread count; with a StageControl a
// batch stops soon after a cancel and before its points pass the memory budget. Depends on
// integrator.h, up_vector.h and core/util/stage_control.h.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

#include "core/field/field_sampler.h"
#include "core/streamline/streamline.h"
#include "core/util/stage_control.h"

namespace tracevol {

Streamline trace_streamline(const FieldSampler& field, const Vec3& seed,
                            const IntegrationOptions& options);

// One line per seed, in seed order (threads = 0: all hardware threads).
std::vector<Streamline> trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                                          const IntegrationOptions& options, int threads = 0);

// Bytes a line's points (and a pathline's times) hold: what a controlled trace charges to the
// budget for it (and what whoever frees the line releases).
inline std::uint64_t line_bytes(const Streamline& line) {
    return std::uint64_t(line.points.size()) * sizeof(StreamlinePoint) +
           std::uint64_t(line.times.size()) * sizeof(double);
}

// The same into *lines, under `control`: every line looks at the flag before it starts and
// every kControlSteps steps, and charges the budget for its points (line_bytes each; the
// half-lines' scratch while it is traced). On Cancelled or OverBudget the batch stops within a
// few lines per thread and *lines is incomplete; what it holds stays charged.
StageStatus trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                              const IntegrationOptions& options, int threads,
                              const StageControl& control, std::vector<Streamline>* lines);

// The same, handing line i to take(i, line) on the thread that traced it as soon as it is done
// (calls for different i may run at once, in any order), so that a caller who keeps less of
// each line never holds the whole batch. Each line arrives charged; a stopped batch leaves
// some i untaken.
StageStatus trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                              const IntegrationOptions& options, int threads,
                              const StageControl& control,
                              const std::function<void(std::size_t i, Streamline&& line)>& take);

}  // namespace tracevol
