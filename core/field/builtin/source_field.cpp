// Extreme test field: a point source v = p / |p|^3 on [-1,1]^3, singular at the origin, where
// evaluate() gives NaN (0/0) so an odd grid gets exactly one invalid sample, at its centre.
#include <cmath>

#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class SourceField final : public AnalyticField {
public:
    explicit SourceField(const Params&)
        : AnalyticField({{-1, -1, -1}, {1, 1, 1}}, kDefaultResolution) {
        init_max_speed();
    }
    std::string_view name() const override { return "source"; }
    Vec3 evaluate(const Vec3& p) const override {
        const double r2 = dot(p, p);
        return p / (r2 * std::sqrt(r2));
    }
};

}  // namespace

const FieldInfo& source_field_info() {
    static const FieldInfo info{"source",
                                "point source v = p/|p|^3 on [-1,1]^3, non-finite at the origin",
                                {},
                                [](const Params& p) -> std::unique_ptr<AnalyticField> {
                                    return std::make_unique<SourceField>(p);
                                }};
    return info;
}

}  // namespace tracevol::builtin
