// Rectilinear grids (VTK RectilinearGrid, legacy RECTILINEAR_GRID: one coordinate array per
// axis, stretched spacing) onto the uniform grid a VectorField holds, as ParaView's Resample To
// Image would: the same box, the finest spacing of the source on every axis unless the memory
// limit asks for coarser, trilinear within the source's cells. Rotated (oriented) images the
// same way, onto their bounding box. Depends on vector_field.h.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/field/vector_field.h"

namespace tracevol {

using AxisCoordinates = std::array<std::vector<double>, 3>;

// Throws Error(Format, context) unless each axis holds finite, strictly increasing
// coordinates (one for a flat axis).
void check_coordinates(const AxisCoordinates& coords, const std::string& context);

// The field of `values` (3 floats per point of the coordinates' grid, x fastest). Evenly
// spaced coordinates (within 1e-6 of a cell) are taken as they are; otherwise the samples are
// resampled, and a note on the field says from what to what. A NaN corner makes the samples of
// its cells NaN, as VectorField::sample does. The uniform grid and the source are checked
// against `memory_limit` before the grid is allocated. A non-zero `target` (field.resample.dims)
// is the grid's points per axis instead (a flat axis stays 1), even for even coordinates.
VectorField resample_rectilinear(const AxisCoordinates& coords, std::vector<float> values,
                                 std::uint64_t memory_limit, const std::string& context,
                                 Dims target = {});

// An oriented grid (a VTK ImageData with a non-identity Direction): point (i, j, k) at
// origin + i axes[0] + j axes[1] + k axes[2], `values` 3 floats per point, x fastest, in world
// coordinates. Resampled trilinearly onto an axis-aligned grid over its bounding box, at the
// shortest of the axes' steps (coarser when needed to fit `memory_limit`); points of the box
// outside the oriented grid are NaN (invalid), as Resample To Image masks them. Throws
// Error(Unsupported, context) for a grid with a single point along an axis.
VectorField resample_oriented(Dims dims, Vec3 origin, const std::array<Vec3, 3>& axes,
                              std::vector<float> values, std::uint64_t memory_limit,
                              const std::string& context, Dims target = {});

}  // namespace tracevol
