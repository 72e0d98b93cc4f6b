// A uniformly translating vortex on [-1,1]^3: solid-body rotation at angular speed omega about
// a z axis through c(t) = (x0, y0, 0) + U t, carried along at U = (ux, uy, uz):
//   v(x, t) = U + omega z^ x (x - c(t)).
// In the frame moving with U the flow is a steady rotation, so a particle at x0 at time t0 is
// at c(t) + R_z(omega (t - t0)) (x0 - c(t0)): a trochoid. At a fixed t the streamlines are
// circles about the stagnation point c(t) + z^ x U / omega (helices with uz), not the
// pathlines.
#include <cmath>

#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class TranslatingVortexField final : public AnalyticTimeField {
public:
    explicit TranslatingVortexField(const Params& p)
        : AnalyticTimeField({{-1, -1, -1}, {1, 1, 1}}, time_range_of(p, "translating_vortex")),
          omega_(p.at("omega")),
          u_{p.at("ux"), p.at("uy"), p.at("uz")},
          c0_{p.at("x0"), p.at("y0"), 0} {
        init_max_speed();
    }
    std::string_view name() const override { return "translating_vortex"; }

    Vec3 evaluate(const Vec3& x, double t) const override {
        const Vec3 r = x - centre(t);
        return {u_.x - omega_ * r.y, u_.y + omega_ * r.x, u_.z};
    }
    Vec3 path_map(const Vec3& s, double t0, double t) const override {
        const Vec3 r = s - centre(t0);
        const double a = omega_ * (t - t0), c = std::cos(a), sn = std::sin(a);
        return centre(t) + Vec3{c * r.x - sn * r.y, sn * r.x + c * r.y, r.z};
    }

private:
    Vec3 centre(double t) const { return c0_ + u_ * t; }

    double omega_;
    Vec3 u_, c0_;
};

std::unique_ptr<AnalyticTimeField> make(const Params& p) {
    return std::make_unique<TranslatingVortexField>(p);
}

std::vector<ParamInfo> params() {
    std::vector<ParamInfo> p = {{"omega", 1.5, "angular speed about the moving axis"},
                                {"ux", 0.25, "translation x"},
                                {"uy", 0, "translation y"},
                                {"uz", 0.05, "translation z"},
                                {"x0", -0.5, "axis x at time 0"},
                                {"y0", 0, "axis y at time 0"}};
    for (const ParamInfo& q : time_params(4)) p.push_back(q);
    return p;
}

}  // namespace

const FieldInfo& translating_vortex_field_info() {
    static const FieldInfo info{
        "translating_vortex",
        "solid-body rotation about a z axis moving at constant velocity, on [-1,1]^3; "
        "time-varying, exact pathlines (trochoids)",
        params(), [](const Params& p) { return snapshot_of(make(p), p.at("t")); }};
    return info;
}

const TimeFieldInfo& translating_vortex_time_info() {
    static const TimeFieldInfo info{&translating_vortex_field_info(), &make};
    return info;
}

}  // namespace tracevol::builtin
