#include "core/field/vector_field.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "core/util/error.h"

namespace tracevol {
namespace {

// A linear field v = (x + 2y, 3z, -x) is reproduced exactly by trilinear interpolation.
VectorField linear_field(Dims d, Vec3 origin, Vec3 spacing) {
    std::vector<float> data;
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const Vec3 p{origin.x + i * spacing.x, origin.y + j * spacing.y,
                             origin.z + k * spacing.z};
                data.insert(data.end(), {float(p.x + 2 * p.y), float(3 * p.z), float(-p.x)});
            }
    return VectorField(d, origin, spacing, std::move(data));
}

TEST(VectorField, TrilinearIsExactForLinearFields) {
    const VectorField f = linear_field({5, 4, 3}, {-1, 0.5, 2}, {0.5, 0.25, 1});
    for (const Vec3 p : {Vec3{-1, 0.5, 2}, Vec3{0.3, 0.77, 3.1}, Vec3{1, 1.25, 4}}) {
        Vec3 v;
        ASSERT_EQ(f.sample(p, &v), SampleStatus::Ok);
        EXPECT_NEAR(v.x, p.x + 2 * p.y, 1e-6);
        EXPECT_NEAR(v.y, 3 * p.z, 1e-6);
        EXPECT_NEAR(v.z, -p.x, 1e-6);
    }
    Vec3 c;
    ASSERT_EQ(f.curl({0, 1, 3}, &c), SampleStatus::Ok);
    // curl of (x + 2y, 3z, -x) = (0 - 3, 0 - (-1), 0 - 2)
    EXPECT_NEAR(c.x, -3, 1e-5);
    EXPECT_NEAR(c.y, 1, 1e-5);
    EXPECT_NEAR(c.z, -2, 1e-5);
}

TEST(VectorField, OutsideTheBoxIsOutOfDomain) {
    const VectorField f = linear_field({3, 3, 3}, {0, 0, 0}, {1, 1, 1});
    Vec3 v;
    EXPECT_EQ(f.sample({-0.01, 1, 1}, &v), SampleStatus::OutOfDomain);
    EXPECT_EQ(f.sample({1, 2.01, 1}, &v), SampleStatus::OutOfDomain);
    EXPECT_EQ(f.sample({2, 2, 2}, &v), SampleStatus::Ok);
    EXPECT_EQ(f.sample({NAN, 1, 1}, &v), SampleStatus::OutOfDomain);
}

TEST(VectorField, NanSamplesAreMaskedAndCounted) {
    std::vector<float> data(3 * 27, 1.0f);
    data[3 * 13 + 1] = NAN;  // the centre sample (1,1,1)
    data[3 * 0 + 2] = INFINITY;
    const VectorField f({3, 3, 3}, {0, 0, 0}, {1, 1, 1}, std::move(data));
    EXPECT_EQ(f.stats().invalid_count, 2u);
    EXPECT_FALSE(f.valid(1, 1, 1));
    EXPECT_TRUE(f.valid(2, 1, 1));
    Vec3 v;
    EXPECT_EQ(f.sample({0.5, 0.5, 0.5}, &v), SampleStatus::Invalid);
    EXPECT_EQ(f.sample({1.5, 1.5, 1.5}, &v), SampleStatus::Invalid);
    EXPECT_DOUBLE_EQ(f.stats().max_speed, std::sqrt(3.0));
}

TEST(VectorField, AMaskedFieldSamplesTheSameBitsAwayFromItsInvalidSamples) {
    // A field with every sample valid takes a shorter path through sample() than one with a
    // mask: away from the invalid sample both must give the same bits.
    const Dims d{6, 5, 7};
    std::vector<float> data(3 * d.count());
    for (std::size_t i = 0; i < data.size(); ++i) data[i] = float(std::sin(0.7 * double(i)) * 3.1);
    std::vector<float> masked = data;
    masked[3 * (d.count() - 1)] = NAN;  // the far corner sample
    const VectorField plain(d, {-0.3, 1.1, 2}, {0.37, 0.5, 0.29}, std::move(data));
    const VectorField with_mask(d, {-0.3, 1.1, 2}, {0.37, 0.5, 0.29}, std::move(masked));
    const Box b = plain.bounds();
    int compared = 0;
    for (int i = 0; i <= 40; ++i) {
        for (int j = 0; j <= 10; ++j) {
            // From the lower faces into the first cells of the upper ones, away from the far
            // corner.
            const Vec3 p{b.lo.x + (b.hi.x - b.lo.x) * i / 40.0 * 0.999,
                         b.lo.y + (b.hi.y - b.lo.y) * j / 10.0 * 0.7,
                         b.lo.z + (b.hi.z - b.lo.z) * std::fmod(0.37 * (i + j), 1.0) * 0.8};
            Vec3 u, v;
            ASSERT_EQ(plain.sample(p, &u), SampleStatus::Ok);
            ASSERT_EQ(with_mask.sample(p, &v), SampleStatus::Ok);
            ASSERT_EQ(std::memcmp(&u, &v, sizeof u), 0) << p.x << " " << p.y << " " << p.z;
            ++compared;
        }
    }
    EXPECT_EQ(compared, 41 * 11);
    Vec3 v;
    EXPECT_EQ(plain.sample(b.hi, &v), SampleStatus::Ok);
    EXPECT_EQ(with_mask.sample(b.hi, &v), SampleStatus::Invalid);
    EXPECT_EQ(plain.sample(b.hi + Vec3{0, 0, 0.01}, &v), SampleStatus::OutOfDomain);
}

TEST(VectorField, RejectsBadGeometry) {
    EXPECT_THROW(VectorField({2, 2, 0}, {}, {1, 1, 1}, {}), Error);
    EXPECT_THROW(VectorField({2, 2, 2}, {}, {1, -1, 1}, std::vector<float>(24)), Error);
    EXPECT_THROW(VectorField({2, 2, 2}, {}, {1, 1, 1}, std::vector<float>(23)), Error);
}

// Finite origin and spacing can still make a grid no double can hold: the last sample or the
// extent overflowing, or neighbouring samples rounding to one coordinate. One-sample axes have
// no extent to check.
TEST(VectorField, GridGeometryMustBeRepresentable) {
    EXPECT_EQ(grid_geometry_problem({3, 2, 2}, {-1, 0, 1e300}, {0.5, 1, 1e290}), "");
    EXPECT_EQ(grid_geometry_problem({1, 1, 1}, {1e300, 0, 0}, {1e308, 1e-320, 1}), "");
    EXPECT_EQ(grid_geometry_problem({3, 1, 1}, {0, 0, 0}, {1e308, 1, 1}),
              "axis x: the last of 3 samples from origin 0 at spacing 1e+308 lies beyond the range "
              "of double");
    // The last sample is finite, the extent from the first is not.
    EXPECT_NE(grid_geometry_problem({1, 3, 1}, {0, -1e308, 0}, {1, 1e308, 1}).find("axis y: "),
              std::string::npos);
    EXPECT_EQ(grid_geometry_problem({1, 1, 3}, {0, 0, 1}, {1, 1, 1e-17}),
              "axis z: spacing 1e-17 is below the precision of coordinates near 1: neighbouring "
              "samples would share a coordinate");
    EXPECT_EQ(grid_geometry_problem({2, 1, 1}, {0, 0, 0}, {0, 1, 1}),
              "axis x: spacing 0 is not positive and finite");
    EXPECT_EQ(grid_geometry_problem({2, 1, 1}, {NAN, 0, 0}, {1, 1, 1}),
              "axis x: origin nan is not finite");
    EXPECT_THROW(VectorField({3, 1, 1}, {}, {1e308, 1, 1}, std::vector<float>(9)), Error);
}

TEST(VectorField, StatsAndMemory) {
    const VectorField f = linear_field({4, 4, 4}, {0, 0, 0}, {1, 1, 1});
    EXPECT_EQ(f.memory_bytes(), 4u * 4 * 4 * 3 * sizeof(float));
    EXPECT_DOUBLE_EQ(f.stats().min_speed, 0.0);  // at the origin
    EXPECT_GT(f.stats().mean_speed, 0.0);
}

TEST(VectorField, DistanceToTheNextCellFace) {
    const VectorField f = linear_field({5, 4, 3}, {-1, 0.5, 2}, {0.5, 0.25, 1});
    // From (-0.9, 0.6, 2.5) in cell (0, 0, 0): faces at x = -0.5, y = 0.75, z = 3.
    EXPECT_NEAR(f.distance_to_cell_face({-0.9, 0.6, 2.5}, {1, 0, 0}), 0.4, 1e-12);
    EXPECT_NEAR(f.distance_to_cell_face({-0.9, 0.6, 2.5}, {0, 1, 0}), 0.15, 1e-12);
    EXPECT_NEAR(f.distance_to_cell_face({-0.9, 0.6, 2.5}, {0, 0, -1}), 0.5, 1e-12);
    const Vec3 d = normalize(Vec3{1, 1, 0});
    EXPECT_NEAR(f.distance_to_cell_face({-0.9, 0.6, 2.5}, d), 0.15 * std::sqrt(2.0), 1e-12);
    // A point on a face belongs to the cell it moves into: the next face is a whole cell on.
    EXPECT_NEAR(f.distance_to_cell_face({-0.5, 0.6, 2.5}, {1, 0, 0}), 0.5, 1e-12);
    EXPECT_NEAR(f.distance_to_cell_face({-0.5, 0.6, 2.5}, {-1, 0, 0}), 0.5, 1e-12);
}

}  // namespace
}  // namespace tracevol
