// The Arnold-Beltrami-Childress flow on the periodic cell [0, 2pi]^3. It is a Beltrami flow
// (curl v = v), so its exact curl costs nothing and checks the ribbon twist (0.5 rad / length).
#include <cmath>
#include <numbers>

#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class AbcField final : public AnalyticField {
public:
    explicit AbcField(const Params& p)
        : AnalyticField(
              {{0, 0, 0}, {2 * std::numbers::pi, 2 * std::numbers::pi, 2 * std::numbers::pi}},
              kDefaultResolution),
          a_(p.at("a")),
          b_(p.at("b")),
          c_(p.at("c")) {
        init_max_speed();
    }
    std::string_view name() const override { return "abc"; }

    Vec3 evaluate(const Vec3& p) const override {
        return {a_ * std::sin(p.z) + c_ * std::cos(p.y), b_ * std::sin(p.x) + a_ * std::cos(p.z),
                c_ * std::sin(p.y) + b_ * std::cos(p.x)};
    }
    SampleStatus curl(const Vec3& p, Vec3* c) const override {
        return exact_curl(*this, p, evaluate(p), c);  // Beltrami: curl v = v
    }

private:
    double a_, b_, c_;
};

}  // namespace

const FieldInfo& abc_field_info() {
    static const FieldInfo info{
        "abc",
        "ABC flow v = (a sin z + c cos y, b sin x + a cos z, c sin y + b cos x) on [0,2pi]^3",
        {{"a", std::numbers::sqrt3, "coefficient of sin z, cos z"},
         {"b", std::numbers::sqrt2, "coefficient of sin x, cos x"},
         {"c", 1, "coefficient of sin y, cos y"}},
        [](const Params& p) -> std::unique_ptr<AnalyticField> {
            return std::make_unique<AbcField>(p);
        }};
    return info;
}

}  // namespace tracevol::builtin
