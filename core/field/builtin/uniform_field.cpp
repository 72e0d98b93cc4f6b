// Extreme test field: a constant v = (vx, vy, vz) on [0,1]^3 (straight lines, known lengths).
#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class UniformField final : public AnalyticField {
public:
    explicit UniformField(const Params& p)
        : AnalyticField({{0, 0, 0}, {1, 1, 1}}, kDefaultResolution),
          v_{p.at("vx"), p.at("vy"), p.at("vz")} {
        init_max_speed();
    }
    std::string_view name() const override { return "uniform"; }
    Vec3 evaluate(const Vec3&) const override { return v_; }
    SampleStatus curl(const Vec3& p, Vec3* c) const override {
        return exact_curl(*this, p, {0, 0, 0}, c);
    }

private:
    Vec3 v_;
};

}  // namespace

const FieldInfo& uniform_field_info() {
    static const FieldInfo info{
        "uniform",
        "constant v = (vx, vy, vz) on [0,1]^3",
        {{"vx", 1, "x component"}, {"vy", 0, "y component"}, {"vz", 0, "z component"}},
        [](const Params& p) -> std::unique_ptr<AnalyticField> {
            return std::make_unique<UniformField>(p);
        }};
    return info;
}

}  // namespace tracevol::builtin
