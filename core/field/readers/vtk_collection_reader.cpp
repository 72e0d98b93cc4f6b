// VTK files that name their data in other files: multiblock (.vtm, <DataSet file="...">, at any
// depth of <Block>s) and the parallel summaries (.pvti, .pvtr, .pvts, .pvtu, <Piece
// Source="...">). The pieces are read as meshes (read_vtk_xml_mesh), merged into one, and
// resampled onto a uniform grid (mesh_resample.h). A piece must lie inside the summary's folder:
// absolute names, '..' and links that lead outside are refused before any piece is opened, and
// with ReadOptions::allow_external_files off (the server) the file is refused outright.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/mesh_resample.h"
#include "core/field/readers/vtk_xml.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

namespace fs = std::filesystem;
using namespace vtk_xml;

// A summary names pieces; it holds no data, so a few MiB is plenty.
constexpr std::uint64_t kMaxSummaryBytes = std::uint64_t(16) << 20;

struct PieceName {
    std::string name;
    std::uint64_t offset = 0;  // of the attribute
};

std::vector<PieceName> piece_names(const std::string& path, std::string* type) {
    const std::uint64_t size = file_size(path);
    if (size > kMaxSummaryBytes) {
        throw Error(ErrorKind::LimitExceeded, path,
                    "a multiblock or parallel summary of " + std::to_string(size) +
                        " bytes; it names its pieces and should be a few KiB (at most " +
                        std::to_string(kMaxSummaryBytes >> 20) + " MiB)");
    }
    const std::vector<std::uint8_t> bytes = read_file_range(path, 0, size, kMaxSummaryBytes);
    const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    XmlScanner xs(text, true, path);
    XmlTag t;
    std::vector<PieceName> names;
    int depth = 0;
    bool root = false;
    while (xs.next(&t)) {
        if (t.kind == XmlTag::Kind::End) {
            if (--depth == 0) break;
            continue;
        }
        if (!root) {
            if (t.name != "VTKFile") {
                throw Error(ErrorKind::Format, at_byte(path, t.offset),
                            "not a VTK XML file: the root element is <" + t.name + ">");
            }
            const XmlAttr* ty = t.find("type");
            *type = ty ? ty->value : "";
            const bool known = *type == "vtkMultiBlockDataSet" || *type == "PImageData" ||
                               *type == "PRectilinearGrid" || *type == "PStructuredGrid" ||
                               *type == "PUnstructuredGrid";
            if (!known) {
                throw Error(ErrorKind::Unsupported, at_byte(path, ty ? ty->offset : t.offset),
                            "VTKFile type is '" + *type +
                                "'; a .vtm holds a vtkMultiBlockDataSet, a .pvti/.pvtr/.pvts/"
                                ".pvtu a PImageData, PRectilinearGrid, PStructuredGrid or "
                                "PUnstructuredGrid");
            }
            root = true;
        } else if (*type == "vtkMultiBlockDataSet" && t.name == "DataSet") {
            if (const XmlAttr* f = t.find("file"); f && !f->value.empty()) {
                names.push_back({f->value, f->offset});
            }
        } else if (*type != "vtkMultiBlockDataSet" && t.name == "Piece" && depth == 2) {
            const XmlAttr* s = t.find("Source");
            if (!s) {
                throw Error(ErrorKind::Format, at_byte(path, t.offset),
                            "<Piece> of a " + *type + " has no Source attribute naming its file");
            }
            if (!s->value.empty()) names.push_back({s->value, s->offset});
        }
        if (t.kind == XmlTag::Kind::Start) ++depth;
        if (t.kind == XmlTag::Kind::Empty && depth == 0) break;
    }
    if (!root) throw Error(ErrorKind::Format, path, "no <VTKFile> element");
    if (names.empty()) {
        throw Error(ErrorKind::Format, path,
                    "the " + *type + " names no piece files; nothing to read");
    }
    return names;
}

// The piece's path, inside the summary's folder, or an error saying why not.
std::string resolve_piece(const std::string& path, const PieceName& piece) {
    const std::string here = at_byte(path, piece.offset);
    const fs::path name(piece.name);
    const auto refuse = [&](const std::string& why) {
        return Error(ErrorKind::InvalidArgument, here,
                     "piece '" + piece.name + "' " + why +
                         "; the pieces must lie in the folder of the file that names them, or "
                         "below it: copy them there (and name them relative to it)");
    };
    if (name.is_absolute() || piece.name.front() == '/' || piece.name.front() == '\\' ||
        name.has_root_name()) {
        throw refuse("is an absolute path");
    }
    for (const fs::path& part : name) {
        if (part == "..") throw refuse("leaves the folder ('..')");
    }
    std::error_code ec;
    const fs::path folder = fs::weakly_canonical(fs::absolute(fs::path(path)).parent_path(), ec);
    const fs::path full = fs::weakly_canonical(folder / name, ec);
    if (ec) throw refuse("cannot be resolved (" + ec.message() + ")");
    const auto [f_end, _] = std::mismatch(folder.begin(), folder.end(), full.begin(), full.end());
    if (f_end != folder.end()) throw refuse("leads outside the folder through a link");
    if (!fs::is_regular_file(full, ec)) {
        throw Error(ErrorKind::Io, here,
                    "piece '" + piece.name + "' does not exist beside " +
                        fs::path(path).filename().string() + " (looked for " + full.string() + ")");
    }
    return full.string();
}

}  // namespace

VectorField read_vtk_collection(const std::string& path, const ReadOptions& options) {
    std::string type;
    const std::vector<PieceName> names = piece_names(path, &type);
    if (!options.allow_external_files) {
        throw Error(
            ErrorKind::Unsupported, path,
            "a " + type +
                " file names its pieces in other files, which an upload may "
                "not; merge the pieces (ParaView: Filters > Merge Blocks) and send the .vtu, "
                "or one piece (.vti, .vtr, .vts, .vtu), or resample onto an image (Resample "
                "To Image) and send the .vti");
    }
    std::vector<std::string> paths;
    for (const PieceName& n : names) paths.push_back(resolve_piece(path, n));

    // Each piece as a mesh, appended to one: its point ids move past the points before it.
    MeshField all;
    std::vector<std::string> notes;
    std::uint64_t held = 0;
    for (std::size_t i = 0; i < paths.size(); ++i) {
        ReadOptions o = options;
        o.memory_limit = held < options.memory_limit ? options.memory_limit - held : 0;
        MeshField piece;
        try {
            piece = read_vtk_xml_mesh(paths[i], o);
        } catch (const Error& e) {
            throw Error(e.kind(), e.context(),
                        e.message() + " (piece " + std::to_string(i + 1) + " of " +
                            std::to_string(paths.size()) + " named by " + path + ")");
        }
        const std::int64_t base = std::int64_t(all.mesh.num_points());
        const std::int64_t conn_base = std::int64_t(all.mesh.connectivity.size());
        Mesh& m = all.mesh;
        m.points.insert(m.points.end(), piece.mesh.points.begin(), piece.mesh.points.end());
        for (std::int64_t id : piece.mesh.connectivity) m.connectivity.push_back(base + id);
        for (std::size_t c = 1; c < piece.mesh.offsets.size(); ++c) {
            m.offsets.push_back(conn_base + piece.mesh.offsets[c]);
        }
        m.types.insert(m.types.end(), piece.mesh.types.begin(), piece.mesh.types.end());
        all.values.insert(all.values.end(), piece.values.begin(), piece.values.end());
        for (std::string& n : piece.notes) {
            if (std::find(notes.begin(), notes.end(), n) == notes.end()) {
                notes.push_back(std::move(n));
            }
        }
        held = m.bytes() + all.values.size() * sizeof(float);
        check_memory_limit(path, held, options.memory_limit);
    }
    std::string list;
    for (std::size_t i = 0; i < names.size() && i < 4; ++i) {
        list += (i ? ", " : "") + names[i].name;
    }
    if (names.size() > 4) list += ", ...";
    VectorField field = resample_mesh(
        all.mesh, all.values,
        "merged " + type + " (" + std::to_string(names.size()) + " pieces: " + list + ")",
        options.resample, options.memory_limit, path);
    for (std::string& n : notes) field.add_note(std::move(n));
    field.add_note(
        "each piece's cell data is averaged onto its own points; at the pieces' "
        "shared faces the first piece that holds a sample gives it");
    return field;
}

}  // namespace tracevol
