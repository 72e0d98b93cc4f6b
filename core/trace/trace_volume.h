// TraceVolume: the paper's trace volume (§3.3). Per voxel the four-tuple (d, l, U, V): the
// distance to the nearest streamline segment, the line parameter l at the nearest point, and
// the voxel's coordinates in the local frame there (eq. 3-4). It is a band-limited field: exact
// wherever the nearest segment is closer than `band`, empty beyond. Normals (eq. 6) are a
// separate volume built only on request. Depends on core/coherence (SegmentTable, VoxelGrid),
// core/streamline and core/util (stage_control.h: cancelling a build, its memory budget).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/coherence/voxel_grid.h"
#include "core/io/file_bytes.h"
#include "core/streamline/streamline.h"
#include "core/util/stage_control.h"

namespace tracevol {

struct TraceVolumeOptions {
    // World units: voxels at least this far from every segment are empty. For rendering use
    // render_band() of the largest thickness, never less than the thickness T: empty voxels
    // hold d = band, which a raycaster testing d < T would draw. The cost grows with band^2.
    double band = 0;
    int threads = 0;  // 0 = all hardware threads; the result does not depend on it
    // Refuse grids whose volume (and build scratch) would need more than this.
    std::uint64_t memory_limit = kDefaultMemoryLimit;
    // The build charges its scratch (released at its end) and the volume's arrays (kept: the
    // caller owns them) to the budget, and looks at the flag between blocks of voxels.
    StageControl control;
};

// Voxels are those of `grid` (x fastest). A voxel is inside when its nearest segment is closer
// than band (line >= 0); then d is that distance, ties going to the lowest line, then segment.
// Empty voxels hold d = band, l = U = V = 0, line = -1, so d = min(true distance, band) on the
// whole grid (continuous, which keeps trilinear filtering sane) and `d >= band` is the
// renderer's outside test (an inside voxel within float rounding of band may pass it too; eq. 5
// gives it alpha 0 when band >= T + t).
//
// The frame at the nearest point p' = a + t (b - a): t̂ the tangent of eq. (1) (interpolated
// unit field vectors, or the segment's direction where they cancel), û the interpolated up
// vector re-orthogonalised against t̂ and normalised, x̂ = û × t̂, so that (x̂, û, t̂) is
// right-handed; then U = (p - p')·x̂ and V = (p - p')·û (eq. 4) and l = l_a + t (l_b - l_a).
// Where the up vectors give no direction (lines traced without them, or û parallel to t̂), û
// falls back to the world axis least aligned with t̂, made perpendicular to it.
struct TraceVolume {
    // float32 d, l, U, V and int32 line.
    static constexpr std::size_t kBytesPerVoxel = 20;
    // rgba16f(): four binary16 values.
    static constexpr std::size_t kHalfBytesPerVoxel = 8;

    VoxelGrid grid;
    float band = 0;
    std::vector<float> d, l, u, v;
    std::vector<std::int32_t> line;  // nearest line, -1 where empty
    std::size_t segments = 0;        // segments the volume was built from
    std::size_t inside = 0;          // voxels with line >= 0

    // Interleaved (d, l, U, V) as IEEE binary16 (round to nearest even), for a GL RGBA16F 3D
    // texture: kHalfBytesPerVoxel bytes per voxel, x fastest. Empty voxels hold d =
    // float_to_half_up(band), so that `d >= band` still holds for them against the float band.
    // d, U and V are divided by `unit` first (the raycaster's frame, RaycastVolumes::unit), so
    // that binary16 keeps its 11 bits whatever the field's scale: in world units a box of
    // 1e-4 would leave d subnormal, one of 1e5 beyond 65504.
    std::vector<std::uint16_t> rgba16f(int threads = 0, double unit = 1) const;
    // Bytes held by the arrays.
    std::size_t memory_bytes() const;
};

// The band a raycaster needs to draw tubes of thickness T (world units) from a volume on
// `grid`: draw_reach(T) plus one voxel diagonal plus the largest spacing (and binary16's
// rounding). A sample is drawn where the filtered d is below draw_reach, so one corner of its
// trilinear cell has d below it and every other corner below it + one diagonal; eq. (6)'s
// differences at those corners reach one spacing further. With this band all of them hold exact values. With a band of T
// the outer corners would hold the empty voxel's (T, 0, 0, 0): l, U and V pulled towards 0
// and the normals bent in a shell about a voxel deep under the surface, in a pattern that
// follows the voxels (stepped strips, a fixed wood-grain of arcs; docs/accuracy.md).
double render_band(double thickness, const VoxelGrid& grid);

// How far trilinear filtering moves a tube's edge inwards, in world units. The filtered distance
// to a line exceeds the true one by about h^2 / (12 r) on average over a cell (the Laplacian of
// the distance to a line is 1/r, and linear interpolation over a spacing h errs by h^2/12 of the
// second derivative on average; h^2 the mean of the squared spacings), so the surface where the
// filtered d is T lies inside the true tube: 0.07 voxels at the default 1.25 voxels, 8% fewer
// pixels than ParaView's tubes of the same radius (docs/paraview). A raycaster draws to
// filtered d < T + edge_bias(T, grid); at most a quarter voxel (thinner tubes are warned about).
double edge_bias(double thickness, const VoxelGrid& grid);

// The largest filtered d a raycaster draws at for tubes of thickness T: the edge (T plus its
// edge_bias) and half a voxel diagonal, to which a hard edge's anti-aliasing ramp, centred on
// the edge, may reach where a pixel is wider than a voxel.
double draw_reach(double thickness, const VoxelGrid& grid);

// The grid a raycaster draws tubes from: `grid` (the field's box) with whole voxels added on
// every side, as many as reach `band` past each face, along every axis with more than one
// voxel; the spacing and the voxels of `grid` stay where they were. A line that leaves the box
// ends at its face, and the volume then holds the round cap beyond it (lit, anti-aliased as
// every other edge is) instead of a flat cut at the box face with eq. (6)'s radial normals on it.
VoxelGrid render_grid(const VoxelGrid& grid, double band);

// Builds the trace volume of `lines` on `grid`. Throws Error(InvalidArgument) for a bad grid, a
// band that is not positive and finite, or a line with a non-finite position or l,
// Error(LimitExceeded) before allocating when the volume would exceed options.memory_limit or
// the budget, and Error(Cancelled) soon after options.control's flag is set.
TraceVolume build_trace_volume(const std::vector<Streamline>& lines, const VoxelGrid& grid,
                               const TraceVolumeOptions& options);
// The same into `out`, reusing its arrays' storage where it is large enough (a loop that
// rebuilds the volume, as the seeding loop does per iteration, then touches no new memory).
void build_trace_volume(const std::vector<Streamline>& lines, const VoxelGrid& grid,
                        const TraceVolumeOptions& options, TraceVolume& out);

// The gradient of d by central differences over one voxel per axis (eq. 6; one-sided on the
// grid's faces, 0 along an axis with one voxel), in world units: 3 floats per voxel (x, y, z),
// x fastest, unnormalised (normalise after filtering). About unit length inside the band away
// from the lines; zero where the band's clamp makes d flat. 12 bytes per voxel; convert with
// floats_to_half() for an RGB16F texture (6 bytes per voxel).
// With a control: charges the gradient's bytes (kept by the caller), looks at the flag every
// slice and throws Error(Cancelled) then.
std::vector<float> distance_gradient(const TraceVolume& volume, int threads = 0,
                                     const StageControl& control = {});

// A .vti with point arrays d, l, U, V and line (and the gradient as "gradient" when given), for
// ParaView. Throws Error(Io) when the file cannot be written.
// `shift` is added to the grid's origin in the file (the pipeline builds volumes relative to
// the field's box corner and writes them in world coordinates).
void write_trace_volume_vti(const std::string& path, const TraceVolume& volume,
                            const std::vector<float>* gradient = nullptr, Vec3 shift = {});

}  // namespace tracevol
