#include "core/field/field_sampler.h"

#include <algorithm>
#include <limits>

namespace tracevol {

double FieldSampler::distance_to_cell_face(const Vec3&, const Vec3&) const {
    return std::numeric_limits<double>::infinity();
}

SampleStatus FieldSampler::curl(const Vec3& p, Vec3* c) const {
    const Vec3 h = curl_step();
    const Box box = bounds();
    // d[a] = derivative of the field along axis a.
    Vec3 d[3];
    for (int a = 0; a < 3; ++a) {
        Vec3 lo = p, hi = p;
        lo[a] = std::max(box.lo[a], p[a] - h[a]);
        hi[a] = std::min(box.hi[a], p[a] + h[a]);
        const double span = hi[a] - lo[a];
        if (!(span > 0)) {
            d[a] = Vec3{};
            continue;
        }
        Vec3 vlo, vhi;
        const SampleStatus s0 = sample(lo, &vlo);
        if (s0 != SampleStatus::Ok) return s0;
        const SampleStatus s1 = sample(hi, &vhi);
        if (s1 != SampleStatus::Ok) return s1;
        d[a] = (vhi - vlo) / span;
    }
    // curl = (dvz/dy - dvy/dz, dvx/dz - dvz/dx, dvy/dx - dvx/dy)
    *c = Vec3{d[1].z - d[2].y, d[2].x - d[0].z, d[0].y - d[1].x};
    return SampleStatus::Ok;
}

}  // namespace tracevol
