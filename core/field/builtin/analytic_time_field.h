// Built-in time-varying analytic fields v(x, t) with closed-form pathlines, whose pathlines
// differ from their streamlines: a uniformly translating vortex and a rotating uniform flow.
// Pathlines trace them exactly (no grid); each is also a builtin field, builtin:NAME, the
// snapshot at its parameter t, so that info, streamlines, seeding and the volumes see it as
// any other. Depends on core/field (TimeSampler) and analytic_field.h.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "core/field/builtin/analytic_field.h"
#include "core/field/time_sampler.h"

namespace tracevol {

class AnalyticTimeField : public TimeSampler {
public:
    // The exact field at world position p and time t (any p, any t).
    virtual Vec3 evaluate(const Vec3& p, double t) const = 0;
    virtual std::string_view name() const = 0;
    // Position at time t of the particle that is at world position `seed` at time t0, solving
    // dx/dt = v(x, t) in closed form (anywhere, ignoring the box and the time range).
    virtual Vec3 path_map(const Vec3& seed, double t0, double t) const = 0;

    // TimeSampler: evaluate() inside bounds() and time_range(), in the local frame once
    // move_to_local_frame() ran (as VectorField's).
    TimeSampleStatus sample(const Vec3& p, double t, Vec3* v) const override;
    TimeRange time_range() const override { return range_; }
    Box bounds() const override;
    // The cell of the grid the builtin name asks for (set_resolution), by default its default
    // resolution: step limits in cells mean the same as on the snapshot's grid.
    Vec3 cell_size() const override;
    double max_speed() const override { return max_speed_; }

    // The box in world coordinates, whatever the frame.
    const Box& world_box() const { return box_; }
    void set_resolution(Dims dims);
    // Puts the box's corner at the origin (what sample() and bounds() see); returns the corner.
    Vec3 move_to_local_frame();

protected:
    AnalyticTimeField(Box box, TimeRange range);
    // Call at the end of a subclass constructor: the largest speed on a lattice over the box
    // and the time range, corners included (exact for fields linear in x and t).
    void init_max_speed();

private:
    Box box_;
    TimeRange range_;
    Dims dims_;
    Vec3 origin_{0, 0, 0};
    double max_speed_ = 0;
};

// True when builtin field `name` varies in time (make_analytic_time_field takes it).
bool is_time_dependent_builtin(std::string_view name);

// The time-varying field `name` with parameters, as make_analytic_field takes them (its t,
// the snapshot time, does not matter here). Throws Error(InvalidArgument) for a steady or
// unknown field.
std::unique_ptr<AnalyticTimeField> make_analytic_time_field(
    const std::string& name, const std::map<std::string, double>& params);

// The same from a parsed builtin name, with its resolution.
std::unique_ptr<AnalyticTimeField> make_analytic_time_field(const BuiltinSpec& spec);

}  // namespace tracevol
