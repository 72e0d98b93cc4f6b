// NearestLineField: for every voxel of a grid, the exact nearest segment of a growing
// streamline set (paper §3.1): its line and segment, the parameter t of the nearest point, the
// distance and (derived) the tangent there by eq. (1). Lines are added incrementally and only
// the voxels whose nearest segment changes are touched; the result is bit-for-bit the full
// rebuild's, for any thread count. Depends on segment_grid.h, voxel_grid.h and core/util.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <vector>

#include "core/coherence/segment_grid.h"
#include "core/coherence/voxel_grid.h"
#include "core/io/file_bytes.h"
#include "core/streamline/streamline.h"
#include "core/util/stage_control.h"

namespace tracevol {

struct NearestLineOptions {
    int threads = 0;  // 0 = all hardware threads; the result does not depend on it
    // Refuse grids whose volumes (and update buffers) would need more than this.
    std::uint64_t memory_limit = kDefaultMemoryLimit;
    // The volumes and every added segment are charged to the budget (and released when the
    // field goes); add_lines looks at the flag between blocks of voxels.
    StageControl control;
};

struct NearestLineUpdate {
    // Every voxel changed (the first segments arrived); `changed` is then left empty.
    bool all_changed = false;
    // Otherwise the voxels whose nearest segment changed, one list per block of the update's
    // traversal (blocks of 8^3 voxels, x fastest), in block order; the same lists for any
    // thread count. Kept apart, not joined, so that the lists are never held twice.
    // Left empty when add_lines was given a ChangedVoxels visitor.
    std::vector<std::vector<std::uint32_t>> changed;
    std::size_t changed_total = 0;  // voxels whose nearest segment changed (not all_changed)
    std::size_t segments_added = 0;

    std::size_t changed_count(std::size_t voxels) const;
    // The lists joined, in order.
    std::vector<std::uint32_t> changed_voxels() const;
};

class NearestLineField {
public:
    // Distance of a voxel that has no line yet (the set is empty): finite, so it sorts and
    // prints, and larger than any real distance.
    static constexpr float kNoDistance = std::numeric_limits<float>::max();
    // What the field holds per voxel: segment id, t and distance.
    static constexpr std::size_t kBytesPerVoxel = 12;
    // The most an update adds transiently: one changed-list entry per voxel.
    static constexpr std::size_t kUpdateBytesPerVoxel = 4;
    // Voxels per edge of the blocks an update walks (each with one ring search and one
    // changed list).
    static constexpr int kBlock = 8;

    // An empty set on `grid`. Throws Error(InvalidArgument) for a bad grid and
    // Error(LimitExceeded) when the volumes would exceed options.memory_limit.
    // Move-only: it holds a charge on the budget.
    explicit NearestLineField(const VoxelGrid& grid, const NearestLineOptions& options = {});

    // Appends lines (their indices continue from line_count()) and updates the voxels they are
    // now nearest to. Any split of a set into add_lines calls gives the same bytes. Throws
    // Error(LimitExceeded) when the budget refuses the new segments (the set is then as it
    // was) and Error(Cancelled) when the flag was set (the field is then unusable).
    NearestLineUpdate add_lines(std::span<const Streamline> lines);
    // Called by add_lines for each block of voxels as soon as it is updated, on the thread
    // that updated it, with the block's voxels whose nearest segment changed (all of them on the
    // first build), so that what depends on them is recomputed while they are in cache (one
    // pass over the volumes instead of two, and no changed lists). Calls for different blocks
    // may run at once; a voxel belongs to one block. The update then holds no lists.
    using ChangedVoxels = std::function<void(std::span<const std::uint32_t> voxels)>;
    NearestLineUpdate add_lines(std::span<const Streamline> lines, const ChangedVoxels& visit);
    NearestLineUpdate add_line(const Streamline& line) { return add_lines({&line, 1}); }

    const VoxelGrid& grid() const { return grid_; }
    const SegmentTable& segments() const { return table_; }
    int line_count() const { return table_.line_count(); }

    // Per voxel, x fastest. segment_id indexes segments() and is -1 while the set has no
    // segment; ties between equally near segments go to the lowest (line, segment).
    const std::vector<std::int32_t>& segment_id() const { return segment_id_; }
    const std::vector<float>& t() const { return t_; }  // in [0, 1] along the segment
    // World units; kNoDistance without a line.
    const std::vector<float>& distance() const { return distance_; }

    std::int32_t line_of(std::size_t voxel) const {
        return segment_id_[voxel] < 0 ? -1 : table_.line[segment_id_[voxel]];
    }
    std::int32_t segment_of(std::size_t voxel) const {
        return segment_id_[voxel] < 0 ? -1 : table_.index[segment_id_[voxel]];
    }
    // eq. (1) at the voxel's nearest point; zero without a line.
    Vec3 tangent(std::size_t voxel) const {
        return segment_id_[voxel] < 0 ? Vec3{} : table_.tangent(segment_id_[voxel], t_[voxel]);
    }

    // Whole volumes of the derived values, for writing out (multithreaded).
    std::vector<std::int32_t> line_volume() const;
    std::vector<std::int32_t> segment_volume() const;
    std::vector<float> tangent_volume() const;  // 3 floats per voxel

    std::size_t memory_bytes() const;

private:
    VoxelGrid grid_;
    NearestLineOptions options_;
    HeldCharge charged_;  // on options_.control's budget
    SegmentTable table_;
    std::vector<std::int32_t> segment_id_;
    std::vector<float> t_, distance_;
};

}  // namespace tracevol
