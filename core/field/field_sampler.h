// FieldSampler: what the integrators need from a vector field: point evaluation with a status,
// the domain box, a cell size (step limits are in cell units), the maximum speed (critical
// point threshold) and the curl (up-vector twist). Implemented by the regular grid
// (VectorField) and by the exact analytic fields.
#pragma once

#include "core/math/vec3.h"

namespace tracevol {

enum class SampleStatus { Ok, OutOfDomain, Invalid };

class FieldSampler {
public:
    virtual ~FieldSampler() = default;

    // Evaluate at world position p. Out of the domain box gives OutOfDomain; a NaN/Inf region
    // gives Invalid. `v` is written only for Ok.
    virtual SampleStatus sample(const Vec3& p, Vec3* v) const = 0;

    // Curl of the field at p. The default uses central differences of sample() with step
    // curl_step() per axis, one-sided where a neighbour falls outside the domain.
    virtual SampleStatus curl(const Vec3& p, Vec3* c) const;

    virtual Box bounds() const = 0;
    // The world size of one cell; integration step limits are multiples of its minimum.
    virtual Vec3 cell_size() const = 0;
    // Largest speed in the domain (over the grid samples, or a dense estimate for analytic
    // fields). Critical-point thresholds are relative to it, so they scale with the field.
    virtual double max_speed() const = 0;

    // Distance from p along the unit direction d to the next face of the interpolation cell
    // holding p, for fields that are smooth only inside cells (trilinear grids: the derivative
    // jumps across faces). Smooth fields have no such faces: +infinity, the default.
    virtual double distance_to_cell_face(const Vec3& p, const Vec3& d) const;

protected:
    // Finite-difference step for the default curl().
    virtual Vec3 curl_step() const { return cell_size(); }
};

}  // namespace tracevol
