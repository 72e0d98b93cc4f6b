// The Burgers vortex on [-1,1]^3: axial strain alpha (v_r = -alpha r/2, v_z = alpha z) holding
// a Gaussian-cored swirl v_theta = Gamma/(2 pi r) (1 - exp(-alpha r^2 / (4 nu))). The defaults
// give a core radius sqrt(4 nu/alpha) ~ 0.45, about 14 cells of the 64^3 grid. Exact flow map.
#include <cmath>
#include <numbers>

#include "core/field/builtin/fields.h"

namespace tracevol::builtin {
namespace {

// Ein(x) = int_0^x (1 - e^-s)/s ds, the entire part of the exponential integral:
// Ei(-x) = gamma + ln x - Ein(x) for x > 0. Splitting off the logarithm keeps the flow map
// exact near the axis, where Ei(-k u) alone diverges.
double ein(double x) {
    if (x < 1) {
        // sum_{n>=1} (-1)^(n+1) x^n / (n n!); 20 terms reach round-off for x < 1.
        double term = 1, sum = 0;
        for (int n = 1; n <= 25; ++n) {
            term *= -x / n;  // (-x)^n / n!
            sum -= term / n;
        }
        return sum;
    }
    return std::numbers::egamma + std::log(x) - std::expint(-x);  // std::expint is Ei
}

// (1 - e^{-k u}) / u, with its limit k at u = 0.
double swirl_factor(double k, double u) { return u > 0 ? -std::expm1(-k * u) / u : k; }

class BurgersField final : public AnalyticField {
public:
    explicit BurgersField(const Params& p)
        : AnalyticField({{-1, -1, -1}, {1, 1, 1}}, kDefaultResolution),
          alpha_(p.at("alpha")),
          gamma_(p.at("gamma")),
          nu_(p.at("nu")),
          k_(alpha_ / (4 * nu_)),
          g_(gamma_ / (2 * std::numbers::pi)) {
        init_max_speed();
    }
    std::string_view name() const override { return "burgers"; }

    Vec3 evaluate(const Vec3& p) const override {
        // v_theta / r = (Gamma / 2pi) (1 - e^{-k r^2}) / r^2, finite (Gamma k / 2pi) on the axis.
        const double omega = g_ * swirl_factor(k_, p.x * p.x + p.y * p.y);
        return {-0.5 * alpha_ * p.x - omega * p.y, -0.5 * alpha_ * p.y + omega * p.x, alpha_ * p.z};
    }

    bool has_flow_map() const override { return true; }
    // With u = r^2: du/dt = -alpha u and dtheta/dt = g (1 - e^{-k u})/u, so
    // theta(t) = theta0 - (g/alpha) [F(u(t)) - F(u0)], F(u) = -(1 - e^{-k u})/u + k Ei(-k u).
    // Writing F = H + k (gamma + ln(k u)), H(u) = -(1 - e^{-k u})/u - k Ein(k u), the log terms
    // give k ln(u(t)/u0) = -k alpha t exactly, and H is smooth down to u = 0.
    Vec3 flow_map(const Vec3& s, double t) const override {
        const double u0 = s.x * s.x + s.y * s.y;
        const double u1 = u0 * std::exp(-alpha_ * t);
        const double dtheta = g_ * k_ * t - (g_ / alpha_) * (h(u1) - h(u0));
        const double shrink = std::exp(-0.5 * alpha_ * t);
        const double c = std::cos(dtheta), sn = std::sin(dtheta);
        return {shrink * (s.x * c - s.y * sn), shrink * (s.x * sn + s.y * c),
                s.z * std::exp(alpha_ * t)};
    }

private:
    double h(double u) const { return -swirl_factor(k_, u) - k_ * ein(k_ * u); }

    double alpha_, gamma_, nu_;
    double k_;  // alpha / (4 nu)
    double g_;  // Gamma / (2 pi)
};

}  // namespace

const FieldInfo& burgers_field_info() {
    static const FieldInfo info{"burgers",
                                "Burgers vortex (axis z) on [-1,1]^3; exact flow map",
                                {{"alpha", 1, "axial strain rate", true},
                                 {"gamma", 2 * std::numbers::pi, "circulation"},
                                 {"nu", 0.05, "viscosity (core radius sqrt(4 nu / alpha))", true}},
                                [](const Params& p) -> std::unique_ptr<AnalyticField> {
                                    return std::make_unique<BurgersField>(p);
                                }};
    return info;
}

}  // namespace tracevol::builtin
