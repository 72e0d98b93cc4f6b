// Crawfis's tornado, exactly as in shared/paper/NOTES.md: a swirl around a centre that drifts
// with height and time, with the generator's deliberate magnitude jump (the `s > r2` branch).
#include <algorithm>
#include <cmath>

#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class TornadoField final : public AnalyticField {
public:
    explicit TornadoField(const Params& p)
        : AnalyticField({{0, 0, 0}, {1, 1, 1}}, kDefaultResolution), t_(p.at("t")) {
        init_max_speed();
    }
    std::string_view name() const override { return "tornado"; }

    Vec3 evaluate(const Vec3& p) const override {
        const double z = p.z;
        const double xc = 0.5 + 0.1 * std::sin(0.04 * t_ + 10 * z);
        const double yc = 0.5 + 0.1 * std::cos(0.03 * t_ + 3 * z);
        const double r = 0.1 + 0.4 * z * z + 0.1 * z * std::sin(8 * z);
        const double r2 = 0.2 + 0.1 * z;
        const double dx = p.x - xc, dy = p.y - yc;
        const double rho = std::sqrt(dx * dx + dy * dy);
        double s = std::abs(r - rho);
        s = s > r2 ? 0.8 - s : 1.0;
        const double z0 = std::max(0.0, 0.1 * (0.1 - rho * z));
        const double rho_p = std::sqrt(rho * rho + z0 * z0);
        s = (r + r2 - rho_p) * s / (rho_p + 1e-11) / (1 + z);
        // The 0.1 radial terms are not scaled by s (a popular port gets this wrong).
        return {s * dy + 0.1 * dx, -s * dx + 0.1 * dy, s * z0};
    }

private:
    double t_;
};

}  // namespace

const FieldInfo& tornado_field_info() {
    static const FieldInfo info{"tornado",
                                "Crawfis's tornado on [0,1]^3; |v| in about [0.03, 0.31]",
                                {{"t", 0, "time (moves the vortex centre)"}},
                                [](const Params& p) -> std::unique_ptr<AnalyticField> {
                                    return std::make_unique<TornadoField>(p);
                                }};
    return info;
}

}  // namespace tracevol::builtin
