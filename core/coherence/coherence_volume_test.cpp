// Tests of CoherenceVolume: eq. (1) on fields and lines with known answers, the masks for
// invalid, zero and out-of-domain voxels, the statistics and the lowest-coherence list, and
// incremental updates against a full recomputation byte for byte.
#include "core/coherence/coherence_volume.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "core/field/builtin/analytic_field.h"
#include "core/field/readers/field_reader.h"
#include "core/streamline/tracer.h"
#include "core/testing/straight_line.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

constexpr double kPi = 3.14159265358979323846;

using test_support::straight;

// v = (cos θ, sin θ, 0) with θ = angle_step * i on grid column i.
VectorField turning_field(Dims dims, double angle_step) {
    std::vector<float> data;
    for (int k = 0; k < dims.z; ++k) {
        for (int j = 0; j < dims.y; ++j) {
            for (int i = 0; i < dims.x; ++i) {
                data.push_back(float(std::cos(angle_step * i)));
                data.push_back(float(std::sin(angle_step * i)));
                data.push_back(0);
            }
        }
    }
    return VectorField(dims, {0, 0, 0}, {1, 1, 1}, std::move(data));
}

TEST(Coherence, CosineOfTheAngleToTheNearestLine) {
    // A line along x through the grid: c = cos θ on every voxel.
    const VectorField field = turning_field({9, 3, 3}, kPi / 8);
    const VoxelGrid grid = VoxelGrid::of(field);
    NearestLineField nearest(grid);
    CoherenceVolume coherence(field, grid);
    coherence.update(nearest, nearest.add_line(straight({-1, 1, 1}, {10, 1, 1})));
    for (int i = 0; i < 9; ++i) {
        for (int k = 0; k < 3; ++k) {
            const std::size_t v = grid.index(i, 2, k);
            EXPECT_EQ(coherence.state()[v], VoxelState::Valid);
            EXPECT_NEAR(coherence.coherence()[v], std::cos(kPi / 8 * i), 1e-6) << i;
        }
    }
    // The mean over the grid and the share below cos(40°) (columns with θ >= 45°).
    const CoherenceStats s = coherence.stats(std::cos(40 * kPi / 180));
    double sum = 0;
    for (int i = 0; i < 9; ++i) sum += std::cos(kPi / 8 * i);
    EXPECT_EQ(s.valid, grid.count());
    EXPECT_NEAR(s.mean, sum / 9, 1e-6);
    EXPECT_EQ(s.below, 9u * 7);
    EXPECT_NEAR(s.fraction_below, 7.0 / 9, 1e-12);
}

TEST(Coherence, LowestFirstSkippingTakenVoxels) {
    const VectorField field = turning_field({9, 2, 1}, kPi / 8);
    const VoxelGrid grid = VoxelGrid::of(field);
    NearestLineField nearest(grid);
    CoherenceVolume coherence(field, grid);
    coherence.update(nearest, nearest.add_line(straight({-1, 0.5, 0}, {10, 0.5, 0})));
    // θ = π (i = 8) is lowest, then i = 7 (twice each: j = 0 and 1), ties by voxel index.
    const std::vector<std::uint32_t> low = coherence.lowest(3, 0.0);
    ASSERT_EQ(low.size(), 3u);
    EXPECT_EQ(low[0], grid.index(8, 0, 0));
    EXPECT_EQ(low[1], grid.index(8, 1, 0));
    EXPECT_EQ(low[2], grid.index(7, 0, 0));
    std::vector<std::uint8_t> taken(grid.count(), 0);
    taken[grid.index(8, 0, 0)] = 1;
    EXPECT_EQ(coherence.lowest(1, 0.0, taken)[0], grid.index(8, 1, 0));
    // Only columns 5..8 have c < 0 (θ > 90°): 8 voxels at most.
    EXPECT_EQ(coherence.lowest(100, 0.0).size(), 8u);
    EXPECT_TRUE(coherence.lowest(0, 0.0).empty());
    EXPECT_THROW(coherence.lowest(1, 0.0, std::vector<std::uint8_t>(3)), Error);
}

TEST(Coherence, AVectorIsZeroUpToAndIncludingTheZeroSpeed) {
    // |v| <= zero_speed * max speed: around the threshold itself, both sides, and far off.
    std::vector<float> data(3 * 8, 0.0f);
    for (std::size_t i = 0; i < data.size(); i += 3) data[i] = 1;  // max speed 1
    const float below = std::nextafter(1e-6f, 0.0f), above = std::nextafter(1e-6f, 1.0f);
    data[3 * 1] = 1e-6f;  // 9.99999997e-07 < 1e-6: zero
    data[3 * 2] = below;  // zero
    data[3 * 3] = above;  // 1.00000011e-06: a direction
    data[3 * 4] = 0;
    data[3 * 4 + 1] = 1e-6f;            // along y, the same
    data[3 * 5] = data[3 * 5 + 1] = 0;  // exactly zero
    const VectorField field({2, 2, 2}, {0, 0, 0}, {1, 1, 1}, std::move(data));
    CoherenceOptions o;
    o.zero_speed = 1e-6;
    const CoherenceVolume c(field, VoxelGrid::of(field), o);
    const std::vector<VoxelState> want = {
        VoxelState::NoLine,     VoxelState::ZeroVector, VoxelState::ZeroVector, VoxelState::NoLine,
        VoxelState::ZeroVector, VoxelState::ZeroVector, VoxelState::NoLine,     VoxelState::NoLine};
    EXPECT_EQ(c.state(), want);
    // A threshold exactly at a vector's length counts it as zero ("<=").
    std::vector<float> exact(3 * 8, 0.0f);
    for (std::size_t i = 0; i < exact.size(); i += 3) exact[i] = 4;
    exact[3 * 2] = 0.5f;
    const VectorField f2({2, 2, 2}, {0, 0, 0}, {1, 1, 1}, std::move(exact));
    o.zero_speed = 0.125;  // 0.5 / 4, exactly
    EXPECT_EQ(CoherenceVolume(f2, VoxelGrid::of(f2), o).state()[2], VoxelState::ZeroVector);
    o.zero_speed = std::nextafter(0.125, 0.0);
    EXPECT_EQ(CoherenceVolume(f2, VoxelGrid::of(f2), o).state()[2], VoxelState::NoLine);
}

TEST(Coherence, MasksInvalidZeroAndOutsideVoxels) {
    std::vector<float> data(3 * 4 * 4 * 4, 0.0f);
    for (std::size_t i = 0; i < data.size(); i += 3) data[i] = 1;  // v = x
    data[3 * 5] = NAN;                                             // voxel 5: invalid
    data[3 * 6] = 0;                                               // voxel 6: zero
    data[3 * 7] = 1e-8f;                                           // voxel 7: below 1e-6 |v|max
    const VectorField field({4, 4, 4}, {0, 0, 0}, {1, 1, 1}, std::move(data));
    NearestLineField nearest(VoxelGrid::of(field));
    CoherenceVolume coherence(field, VoxelGrid::of(field));
    EXPECT_EQ(coherence.state()[0], VoxelState::NoLine);
    EXPECT_EQ(coherence.stats(0.5).valid, 0u);
    coherence.update(nearest, nearest.add_line(straight({0, 0, 0}, {0, 1, 0})));  // along y
    EXPECT_EQ(coherence.state()[5], VoxelState::InvalidValue);
    EXPECT_EQ(coherence.state()[6], VoxelState::ZeroVector);
    EXPECT_EQ(coherence.state()[7], VoxelState::ZeroVector);
    EXPECT_EQ(coherence.coherence()[5], 1.0f);  // masked voxels read as coherent
    const CoherenceStats s = coherence.stats(0.5);
    EXPECT_EQ(s.valid, 64u - 3);
    EXPECT_NEAR(s.mean, 0, 1e-7);  // x against y everywhere else
    EXPECT_EQ(s.below, 64u - 3);

    // On a grid larger than the field's domain, sampling the field: outside voxels are masked.
    const VoxelGrid wide{{6, 4, 4}, {-1, 0, 0}, {1, 1, 1}};
    NearestLineField n2(wide);
    CoherenceVolume c2(field, wide);
    c2.update(n2, n2.add_line(straight({0, 0, 0}, {3, 0, 0})));
    EXPECT_EQ(c2.state()[wide.index(0, 0, 0)], VoxelState::OutOfDomain);
    EXPECT_EQ(c2.state()[wide.index(5, 1, 1)], VoxelState::OutOfDomain);
    EXPECT_EQ(c2.state()[wide.index(1, 1, 1)], VoxelState::Valid);
    EXPECT_NEAR(c2.coherence()[wide.index(1, 1, 1)], 1, 1e-7);
}

// Four short lines through a sampled tornado, and volumes with a thread count.
std::vector<Streamline> tornado_lines(const VectorField& field) {
    IntegrationOptions o;
    o.max_steps = 200;
    o.compute_up = false;
    return trace_streamlines(
        field, {{0.3, 0.4, 0.2}, {0.6, 0.5, 0.5}, {0.45, 0.7, 0.8}, {0.2, 0.2, 0.6}}, o, 2);
}
NearestLineOptions nearest_on(int threads) {
    NearestLineOptions o;
    o.threads = threads;
    return o;
}
CoherenceOptions coherence_on(int threads) {
    CoherenceOptions o;
    o.threads = threads;
    return o;
}

TEST(Coherence, IncrementalEqualsFullAndAnyThreadCount) {
    const auto tornado = make_analytic_field("tornado", {});
    const VectorField field = tornado->sample_grid({24, 24, 24}, 2);
    const std::vector<Streamline> lines = tornado_lines(field);
    const VoxelGrid grid = VoxelGrid::of(field);

    NearestLineField full(grid);
    CoherenceVolume c_full(field, grid);
    full.add_lines(lines);
    c_full.update_all(full);

    for (int threads : {1, 3}) {
        NearestLineField step(grid, nearest_on(threads));
        CoherenceVolume c_step(field, grid, coherence_on(threads));
        for (const Streamline& l : lines) c_step.update(step, step.add_line(l));
        EXPECT_EQ(std::memcmp(c_full.coherence().data(), c_step.coherence().data(),
                              grid.count() * sizeof(float)),
                  0);
        EXPECT_EQ(c_full.state(), c_step.state());
        const CoherenceStats a = c_full.stats(0.766), b = c_step.stats(0.766);
        EXPECT_EQ(a.mean, b.mean);
        EXPECT_EQ(a.below, b.below);
        EXPECT_EQ(c_full.lowest(50, 0.766), c_step.lowest(50, 0.766));
    }
    const CoherenceStats s = c_full.stats(0.766);
    EXPECT_GT(s.mean, 0.0);
    EXPECT_LE(s.mean, 1.0);
    for (float c : c_full.coherence()) {
        ASSERT_GE(c, -1.0f);
        ASSERT_LE(c, 1.0f);
    }
}

TEST(Coherence, UpdatedBlockByBlockWithTheNearestLinesItIsTheSameAsAfterThem) {
    // add_lines' visitor hands each block's changed voxels to update_voxels while the update
    // runs: the same bytes as a separate update afterwards, the same count, no lists kept.
    const auto tornado = make_analytic_field("tornado", {});
    const VectorField field = tornado->sample_grid({20, 22, 24}, 2);
    const std::vector<Streamline> lines = tornado_lines(field);
    const VoxelGrid grid = VoxelGrid::of(field);
    NearestLineField apart(grid);
    CoherenceVolume c_apart(field, grid);
    std::vector<std::size_t> counts;
    for (const Streamline& l : lines) {
        const NearestLineUpdate u = apart.add_line(l);
        counts.push_back(u.changed_count(grid.count()));
        c_apart.update(apart, u);
    }
    for (int threads : {1, 2, 3}) {
        NearestLineField together(grid, nearest_on(threads));
        CoherenceVolume c_together(field, grid, coherence_on(threads));
        std::vector<int> seen(grid.count(), 0);
        for (std::size_t i = 0; i < lines.size(); ++i) {
            std::fill(seen.begin(), seen.end(), 0);
            const NearestLineUpdate u =
                together.add_lines({&lines[i], 1}, [&](std::span<const std::uint32_t> voxels) {
                    for (std::uint32_t v : voxels) ++seen[v];  // each voxel in one block
                    c_together.update_voxels(together, voxels);
                });
            EXPECT_EQ(u.changed_count(grid.count()), counts[i]) << i;
            EXPECT_TRUE(u.changed.empty());
            std::size_t visited = 0;
            for (int n : seen) {
                ASSERT_LE(n, 1);
                visited += std::size_t(n);
            }
            EXPECT_EQ(visited, counts[i]) << i;
        }
        EXPECT_EQ(std::memcmp(c_apart.coherence().data(), c_together.coherence().data(),
                              grid.count() * sizeof(float)),
                  0);
        EXPECT_EQ(c_apart.state(), c_together.state());
        EXPECT_EQ(apart.segment_id(), together.segment_id());
    }
}

TEST(Coherence, BlockByBlockGivesTheVoxelByVoxelBytesOnMaskedVoxelsAndCancellingTangents) {
    // update_voxels takes two voxels at a time where nothing is special; masked voxels, zero
    // field vectors and a segment whose end tangents cancel (eq. 1 falls back to its direction)
    // go one at a time. Every case must give compute()'s bytes.
    const Dims d{14, 11, 9};
    std::vector<float> data;
    for (int k = 0; k < d.z; ++k) {
        for (int j = 0; j < d.y; ++j) {
            for (int i = 0; i < d.x; ++i) {
                const bool nan = i > 10 && j > 7, zero = (i + 2 * j + 3 * k) % 17 == 0;
                data.push_back(nan ? NAN : zero ? 0.0f : float(std::cos(0.4 * i + 0.1 * k)));
                data.push_back(zero ? 0.0f : float(std::sin(0.3 * j - 0.2 * i)));
                data.push_back(zero ? 0.0f : float(0.5 + 0.05 * k));
            }
        }
    }
    const VectorField field(d, {0, 0, 0}, {1, 1, 1}, std::move(data));
    const VoxelGrid grid = VoxelGrid::of(field);
    // A line whose field vector turns back along its first segment (the voxels at x = 3 see
    // t = 0.5 exactly, where eq. 1's interpolation is zero), and two ordinary ones.
    Streamline back;
    for (const auto& [p, v] : {std::pair{Vec3{1, 2, 3}, Vec3{1, 0, 0}},
                               {Vec3{5, 2, 3}, {-1, 0, 0}},
                               {Vec3{9, 7, 5}, {0, 1, 0}}}) {
        StreamlinePoint q;
        q.position = p;
        q.velocity = v;
        back.points.push_back(q);
    }
    const std::vector<Streamline> lines = {back, straight({0, 9, 1}, {13, 3, 8}),
                                           straight({12, 0, 0}, {2, 10, 8})};
    for (const VoxelGrid& g : {grid, VoxelGrid::spanning(field.bounds(), {17, 10, 12})}) {
        NearestLineField a(g), b(g);
        CoherenceVolume one(field, g), two(field, g);
        EXPECT_EQ(one.reads_field(), g == grid);
        for (const Streamline& l : lines) {
            one.update(a, a.add_line(l));
            EXPECT_TRUE(two.add_lines(b, {&l, 1}).changed.empty());  // update_voxels per block
        }
        EXPECT_EQ(
            std::memcmp(one.coherence().data(), two.coherence().data(), g.count() * sizeof(float)),
            0);
        EXPECT_EQ(one.state(), two.state());
        if (g == grid) {
            const std::size_t v = g.index(3, 2, 3);  // on the turning segment, at its middle
            EXPECT_EQ(b.line_of(v), 0);
            EXPECT_EQ(b.segment_of(v), 0);
            EXPECT_EQ(b.t()[v], 0.5f);
            EXPECT_EQ(b.tangent(v), (Vec3{1, 0, 0}));  // the segment's own direction
            EXPECT_EQ(two.state()[v], VoxelState::Valid);
        }
        std::size_t masked = 0, valid = 0;
        for (VoxelState s : two.state()) {
            masked += s == VoxelState::InvalidValue || s == VoxelState::ZeroVector;
            valid += s == VoxelState::Valid;
        }
        EXPECT_GT(masked, 0u);
        EXPECT_GT(valid, g.count() / 2);
    }
}

TEST(Coherence, LowestIsTheStartOfASortOfEveryVoxelBelowTheThreshold) {
    // Many equal values (ties by index), a taken mask, and k from 1 to past the count: each
    // chunk's running cut must keep exactly what a sort of every eligible voxel would.
    const VectorField field = turning_field({33, 17, 9}, kPi / 6);
    const VoxelGrid grid = VoxelGrid::of(field);
    NearestLineField nearest(grid);
    CoherenceVolume coherence(field, grid);
    coherence.update(nearest, nearest.add_line(straight({-1, 3.3, 2}, {40, 3.3, 2})));
    std::vector<std::uint8_t> taken(grid.count(), 0);
    for (std::size_t v = 0; v < taken.size(); v += 7) taken[v] = 1;
    for (const double threshold : {0.9, 0.0, -0.5}) {
        std::vector<std::pair<float, std::uint32_t>> all;
        for (std::size_t v = 0; v < grid.count(); ++v) {
            if (coherence.coherence()[v] < threshold && !taken[v])
                all.push_back({coherence.coherence()[v], std::uint32_t(v)});
        }
        std::sort(all.begin(), all.end());
        ASSERT_GT(all.size(), 200u);
        for (const std::size_t k : {std::size_t(1), std::size_t(3), std::size_t(40),
                                    std::size_t(150), all.size(), all.size() + 5}) {
            const std::vector<std::uint32_t> low = coherence.lowest(k, threshold, taken);
            ASSERT_EQ(low.size(), std::min(k, all.size()));
            for (std::size_t i = 0; i < low.size(); ++i) ASSERT_EQ(low[i], all[i].second) << k;
        }
    }
}

// The field's samples at its own grid points, as any sampler (not a VectorField) gives them.
struct OwnSamples final : FieldSampler {
    const VectorField& f;
    explicit OwnSamples(const VectorField& field) : f(field) {}
    SampleStatus sample(const Vec3& p, Vec3* v) const override {
        int ijk[3];
        for (int a = 0; a < 3; ++a) {
            ijk[a] = int(std::lround((p[a] - f.origin()[a]) / f.spacing()[a]));
            if (ijk[a] < 0 || ijk[a] >= f.dims()[a]) return SampleStatus::OutOfDomain;
        }
        *v = f.at(ijk[0], ijk[1], ijk[2]);
        return f.valid(ijk[0], ijk[1], ijk[2]) ? SampleStatus::Ok : SampleStatus::Invalid;
    }
    Box bounds() const override { return f.bounds(); }
    Vec3 cell_size() const override { return f.cell_size(); }
    double distance_to_cell_face(const Vec3& p, const Vec3& d) const override {
        return f.distance_to_cell_face(p, d);
    }
    double max_speed() const override { return f.max_speed(); }
};

TEST(Coherence, OnTheFieldsOwnGridItReadsTheFieldAndGivesTheCachedBytes) {
    const auto tornado = make_analytic_field("tornado", {});
    const VectorField field = tornado->sample_grid({20, 18, 16}, 2);
    IntegrationOptions o;
    o.max_steps = 200;
    o.compute_up = false;
    const std::vector<Streamline> lines =
        trace_streamlines(field, {{0.3, 0.4, 0.2}, {0.6, 0.5, 0.5}}, o, 2);
    const VoxelGrid grid = VoxelGrid::of(field);
    NearestLineField nearest(grid);
    const NearestLineUpdate first = nearest.add_line(lines[0]);
    CoherenceVolume own(field, grid);
    const OwnSamples samples(field);
    CoherenceVolume cached(samples, grid);
    EXPECT_TRUE(own.reads_field());
    EXPECT_FALSE(cached.reads_field());
    // 5 bytes a voxel against 17: the direction is not copied.
    EXPECT_EQ(own.memory_bytes(), grid.count() * CoherenceVolume::bytes_per_voxel(true));
    EXPECT_EQ(cached.memory_bytes(), grid.count() * CoherenceVolume::bytes_per_voxel(false));
    own.update(nearest, first);
    cached.update(nearest, first);
    const NearestLineUpdate second = nearest.add_line(lines[1]);
    own.update(nearest, second);
    cached.update(nearest, second);
    // Bit for bit (a compiler that dropped the float rounding of the direction would differ
    // in the last bits of about a quarter of the voxels).
    EXPECT_EQ(std::memcmp(own.coherence().data(), cached.coherence().data(),
                          grid.count() * sizeof(float)),
              0);
    EXPECT_EQ(own.state(), cached.state());
}

std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Coherence, WritesVtiThatReadsBack) {
    const VectorField field = turning_field({5, 4, 3}, kPi / 6);
    const VoxelGrid grid = VoxelGrid::of(field);
    NearestLineField nearest(grid);
    CoherenceVolume coherence(field, grid);
    coherence.update(nearest, nearest.add_line(straight({-1, 1, 1}, {6, 1, 1})));
    const fs::path dir =
        fs::temp_directory_path() / ("tracevol_coherence_" + std::to_string(::getpid()));
    const std::string path = (dir / "coherence.vti").string();
    write_coherence_vti(path, nearest, coherence);
    ReadOptions ro;
    ro.array_name = "tangent";
    const VectorField back = read_vti(path, ro);
    EXPECT_EQ(back.dims(), grid.dims);
    const std::vector<float> tangent = nearest.tangent_volume();
    EXPECT_EQ(back.data(), tangent);
    // The arrays computed while writing hold what the whole volumes do.
    const std::string file = read_file(path);
    for (const auto& [name, values] : {std::pair{"line", nearest.line_volume()},
                                       std::pair{"segment", nearest.segment_volume()}}) {
        const std::string key = std::string("Name=\"") + name + "\" format=\"appended\" offset=\"";
        const std::size_t at = file.find(key);
        ASSERT_NE(at, std::string::npos) << name;
        const std::size_t offset = std::stoull(file.substr(at + key.size()));
        const std::size_t data = file.find("<AppendedData encoding=\"raw\">\n   _") + 34;
        std::vector<std::int32_t> back(values.size());
        std::memcpy(back.data(), file.data() + data + offset + 8, back.size() * 4);
        EXPECT_EQ(back, values) << name;
    }
    fs::remove_all(dir);
}

}  // namespace
}  // namespace tracevol
