// Adapters between steady and time-varying fields. SteadyTimeField shows a FieldSampler as a
// TimeSampler with the same v at every time (its pathlines are its streamlines, traced in
// time); FieldAtTime shows one instant of a TimeSampler as a FieldSampler (the curl behind a
// pathline's up vector, automatic seeding at the release time). Both hold a reference to the
// field they wrap. Depends on time_sampler.h.
#pragma once

#include <limits>

#include "core/field/field_sampler.h"
#include "core/field/time_sampler.h"

namespace tracevol {

inline constexpr TimeRange kAllTime{-std::numeric_limits<double>::infinity(),
                                    std::numeric_limits<double>::infinity()};

class SteadyTimeField final : public TimeSampler {
public:
    // `range`: the times it answers for (all of them by default, so that a pathline ends for
    // another reason: the domain, its length, its steps or its duration).
    explicit SteadyTimeField(const FieldSampler& field, TimeRange range = kAllTime)
        : field_(field), range_(range) {}

    TimeSampleStatus sample(const Vec3& p, double t, Vec3* v) const override;
    TimeRange time_range() const override { return range_; }
    Box bounds() const override { return field_.bounds(); }
    Vec3 cell_size() const override { return field_.cell_size(); }
    double max_speed() const override { return field_.max_speed(); }
    const FieldSampler* as_steady() const override { return &field_; }

private:
    const FieldSampler& field_;
    TimeRange range_;
};

class FieldAtTime final : public FieldSampler {
public:
    FieldAtTime(const TimeSampler& field, double t) : field_(field), t_(t) {}

    // A time outside the field's range, or outside what it holds now (NotLoaded: load() it
    // first), reads as outside its domain: nothing is there.
    SampleStatus sample(const Vec3& p, Vec3* v) const override;
    // A steady field's own curl (exact for the analytic ones); else central differences.
    SampleStatus curl(const Vec3& p, Vec3* c) const override;
    Box bounds() const override { return field_.bounds(); }
    Vec3 cell_size() const override { return field_.cell_size(); }
    // Over the whole time range: critical-point thresholds stay the same at every instant.
    double max_speed() const override { return field_.max_speed(); }
    double distance_to_cell_face(const Vec3& p, const Vec3& d) const override;

private:
    const TimeSampler& field_;
    double t_;
};

}  // namespace tracevol
