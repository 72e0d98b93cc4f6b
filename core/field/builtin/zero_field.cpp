// Extreme test field: v = 0 everywhere on [0,1]^3 (every seed is a critical point).
#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class ZeroField final : public AnalyticField {
public:
    explicit ZeroField(const Params&) : AnalyticField({{0, 0, 0}, {1, 1, 1}}, kDefaultResolution) {
        init_max_speed();
    }
    std::string_view name() const override { return "zero"; }
    Vec3 evaluate(const Vec3&) const override { return {0, 0, 0}; }
    SampleStatus curl(const Vec3& p, Vec3* c) const override {
        return exact_curl(*this, p, {0, 0, 0}, c);
    }
};

}  // namespace

const FieldInfo& zero_field_info() {
    static const FieldInfo info{
        "zero", "v = 0 on [0,1]^3", {}, [](const Params& p) -> std::unique_ptr<AnalyticField> {
            return std::make_unique<ZeroField>(p);
        }};
    return info;
}

}  // namespace tracevol::builtin
