// A 2-D field (one sample along an axis) as a slab one cell thick: the volumes and the
// raycaster need a box with depth, so `render` draws a plane as ParaView shows a slice, a flat
// sheet seen from above; SlabTimeField shows a time-varying plane (a series of 2-D fields) as
// the same slab at every time. Depends on vector_field.h and time_sampler.h.
#pragma once

#include "core/field/time_sampler.h"
#include "core/field/vector_field.h"

namespace tracevol {

// The field with its flat axis (VectorField::flat_axis) given two equal layers, one cell (the
// smaller in-plane spacing, at most 1/20 of the plane) apart and centred on the plane; a 3-D field
// is returned as it is. The vectors keep their component along that axis (0 for a 2-component
// file), so lines stay in the plane they start in.
VectorField slab_of_flat_field(const VectorField& field);

// `plane`, a TimeSampler one sample thick along `axis`, as the slab slab_of_flat_field makes
// of each of its instants: `slab` is that slab's box and `cell` its cell size, in a frame that
// agrees with the plane's on the other two axes. A point inside the slab samples the plane
// beneath it (both layers are the plane's samples); the rest (time range, loading, knots) is
// the plane's. Holds a reference to the plane.
class SlabTimeField final : public TimeSampler {
public:
    SlabTimeField(TimeSampler& plane, int axis, const Box& slab, const Vec3& cell)
        : plane_(plane), axis_(axis), slab_(slab), cell_(cell) {}

    TimeSampleStatus sample(const Vec3& p, double t, Vec3* v) const override;
    TimeRange time_range() const override { return plane_.time_range(); }
    Box bounds() const override { return slab_; }
    Vec3 cell_size() const override { return cell_; }
    double max_speed() const override { return plane_.max_speed(); }
    std::vector<double> time_knots() const override { return plane_.time_knots(); }
    TimeRange loaded_range() const override { return plane_.loaded_range(); }
    TimeRange load(double t) override { return plane_.load(t); }

private:
    TimeSampler& plane_;
    int axis_;
    Box slab_;
    Vec3 cell_;
};

}  // namespace tracevol
