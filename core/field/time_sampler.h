// TimeSampler: a vector field that varies in time, v(x, t), for pathlines (dx/dt = v(x, t))
// and per-step streamlines. Implemented by a series of grids held two steps at a time, linear
// in time between them (core/field/field_series.*), and by analytic fields with a closed-form
// time dependence. Times are in the series' own units; the domain and cell size are the same
// at every time (every step of a series shares one grid).
#pragma once

#include "core/field/field_sampler.h"
#include "core/math/vec3.h"

namespace tracevol {

struct TimeRange {
    double begin = 0.0;
    double end = 0.0;
    bool contains(double t) const { return t >= begin && t <= end; }
};

enum class TimeSampleStatus { Ok, OutOfDomain, Invalid, OutOfTime };

class TimeSampler {
public:
    virtual ~TimeSampler() = default;

    // Evaluate at world position p and time t. A t outside time_range() gives OutOfTime (a
    // pathline that leaves the time range ends with its own reason); otherwise as
    // FieldSampler::sample. `v` is written only for Ok.
    virtual TimeSampleStatus sample(const Vec3& p, double t, Vec3* v) const = 0;

    virtual TimeRange time_range() const = 0;
    virtual Box bounds() const = 0;
    virtual Vec3 cell_size() const = 0;
    // Largest speed over the domain and the whole time range (critical-point thresholds).
    virtual double max_speed() const = 0;

    // The field itself when v does not depend on t (a steady field seen through time), else
    // null. A pathline stops at a critical point only in a steady field: a time-varying one at
    // rest (a flow started from rest) may move again. Its curl also gives the up vector.
    virtual const FieldSampler* as_steady() const { return nullptr; }
};

}  // namespace tracevol
