// Extreme test field: a point sink v = -p on [-1,1]^3 (a critical point at the origin that
// every line reaches only asymptotically).
#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class SinkField final : public AnalyticField {
public:
    explicit SinkField(const Params&)
        : AnalyticField({{-1, -1, -1}, {1, 1, 1}}, kDefaultResolution) {
        init_max_speed();
    }
    std::string_view name() const override { return "sink"; }
    Vec3 evaluate(const Vec3& p) const override { return -p; }
    SampleStatus curl(const Vec3& p, Vec3* c) const override {
        return exact_curl(*this, p, {0, 0, 0}, c);
    }
};

}  // namespace

const FieldInfo& sink_field_info() {
    static const FieldInfo info{"sink",
                                "point sink v = -p on [-1,1]^3",
                                {},
                                [](const Params& p) -> std::unique_ptr<AnalyticField> {
                                    return std::make_unique<SinkField>(p);
                                }};
    return info;
}

}  // namespace tracevol::builtin
