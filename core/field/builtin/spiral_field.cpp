// A linear spiral v = A p on [-1,1]^3, A = [[-a, -w, 0], [w, -a, 0], [0, 0, b]]: a focus in xy
// (decaying at rate a, turning at w) stretched along z. Its flow map and curl are exact.
#include <cmath>

#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class SpiralField final : public AnalyticField {
public:
    explicit SpiralField(const Params& p)
        : AnalyticField({{-1, -1, -1}, {1, 1, 1}}, kDefaultResolution),
          a_(p.at("a")),
          w_(p.at("w")),
          b_(p.at("b")) {
        init_max_speed();
    }
    std::string_view name() const override { return "spiral"; }

    Vec3 evaluate(const Vec3& p) const override {
        return {-a_ * p.x - w_ * p.y, w_ * p.x - a_ * p.y, b_ * p.z};
    }
    SampleStatus curl(const Vec3& p, Vec3* c) const override {
        return exact_curl(*this, p, {0, 0, 2 * w_}, c);
    }

    bool has_flow_map() const override { return true; }
    Vec3 flow_map(const Vec3& s, double t) const override {
        const double e = std::exp(-a_ * t), cw = std::cos(w_ * t), sw = std::sin(w_ * t);
        return {e * (s.x * cw - s.y * sw), e * (s.x * sw + s.y * cw), s.z * std::exp(b_ * t)};
    }

private:
    double a_, w_, b_;
};

}  // namespace

const FieldInfo& spiral_field_info() {
    static const FieldInfo info{
        "spiral",
        "linear spiral v = (-a x - w y, w x - a y, b z) on [-1,1]^3; exact flow map",
        {{"a", 0.1, "decay rate towards the z axis"},
         {"w", 1, "angular speed about z"},
         {"b", 0.05, "growth rate along z"}},
        [](const Params& p) -> std::unique_ptr<AnalyticField> {
            return std::make_unique<SpiralField>(p);
        }};
    return info;
}

}  // namespace tracevol::builtin
