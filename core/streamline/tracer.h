// Tracing whole streamlines: backward and forward half-lines stitched at the seed, with arc
// length, the normalised parameter l and the up vector per point. trace_streamlines() runs
// seeds in parallel and returns the same lines for any thread count. Depends on integrator.h
// and up_vector.h.
#pragma once

#include <vector>

#include "core/field/field_sampler.h"
#include "core/streamline/streamline.h"

namespace tracevol {

Streamline trace_streamline(const FieldSampler& field, const Vec3& seed,
                            const IntegrationOptions& options);

// One line per seed, in seed order (threads = 0: all hardware threads).
std::vector<Streamline> trace_streamlines(const FieldSampler& field, const std::vector<Vec3>& seeds,
                                          const IntegrationOptions& options, int threads = 0);

}  // namespace tracevol
