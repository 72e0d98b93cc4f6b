// read_field_file: picks a reader by file extension (case-insensitive); .vtr, .vts and .vtu go
// to the .vti reader, which reads every VTK XML dataset but PolyData. An explicit raw layout
// overrides the extension, so any file can be read as headerless samples.
#include "core/field/readers/field_reader.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "core/util/error.h"

namespace tracevol {

namespace {

const char* const kAxis[3] = {"x", "y", "z"};
const std::string kKnown =
    ".vtk, .vti, .vtr, .vts, .vtu, .vtm, .pvti, .pvtr, .pvts, .pvtu, .nrrd, .nhdr, .vec, .raw";

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

}  // namespace

std::string resolve_in_folder(const std::string& folder_path, const std::string& name,
                              const std::string& context, const std::string& noun,
                              const std::string& rule) {
    namespace fs = std::filesystem;
    const fs::path rel(name);
    const auto refuse = [&](const std::string& why) {
        return Error(ErrorKind::InvalidArgument, context, noun + " '" + name + "' " + why + rule);
    };
    if (name.empty()) throw refuse("is empty");
    if (rel.is_absolute() || name.front() == '/' || name.front() == '\\' || rel.has_root_name()) {
        throw refuse("is an absolute path");
    }
    for (const fs::path& part : rel) {
        if (part == "..") throw refuse("leaves the folder ('..')");
    }
    std::error_code ec;
    const fs::path folder = fs::weakly_canonical(fs::absolute(fs::path(folder_path)), ec);
    const fs::path full = fs::weakly_canonical(folder / rel, ec);
    if (ec) throw refuse("cannot be resolved (" + ec.message() + ")");
    const auto [f_end, _] = std::mismatch(folder.begin(), folder.end(), full.begin(), full.end());
    if (f_end != folder.end()) throw refuse("leads outside the folder through a link");
    if (!fs::is_regular_file(full, ec)) {
        throw Error(ErrorKind::Io, context,
                    noun + " '" + name + "' does not exist (looked for " + full.string() + ")");
    }
    // The path as the caller's folder spells it (the same file), so that messages show it as
    // the caller knows it (the server replaces its own folders' names in what a client reads).
    return (fs::path(folder_path) / rel).lexically_normal().string();
}

std::string resolve_named_file(const std::string& path, const std::string& name,
                               std::uint64_t offset, const std::string& noun) {
    namespace fs = std::filesystem;
    const fs::path folder = fs::absolute(fs::path(path)).parent_path();
    try {
        return resolve_in_folder(folder.string(), name, at_byte(path, offset), noun,
                                 "; the " + noun +
                                     "s must lie in the folder of the file that names them, or "
                                     "below it: copy them there (and name them relative to it)");
    } catch (const Error& e) {
        if (e.kind() != ErrorKind::Io) throw;
        // Said as the file names it: beside the summary.
        std::error_code ec;
        const fs::path full = fs::weakly_canonical(folder / name, ec);
        throw Error(ErrorKind::Io, e.context(),
                    noun + " '" + name + "' does not exist beside " +
                        fs::path(path).filename().string() + " (looked for " + full.string() + ")");
    }
}

void check_field_dims(const std::string& path, Dims dims) {
    int flat = 0;
    for (int a = 0; a < 3; ++a) flat += dims[a] < 2;
    if (flat < 2) return;
    const int a = dims.x < 2 ? 0 : 1;  // the first flat axis
    throw Error(ErrorKind::Format, path,
                "the field has " + std::to_string(dims[a]) + " sample" + (dims[a] == 1 ? "" : "s") +
                    " along " + kAxis[a] + " (grid " + std::to_string(dims.x) + " x " +
                    std::to_string(dims.y) + " x " + std::to_string(dims.z) +
                    "): a field needs at least 2 samples along two axes to have an area to "
                    "trace in (a single slice, one axis of 1 sample, is drawn as a thin slab)");
}

void check_field_grid(const std::string& path, Dims dims, Vec3 origin, Vec3 spacing) {
    check_field_dims(path, dims);
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(spacing[a]) || !(spacing[a] > 0)) {
            throw Error(ErrorKind::Format, path,
                        std::string("the spacing along ") + kAxis[a] + " is " + num(spacing[a]) +
                            ": it must be positive and finite");
        }
        if (!std::isfinite(origin[a])) {
            throw Error(ErrorKind::Format, path,
                        std::string("the origin along ") + kAxis[a] + " is " + num(origin[a]) +
                            ": it must be finite");
        }
        // The box's far corner, as VectorField::bounds computes it, must be finite and beyond
        // the origin (a spacing below the origin's precision gives a box of zero size).
        if (dims[a] < 2) continue;  // a slice: no extent along this axis
        const double hi = origin[a] + (dims[a] - 1) * spacing[a];
        if (!std::isfinite(hi) || !(hi > origin[a])) {
            throw Error(ErrorKind::Format, path,
                        std::string("the box along ") + kAxis[a] + " runs from " + num(origin[a]) +
                            " to " + num(hi) + " (" + std::to_string(dims[a]) +
                            " samples, spacing " + num(spacing[a]) +
                            "): the field's box has no volume");
        }
    }
    if (const std::string problem = grid_geometry_problem(dims, origin, spacing);
        !problem.empty()) {
        throw Error(ErrorKind::Format, path, problem);
    }
}

VectorField read_field_file(const std::string& path, const ReadOptions& options) {
    if (options.raw) return read_raw(path, *options.raw, options);

    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".vtk") return read_vtk_legacy(path, options);
    if (ext == ".vti" || ext == ".vtr" || ext == ".vts" || ext == ".vtu") {
        return read_vti(path, options);
    }
    if (ext == ".nrrd" || ext == ".nhdr") return read_nrrd(path, options);
    if (ext == ".vec") return read_osu_vec(path, options);
    if (ext == ".raw") {
        throw Error(ErrorKind::InvalidArgument, path,
                    "a .raw file has no header: its layout (dims, and optionally origin, "
                    "spacing, type, endianness, header bytes) must be given");
    }
    if (ext == ".vtm" || ext == ".pvti" || ext == ".pvtr" || ext == ".pvts" || ext == ".pvtu") {
        return read_vtk_collection(path, options);
    }
    if (ext == ".vtp" || ext == ".pvd") {
        throw Error(ErrorKind::Unsupported, path,
                    "a VTK " + ext +
                        " file (polygonal data, or a time collection) is not read; load one of a "
                        ".pvd's datasets, or in ParaView resample onto an image (Filters > "
                        "Resample To Image) and save the result as .vti; known: " +
                        kKnown);
    }
    throw Error(
        ErrorKind::Unsupported, path,
        (ext.empty() ? std::string("no file extension") : "unknown file extension '" + ext + "'") +
            "; known: " + kKnown);
}

}  // namespace tracevol
