// Extreme test field: a thin shear layer v = (tanh(y/delta), 0.05 sin(pi x), 0) on [-1,1]^3,
// stiff across y = 0 (the step controller must shrink there).
#include <cmath>
#include <numbers>

#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class ShearField final : public AnalyticField {
public:
    explicit ShearField(const Params& p)
        : AnalyticField({{-1, -1, -1}, {1, 1, 1}}, kDefaultResolution), delta_(p.at("delta")) {
        init_max_speed();
    }
    std::string_view name() const override { return "shear"; }
    Vec3 evaluate(const Vec3& p) const override {
        return {std::tanh(p.y / delta_), 0.05 * std::sin(std::numbers::pi * p.x), 0};
    }

private:
    double delta_;
};

}  // namespace

const FieldInfo& shear_field_info() {
    static const FieldInfo info{
        "shear",
        "thin shear layer v = (tanh(y/delta), 0.05 sin(pi x), 0) on [-1,1]^3",
        {{"delta", 0.02, "layer thickness", true}},
        [](const Params& p) -> std::unique_ptr<AnalyticField> {
            return std::make_unique<ShearField>(p);
        }};
    return info;
}

}  // namespace tracevol::builtin
