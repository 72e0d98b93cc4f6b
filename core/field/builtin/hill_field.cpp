// Hill's spherical vortex (radius a, speed U) in the frame moving with it, on [-2a, 2a]^3.
// Stokes stream function, axis z, rho the cylindrical radius, with u_rho = -(1/rho) dpsi/dz,
// u_z = (1/rho) dpsi/drho:
//   inside  psi = (3U/4) rho^2 (1 - r^2/a^2)    (closed orbits around the ring rho = a/sqrt2)
//   outside psi = -(U/2) rho^2 (1 - a^3/r^3)     (potential flow past the sphere, -U far away)
// Both vanish on r = a, and both give u = (1.5 U rho z/a^2, -1.5 U rho^2/a^2) there, so the
// velocity is continuous and tangent to the sphere.
#include <cmath>

#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class HillField final : public AnalyticField {
public:
    explicit HillField(const Params& p)
        : AnalyticField({{-2 * p.at("a"), -2 * p.at("a"), -2 * p.at("a")},
                         {2 * p.at("a"), 2 * p.at("a"), 2 * p.at("a")}},
                        kDefaultResolution),
          a_(p.at("a")),
          u_(p.at("u")) {
        init_max_speed();
    }
    std::string_view name() const override { return "hill"; }

    Vec3 evaluate(const Vec3& p) const override {
        const double rho2 = p.x * p.x + p.y * p.y;
        const double r2 = rho2 + p.z * p.z;
        const double a2 = a_ * a_;
        if (r2 < a2) {
            // u_rho = 1.5 U rho z / a^2, u_z = 1.5 U (1 - (2 rho^2 + z^2) / a^2)
            const double k = 1.5 * u_ / a2;
            return {k * p.x * p.z, k * p.y * p.z, 1.5 * u_ * (1 - (2 * rho2 + p.z * p.z) / a2)};
        }
        // u_rho = 1.5 U a^3 rho z / r^5, u_z = -U (1 - a^3/r^3) - 1.5 U a^3 rho^2 / r^5
        const double r = std::sqrt(r2);
        const double a3 = a2 * a_;
        const double q = 1.5 * u_ * a3 / (r2 * r2 * r);
        return {q * p.x * p.z, q * p.y * p.z, -u_ * (1 - a3 / (r2 * r)) - q * rho2};
    }

private:
    double a_, u_;
};

}  // namespace

const FieldInfo& hill_field_info() {
    static const FieldInfo info{
        "hill",
        "Hill's spherical vortex (axis z) in its own frame on [-2a,2a]^3; closed orbits inside",
        {{"a", 1, "vortex radius", true}, {"u", 1, "propagation speed (the far field is -u z)"}},
        [](const Params& p) -> std::unique_ptr<AnalyticField> {
            return std::make_unique<HillField>(p);
        }};
    return info;
}

}  // namespace tracevol::builtin
