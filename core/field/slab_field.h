// A 2-D field (one sample along an axis) as a slab one cell thick: the volumes and the
// raycaster need a box with depth, so `render` draws a plane as ParaView shows a slice, a flat
// sheet seen from above. Depends on vector_field.h.
#pragma once

#include "core/field/vector_field.h"

namespace tracevol {

// The field with its flat axis (VectorField::flat_axis) given two equal layers, one cell (the
// smaller in-plane spacing, at most 1/20 of the plane) apart and centred on the plane; a 3-D field
// is returned as it is. The vectors keep their component along that axis (0 for a 2-component
// file), so lines stay in the plane they start in.
VectorField slab_of_flat_field(const VectorField& field);

}  // namespace tracevol
