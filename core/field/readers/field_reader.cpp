// read_field_file: picks a reader by file extension (case-insensitive); .vtr goes to the .vti
// reader, which reads RectilinearGrid too. An explicit raw layout
// overrides the extension, so any file can be read as headerless samples.
#include "core/field/readers/field_reader.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>

#include "core/util/error.h"

namespace tracevol {

VectorField read_field_file(const std::string& path, const ReadOptions& options) {
    if (options.raw) return read_raw(path, *options.raw, options);

    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".vtk") return read_vtk_legacy(path, options);
    if (ext == ".vti" || ext == ".vtr") return read_vti(path, options);
    if (ext == ".nrrd" || ext == ".nhdr") return read_nrrd(path, options);
    if (ext == ".vec") return read_osu_vec(path, options);
    if (ext == ".raw") {
        throw Error(ErrorKind::InvalidArgument, path,
                    "a .raw file has no header: its layout (dims, and optionally origin, "
                    "spacing, type, endianness, header bytes) must be given");
    }
    if (ext == ".vts" || ext == ".vtu" || ext == ".vtm" || ext == ".vtp" || ext == ".pvti" ||
        ext == ".pvtr" || ext == ".pvts" || ext == ".pvtu" || ext == ".pvd") {
        throw Error(ErrorKind::Unsupported, path,
                    "a VTK " + ext +
                        " file (curvilinear, unstructured, multiblock or parallel data) is not "
                        "read yet; in ParaView, apply Filters > Resample To Image (for parallel "
                        "pieces: Merge Blocks first) and save the result as .vti; known: .vtk, "
                        ".vti, .vtr, .nrrd, .nhdr, .vec, .raw");
    }
    throw Error(
        ErrorKind::Unsupported, path,
        (ext.empty() ? std::string("no file extension") : "unknown file extension '" + ext + "'") +
            "; known: .vtk, .vti, .vtr, .nrrd, .nhdr, .vec, .raw");
}

}  // namespace tracevol
