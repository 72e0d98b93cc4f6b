// read_field_file: picks a reader by file extension (case-insensitive). An explicit raw layout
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
    if (ext == ".vti") return read_vti(path, options);
    if (ext == ".nrrd" || ext == ".nhdr") return read_nrrd(path, options);
    if (ext == ".vec") return read_osu_vec(path, options);
    if (ext == ".raw") {
        throw Error(ErrorKind::InvalidArgument, path,
                    "a .raw file has no header: its layout (dims, and optionally origin, "
                    "spacing, type, endianness, header bytes) must be given");
    }
    throw Error(
        ErrorKind::Unsupported, path,
        (ext.empty() ? std::string("no file extension") : "unknown file extension '" + ext + "'") +
            "; known: .vtk, .vti, .nrrd, .nhdr, .vec, .raw");
}

}  // namespace tracevol
