#include "core/field/builtin/analytic_field.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <numbers>

#include "core/util/error.h"

namespace tracevol {
namespace {

using std::numbers::pi;

std::unique_ptr<AnalyticField> make(const std::string& name,
                                    const std::map<std::string, double>& params = {}) {
    return make_analytic_field(name, params);
}

void expect_vec_near(const Vec3& a, const Vec3& b, double tol) {
    EXPECT_NEAR(a.x, b.x, tol);
    EXPECT_NEAR(a.y, b.y, tol);
    EXPECT_NEAR(a.z, b.z, tol);
}

// Central differences of the exact field, h = 1e-5: truncation ~h^2 |v'''| and round-off
// ~1e-16/h, both below 1e-8 for these smooth fields of unit scale.
Vec3 fd_derivative(const AnalyticField& f, const Vec3& p, int axis, double h = 1e-5) {
    Vec3 lo = p, hi = p;
    lo[axis] -= h;
    hi[axis] += h;
    return (f.evaluate(hi) - f.evaluate(lo)) / (2 * h);
}
double fd_divergence(const AnalyticField& f, const Vec3& p) {
    return fd_derivative(f, p, 0).x + fd_derivative(f, p, 1).y + fd_derivative(f, p, 2).z;
}
Vec3 fd_curl(const AnalyticField& f, const Vec3& p) {
    const Vec3 dx = fd_derivative(f, p, 0), dy = fd_derivative(f, p, 1),
               dz = fd_derivative(f, p, 2);
    return {dy.z - dz.y, dz.x - dx.z, dx.y - dy.x};
}

// Classic RK4 with a fixed step: the independent reference for the closed-form flow maps.
Vec3 rk4(const std::function<Vec3(const Vec3&)>& v, Vec3 p, double t, double dt) {
    const int steps = int(std::ceil(std::abs(t) / dt));
    const double h = t / steps;
    for (int i = 0; i < steps; ++i) {
        const Vec3 k1 = v(p), k2 = v(p + 0.5 * h * k1), k3 = v(p + 0.5 * h * k2),
                   k4 = v(p + h * k3);
        p += (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    return p;
}

// d/dt flow_map(s, t) = v(flow_map(s, t)), by central differences in t (h = 1e-4: error
// ~h^2 |x'''| ~ 1e-8 relative for rates of order 1-5), to 1e-6 relative.
void expect_flow_map_solves_ode(const AnalyticField& f, const Vec3& s, double t) {
    const double h = 1e-4;
    const Vec3 dxdt = (f.flow_map(s, t + h) - f.flow_map(s, t - h)) / (2 * h);
    const Vec3 v = f.evaluate(f.flow_map(s, t));
    const double tol = 1e-6 * std::max(length(v), 1e-3);
    EXPECT_LE(length(dxdt - v), tol) << "seed " << s.x << "," << s.y << "," << s.z << " t " << t;
}

// ---- tornado ---------------------------------------------------------------------------------

TEST(AnalyticTornado, MatchesHandComputedValue) {
    const auto f = make("tornado");
    // (0.5, 0.5, 0), t = 0: xc = 0.5, yc = 0.6, r = 0.1, r2 = 0.2, rho = 0.1, |r - rho| = 0
    // (not > r2, so s = 1), z0 = 0.1 * 0.1 = 0.01, rho' = sqrt(0.0101).
    const double rho_p = std::sqrt(0.0101);
    const double s = (0.1 + 0.2 - rho_p) / (rho_p + 1e-11) / 1.0;
    const Vec3 v = f->evaluate({0.5, 0.5, 0});
    EXPECT_NEAR(v.x, s * -0.1 + 0.1 * 0.0, 1e-14);
    // The radial 0.1 (y - yc) term is not multiplied by s: -0.01, not -0.01 s (s ~ 1.99).
    EXPECT_NEAR(v.y, -s * 0.0 + 0.1 * -0.1, 1e-14);
    EXPECT_NEAR(v.z, s * 0.01, 1e-14);
}

TEST(AnalyticTornado, MatchesReferenceValues) {
    // From an independent double-precision script of the NOTES.md formula.
    struct Case {
        Vec3 p;
        double t;
        Vec3 v;
    };
    const Case cases[] = {
        {{0.25, 0.75, 0.5}, 0, {0.054662234044876246, 0.068745531953037772, 0}},
        {{0.9, 0.1, 0.8}, 0, {-0.052114521168316219, -0.10849724357437449, 0}},  // s > r2
        {{0.3, 0.6, 0.2}, 10, {-0.016750083622659347, 0.074522551065940315, 0.0012151253691761676}},
        {{0.5, 0.5, 0.95}, 10, {0.12743869095751628, -0.046216724615656797, 0}},
    };
    for (const Case& c : cases) {
        const auto f = make("tornado", {{"t", c.t}});
        expect_vec_near(f->evaluate(c.p), c.v, 1e-14);
    }
}

TEST(AnalyticTornado, SpeedRangeOnTheGrid) {
    const VectorField g = make_builtin_grid("builtin:tornado:64");
    EXPECT_EQ(g.dims(), (Dims{64, 64, 64}));
    EXPECT_EQ(g.stats().invalid_count, 0u);
    // NOTES.md: |v| in about [0.03, 0.31] (the script gives 0.02983 and 0.31328).
    EXPECT_NEAR(g.stats().min_speed, 0.02983, 2e-4);
    EXPECT_NEAR(g.stats().max_speed, 0.31328, 2e-4);
    const auto f = make("tornado");
    EXPECT_GE(f->max_speed(), 0.30);
    EXPECT_LE(f->max_speed(), 0.32);
    EXPECT_FALSE(f->has_flow_map());
    try {
        f->flow_map({0.5, 0.5, 0.5}, 1);
        FAIL() << "expected Unsupported";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Unsupported);
    }
}

// ---- abc ---------------------------------------------------------------------------------------

TEST(AnalyticAbc, SpotValueAndBeltramiCurl) {
    const auto f = make("abc");
    const double a = std::sqrt(3.0), b = std::sqrt(2.0), c = 1;
    const Vec3 p{0.5, 1, 2};
    expect_vec_near(f->evaluate(p),
                    {a * std::sin(2.0) + c * std::cos(1.0), b * std::sin(0.5) + a * std::cos(2.0),
                     c * std::sin(1.0) + b * std::cos(0.5)},
                    1e-15);
    EXPECT_NEAR(f->bounds().hi.y, 2 * pi, 1e-15);
    const auto g = make("abc", {{"a", 1.5}, {"b", 0.7}, {"c", -0.4}});
    for (const Vec3 q : {Vec3{0.5, 1, 2}, Vec3{3, 0.1, 5.5}, Vec3{6, 4, 1}}) {
        for (const AnalyticField* h : {f.get(), g.get()}) {
            Vec3 curl;
            ASSERT_EQ(h->curl(q, &curl), SampleStatus::Ok);
            EXPECT_EQ(curl, h->evaluate(q));  // the override is exact
            expect_vec_near(fd_curl(*h, q), h->evaluate(q), 1e-8);
            EXPECT_NEAR(fd_divergence(*h, q), 0, 1e-8);
        }
    }
    Vec3 curl;
    EXPECT_EQ(f->curl({-0.1, 1, 1}, &curl), SampleStatus::OutOfDomain);
}

// ---- hill --------------------------------------------------------------------------------------

// Stokes stream function with u_rho = -(1/rho) dpsi/dz, u_z = (1/rho) dpsi/drho (a = U = 1).
double hill_psi(double rho, double z) {
    const double r2 = rho * rho + z * z;
    if (r2 < 1) return 0.75 * rho * rho * (1 - r2);
    return -0.5 * rho * rho * (1 - 1 / (r2 * std::sqrt(r2)));
}

TEST(AnalyticHill, SpotValues) {
    const auto f = make("hill");
    EXPECT_EQ(f->bounds().lo, (Vec3{-2, -2, -2}));
    expect_vec_near(f->evaluate({0, 0, 0}), {0, 0, 1.5}, 1e-15);
    // rho^2 = 0.25: (1.5 x z, 1.5 y z, 1.5 (1 - 0.5 - 0.04))
    expect_vec_near(f->evaluate({0.3, 0.4, 0.2}), {0.09, 0.12, 0.69}, 1e-15);
    // On the axis outside: u_z = -(1 - 1/8).
    expect_vec_near(f->evaluate({0, 0, 2}), {0, 0, -0.875}, 1e-15);
    // Far field tends to -U z.
    expect_vec_near(f->evaluate({2, 2, 2}), {0, 0, -1}, 0.1);
    // Radius and speed scale: centre speed is 1.5 U.
    expect_vec_near(make("hill", {{"a", 2}, {"u", 3}})->evaluate({0, 0, 0}), {0, 0, 4.5}, 1e-14);
}

TEST(AnalyticHill, VelocityComesFromTheStreamFunction) {
    const auto f = make("hill");
    const double h = 1e-6;
    for (const Vec3 p : {Vec3{0.3, 0.4, 0.2}, Vec3{-0.5, 0.1, -0.6}, Vec3{1.2, -0.3, 0.5},
                         Vec3{0.2, 0.9, -1.4}, Vec3{-1.9, -1.9, 1.9}}) {
        const double rho = std::hypot(p.x, p.y);
        const double u_rho = -(hill_psi(rho, p.z + h) - hill_psi(rho, p.z - h)) / (2 * h) / rho;
        const double u_z = (hill_psi(rho + h, p.z) - hill_psi(rho - h, p.z)) / (2 * h) / rho;
        expect_vec_near(f->evaluate(p), {u_rho * p.x / rho, u_rho * p.y / rho, u_z}, 1e-8);
        EXPECT_NEAR(fd_divergence(*f, p), 0, 1e-8);
    }
}

TEST(AnalyticHill, VelocityIsContinuousAndTangentAtTheSphere) {
    const auto f = make("hill");
    for (double theta = 0.1; theta < pi; theta += 0.37) {
        for (double phi : {0.0, 1.0, 2.5}) {
            const Vec3 n{std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                         std::cos(theta)};
            const Vec3 in = f->evaluate(n * (1 - 1e-12)), out = f->evaluate(n * (1 + 1e-12));
            expect_vec_near(in, out, 1e-10);
            EXPECT_NEAR(dot(in, n), 0, 1e-10);
            EXPECT_GT(length(in), 0.1);  // tangential flow, not a stagnant sphere
        }
    }
}

TEST(AnalyticHill, InsideOrbitsAreClosed) {
    const auto f = make("hill");
    const auto v = [&](const Vec3& p) { return f->evaluate(p); };
    // The orbit through (0.4, 0, 0) keeps psi and returns to its start within one period;
    // find the return by the closest approach after leaving.
    Vec3 p{0.4, 0, 0};
    const double psi0 = hill_psi(0.4, 0);
    double closest = 1e9;
    bool left = false;
    for (int i = 0; i < 20000; ++i) {
        p = rk4(v, p, 1e-3, 1e-3);
        EXPECT_LT(length(p), 1.0);
        const double d = distance(p, {0.4, 0, 0});
        if (d > 0.2) left = true;
        if (left) closest = std::min(closest, d);
    }
    EXPECT_TRUE(left);
    EXPECT_LT(closest, 1e-3);
    EXPECT_NEAR(hill_psi(std::hypot(p.x, p.y), p.z), psi0, 1e-9);
}

// ---- spiral ------------------------------------------------------------------------------------

TEST(AnalyticSpiral, SpotValueDivergenceAndCurl) {
    const auto f = make("spiral");
    expect_vec_near(f->evaluate({0.5, -0.25, 0.8}), {0.2, 0.525, 0.04}, 1e-15);
    const auto g = make("spiral", {{"a", 0.3}, {"w", 2}, {"b", 0.1}});
    for (const Vec3 p : {Vec3{0.5, -0.25, 0.8}, Vec3{-0.9, 0.9, -0.9}, Vec3{0, 0, 0}}) {
        EXPECT_NEAR(fd_divergence(*g, p), -2 * 0.3 + 0.1, 1e-9);
        Vec3 c;
        ASSERT_EQ(g->curl(p, &c), SampleStatus::Ok);
        EXPECT_EQ(c, (Vec3{0, 0, 4}));
        expect_vec_near(fd_curl(*g, p), c, 1e-9);
    }
}

TEST(AnalyticSpiral, FlowMapSolvesTheOde) {
    const auto f = make("spiral", {{"a", 0.3}, {"w", 2}, {"b", 0.1}});
    ASSERT_TRUE(f->has_flow_map());
    const auto v = [&](const Vec3& p) { return f->evaluate(p); };
    for (const Vec3 s : {Vec3{0.5, -0.25, 0.8}, Vec3{-0.9, 0.1, -0.3}, Vec3{0, 0, 0.5}}) {
        EXPECT_EQ(f->flow_map(s, 0), s);
        for (double t : {0.3, 1.0, 4.0, -0.7}) {
            expect_flow_map_solves_ode(*f, s, t);
            expect_vec_near(f->flow_map(s, t), rk4(v, s, t, 1e-3), 1e-10);
        }
    }
    // One quarter turn at w = 2 is t = pi/4: (1, 0) -> e^{-0.3 t} (0, 1).
    expect_vec_near(f->flow_map({1, 0, 0}, pi / 4), {0, std::exp(-0.3 * pi / 4), 0}, 1e-15);
}

// ---- burgers -----------------------------------------------------------------------------------

TEST(AnalyticBurgers, SpotValuesAndAxisLimit) {
    const auto f = make("burgers");  // alpha 1, Gamma 2 pi, nu 0.05: k = alpha/(4 nu) = 5
    // On the axis v_theta = 0 exactly: only the strain remains.
    EXPECT_EQ(f->evaluate({0, 0, 0.5}), (Vec3{0, 0, 0.5}));
    // (0.4, 0, 0): v_r = -0.2, v_theta = (1/0.4) (1 - e^{-5 * 0.16}).
    expect_vec_near(f->evaluate({0.4, 0, 0}), {-0.2, 2.5 * (1 - std::exp(-0.8)), 0}, 1e-15);
    // Near the axis v_theta ~ (Gamma k / 2 pi) r = 5 r, without cancellation.
    const Vec3 near = f->evaluate({1e-9, 0, 0});
    EXPECT_NEAR(near.y, 5e-9, 1e-15);
    const auto g = make("burgers", {{"alpha", 2}, {"gamma", 3}, {"nu", 0.1}});
    const double vt = 3 / (2 * pi * 0.5) * (1 - std::exp(-2 * 0.25 / 0.4));
    expect_vec_near(g->evaluate({0, 0.5, 0.25}), {-vt, -0.5, 0.5}, 1e-15);
}

TEST(AnalyticBurgers, InheritedCurlMatchesTheVorticity) {
    // omega_z = (1/r) d(r v_theta)/dr = (Gamma k / pi) e^{-k r^2}; omega_r = omega_theta = 0.
    const auto f = make("burgers");
    for (const Vec3 p : {Vec3{0.2, 0.1, 0.3}, Vec3{0, 0, 0}, Vec3{-0.6, 0.5, -0.9}}) {
        Vec3 c;
        ASSERT_EQ(f->curl(p, &c), SampleStatus::Ok);
        const double r2 = p.x * p.x + p.y * p.y;
        expect_vec_near(c, {0, 0, 10 * std::exp(-5 * r2)}, 1e-6);
    }
}

TEST(AnalyticBurgers, FlowMapMatchesFineRk4) {
    for (const std::map<std::string, double>& params :
         {std::map<std::string, double>{}, {{"alpha", 2}, {"gamma", 3}, {"nu", 0.1}}}) {
        const auto f = make("burgers", params);
        ASSERT_TRUE(f->has_flow_map());
        const auto v = [&](const Vec3& p) { return f->evaluate(p); };
        for (const Vec3 s : {Vec3{0.4, 0.1, 0.2}, Vec3{0.05, -0.02, 0.1}, Vec3{-0.9, 0.7, -0.1},
                             Vec3{1e-6, 2e-6, 0.3}, Vec3{1e-12, 0, 0.3}, Vec3{0, 0, 0.2}}) {
            EXPECT_EQ(f->flow_map(s, 0), s);
            for (double t : {0.25, 1.0, 3.0, -0.4}) {
                // RK4 at dt = 1e-4: the fastest rotation (5 rad per unit time on the axis)
                // gives a global error ~(5 dt)^4 ~ 1e-13.
                const Vec3 ref = rk4(v, s, t, 1e-4);
                const Vec3 got = f->flow_map(s, t);
                EXPECT_LE(length(got - ref), 1e-10 * std::max(1.0, length(ref)))
                    << "seed " << s.x << "," << s.y << "," << s.z << " t " << t;
                // Near-axis seeds: the relative position in the plane is right, not just ~0.
                const double r_ref = std::hypot(ref.x, ref.y);
                if (r_ref > 0) {
                    EXPECT_NEAR(std::atan2(got.y, got.x), std::atan2(ref.y, ref.x), 1e-8);
                }
                expect_flow_map_solves_ode(*f, s, t);
            }
        }
        // Exactly on the axis the point stays there.
        const Vec3 axis = f->flow_map({0, 0, 0.2}, 1.5);
        EXPECT_EQ(axis.x, 0);
        EXPECT_EQ(axis.y, 0);
    }
}

// ---- lorenz ------------------------------------------------------------------------------------

TEST(AnalyticLorenz, SpotValueAndTheAttractorFitsTheBox) {
    const auto f = make("lorenz");
    expect_vec_near(f->evaluate({1, 2, 3}), {10, 23, 2 - 8}, 1e-13);
    const auto v = [&](const Vec3& p) { return f->evaluate(p); };
    Vec3 p{1, 1, 1};
    for (int i = 0; i < 6000; ++i) {
        p = rk4(v, p, 5e-3, 5e-3);  // 30 time units
        ASSERT_TRUE(f->bounds().contains(p)) << "left at step " << i;
    }
}

// ---- extreme fields ----------------------------------------------------------------------------

TEST(AnalyticExtreme, SinkShearZeroUniform) {
    const auto sink = make("sink");
    EXPECT_EQ(sink->evaluate({0.3, -0.2, 0.1}), (Vec3{-0.3, 0.2, -0.1}));
    Vec3 c{1, 1, 1};
    ASSERT_EQ(sink->curl({0.3, -0.2, 0.1}, &c), SampleStatus::Ok);
    EXPECT_EQ(c, (Vec3{0, 0, 0}));
    EXPECT_NEAR(sink->max_speed(), std::sqrt(3.0), 1e-12);  // the box corners

    const auto shear = make("shear");
    expect_vec_near(shear->evaluate({0.3, 0.01, 0}), {std::tanh(0.5), 0.05 * std::sin(0.3 * pi), 0},
                    1e-15);
    expect_vec_near(make("shear", {{"delta", 0.1}})->evaluate({0, 0.05, 0}), {std::tanh(0.5), 0, 0},
                    1e-15);

    const auto zero = make("zero");
    EXPECT_EQ(zero->evaluate({0.5, 0.5, 0.5}), (Vec3{0, 0, 0}));
    EXPECT_EQ(zero->max_speed(), 0);

    EXPECT_EQ(make("uniform")->evaluate({0.2, 0.2, 0.2}), (Vec3{1, 0, 0}));
    const auto uniform = make("uniform", {{"vx", 0.5}, {"vy", -1}, {"vz", 2}});
    EXPECT_EQ(uniform->evaluate({0.2, 0.9, 0.4}), (Vec3{0.5, -1, 2}));
    EXPECT_NEAR(uniform->max_speed(), std::sqrt(5.25), 1e-15);
}

TEST(AnalyticExtreme, SourceHasOneInvalidCentreSample) {
    const auto f = make("source");
    expect_vec_near(f->evaluate({0.5, 0, 0}), {4, 0, 0}, 1e-14);
    Vec3 v;
    EXPECT_EQ(f->sample({0, 0, 0}, &v), SampleStatus::Invalid);
    EXPECT_EQ(f->sample({0.5, 0, 0}, &v), SampleStatus::Ok);
    EXPECT_TRUE(std::isfinite(f->max_speed()));
    EXPECT_GT(f->max_speed(), 100);  // 1/r^2 next to the skipped centre of the 65^3 lattice

    const VectorField g = make_builtin_grid("builtin:source:5");
    EXPECT_EQ(g.stats().invalid_count, 1u);
    EXPECT_FALSE(g.valid(2, 2, 2));
    EXPECT_TRUE(g.valid(1, 2, 2));
    EXPECT_EQ(make_builtin_grid("builtin:source:4").stats().invalid_count, 0u);  // even: no centre
}

// ---- FieldSampler behaviour and grids ----------------------------------------------------------

TEST(AnalyticField, SampleBoundsAndCellSize) {
    const auto f = make("lorenz");
    EXPECT_EQ(f->bounds().lo, (Vec3{-25, -30, 0}));
    EXPECT_EQ(f->bounds().hi, (Vec3{25, 30, 55}));
    EXPECT_EQ(f->default_resolution(), 64);
    expect_vec_near(f->cell_size(), Vec3{50, 60, 55} / 63.0, 1e-12);
    Vec3 v{7, 7, 7};
    EXPECT_EQ(f->sample({25.001, 0, 10}, &v), SampleStatus::OutOfDomain);
    EXPECT_EQ(f->sample({NAN, 0, 10}, &v), SampleStatus::OutOfDomain);
    EXPECT_EQ(v, (Vec3{7, 7, 7}));  // untouched unless Ok
    ASSERT_EQ(f->sample({25, 30, 55}, &v), SampleStatus::Ok);
    EXPECT_EQ(v, f->evaluate({25, 30, 55}));
}

TEST(AnalyticField, GridPointsSitAtLoPlusFractionOfSize) {
    const auto f = make("lorenz");
    const Dims d{5, 7, 3};
    const VectorField g = f->sample_grid(d, 1);
    ASSERT_EQ(g.dims(), d);
    EXPECT_EQ(g.origin(), (Vec3{-25, -30, 0}));
    expect_vec_near(g.spacing(), {50.0 / 4, 60.0 / 6, 55.0 / 2}, 1e-12);
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const Vec3 p{-25 + 50 * (i / 4.0), -30 + 60 * (j / 6.0), 55 * (k / 2.0)};
                const Vec3 e = f->evaluate(p);
                // x fastest: the flat index is (k * ny + j) * nx + i.
                const float* s = &g.data()[3 * ((k * d.y + j) * d.x + i)];
                EXPECT_EQ(s[0], float(e.x));
                EXPECT_EQ(s[1], float(e.y));
                EXPECT_EQ(s[2], float(e.z));
                expect_vec_near(g.position(i, j, k), p, 1e-12);
            }
}

TEST(AnalyticField, GridIsIndependentOfThreadCount) {
    const auto f = make("tornado", {{"t", 3}});
    const VectorField a = f->sample_grid({33, 34, 35}, 1);
    const VectorField b = f->sample_grid({33, 34, 35}, 2);
    ASSERT_EQ(a.data().size(), b.data().size());
    EXPECT_EQ(std::memcmp(a.data().data(), b.data().data(), a.data().size() * sizeof(float)), 0);
}

TEST(AnalyticField, GridRejectsBadDims) {
    const auto f = make("zero");
    EXPECT_THROW(f->sample_grid({1, 4, 4}), Error);
    try {
        f->sample_grid({2048, 2048, 2048});
        FAIL() << "expected LimitExceeded";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded);
    }
}

TEST(AnalyticField, BuiltinGridDefaultsAndResolutions) {
    EXPECT_EQ(make_builtin_grid("builtin:abc").dims(), (Dims{64, 64, 64}));
    EXPECT_EQ(make_builtin_grid("builtin:abc:8x9x10:a=1.5").dims(), (Dims{8, 9, 10}));
    const VectorField g = make_builtin_grid("builtin:uniform:3:vy=2");
    EXPECT_EQ(g.at(2, 2, 2).y, 2.0);
}

// ---- names, parsing, help ----------------------------------------------------------------------

TEST(BuiltinSpec, ParsesEveryForm) {
    EXPECT_TRUE(is_builtin_name("builtin:tornado"));
    EXPECT_FALSE(is_builtin_name("tornado.vtk"));
    BuiltinSpec s = parse_builtin_spec("builtin:tornado");
    EXPECT_EQ(s.name, "tornado");
    EXPECT_EQ(s.dims, (Dims{0, 0, 0}));
    EXPECT_TRUE(s.params.empty());
    s = parse_builtin_spec("builtin:tornado:64:t=10");
    EXPECT_EQ(s.dims, (Dims{64, 64, 64}));
    EXPECT_EQ(s.params, (std::map<std::string, double>{{"t", 10}}));
    s = parse_builtin_spec("builtin:abc:32x32x16:a=1.5:c=-2e-1");
    EXPECT_EQ(s.dims, (Dims{32, 32, 16}));
    EXPECT_EQ(s.params, (std::map<std::string, double>{{"a", 1.5}, {"c", -0.2}}));
    s = parse_builtin_spec("builtin:burgers:nu=0.1");
    EXPECT_EQ(s.dims, (Dims{0, 0, 0}));
    EXPECT_EQ(s.params.at("nu"), 0.1);
    EXPECT_EQ(parse_builtin_spec("builtin:zero:2").dims, (Dims{2, 2, 2}));
    EXPECT_EQ(parse_builtin_spec("builtin:zero:2048x2x2").dims, (Dims{2048, 2, 2}));
}

void expect_parse_error(const std::string& text, const std::string& needle) {
    try {
        parse_builtin_spec(text);
        ADD_FAILURE() << text << ": expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument) << text;
        EXPECT_EQ(e.context(), text);
        EXPECT_NE(e.message().find(needle), std::string::npos)
            << text << ": '" << e.message() << "' lacks '" << needle << "'";
    }
}

TEST(BuiltinSpec, ErrorsNameTheBadPart) {
    expect_parse_error("tornado", "builtin:NAME");
    expect_parse_error("builtin:", "known: abc, burgers, hill");
    expect_parse_error("builtin:tornad:64", "'tornad'; known: abc, burgers, hill, lorenz");
    expect_parse_error("builtin:tornado:64:q=1",
                       "'q' for builtin field tornado; its parameters: t");
    expect_parse_error("builtin:abc:a=1:d=2", "its parameters: a, b, c");
    expect_parse_error("builtin:sink:c=1", "it takes none");
    expect_parse_error("builtin:tornado:1", "resolution 1 is out of range [2, 2048]");
    expect_parse_error("builtin:tornado:2049", "resolution 2049");
    expect_parse_error("builtin:tornado:99999999999", "out of range");
    expect_parse_error("builtin:tornado:64x64", "bad resolution '64x64'");
    expect_parse_error("builtin:tornado:64x0x64", "resolution 0");
    expect_parse_error("builtin:tornado:abc", "bad resolution 'abc'");
    expect_parse_error("builtin:tornado:64x-3x2", "resolution -3 is out of range");
    expect_parse_error("builtin:tornado:+64", "bad resolution");
    expect_parse_error("builtin:tornado:t=ten", "bad number 'ten' for parameter t");
    expect_parse_error("builtin:tornado:t=", "bad number ''");
    expect_parse_error("builtin:tornado:t=1.5x", "bad number '1.5x'");
    expect_parse_error("builtin:tornado:t=nan", "bad number 'nan'");
    expect_parse_error("builtin:tornado:t=1e999", "bad number '1e999'");
    expect_parse_error("builtin:tornado:t=1:t=2", "t given twice");
    expect_parse_error("builtin:tornado:t=1:64", "expected key=value, got '64'");
    expect_parse_error("builtin:tornado:64:=3", "expected key=value");
    expect_parse_error("builtin:burgers:nu=0", "nu of burgers must be > 0");
    expect_parse_error("builtin:hill:a=-1", "a of hill must be > 0");
}

TEST(BuiltinSpec, FactoryErrorsListTheKnownNames) {
    try {
        make("vortex");
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        EXPECT_NE(e.message().find("tornado, translating_vortex, uniform, zero"), std::string::npos)
            << e.message();
    }
    try {
        make("spiral", {{"omega", 1}});
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(e.message().find("its parameters: a, w, b"), std::string::npos) << e.message();
    }
    EXPECT_THROW(make("shear", {{"delta", 0}}), Error);
    EXPECT_THROW(make("uniform", {{"vx", INFINITY}}), Error);
}

TEST(BuiltinSpec, NamesAndHelp) {
    const std::vector<std::string> expected = {
        "abc",  "burgers", "hill",   "lorenz",  "rotating_uniform",   "shear",
        "sink", "source",  "spiral", "tornado", "translating_vortex", "uniform",
        "zero"};
    EXPECT_EQ(builtin_field_names(), expected);
    const std::string help = builtin_field_help();
    for (const std::string& name : expected) {
        EXPECT_NE(help.find("  " + name + ": "), std::string::npos) << name;
        EXPECT_EQ(make(name)->name(), name);
    }
    for (const char* p : {"t=0", "a=1.73205", "b=1.41421", "c=1", "u=1", "alpha=1", "gamma=6.28319",
                          "nu=0.05", "sigma=10", "rho=28", "beta=2.66667", "delta=0.02", "vx=1",
                          "vy=0", "vz=0", "w=1", "b=0.05", "a=0.1"}) {
        EXPECT_NE(help.find("      " + std::string(p) + "  "), std::string::npos) << p;
    }
}

}  // namespace
}  // namespace tracevol
