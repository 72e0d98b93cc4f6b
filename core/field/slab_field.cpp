#include "core/field/slab_field.h"

#include <algorithm>
#include <cstdio>
#include <string>

namespace tracevol {

VectorField slab_of_flat_field(const VectorField& field) {
    const int flat = field.flat_axis();
    if (flat < 0) return field;
    const int u = (flat + 1) % 3, v = (flat + 2) % 3;
    // One cell, or a twentieth of the plane if that is thinner, so that default_camera sees a
    // sheet and looks down on it whatever the grid's size.
    const Box b = field.bounds();
    const double largest = std::max(b.hi[u] - b.lo[u], b.hi[v] - b.lo[v]);
    double h = std::min(field.spacing()[u], field.spacing()[v]);
    if (largest > 0) h = std::min(h, largest / 20);
    Dims dims = field.dims();
    Vec3 origin = field.origin(), spacing = field.spacing();
    (flat == 0 ? dims.x : flat == 1 ? dims.y : dims.z) = 2;
    origin[flat] -= h / 2;
    spacing[flat] = h;
    // With the flat axis slowest (z), the layer is the whole array; otherwise rows interleave.
    const std::vector<float>& src = field.data();
    std::vector<float> data(2 * src.size());
    const Dims d = field.dims();
    for (int k = 0; k < dims.z; ++k)
        for (int j = 0; j < dims.y; ++j)
            for (int i = 0; i < dims.x; ++i) {
                const int si = flat == 0 ? 0 : i, sj = flat == 1 ? 0 : j, sk = flat == 2 ? 0 : k;
                const std::size_t from = (static_cast<std::size_t>(sk) * d.y + sj) * d.x + si;
                const std::size_t to = (static_cast<std::size_t>(k) * dims.y + j) * dims.x + i;
                std::copy_n(&src[3 * from], 3, &data[3 * to]);
            }
    VectorField out(dims, origin, spacing, std::move(data));
    for (const std::string& n : field.notes()) out.add_note(n);
    char note[160];
    std::snprintf(note, sizeof note,
                  "2-D field (one sample along %c): drawn as a slab %g thick around the plane, "
                  "seen from above",
                  "xyz"[flat], h);
    out.add_note(note);
    return out;
}

TimeSampleStatus SlabTimeField::sample(const Vec3& p, double t, Vec3* v) const {
    if (!time_range().contains(t)) return TimeSampleStatus::OutOfTime;
    // The slack VectorField::sample gives its far face, in the slab's cells.
    const double slack = 1e-9 * cell_[axis_];
    if (!(p[axis_] >= slab_.lo[axis_] - slack) || !(p[axis_] <= slab_.hi[axis_] + slack))
        return TimeSampleStatus::OutOfDomain;
    Vec3 q = p;
    q[axis_] = plane_.bounds().lo[axis_];
    return plane_.sample(q, t, v);
}

}  // namespace tracevol
