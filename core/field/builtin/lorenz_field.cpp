// The Lorenz system as a steady 3D field on a box holding the attractor
// (x in [-25,25], y in [-30,30], z in [0,55] for the classic parameters).
#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class LorenzField final : public AnalyticField {
public:
    explicit LorenzField(const Params& p)
        : AnalyticField({{-25, -30, 0}, {25, 30, 55}}, kDefaultResolution),
          sigma_(p.at("sigma")),
          rho_(p.at("rho")),
          beta_(p.at("beta")) {
        init_max_speed();
    }
    std::string_view name() const override { return "lorenz"; }

    Vec3 evaluate(const Vec3& p) const override {
        return {sigma_ * (p.y - p.x), p.x * (rho_ - p.z) - p.y, p.x * p.y - beta_ * p.z};
    }

private:
    double sigma_, rho_, beta_;
};

}  // namespace

const FieldInfo& lorenz_field_info() {
    static const FieldInfo info{"lorenz",
                                "Lorenz system on [-25,25] x [-30,30] x [0,55]",
                                {{"sigma", 10, "Prandtl number"},
                                 {"rho", 28, "Rayleigh number"},
                                 {"beta", 8.0 / 3.0, "geometric factor"}},
                                [](const Params& p) -> std::unique_ptr<AnalyticField> {
                                    return std::make_unique<LorenzField>(p);
                                }};
    return info;
}

}  // namespace tracevol::builtin
