// Geometric error of a traced streamline against the exact solution of an analytic field with
// a closed-form flow map: for each point, the distance to the nearest point of the exact curve
// through the seed; and a pathline's against the exact position at each point's time. Used by
// the accuracy tests and `tracevol bench trace`.
#pragma once

#include "core/field/builtin/analytic_field.h"
#include "core/field/builtin/analytic_time_field.h"
#include "core/streamline/streamline.h"

namespace tracevol {

struct CurveError {
    double mean = 0, max = 0;  // world units
    std::size_t points = 0;
};

// Requires field.has_flow_map(). The exact curve is x(t) = flow_map(seed, t); each point's
// nearest parameter is found by Newton's method starting from its neighbour's.
CurveError flow_curve_error(const AnalyticField& field, const Streamline& line);

// Error of a pathline (in the field's world frame) against its closed form: for each point,
// the distance to where the particle at the seed at the seed's time is at the point's time.
// Stricter than the distance to the curve: an error along the path counts too.
CurveError pathline_error(const AnalyticTimeField& field, const Streamline& line);

// Error against a reference line (e.g. traced with a far tighter tolerance from the same
// seed): for each point, the distance to the reference polyline. The reference's own chord
// error sets the floor of what this can resolve.
CurveError polyline_error(const Streamline& reference, const Streamline& line);

}  // namespace tracevol
