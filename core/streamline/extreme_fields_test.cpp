// Extreme builtin fields end with the right reason in a bounded number of steps, without NaN.
#include <gtest/gtest.h>

#include <cmath>

#include "core/field/builtin/analytic_field.h"
#include "core/streamline/tracer.h"

namespace tracevol {
namespace {

void expect_finite(const Streamline& l) {
    for (const auto& p : l.points) {
        ASSERT_TRUE(is_finite(p.position));
        ASSERT_TRUE(is_finite(p.up));
        ASSERT_TRUE(std::isfinite(p.l));
    }
}

TEST(ExtremeFields, PointSinkOnItsGrid) {
    const VectorField g = make_builtin_grid("builtin:sink:33");
    const Streamline l = trace_streamline(g, {0.3, 0.5, -0.2}, {});
    EXPECT_EQ(l.end_reason, Termination::CriticalPoint);
    EXPECT_EQ(l.begin_reason, Termination::OutOfDomain);
    EXPECT_LT(length(l.points.back().position), 1e-3);
    EXPECT_LT(l.steps_forward, 1000);
    expect_finite(l);
}

TEST(ExtremeFields, SourceSingularityStopsWithoutNan) {
    IntegrationOptions o;
    for (const char* name : {"builtin:source:33", "builtin:source:32"}) {
        const VectorField g = make_builtin_grid(name);
        for (const Vec3 seed : {Vec3{0.3, 0.2, 0.1}, Vec3{0.1, 0.01, 0.0}, Vec3{-0.5, 0.5, 0.5}}) {
            const Streamline l = trace_streamline(g, seed, o);
            SCOPED_TRACE(name);
            expect_finite(l);
            // Backward runs into the singularity (an invalid centre sample on the odd grid, a
            // reversal on the even one); forward leaves the box.
            EXPECT_TRUE(l.begin_reason == Termination::CriticalPoint ||
                        l.begin_reason == Termination::InvalidValue)
                << to_string(l.begin_reason);
            EXPECT_EQ(l.end_reason, Termination::OutOfDomain);
            EXPECT_LT(l.steps_backward + l.steps_forward, 5000);
        }
    }
    // The exact field, singular at the origin itself.
    const auto exact = make_analytic_field("source", {});
    const Streamline l = trace_streamline(*exact, {0.2, 0.1, 0.05}, o);
    expect_finite(l);
    EXPECT_NE(l.begin_reason, Termination::MaxSteps);
    EXPECT_LT(l.steps_backward, 5000);
}

TEST(ExtremeFields, HillVortexOrbitIsALoop) {
    const auto hill = make_analytic_field("hill", {});
    // Inside the sphere (radius 1) off the axis, the orbits are closed.
    const Streamline l = trace_streamline(*hill, {0.5, 0.0, 0.2}, {});
    EXPECT_EQ(l.end_reason, Termination::Loop);
    EXPECT_EQ(l.begin_reason, Termination::Loop);
    for (const auto& p : l.points) EXPECT_LT(length(p.position), 1.0);
    // The same on the sampled grid.
    const VectorField g = hill->sample_grid({64, 64, 64});
    const Streamline lg = trace_streamline(g, {0.5, 0.0, 0.2}, {});
    EXPECT_EQ(lg.end_reason, Termination::Loop);
}

TEST(ExtremeFields, ZeroFieldAndStiffShear) {
    const VectorField z = make_builtin_grid("builtin:zero:8");
    const Streamline l = trace_streamline(z, {0.5, 0.5, 0.5}, {});
    EXPECT_EQ(l.points.size(), 1u);
    EXPECT_EQ(l.end_reason, Termination::CriticalPoint);
    // Across a thin shear layer the speed changes sign over 2% of the box; lines on either
    // side run out of the domain, the one on the layer stops without hanging.
    const auto shear = make_analytic_field("shear", {});
    for (double y : {-0.5, -0.01, 0.0, 0.01, 0.5}) {
        const Streamline s = trace_streamline(*shear, {0.0, y, 0.0}, {});
        expect_finite(s);
        EXPECT_LT(s.steps_backward + s.steps_forward, 20000) << "y = " << y;
    }
}

}  // namespace
}  // namespace tracevol
