// Rectilinear grids (VTK RectilinearGrid, legacy RECTILINEAR_GRID: one coordinate array per
// axis, stretched spacing) onto the uniform grid a VectorField holds, as ParaView's Resample To
// Image would: the same box, the finest spacing of the source on every axis unless the memory
// limit asks for coarser, trilinear within the source's cells. Rotated (oriented) images the
// same way, onto their bounding box (a rotated slice through mesh_resample.h's quads). Depends
// on vector_field.h, field_reader.h (ResampleOptions), mesh_resample.h.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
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
// against `memory_limit` before the grid is allocated, and coarsened (keeping its aspect) to at
// most `resample.max_points` points. Non-zero `resample.dims` (field.resample.dims) are the
// grid's points per axis instead (a flat axis stays 1), even for even coordinates.
VectorField resample_rectilinear(const AxisCoordinates& coords, std::vector<float> values,
                                 std::uint64_t memory_limit, const std::string& context,
                                 const ResampleOptions& resample = {});

// An oriented grid (a VTK ImageData with a non-identity Direction): point (i, j, k) at
// origin + i axes[0] + j axes[1] + k axes[2], `values` 3 floats per point, x fastest, in world
// coordinates. Resampled trilinearly onto an axis-aligned grid over its bounding box, at the
// shortest of the axes' steps (coarser when needed to fit `memory_limit` and
// `resample.max_points`, or `resample.dims`); points of the box outside the oriented grid are
// NaN (invalid), as Resample To Image masks them. A grid with a single point along an axis (a
// rotated slice) whose plane is perpendicular to x, y or z becomes a 2-D field (its quads
// through resample_mesh); a tilted plane throws Error(Unsupported, context).
VectorField resample_oriented(Dims dims, Vec3 origin, const std::array<Vec3, 3>& axes,
                              std::vector<float> values, std::uint64_t memory_limit,
                              const std::string& context, const ResampleOptions& resample = {});

}  // namespace tracevol
