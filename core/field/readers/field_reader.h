// Vector field readers: VTK legacy (.vtk), VTK XML image data (.vti), NRRD (.nrrd/.nhdr), the
// OSU .vec and headerless raw. read_field_file() picks the reader by extension and each reader
// checks the content (magic, header) before trusting it. Every size computed from a header is
// checked against ReadOptions::memory_limit before anything is allocated; errors are
// tracevol::Error naming the file and the byte offset or line.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "core/field/vector_field.h"
#include "core/io/file_bytes.h"

namespace tracevol {

enum class ScalarType { Float32, Float64 };

// The uniform grid a non-uniform dataset (curvilinear, unstructured) is resampled onto.
struct ResampleOptions {
    // Points per axis; all zero = automatic: the data's bounds at the mesh's median cell size.
    Dims dims;
    // The most points an automatic grid may have (it is coarsened, keeping its aspect).
    std::uint64_t max_points = std::uint64_t(1) << 24;
    int threads = 0;  // for point location; the result does not depend on it
};

// Layout of a headerless raw file: vx vy vz per sample, x fastest.
struct RawLayout {
    Dims dims;
    Vec3 origin{0, 0, 0};
    Vec3 spacing{1, 1, 1};
    ScalarType type = ScalarType::Float32;
    bool big_endian = false;
    std::uint64_t header_bytes = 0;  // bytes to skip before the data
};

struct ReadOptions {
    // The most one field may allocate (samples plus decoding buffers).
    std::uint64_t memory_limit = kDefaultMemoryLimit;
    // For .raw files (required there) and as an explicit override for any extension.
    std::optional<RawLayout> raw;
    // Name of the array to load when a file holds several vector arrays; empty = the first
    // 3-component array (VTK: the active VECTORS, then any 3-component array).
    std::string array_name;
    // Whether a file may name another file for the reader to open. NRRD can (detached data,
    // "data file:"; with this off such a header is refused at that line before anything but
    // `path` is opened), and .vtm / .pvt* files name their pieces (refused outright with this
    // off). The CLI reads the user's own files with it on; the server reads uploads with it off
    // (docs/security.md).
    bool allow_external_files = true;
    // Curvilinear and unstructured grids (.vts, .vtu, legacy STRUCTURED_GRID and
    // UNSTRUCTURED_GRID) onto a uniform grid.
    ResampleOptions resample;
};

// Chooses the reader by extension (.vtk, .vti, .vtr, .vts, .vtu, .vtm, .pvt*, .nrrd, .nhdr,
// .vec, .raw); an unknown extension is an error listing the known ones.
VectorField read_field_file(const std::string& path, const ReadOptions& options = {});

// Refuses a grid without area, naming `path`: fewer than 2 samples along two or more axes. One
// axis of 1 sample is a 2-D slice, which the pipeline draws as a thin slab (docs/spec.md).
// Readers whose grid is not uniform (rectilinear, oriented) call this before reading samples.
void check_field_dims(const std::string& path, Dims dims);

// check_field_dims, and a uniform grid's geometry: a spacing that is zero, negative or not
// finite, an origin that is not finite, a box whose size overflows or is zero, or neighbouring
// samples that share a coordinate (grid_geometry_problem). Every reader of a uniform grid calls
// it before reading samples.
void check_field_grid(const std::string& path, Dims dims, Vec3 origin, Vec3 spacing);

// The file `name` (relative) inside `folder` or below it: an absolute name, '..' or a link
// that leads outside is refused (InvalidArgument: "NOUN 'NAME' WHY" + `rule`), a missing file
// is an Io error; both at `context`. Returns folder / name, lexically normalised (the file
// checked, as the caller's folder names it). The server confines series
// names to a job's folder with it.
std::string resolve_in_folder(const std::string& folder, const std::string& name,
                              const std::string& context, const std::string& noun,
                              const std::string& rule);

// The same for a file that another file names (a piece of a .vtm or .pvt*, a dataset of a
// .pvd), at byte `offset` of `path`, inside path's folder.
std::string resolve_named_file(const std::string& path, const std::string& name,
                               std::uint64_t offset, const std::string& noun);

VectorField read_vtk_legacy(const std::string& path, const ReadOptions& options = {});
VectorField read_vti(const std::string& path, const ReadOptions& options = {});
// The time a VTK XML dataset (.vti, .vtr, .vts, .vtu) carries as ParaView writes it: the
// dataset's FieldData array "TimeValue", one value (any number type, any encoding); nullopt when
// the file has none. Reads the markup up to the first <Piece> (and an appended value), not the
// samples. Throws Error(Format, file:byte) for a TimeValue of more than one value or not finite,
// and the reader's errors for the markup.
std::optional<double> read_vtk_xml_time_value(const std::string& path,
                                              const ReadOptions& options = {});
// .vtm (multiblock) and .pvti, .pvtr, .pvts, .pvtu (parallel pieces): the pieces, each inside
// the file's folder, merged and resampled onto a uniform grid; refused outright without
// ReadOptions::allow_external_files.
VectorField read_vtk_collection(const std::string& path, const ReadOptions& options = {});
VectorField read_nrrd(const std::string& path, const ReadOptions& options = {});
VectorField read_osu_vec(const std::string& path, const ReadOptions& options = {});
VectorField read_raw(const std::string& path, const RawLayout& layout,
                     const ReadOptions& options = {});

}  // namespace tracevol
