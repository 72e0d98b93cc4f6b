// Tests of NearestLineField against brute force (every voxel against every segment, with its
// own distance formula), incremental updates against full rebuilds byte for byte, thread-count
// independence, eq. (1) tangents and the memory check.
#include "core/coherence/nearest_line_field.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <set>

#include "core/field/builtin/analytic_field.h"
#include "core/streamline/tracer.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

// A line through `pts`; the field vector at each point is the line's own direction (or `vel`).
Streamline polyline(const std::vector<Vec3>& pts, std::vector<Vec3> vel = {}) {
    Streamline s;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        StreamlinePoint p;
        p.position = pts[i];
        if (!vel.empty()) {
            p.velocity = vel[i];
        } else if (pts.size() > 1) {
            p.velocity = i + 1 < pts.size() ? pts[i + 1] - pts[i] : pts[i] - pts[i - 1];
        }
        s.points.push_back(p);
    }
    return s;
}

struct BruteForce {
    std::vector<double> d;       // least distance per voxel
    std::vector<double> margin;  // to the second nearest segment (another id)
    std::vector<int> line, seg;
};

// Every voxel against every segment, with the textbook formula (a division, not the library's
// stored inverse), so that agreement is not agreement with itself.
BruteForce brute_force(const VoxelGrid& g, const std::vector<Streamline>& lines) {
    BruteForce b;
    const std::size_t n = g.count();
    b.d.assign(n, std::numeric_limits<double>::infinity());
    b.margin.assign(n, std::numeric_limits<double>::infinity());
    b.line.assign(n, -1);
    b.seg.assign(n, -1);
    for (int k = 0; k < g.dims.z; ++k) {
        for (int j = 0; j < g.dims.y; ++j) {
            for (int i = 0; i < g.dims.x; ++i) {
                const std::size_t v = g.index(i, j, k);
                const Vec3 p = g.position(i, j, k);
                for (std::size_t l = 0; l < lines.size(); ++l) {
                    const auto& pts = lines[l].points;
                    const std::size_t segs = pts.size() < 2 ? pts.size() : pts.size() - 1;
                    for (std::size_t s = 0; s < segs; ++s) {
                        const Vec3 a = pts[s].position;
                        const Vec3 ab = (pts.size() == 1 ? a : pts[s + 1].position) - a;
                        const double len2 = dot(ab, ab);
                        const double t =
                            len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
                        const double d = distance(p, a + ab * t);
                        if (d < b.d[v]) {
                            b.margin[v] = b.d[v] - d;
                            b.d[v] = d;
                            b.line[v] = int(l);
                            b.seg[v] = int(s);
                        } else {
                            b.margin[v] = std::min(b.margin[v], d - b.d[v]);
                        }
                    }
                }
            }
        }
    }
    return b;
}

// Compares with brute force: the distance within 1e-4 voxel everywhere (the issue asks for it
// on 99.9% of voxels and 0.5 voxel elsewhere; an exact method should meet it on all), and the
// same segment wherever the runner-up is more than 1e-9 voxel farther (closer than that, the
// two formulas' rounding may order them differently).
void expect_matches_brute_force(const NearestLineField& f, const std::vector<Streamline>& lines) {
    const VoxelGrid& g = f.grid();
    const BruteForce b = brute_force(g, lines);
    const double voxel = min_component(g.spacing);
    std::size_t exact = 0, same_segment = 0, unique = 0;
    double max_error = 0;
    for (std::size_t v = 0; v < g.count(); ++v) {
        const double err = std::abs(double(f.distance()[v]) - b.d[v]) / voxel;
        max_error = std::max(max_error, err);
        exact += err <= 1e-4;
        if (b.margin[v] > 1e-9 * voxel) {
            ++unique;
            same_segment += f.line_of(v) == b.line[v] && f.segment_of(v) == b.seg[v];
        }
    }
    EXPECT_EQ(exact, g.count()) << "max error " << max_error << " voxel";
    EXPECT_EQ(same_segment, unique);
    EXPECT_LT(max_error, 1e-5);
}

std::vector<Streamline> tornado_lines(int n, int count, int max_steps = 20000) {
    const auto field = make_analytic_field("tornado", {});
    const VectorField grid = field->sample_grid({n, n, n}, 2);
    std::vector<Vec3> seeds;
    for (int i = 0; i < count; ++i) {
        // A deterministic spread of seeds over the inner box.
        seeds.push_back({0.15 + 0.7 * std::fmod(0.37 * i + 0.11, 1.0),
                         0.15 + 0.7 * std::fmod(0.61 * i + 0.53, 1.0),
                         0.15 + 0.7 * std::fmod(0.23 * i + 0.29, 1.0)});
    }
    IntegrationOptions o;
    o.max_steps = max_steps;
    o.compute_up = false;
    return trace_streamlines(grid, seeds, o, 2);
}

VoxelGrid unit_grid(int n) { return VoxelGrid::spanning({{0, 0, 0}, {1, 1, 1}}, {n, n, n}); }

template <typename T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

void expect_same_bytes(const NearestLineField& a, const NearestLineField& b) {
    EXPECT_TRUE(same_bytes(a.segment_id(), b.segment_id()));
    EXPECT_TRUE(same_bytes(a.t(), b.t()));
    EXPECT_TRUE(same_bytes(a.distance(), b.distance()));
    EXPECT_TRUE(same_bytes(a.line_volume(), b.line_volume()));
    EXPECT_TRUE(same_bytes(a.segment_volume(), b.segment_volume()));
    EXPECT_TRUE(same_bytes(a.tangent_volume(), b.tangent_volume()));
}

TEST(NearestLine, MatchesBruteForceOnTornadoLines) {
    const std::vector<Streamline> lines = tornado_lines(24, 8, 200);
    NearestLineField f(unit_grid(24));
    const NearestLineUpdate u = f.add_lines(lines);
    EXPECT_TRUE(u.all_changed);
    expect_matches_brute_force(f, lines);
}

// Crossing lines, lines on and beyond the grid's boundary, zero-length segments, a single-point
// line, an empty line, one long diagonal segment and an exact duplicate, on an anisotropic grid
// that is not at the origin.
VoxelGrid edge_case_grid() { return {{28, 24, 20}, {-0.05, 0.02, 0.1}, {0.04, 0.045, 0.05}}; }

std::vector<Streamline> edge_case_lines() {
    const VoxelGrid g = edge_case_grid();
    return {
        polyline({{0.1, 0.5, 0.5}, {0.5, 0.5, 0.5}, {0.9, 0.5, 0.5}}),
        polyline({{0.5, 0.1, 0.5}, {0.5, 0.5, 0.5}, {0.5, 0.9, 0.5}}),  // crosses line 0
        polyline({{0.2, 0.2, 0.8}, {0.8, 0.8, 0.2}}),                   // passes between them
        // Along two edges of the grid, through its corner voxels.
        polyline({g.position(0, 0, 0), g.position(27, 0, 0), g.position(27, 23, 0)}),
        polyline({{-0.5, 0.3, 0.3}, {0.3, 0.3, 1.4}}),  // partly outside
        polyline({{0.3, 0.7, 0.2}, {0.3, 0.7, 0.2}, {0.35, 0.75, 0.25}, {0.35, 0.75, 0.25}}),
        polyline({{0.7, 0.2, 0.3}}),                         // a single point
        polyline({}),                                        // no point: takes index 7, no segment
        polyline({{0.05, 0.95, 0.05}, {0.95, 0.05, 0.95}}),  // one long diagonal
        polyline({{0.2, 0.2, 0.8}, {0.8, 0.8, 0.2}}),        // duplicate of line 2
    };
}

TEST(NearestLine, MatchesBruteForceOnEdgeCases) {
    const std::vector<Streamline> lines = edge_case_lines();
    NearestLineField f(edge_case_grid());
    f.add_lines(lines);
    EXPECT_EQ(f.line_count(), 10);
    expect_matches_brute_force(f, lines);
    // Exact ties go to the lower line: the duplicate never wins.
    for (std::size_t v = 0; v < f.grid().count(); ++v) EXPECT_NE(f.line_of(v), 9);
    for (std::size_t v = 0; v < f.grid().count(); ++v) {
        ASSERT_GE(f.t()[v], 0.0f);
        ASSERT_LE(f.t()[v], 1.0f);
    }
    // One line at a time, in either order of arrival within the set, gives the same bytes.
    NearestLineField step(edge_case_grid());
    for (const Streamline& l : lines) step.add_line(l);
    expect_same_bytes(f, step);
}

TEST(NearestLine, LinesThroughVoxelCentres) {
    // Node centres exactly on (or within rounding of) a segment leave the direction from its
    // nearest point to them undefined; the bounds must not trust it. Diagonals through grid
    // points and cell centres, added one at a time (without the guard most of these sets give
    // an update that misses voxels).
    for (int n : {16, 20}) {
        for (double a : {0.1, 0.15, 0.2, 0.3}) {
            const std::vector<Streamline> lines = {
                polyline({{0.5, 0.5, 0}, {0.5, 0.5, 1}}),
                polyline({{0.2, 0.1, 0.3}, {0.8, 0.9, 0.6}}),
                polyline({{a, 1 - a, a}, {1 - a, a, 1 - a}}),
                polyline({{a, a, a}, {1 - a, 1 - a, 1 - a}}),
                polyline({{1 - a, a, a}, {a, 1 - a, 1 - a}}),
            };
            NearestLineField full(unit_grid(n));
            full.add_lines(lines);
            expect_matches_brute_force(full, lines);
            NearestLineField step(unit_grid(n));
            for (const Streamline& l : lines) step.add_line(l);
            expect_same_bytes(full, step);
        }
    }
}

TEST(NearestLine, IncrementalEqualsFullRebuild) {
    std::vector<Streamline> lines = tornado_lines(32, 4, 300);
    lines.push_back(edge_case_lines()[8]);
    NearestLineField full(unit_grid(32));
    full.add_lines(lines);

    NearestLineField step(unit_grid(32));
    step.add_line(lines[0]);
    for (std::size_t l = 1; l < lines.size(); ++l) {
        const std::vector<std::int32_t> before = step.segment_id();
        const NearestLineUpdate u = step.add_line(lines[l]);
        EXPECT_FALSE(u.all_changed);
        // The changed list is exactly the voxels whose nearest segment changed, each once.
        const std::vector<std::uint32_t> changed = u.changed_voxels();
        std::set<std::uint32_t> listed(changed.begin(), changed.end());
        EXPECT_EQ(listed.size(), changed.size());
        EXPECT_EQ(u.changed_count(before.size()), changed.size());
        std::size_t differ = 0;
        for (std::size_t v = 0; v < before.size(); ++v) {
            if (before[v] != step.segment_id()[v]) {
                ++differ;
                EXPECT_TRUE(listed.count(static_cast<std::uint32_t>(v)));
            }
        }
        EXPECT_EQ(differ, changed.size());
        EXPECT_GT(differ, 0u);
        EXPECT_LT(differ, before.size());
    }
    expect_same_bytes(full, step);

    // Two batches give the same bytes as well.
    NearestLineField batches(unit_grid(32));
    batches.add_lines(std::span(lines).first(2));
    batches.add_lines(std::span(lines).subspan(2));
    expect_same_bytes(full, batches);
}

TEST(NearestLine, SameBytesForAnyThreadCount) {
    const std::vector<Streamline> lines = tornado_lines(32, 5, 300);
    std::vector<NearestLineField> fields;
    std::vector<std::vector<std::uint32_t>> changed;
    for (int threads : {1, 2, 5}) {
        NearestLineOptions o;
        o.threads = threads;
        fields.emplace_back(unit_grid(32), o);
        fields.back().add_lines(std::span(lines).first(4));
        changed.push_back(fields.back().add_line(lines[4]).changed_voxels());
    }
    for (std::size_t i = 1; i < fields.size(); ++i) {
        expect_same_bytes(fields[0], fields[i]);
        EXPECT_EQ(changed[0], changed[i]);
    }
}

TEST(NearestLine, TangentInterpolatesUnitTangents) {
    // eq. (1): the unit tangents at the ends (here x and y, the second from a longer vector) are
    // interpolated at t and normalised.
    NearestLineField f({{5, 3, 1}, {0, 1, 0}, {0.25, 1, 1}});
    f.add_line(polyline({{0, 0, 0}, {1, 0, 0}}, {{1, 0, 0}, {0, 2, 0}}));
    const std::size_t mid = f.grid().index(2, 0, 0);  // x = 0.5, one unit off the line
    EXPECT_FLOAT_EQ(f.t()[mid], 0.5f);
    EXPECT_FLOAT_EQ(f.distance()[mid], 1.0f);
    const Vec3 t = f.tangent(mid);
    EXPECT_NEAR(t.x, std::sqrt(0.5), 1e-7);
    EXPECT_NEAR(t.y, std::sqrt(0.5), 1e-7);
    const Vec3 end = f.tangent(f.grid().index(4, 0, 0));  // x = 1: t = 1
    EXPECT_NEAR(end.y, 1, 1e-12);
    // A zero field vector at an end falls back to the line's direction.
    NearestLineField g({{3, 1, 1}, {0, 1, 0}, {0.5, 1, 1}});
    g.add_line(polyline({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}, {0, 0, 0}}));
    EXPECT_NEAR(g.tangent(1).x, 1, 1e-12);
}

TEST(NearestLine, EmptySetAndEmptyLines) {
    NearestLineField f(unit_grid(6));
    EXPECT_EQ(f.segment_id()[0], -1);
    EXPECT_EQ(f.distance()[0], NearestLineField::kNoDistance);
    const Streamline none;
    const NearestLineUpdate u = f.add_line(none);
    EXPECT_FALSE(u.all_changed);
    EXPECT_TRUE(u.changed.empty());
    EXPECT_EQ(u.changed_count(10), 0u);
    EXPECT_EQ(f.line_count(), 1);
    EXPECT_EQ(f.line_of(0), -1);
    const NearestLineUpdate w = f.add_line(polyline({{0.5, 0.5, 0.5}}));
    EXPECT_TRUE(w.all_changed);
    EXPECT_EQ(f.line_of(0), 1);  // line indices count the empty line
    EXPECT_NEAR(f.distance()[0], std::sqrt(0.75), 1e-6);
}

TEST(NearestLine, ChargesItsVolumesAndSegmentsAndStopsWhenCancelled) {
    std::vector<Vec3> pts;
    for (int i = 0; i <= 10; ++i) pts.push_back(Vec3{1, 1, 1} * (i / 10.0));
    const std::vector<Streamline> lines = {polyline(pts)};  // 10 segments
    const VoxelGrid g = VoxelGrid::spanning({{0, 0, 0}, {1, 1, 1}}, {16, 16, 16});
    MemoryBudget budget(std::uint64_t(1) << 30);
    std::atomic<bool> cancel{false};
    NearestLineOptions o;
    o.control = {&cancel, &budget};
    {
        NearestLineField field(g, o);
        field.add_lines(lines);
        EXPECT_EQ(budget.used(), g.count() * NearestLineField::kBytesPerVoxel +
                                     10 * SegmentTable::kBytesPerSegment);
        cancel = true;
        try {
            field.add_lines(lines);
            FAIL() << "not cancelled";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
        }
    }
    EXPECT_EQ(budget.used(), 0u);  // released with the field
}

TEST(NearestLine, RefusesAbsurdGridsAndBadInput) {
    EXPECT_THROW(NearestLineField({{100000, 100000, 100000}, {0, 0, 0}, {1, 1, 1}}), Error);
    NearestLineOptions small;
    small.memory_limit = 1000;
    try {
        NearestLineField f(unit_grid(16), small);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded);
    }
    try {
        NearestLineField f({{4, 4, 4}, {0, 0, 0}, {1, 0, 1}});
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
    }
    NearestLineField f(unit_grid(4));
    const std::vector<Streamline> bad = {polyline({{0, 0, 0}, {1, 0, 0}}),
                                         polyline({{0, 0, 0}, {NAN, 0, 0}})};
    EXPECT_THROW(f.add_lines(bad), Error);
    EXPECT_EQ(f.line_count(), 0);  // the good line went back out with the bad one
    EXPECT_EQ(f.segments().size(), 0u);
}

}  // namespace
}  // namespace tracevol
