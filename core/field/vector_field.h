// VectorField: a 3D vector field on a regular grid (dimensions, origin, spacing), float32
// vectors stored x fastest, with trilinear sampling in world coordinates and a validity mask
// for samples that hold NaN or Inf. Depends on core/math and the FieldSampler interface.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/field/field_sampler.h"
#include "core/math/vec3.h"

namespace tracevol {

struct Dims {
    int x = 0, y = 0, z = 0;
    constexpr std::size_t count() const {
        return static_cast<std::size_t>(x) * static_cast<std::size_t>(y) *
               static_cast<std::size_t>(z);
    }
    constexpr int operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    constexpr bool operator==(const Dims&) const = default;
};

struct FieldStats {
    double min_speed = 0, max_speed = 0, mean_speed = 0;  // over valid samples
    std::size_t invalid_count = 0;                        // samples holding NaN or Inf
};

// What is wrong with a grid of `dims` samples from `origin` at `spacing`, or "" if nothing is:
// the spacing must be positive and finite, the origin finite, the last sample's coordinate and
// the extent finite too, and neighbouring samples must have distinct coordinates (a spacing
// below the precision of the coordinates gives an empty box). Readers check their headers with
// it and report a Format error naming the file; the VectorField constructor enforces it.
std::string grid_geometry_problem(Dims dims, Vec3 origin, Vec3 spacing);

class VectorField final : public FieldSampler {
public:
    VectorField() = default;
    // `data` holds 3 * dims.count() floats (vx, vy, vz per sample, x fastest). Throws
    // Error(InvalidArgument) for a geometry grid_geometry_problem() finds wrong.
    VectorField(Dims dims, Vec3 origin, Vec3 spacing, std::vector<float> data);

    const Dims& dims() const { return dims_; }
    const Vec3& origin() const { return origin_; }
    // Moves the grid (the samples stay): the pipeline computes relative to the box's corner.
    void set_origin(const Vec3& origin) { origin_ = origin; }
    // Moves the box's corner to (0, 0, 0) and returns where it was: world = local + the result.
    // An origin of 4.5e6 with a spacing of 1e-5 keeps double's digits for the box itself.
    Vec3 move_to_local_frame() {
        const Vec3 corner = origin_;
        origin_ = {0, 0, 0};
        return corner;
    }
    const Vec3& spacing() const { return spacing_; }
    std::size_t num_samples() const { return dims_.count(); }
    const std::vector<float>& data() const { return data_; }
    const FieldStats& stats() const { return stats_; }
    // Bytes held by the samples and the validity mask.
    std::size_t memory_bytes() const;
    // What the reader did beyond copying point vectors (cell data averaged onto points, points
    // masked, a grid resampled), a sentence each, for `info` and the render report.
    const std::vector<std::string>& notes() const { return notes_; }
    void add_note(std::string note) { notes_.push_back(std::move(note)); }
    // The axis (0, 1, 2) along which the grid has a single sample, or -1: a 2-D field.
    int flat_axis() const;

    std::size_t index(int i, int j, int k) const {
        return (static_cast<std::size_t>(k) * dims_.y + j) * dims_.x + i;
    }
    Vec3 at(int i, int j, int k) const {
        const float* v = &data_[3 * index(i, j, k)];
        return {v[0], v[1], v[2]};
    }
    bool valid(int i, int j, int k) const { return mask_.empty() || mask_[index(i, j, k)] != 0; }
    Vec3 position(int i, int j, int k) const {
        return {origin_.x + i * spacing_.x, origin_.y + j * spacing_.y, origin_.z + k * spacing_.z};
    }

    // FieldSampler
    SampleStatus sample(const Vec3& p, Vec3* v) const override;
    Box bounds() const override;
    Vec3 cell_size() const override { return spacing_; }
    double distance_to_cell_face(const Vec3& p, const Vec3& d) const override;
    double max_speed() const override { return stats_.max_speed; }

private:
    Dims dims_;
    Vec3 origin_, spacing_{1, 1, 1};
    std::vector<float> data_;
    std::vector<std::uint8_t> mask_;  // empty when every sample is valid
    FieldStats stats_;
    std::vector<std::string> notes_;
};

}  // namespace tracevol
