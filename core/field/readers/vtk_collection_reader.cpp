// VTK files that name their data in other files: multiblock (.vtm, <DataSet file="...">, at any
// depth of <Block>s) and the parallel summaries (.pvti, .pvtr, .pvts, .pvtu, <Piece
// Source="...">). The pieces are read as meshes (read_vtk_xml_mesh), merged into one (shared
// points joined, cell data averaged across pieces, ghost cells left out), and resampled onto a
// uniform grid (mesh_resample.h). A piece must lie inside the summary's folder:
// absolute names, '..' and links that lead outside are refused before any piece is opened, and
// with ReadOptions::allow_external_files off (the server) the file is refused outright.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numeric>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/readers/mesh_resample.h"
#include "core/field/readers/vtk_xml.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"
#include "core/util/large_array.h"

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
    const std::string text =
        read_summary_text(path, kMaxSummaryBytes, "a multiblock or parallel summary", "its pieces");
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
            const XmlAttr* ty = vtk_file_type(path, t);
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

struct MergeResult {
    std::size_t points_before = 0, points_after = 0;
    std::uint64_t ghost_cells = 0;
    double tolerance = 0;
};

// Points of later pieces that coincide with a point of an earlier piece (every coordinate
// within `tolerance`) become that point (the lowest id, so the result does not depend on hash
// order); within one piece points stay apart, as the file has them. Then the vectors: cell
// data averaged onto the merged points across pieces (as CellDatatoPointData on the merged
// mesh), point data the mean of the pieces' values. A merged point is invalid only when it is
// invalid in every piece that has it. Cells that do not count (ghosts) take no part at all.
MergeResult merge_pieces(MeshField* all, const std::vector<std::size_t>& piece_start,
                         bool cell_data) {
    Mesh& m = all->mesh;
    MergeResult r;
    const std::size_t np = m.num_points();
    r.points_before = np;
    // The smallest cell: the least of the cells' bounding-box diagonals.
    double smallest = std::numeric_limits<double>::infinity();
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        lo[a] = std::numeric_limits<double>::infinity();
        hi[a] = -lo[a];
    }
    for (std::size_t p = 0; p < np; ++p) {
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], m.points[3 * p + a]);
            hi[a] = std::max(hi[a], m.points[3 * p + a]);
        }
    }
    double diag = 0;
    for (int a = 0; a < 3; ++a) diag = std::max(diag, np ? hi[a] - lo[a] : 0.0);
    for (std::size_t c = 0; c < m.num_cells(); ++c) {
        if (m.types[c] == kVtkEmptyCell || m.offsets[c + 1] - m.offsets[c] < 2) continue;
        double b[6];
        for (int a = 0; a < 3; ++a) {
            b[a] = std::numeric_limits<double>::infinity();
            b[3 + a] = -b[a];
        }
        for (std::int64_t i = m.offsets[c]; i < m.offsets[c + 1]; ++i) {
            for (int a = 0; a < 3; ++a) {
                b[a] = std::min(b[a], m.points[3 * m.connectivity[i] + a]);
                b[3 + a] = std::max(b[3 + a], m.points[3 * m.connectivity[i] + a]);
            }
        }
        const double d = std::max({b[3] - b[0], b[4] - b[1], b[5] - b[2]});
        if (d > 0) smallest = std::min(smallest, d);
    }
    if (!std::isfinite(smallest)) smallest = diag;
    // Floored so that coordinates over the quantum stay far inside int64.
    const double tol = std::max(1e-6 * smallest, 1e-12 * diag);
    r.tolerance = tol;
    std::vector<std::int64_t> to(np);
    std::iota(to.begin(), to.end(), std::int64_t(0));
    if (tol > 0 && piece_start.size() > 1) {
        using Key = std::array<std::int64_t, 3>;
        struct KeyHash {
            std::size_t operator()(const Key& k) const {
                return std::size_t(std::uint64_t(k[0]) * 73856093u ^
                                   std::uint64_t(k[1]) * 19349663u ^
                                   std::uint64_t(k[2]) * 83492791u);
            }
        };
        std::unordered_map<Key, std::int64_t, KeyHash> seen;  // cell of the quantum: lowest id
        const auto key_of = [&](std::size_t p) {
            Key k;
            for (int a = 0; a < 3; ++a) {
                k[a] = std::int64_t(std::floor((m.points[3 * p + a] - lo[a]) / tol));
            }
            return k;
        };
        for (std::size_t piece = 0; piece < piece_start.size(); ++piece) {
            const std::size_t begin = piece_start[piece];
            const std::size_t end = piece + 1 < piece_start.size() ? piece_start[piece + 1] : np;
            if (piece > 0) {
                for (std::size_t p = begin; p < end; ++p) {
                    const Key k = key_of(p);
                    std::int64_t best = -1;
                    for (int dz = -1; dz <= 1; ++dz)
                        for (int dy = -1; dy <= 1; ++dy)
                            for (int dx = -1; dx <= 1; ++dx) {
                                const auto it = seen.find({k[0] + dx, k[1] + dy, k[2] + dz});
                                if (it == seen.end()) continue;
                                const std::int64_t q = it->second;
                                bool near = true;
                                for (int a = 0; a < 3 && near; ++a) {
                                    near =
                                        std::abs(m.points[3 * q + a] - m.points[3 * p + a]) <= tol;
                                }
                                if (near && (best < 0 || q < best)) best = q;
                            }
                    if (best >= 0) to[p] = best;
                }
            }
            // This piece's own points become candidates for the pieces after it.
            for (std::size_t p = begin; p < end; ++p) {
                if (to[p] != std::int64_t(p)) continue;
                seen.emplace(key_of(p), std::int64_t(p));  // keeps the lowest id of the quantum
            }
        }
    }
    // Renumber the kept points densely, in order.
    std::vector<std::int64_t> id(np, -1);
    std::size_t kept = 0;
    for (std::size_t p = 0; p < np; ++p) {
        if (to[p] == std::int64_t(p)) id[p] = std::int64_t(kept++);
    }
    r.points_after = kept;
    // Ghost cells take no part; the rest use the merged points.
    for (std::size_t c = 0; c < m.num_cells(); ++c) {
        if (!all->cell_valid.empty() && !all->cell_valid[c] && m.types[c] != kVtkEmptyCell) {
            m.types[c] = kVtkEmptyCell;
            ++r.ghost_cells;
        }
    }
    for (std::int64_t& v : m.connectivity) v = id[to[v]];
    std::vector<double> points(3 * kept);
    std::vector<std::uint8_t> any_valid(kept, 0);
    std::vector<double> sum(3 * kept, 0.0);
    std::vector<std::uint32_t> count(kept, 0);
    for (std::size_t p = 0; p < np; ++p) {
        const std::size_t q = std::size_t(id[to[p]]);
        if (to[p] == std::int64_t(p)) {
            for (int a = 0; a < 3; ++a) points[3 * q + a] = m.points[3 * p + a];
        }
        const float* v = &all->values[3 * p];
        if (std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2])) {
            any_valid[q] = 1;
            for (int a = 0; a < 3; ++a) sum[3 * q + a] += v[a];
            ++count[q];
        }
    }
    m.points = std::move(points);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::vector<float> values;
    if (cell_data) {
        values = mesh_cell_to_point(m, all->cell_values, {});
    } else {
        values.assign(3 * kept, nan);
        for (std::size_t q = 0; q < kept; ++q) {
            if (!count[q]) continue;
            for (int a = 0; a < 3; ++a) values[3 * q + a] = float(sum[3 * q + a] / count[q]);
        }
    }
    for (std::size_t q = 0; q < kept; ++q) {
        if (!any_valid[q]) values[3 * q] = values[3 * q + 1] = values[3 * q + 2] = nan;
    }
    all->values = std::move(values);
    release(all->cell_values);
    return r;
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
    for (const PieceName& n : names)
        paths.push_back(resolve_named_file(path, n.name, n.offset, "piece"));

    // Each piece as a mesh, appended to one: its point ids move past the points before it.
    MeshField all;
    std::vector<std::string> notes;
    std::vector<std::size_t> piece_start;  // first point of each piece
    bool all_cell_data = true;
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
        const std::size_t cells_before = all.mesh.num_cells();
        piece_start.push_back(std::size_t(base));
        Mesh& m = all.mesh;
        m.points.insert(m.points.end(), piece.mesh.points.begin(), piece.mesh.points.end());
        for (std::int64_t id : piece.mesh.connectivity) m.connectivity.push_back(base + id);
        for (std::size_t c = 1; c < piece.mesh.offsets.size(); ++c) {
            m.offsets.push_back(conn_base + piece.mesh.offsets[c]);
        }
        m.types.insert(m.types.end(), piece.mesh.types.begin(), piece.mesh.types.end());
        all.values.insert(all.values.end(), piece.values.begin(), piece.values.end());
        const std::size_t piece_cells = piece.mesh.num_cells();
        all_cell_data = all_cell_data && piece.cell_values.size() == 3 * piece_cells;
        if (all_cell_data) {
            all.cell_values.insert(all.cell_values.end(), piece.cell_values.begin(),
                                   piece.cell_values.end());
        } else {
            release(all.cell_values);
        }
        if (!piece.cell_valid.empty() || !all.cell_valid.empty()) {
            all.cell_valid.resize(cells_before, 1);
            if (piece.cell_valid.size() == piece_cells) {
                all.cell_valid.insert(all.cell_valid.end(), piece.cell_valid.begin(),
                                      piece.cell_valid.end());
            } else {
                all.cell_valid.resize(cells_before + piece_cells, 1);
            }
        }
        for (std::string& n : piece.notes) {
            if (std::find(notes.begin(), notes.end(), n) == notes.end()) {
                notes.push_back(std::move(n));
            }
        }
        held = m.bytes() + (all.values.size() + all.cell_values.size()) * sizeof(float) +
               all.cell_valid.size();
        check_memory_limit(path, held, options.memory_limit);
    }
    check_memory_limit(path, held * 2 + all.mesh.num_points() * 48, options.memory_limit);
    const MergeResult merge = merge_pieces(&all, piece_start, all_cell_data);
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
    char note[400];
    std::snprintf(note, sizeof note,
                  "the pieces' %zu points merged into %zu where they coincide (within %g, 1e-6 "
                  "of the smallest cell); %s%s",
                  merge.points_before, merge.points_after, merge.tolerance,
                  all_cell_data ? "the cell data averaged onto the merged points across pieces"
                                : "a shared point takes the mean of its pieces' values",
                  merge.ghost_cells ? (", leaving out " + std::to_string(merge.ghost_cells) +
                                       " ghost cells (vtkGhostType: duplicate or hidden)")
                                          .c_str()
                                    : "");
    field.add_note(note);
    return field;
}

}  // namespace tracevol
