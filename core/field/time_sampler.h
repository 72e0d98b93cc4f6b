// TimeSampler: a vector field that varies in time, v(x, t), for pathlines (dx/dt = v(x, t))
// and per-step streamlines. Implemented by a series of grids held two steps at a time, linear
// in time between them (core/field/field_series.*), and by analytic fields with a closed-form
// time dependence. Times are in the series' own units; the domain and cell size are the same
// at every time (every step of a series shares one grid).
#pragma once

#include <vector>

#include "core/field/field_sampler.h"
#include "core/math/vec3.h"

namespace tracevol {

struct TimeRange {
    double begin = 0.0;
    double end = 0.0;
    bool contains(double t) const { return t >= begin && t <= end; }
};

// NotLoaded: t is inside time_range() but outside loaded_range() (a series holds two steps at
// a time): load() the interval first. Never returned by a sampler that holds all of its times.
enum class TimeSampleStatus { Ok, OutOfDomain, Invalid, OutOfTime, NotLoaded };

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

    // The times where v may have a kink in t, ascending: a series' step times (linear in time
    // between them). Empty for a field smooth in time (the default). An integrator ends its
    // steps on them rather than stepping across one.
    virtual std::vector<double> time_knots() const { return {}; }

    // The times sample() answers now without reading anything: all of time_range() by default;
    // a series holds the two steps around one interval, [t_k, t_k+1].
    virtual TimeRange loaded_range() const { return time_range(); }

    // Makes sample() answer from t onwards (a series reads the two steps of the interval that
    // holds t, t_k <= t < t_k+1, or the last one at the end time, dropping the others) and
    // returns loaded_range(). Not safe against concurrent sample() calls: call it between the
    // parallel passes of a tracer, which traces every line to the end of the range it returns.
    // Throws what reading a step throws. The default loads nothing.
    virtual TimeRange load(double t) {
        (void)t;
        return loaded_range();
    }

    // The field itself when v does not depend on t (a steady field seen through time), else
    // null. A pathline stops at a critical point only in a steady field: a time-varying one at
    // rest (a flow started from rest) may move again. Its curl also gives the up vector.
    virtual const FieldSampler* as_steady() const { return nullptr; }
};

}  // namespace tracevol
