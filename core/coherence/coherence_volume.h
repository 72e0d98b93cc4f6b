// CoherenceVolume: the vector coherence c = v̂_p · v̂_s of eq. (1) on every voxel (paper §3.1):
// v̂_p the unit field vector at the voxel, v̂_s the unit tangent at its nearest streamline point
// (NearestLineField). Voxels where the field is invalid, zero or outside the domain are marked
// and left out of every statistic; the seeding loop takes the lowest-coherence voxels from here.
// Depends on nearest_line_field.h and core/field.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/coherence/nearest_line_field.h"
#include "core/coherence/voxel_grid.h"
#include "core/field/field_sampler.h"
#include "core/field/vector_field.h"
#include "core/util/stage_control.h"

namespace tracevol {

enum class VoxelState : std::uint8_t {
    Valid = 0,         // coherence defined
    NoLine = 1,        // field fine, but the streamline set is still empty
    ZeroVector = 2,    // |v| below CoherenceOptions::zero_speed of the maximum speed
    InvalidValue = 3,  // the field holds NaN or Inf here
    OutOfDomain = 4,   // the voxel lies outside the field's domain
};

struct CoherenceOptions {
    // A field vector shorter than this fraction of the field's maximum speed has no direction.
    double zero_speed = 1e-6;
    int threads = 0;  // 0 = all hardware threads; the result does not depend on it
    std::uint64_t memory_limit = kDefaultMemoryLimit;
    // The volume is charged to the budget (released when it goes); the build and the updates
    // look at the flag every slice or chunk of voxels and then throw Error(Cancelled) (the
    // volume is then unusable).
    StageControl control;
};

struct CoherenceStats {
    std::size_t valid = 0;      // voxels in state Valid
    double mean = 0;            // mean coherence over them (0 when there are none)
    std::size_t below = 0;      // of them, those with c < threshold
    double fraction_below = 0;  // below / valid (0 when there are none)
};

class CoherenceVolume {
public:
    // Samples the field's direction at every voxel of `grid` once and keeps it (12 bytes per
    // voxel). On the field's own grid (a VectorField with the same VoxelGrid) the samples are
    // the field's own vectors, so nothing is copied: the updates read the field, which must
    // then outlive them (the statistics and the arrays never read it). Throws
    // Error(LimitExceeded) past options.memory_limit.
    CoherenceVolume(const FieldSampler& field, const VoxelGrid& grid,
                    const CoherenceOptions& options = {});
    // Move-only: it holds a charge on the budget.

    // After nearest.add_lines(): recomputes the voxels that update says changed (add_lines
    // below does both at once).
    void update(const NearestLineField& nearest, const NearestLineUpdate& update);
    void update(const NearestLineField& nearest, std::span<const std::uint32_t> changed);
    // Recomputes every voxel.
    void update_all(const NearestLineField& nearest);
    // Recomputes `voxels` on the calling thread: for NearestLineField::add_lines' visitor,
    // which hands over each block's changed voxels while they are in cache (calls for
    // different voxels may run at once).
    void update_voxels(const NearestLineField& nearest, std::span<const std::uint32_t> voxels);
    // nearest.add_lines(lines) with each block's changed voxels recomputed here as soon as the
    // block is updated (one pass over the volumes, no changed lists); the same bytes as
    // update(nearest, nearest.add_lines(lines)). The update returned holds no lists.
    NearestLineUpdate add_lines(NearestLineField& nearest, std::span<const Streamline> lines);

    const VoxelGrid& grid() const { return grid_; }
    int threads() const { return options_.threads; }
    // In [-1, 1] on Valid voxels; 1 elsewhere, so a masked voxel never looks incoherent and a
    // renderer's alpha k (1 - c) / 2 leaves it clear.
    const std::vector<float>& coherence() const { return coherence_; }
    const std::vector<VoxelState>& state() const { return state_; }

    // Mean over Valid voxels and the share below `threshold` (the seeding loop's cos(theta)).
    // Summed in fixed slices, so the same bits for any thread count.
    CoherenceStats stats(double threshold) const;

    // Up to k Valid voxels with c < threshold, lowest coherence first (the paper's priority
    // key w = 1 - c), ties by voxel index; voxels with taken[v] != 0 are skipped (`taken` is
    // empty or has one entry per voxel).
    std::vector<std::uint32_t> lowest(std::size_t k, double threshold,
                                      std::span<const std::uint8_t> taken = {}) const;

    // Bytes per voxel held here: coherence and state, and on a grid other than the field's
    // own the cached unit field direction.
    static constexpr std::size_t kBytesPerVoxel = 4 + 1;
    static constexpr std::size_t kDirectionBytesPerVoxel = 12;
    static std::size_t bytes_per_voxel(bool own_grid) {
        return kBytesPerVoxel + (own_grid ? 0 : kDirectionBytesPerVoxel);
    }
    // Whether the field's own vectors serve as the directions (no cache).
    bool reads_field() const { return own_ != nullptr; }
    std::size_t memory_bytes() const;

private:
    void compute(const NearestLineField& nearest, std::size_t voxel);
    Vec3 direction(std::size_t voxel) const;

    VoxelGrid grid_;
    CoherenceOptions options_;
    HeldCharge charged_;
    const VectorField* own_ = nullptr;  // the field, on its own grid
    std::vector<float> direction_;      // otherwise its unit vector, 3 per voxel (zero if masked)
    std::vector<float> coherence_;
    std::vector<VoxelState> state_;
};

// The nearest-line and coherence volumes as one VTK image (.vti) for ParaView: point arrays
// coherence, distance, t, line, segment, state and tangent.
// `shift` is added to the grid's origin in the file (volumes built relative to the box corner).
void write_coherence_vti(const std::string& path, const NearestLineField& nearest,
                         const CoherenceVolume& coherence, Vec3 shift = {});

}  // namespace tracevol
