// What solver output carries beside plain point vectors, turned into the point vectors a
// VectorField holds: cell data averaged onto the points (as VTK's vtkCellDataToPointData),
// 2-component vectors as (u, v, 0), and validity masks (vtkValidPointMask) and ghost flags
// (vtkGhostType) as NaN samples. Shared by the VTK readers; depends only on vector_field.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/field/vector_field.h"

namespace tracevol {

// VTK's names for the arrays that mark points or cells, never loaded as vectors.
inline constexpr const char* kValidPointMaskName = "vtkValidPointMask";
inline constexpr const char* kGhostArrayName = "vtkGhostType";
// vtkDataSetAttributes ghost bits: a hidden point or cell holds no data.
inline constexpr unsigned kHiddenPoint = 2, kHiddenCell = 32;
// A duplicate cell is a copy of one another piece owns (a parallel file's ghost layer).
inline constexpr unsigned kDuplicateCell = 1;

// The cells of a grid of `points`: one fewer per axis, and one layer along a flat axis (VTK's
// 2-D images have one layer of pixels).
Dims cell_dims(Dims points);

// `tuples` tuples of `components` (2 or 3) floats as 3 per tuple; 2 gives (u, v, 0).
std::vector<float> to_three_components(std::vector<float> values, std::uint64_t components);

// Per-point vectors from per-cell vectors: each point gets the mean of the cells that use it,
// as vtkCellDataToPointData does, leaving out cells whose `cell_valid` entry is 0 (hidden
// cells; empty = all valid). A point whose cells are all hidden becomes NaN (invalid).
std::vector<float> cell_to_point(const std::vector<float>& cells, Dims points,
                                 const std::vector<std::uint8_t>& cell_valid);

// Validity from a mask array's values: non-zero is valid (vtkValidPointMask).
std::vector<std::uint8_t> valid_from_mask(const std::vector<float>& mask);
// Validity from vtkGhostType values: valid unless the `hidden` bit is set.
std::vector<std::uint8_t> valid_from_ghosts(const std::vector<float>& ghosts, unsigned hidden);
// A point is valid when one of the cells that use it is.
std::vector<std::uint8_t> points_of_valid_cells(const std::vector<std::uint8_t>& cell_valid,
                                                Dims points);

// Sets the vectors of the points whose `valid` entry is 0 to NaN; returns how many were valid
// before and are masked now.
std::uint64_t mask_points(std::vector<float>* vectors, const std::vector<std::uint8_t>& valid);

// "vtkValidPointMask marks 12 of 4096 points invalid" for the reader's notes.
std::string masked_note(const std::string& array, std::uint64_t masked, std::uint64_t points);

// The point markers every reader honours, each read by `read_point_array(name)` (an optional
// vector of values, empty when the file has no such point array): vtkValidPointMask (0 is
// invalid) and a point vtkGhostType's hidden points. Their points' vectors become NaN, and each
// marker found adds its note.
template <typename ReadPointArray>
void mask_marked_points(std::vector<float>* vectors, std::uint64_t points,
                        ReadPointArray&& read_point_array, std::vector<std::string>* notes) {
    if (auto mask = read_point_array(kValidPointMaskName)) {
        const std::uint64_t n = mask_points(vectors, valid_from_mask(*mask));
        notes->push_back(masked_note(kValidPointMaskName, n, points));
    }
    if (auto ghosts = read_point_array(kGhostArrayName)) {
        const std::uint64_t n = mask_points(vectors, valid_from_ghosts(*ghosts, kHiddenPoint));
        notes->push_back(masked_note("point array vtkGhostType (hidden points)", n, points));
    }
}

}  // namespace tracevol
