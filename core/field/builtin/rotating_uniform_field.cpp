// A rotating uniform flow on [-1,1]^3: the same vector everywhere, turning at angular speed
// omega, v(t) = (speed cos(omega t), speed sin(omega t), vz). Every streamline is straight;
// the particle at x0 at time t0 is at
//   x0 + (speed / omega) (sin(omega t) - sin(omega t0), cos(omega t0) - cos(omega t), 0)
//      + (0, 0, vz (t - t0)),
// a circle of radius speed / omega (a helix with vz).
#include <cmath>

#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

class RotatingUniformField final : public AnalyticTimeField {
public:
    explicit RotatingUniformField(const Params& p)
        : AnalyticTimeField({{-1, -1, -1}, {1, 1, 1}}, time_range_of(p, "rotating_uniform")),
          speed_(p.at("speed")),
          omega_(p.at("omega")),
          vz_(p.at("vz")) {
        init_max_speed();
    }
    std::string_view name() const override { return "rotating_uniform"; }

    Vec3 evaluate(const Vec3&, double t) const override {
        return {speed_ * std::cos(omega_ * t), speed_ * std::sin(omega_ * t), vz_};
    }
    Vec3 path_map(const Vec3& s, double t0, double t) const override {
        const double r = speed_ / omega_;
        return s + Vec3{r * (std::sin(omega_ * t) - std::sin(omega_ * t0)),
                        r * (std::cos(omega_ * t0) - std::cos(omega_ * t)), vz_ * (t - t0)};
    }

private:
    double speed_, omega_, vz_;
};

std::unique_ptr<AnalyticTimeField> make(const Params& p) {
    return std::make_unique<RotatingUniformField>(p);
}

std::vector<ParamInfo> params() {
    std::vector<ParamInfo> p = {{"speed", 0.5, "speed in the xy plane", true},
                                {"omega", 1, "angular speed of the direction", true},
                                {"vz", 0, "z component"}};
    for (const ParamInfo& q : time_params(6)) p.push_back(q);
    return p;
}

}  // namespace

const FieldInfo& rotating_uniform_field_info() {
    static const FieldInfo info{
        "rotating_uniform",
        "a uniform flow turning about z, v = speed (cos omega t, sin omega t, 0) + (0, 0, vz), "
        "on [-1,1]^3; time-varying, straight streamlines, circular pathlines",
        params(), [](const Params& p) { return snapshot_of(make(p), p.at("t")); }};
    return info;
}

const TimeFieldInfo& rotating_uniform_time_info() {
    static const TimeFieldInfo info{&rotating_uniform_field_info(), &make};
    return info;
}

}  // namespace tracevol::builtin
