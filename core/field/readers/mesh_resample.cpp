#include "core/field/readers/mesh_resample.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "core/io/file_bytes.h"
#include "core/util/error.h"
#include "core/util/large_array.h"
#include "core/util/parallel.h"

namespace tracevol {

namespace {

// Parametric slack: a sample this far outside a cell (in its own coordinates) still counts as
// inside, so that samples on shared faces and on the mesh's hull are found despite rounding.
constexpr double kInsideTol = 1e-6;
constexpr int kNewtonIterations = 30;

// Corners of the unit hexahedron and quad in VTK's vertex order.
constexpr double kHexCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                                     {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
// Voxel and pixel vertices in hexahedron / quad order (VTK's voxel is x fastest).
constexpr int kVoxelToHex[8] = {0, 1, 3, 2, 4, 5, 7, 6};

int cell_dimension(int type) {
    switch (type) {
        case kVtkVertex:
        case kVtkPolyVertex:
            return 0;
        case kVtkLine:
        case kVtkPolyLine:
            return 1;
        case kVtkTriangle:
        case kVtkTriangleStrip:
        case kVtkPolygon:
        case kVtkPixel:
        case kVtkQuad:
            return 2;
        case kVtkTetra:
        case kVtkVoxel:
        case kVtkHexahedron:
        case kVtkWedge:
        case kVtkPyramid:
            return 3;
        default:
            return -1;  // empty or unsupported
    }
}

// Vertex count of a fixed-size cell; 0 for the variable ones (poly-vertex, strip, polygon).
int fixed_vertices(int type) {
    switch (type) {
        case kVtkVertex:
            return 1;
        case kVtkLine:
            return 2;
        case kVtkTriangle:
            return 3;
        case kVtkPixel:
        case kVtkQuad:
        case kVtkTetra:
            return 4;
        case kVtkPyramid:
            return 5;
        case kVtkWedge:
            return 6;
        case kVtkVoxel:
        case kVtkHexahedron:
            return 8;
        default:
            return 0;
    }
}

// Shape functions of the cells interpolated by Newton's method, with their derivatives in the
// D parametric coordinates. Vertex order as VTK's (vtkHexahedron, vtkWedge, vtkPyramid, vtkQuad).
struct Shape {
    int n = 0;
    double w[8];
    double dw[8][3];
};

void hex_shape(const double p[3], Shape* s) {
    s->n = 8;
    for (int i = 0; i < 8; ++i) {
        double f[3], d[3];
        for (int a = 0; a < 3; ++a) {
            f[a] = kHexCorner[i][a] ? p[a] : 1 - p[a];
            d[a] = kHexCorner[i][a] ? 1 : -1;
        }
        s->w[i] = f[0] * f[1] * f[2];
        s->dw[i][0] = d[0] * f[1] * f[2];
        s->dw[i][1] = f[0] * d[1] * f[2];
        s->dw[i][2] = f[0] * f[1] * d[2];
    }
}

void quad_shape(const double p[3], Shape* s) {
    s->n = 4;
    for (int i = 0; i < 4; ++i) {
        const double fx = kHexCorner[i][0] ? p[0] : 1 - p[0];
        const double fy = kHexCorner[i][1] ? p[1] : 1 - p[1];
        const double dx = kHexCorner[i][0] ? 1 : -1, dy = kHexCorner[i][1] ? 1 : -1;
        s->w[i] = fx * fy;
        s->dw[i][0] = dx * fy;
        s->dw[i][1] = fx * dy;
        s->dw[i][2] = 0;
    }
}

void wedge_shape(const double p[3], Shape* s) {
    const double r = p[0], q = p[1], t = p[2], u = 1 - r - q;
    s->n = 6;
    const double base[3] = {u, r, q};
    const double dbase[3][2] = {{-1, -1}, {1, 0}, {0, 1}};
    for (int i = 0; i < 6; ++i) {
        const int b = i % 3;
        const double ft = i < 3 ? 1 - t : t, dt = i < 3 ? -1 : 1;
        s->w[i] = base[b] * ft;
        s->dw[i][0] = dbase[b][0] * ft;
        s->dw[i][1] = dbase[b][1] * ft;
        s->dw[i][2] = base[b] * dt;
    }
}

void pyramid_shape(const double p[3], Shape* s) {
    const double r = p[0], q = p[1], t = p[2];
    s->n = 5;
    for (int i = 0; i < 4; ++i) {
        const double fx = kHexCorner[i][0] ? r : 1 - r, fy = kHexCorner[i][1] ? q : 1 - q;
        const double dx = kHexCorner[i][0] ? 1 : -1, dy = kHexCorner[i][1] ? 1 : -1;
        s->w[i] = fx * fy * (1 - t);
        s->dw[i][0] = dx * fy * (1 - t);
        s->dw[i][1] = fx * dy * (1 - t);
        s->dw[i][2] = -fx * fy;
    }
    s->w[4] = t;
    s->dw[4][0] = s->dw[4][1] = 0;
    s->dw[4][2] = 1;
}

bool inside_params(int type, const double p[3], int dim) {
    const double lo = -kInsideTol, hi = 1 + kInsideTol;
    if (type == kVtkWedge) {
        return p[0] >= lo && p[1] >= lo && p[0] + p[1] <= hi && p[2] >= lo && p[2] <= hi;
    }
    for (int a = 0; a < dim; ++a) {
        if (!(p[a] >= lo && p[a] <= hi)) return false;
    }
    return true;
}

// Solves the dim x dim system m x = b (Cramer's rule); false when singular.
bool solve(int dim, const double m[3][3], const double b[3], double x[3]) {
    if (dim == 2) {
        const double det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        if (!(std::abs(det) > 0) || !std::isfinite(det)) return false;
        x[0] = (b[0] * m[1][1] - m[0][1] * b[1]) / det;
        x[1] = (m[0][0] * b[1] - b[0] * m[1][0]) / det;
        x[2] = 0;
        return true;
    }
    const double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    const double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    const double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    const double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    if (!(std::abs(det) > 0) || !std::isfinite(det)) return false;
    double inv[3][3];
    inv[0][0] = c00;
    inv[1][0] = c01;
    inv[2][0] = c02;
    inv[0][1] = m[0][2] * m[2][1] - m[0][1] * m[2][2];
    inv[1][1] = m[0][0] * m[2][2] - m[0][2] * m[2][0];
    inv[2][1] = m[0][1] * m[2][0] - m[0][0] * m[2][1];
    inv[0][2] = m[0][1] * m[1][2] - m[0][2] * m[1][1];
    inv[1][2] = m[0][2] * m[1][0] - m[0][0] * m[1][2];
    inv[2][2] = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    for (int i = 0; i < 3; ++i) {
        x[i] = (inv[i][0] * b[0] + inv[i][1] * b[1] + inv[i][2] * b[2]) / det;
    }
    return true;
}

// The sample grid's axes in the mesh's coordinates: the dim axes that are not flat.
struct Frame {
    int dim = 3;
    int axis[3] = {0, 1, 2};
};

class Locator {
public:
    Locator(const Mesh& mesh, const Frame& frame) : mesh_(mesh), frame_(frame) {}

    // Vertex v of the mesh in the frame's coordinates.
    void vertex(std::int64_t v, double out[3]) const {
        for (int a = 0; a < frame_.dim; ++a) out[a] = mesh_.points[3 * v + frame_.axis[a]];
        if (frame_.dim == 2) out[2] = 0;
    }

    // The interpolation weights of cell c at x (frame coordinates) and its vertex ids, when x
    // is inside; n = 0 otherwise.
    int weights(std::size_t c, const double x[3], double w[8], std::int64_t ids[8]) const {
        const int type = mesh_.types[c];
        const std::int64_t* conn = &mesh_.connectivity[mesh_.offsets[c]];
        const int dim = frame_.dim;
        if (type == kVtkTetra || type == kVtkTriangle) {
            const int n = dim + 1;
            double v0[3], m[3][3], b[3], l[3];
            vertex(conn[0], v0);
            for (int i = 1; i < n; ++i) {
                double vi[3];
                vertex(conn[i], vi);
                for (int a = 0; a < dim; ++a) m[a][i - 1] = vi[a] - v0[a];
            }
            for (int a = 0; a < dim; ++a) b[a] = x[a] - v0[a];
            if (!solve(dim, m, b, l)) return 0;
            double sum = 0;
            for (int i = 0; i < dim; ++i) {
                if (!(l[i] >= -kInsideTol)) return 0;
                sum += l[i];
            }
            if (!(sum <= 1 + kInsideTol)) return 0;
            w[0] = 1 - sum;
            ids[0] = conn[0];
            for (int i = 0; i < dim; ++i) {
                w[i + 1] = l[i];
                ids[i + 1] = conn[i + 1];
            }
            return n;
        }
        // Hexahedra, voxels, wedges, pyramids, quads, pixels: Newton on x(p) = x.
        double verts[8][3];
        int n = 0;
        const bool permuted = type == kVtkVoxel || type == kVtkPixel;
        const int count = fixed_vertices(type);
        for (int i = 0; i < count; ++i) {
            ids[i] = conn[permuted ? kVoxelToHex[i] : i];
            vertex(ids[i], verts[i]);
        }
        double p[3] = {0.5, 0.5, 0.5};
        if (type == kVtkWedge) p[0] = p[1] = 1.0 / 3;
        if (type == kVtkPyramid) p[2] = 0.2;
        if (dim == 2) p[2] = 0;
        Shape s;
        bool converged = false;
        for (int it = 0; it < kNewtonIterations; ++it) {
            shape(type, p, &s);
            double f[3] = {0, 0, 0}, jac[3][3] = {};
            for (int i = 0; i < s.n; ++i) {
                for (int a = 0; a < dim; ++a) {
                    f[a] += s.w[i] * verts[i][a];
                    for (int b = 0; b < dim; ++b) jac[a][b] += verts[i][a] * s.dw[i][b];
                }
            }
            for (int a = 0; a < dim; ++a) f[a] -= x[a];
            double dp[3];
            if (!solve(dim, jac, f, dp)) return 0;
            double step = 0;
            for (int a = 0; a < dim; ++a) {
                p[a] -= dp[a];
                step = std::max(step, std::abs(dp[a]));
            }
            if (!std::isfinite(step) || step > 1e6) return 0;
            if (step < 1e-12) {
                converged = true;
                break;
            }
            n = it;
        }
        (void)n;
        if (!converged || !inside_params(type, p, dim)) return 0;
        shape(type, p, &s);
        for (int i = 0; i < s.n; ++i) w[i] = s.w[i];
        return s.n;
    }

private:
    static void shape(int type, const double p[3], Shape* s) {
        switch (type) {
            case kVtkWedge:
                return wedge_shape(p, s);
            case kVtkPyramid:
                return pyramid_shape(p, s);
            case kVtkQuad:
            case kVtkPixel:
                return quad_shape(p, s);
            default:
                return hex_shape(p, s);
        }
    }

    const Mesh& mesh_;
    const Frame& frame_;
};

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

// The polygons and triangle strips of a flat mesh as triangles: a strip's consecutive
// triples, a convex polygon fanned from its first vertex (fan triangles cover a convex polygon
// exactly; a non-convex one they would overfill, so it is refused). Coordinates along the
// frame's two axes. Returns false (and leaves `out` empty) when there is nothing to split.
bool split_flat_cells(const Mesh& mesh, const Frame& frame, const std::string& context, Mesh* out,
                      std::uint64_t* polygons, std::uint64_t* strips) {
    *polygons = *strips = 0;
    for (std::uint8_t t : mesh.types) {
        *polygons += t == kVtkPolygon;
        *strips += t == kVtkTriangleStrip;
    }
    if (*polygons + *strips == 0) return false;
    const int u = frame.axis[0], v = frame.axis[1];
    out->points = mesh.points;
    out->offsets.assign(1, 0);
    out->connectivity.clear();
    out->types.clear();
    const auto add_triangle = [&](std::int64_t a, std::int64_t b, std::int64_t c) {
        out->connectivity.insert(out->connectivity.end(), {a, b, c});
        out->offsets.push_back(std::int64_t(out->connectivity.size()));
        out->types.push_back(kVtkTriangle);
    };
    for (std::size_t c = 0; c < mesh.types.size(); ++c) {
        const int type = mesh.types[c];
        const std::int64_t* ids = &mesh.connectivity[mesh.offsets[c]];
        const std::int64_t n = mesh.offsets[c + 1] - mesh.offsets[c];
        if (type == kVtkTriangleStrip) {
            for (std::int64_t i = 0; i + 2 < n; ++i) add_triangle(ids[i], ids[i + 1], ids[i + 2]);
            continue;
        }
        if (type != kVtkPolygon) {
            out->connectivity.insert(out->connectivity.end(), ids, ids + n);
            out->offsets.push_back(std::int64_t(out->connectivity.size()));
            out->types.push_back(std::uint8_t(type));
            continue;
        }
        // Convex: every turn the same way, and the turns add up to one full turn (a star
        // polygon turns the same way but twice or more).
        const auto at = [&](std::int64_t i, int a) { return mesh.points[3 * ids[i % n] + a]; };
        double extent = 0;
        for (std::int64_t i = 0; i < n; ++i) {
            extent =
                std::max({extent, std::abs(at(i, u) - at(0, u)), std::abs(at(i, v) - at(0, v))});
        }
        const double tol = 1e-12 * extent * extent;
        double turning = 0;
        int sign = 0, bad = -1;
        for (std::int64_t i = 0; i < n && bad < 0; ++i) {
            const double e1u = at(i + 1, u) - at(i, u), e1v = at(i + 1, v) - at(i, v);
            const double e2u = at(i + 2, u) - at(i + 1, u), e2v = at(i + 2, v) - at(i + 1, v);
            const double z = e1u * e2v - e1v * e2u;
            if (z > tol || z < -tol) {
                const int s = z > 0 ? 1 : -1;
                if (sign != 0 && s != sign) bad = int((i + 1) % n);
                sign = s;
            }
            turning += std::atan2(z, e1u * e2u + e1v * e2v);
        }
        if (bad < 0 && sign != 0 && std::abs(std::abs(turning) - 2 * std::numbers::pi) > 1e-6)
            bad = 0;
        if (bad >= 0) {
            throw Error(ErrorKind::Unsupported, context,
                        "cell " + std::to_string(c) + " (" + vtk_cell_name(type) +
                            ") of the flat mesh is not convex (at its vertex " +
                            std::to_string(bad) +
                            "); only convex polygons are split into triangles here: "
                            "triangulate the mesh (ParaView: Filters > Triangulate) or resample "
                            "it in ParaView (Filters > Resample To Image) and save as .vti");
        }
        for (std::int64_t i = 1; i + 1 < n; ++i) add_triangle(ids[0], ids[i], ids[i + 1]);
    }
    return true;
}

}  // namespace

std::string vtk_cell_name(int type) {
    static const std::pair<int, const char*> kNames[] = {
        {0, "VTK_EMPTY_CELL"},
        {1, "VTK_VERTEX"},
        {2, "VTK_POLY_VERTEX"},
        {3, "VTK_LINE"},
        {4, "VTK_POLY_LINE"},
        {5, "VTK_TRIANGLE"},
        {6, "VTK_TRIANGLE_STRIP"},
        {7, "VTK_POLYGON"},
        {8, "VTK_PIXEL"},
        {9, "VTK_QUAD"},
        {10, "VTK_TETRA"},
        {11, "VTK_VOXEL"},
        {12, "VTK_HEXAHEDRON"},
        {13, "VTK_WEDGE"},
        {14, "VTK_PYRAMID"},
        {15, "VTK_PENTAGONAL_PRISM"},
        {16, "VTK_HEXAGONAL_PRISM"},
        {21, "VTK_QUADRATIC_EDGE"},
        {22, "VTK_QUADRATIC_TRIANGLE"},
        {23, "VTK_QUADRATIC_QUAD"},
        {24, "VTK_QUADRATIC_TETRA"},
        {25, "VTK_QUADRATIC_HEXAHEDRON"},
        {26, "VTK_QUADRATIC_WEDGE"},
        {27, "VTK_QUADRATIC_PYRAMID"},
        {28, "VTK_BIQUADRATIC_QUAD"},
        {29, "VTK_TRIQUADRATIC_HEXAHEDRON"},
        {30, "VTK_QUADRATIC_LINEAR_QUAD"},
        {31, "VTK_QUADRATIC_LINEAR_WEDGE"},
        {32, "VTK_BIQUADRATIC_QUADRATIC_WEDGE"},
        {33, "VTK_BIQUADRATIC_QUADRATIC_HEXAHEDRON"},
        {34, "VTK_BIQUADRATIC_TRIANGLE"},
        {35, "VTK_CUBIC_LINE"},
        {36, "VTK_QUADRATIC_POLYGON"},
        {37, "VTK_TRIQUADRATIC_PYRAMID"},
        {41, "VTK_CONVEX_POINT_SET"},
        {42, "VTK_POLYHEDRON"},
        {68, "VTK_LAGRANGE_CURVE"},
        {69, "VTK_LAGRANGE_TRIANGLE"},
        {70, "VTK_LAGRANGE_QUADRILATERAL"},
        {71, "VTK_LAGRANGE_TETRAHEDRON"},
        {72, "VTK_LAGRANGE_HEXAHEDRON"},
        {73, "VTK_LAGRANGE_WEDGE"},
        {74, "VTK_LAGRANGE_PYRAMID"},
        {75, "VTK_BEZIER_CURVE"},
        {76, "VTK_BEZIER_TRIANGLE"},
        {77, "VTK_BEZIER_QUADRILATERAL"},
        {78, "VTK_BEZIER_TETRAHEDRON"},
        {79, "VTK_BEZIER_HEXAHEDRON"},
        {80, "VTK_BEZIER_WEDGE"},
        {81, "VTK_BEZIER_PYRAMID"},
    };
    for (const auto& [n, name] : kNames) {
        if (n == type) return std::string(name) + " (" + std::to_string(type) + ")";
    }
    return "cell type " + std::to_string(type);
}

Mesh structured_mesh(Dims dims, std::vector<double> points) {
    Mesh m;
    m.points = std::move(points);
    const int flat = dims.x < 2 ? 0 : dims.y < 2 ? 1 : dims.z < 2 ? 2 : -1;
    // Cells per axis; along a flat axis there is no cell step.
    const std::int64_t cx = std::max(dims.x - 1, 1), cy = std::max(dims.y - 1, 1),
                       cz = std::max(dims.z - 1, 1);
    const std::int64_t cells = cx * cy * cz;
    const int per = flat < 0 ? 8 : 4;
    m.types.assign(static_cast<std::size_t>(cells), flat < 0 ? kVtkHexahedron : kVtkQuad);
    m.offsets.resize(static_cast<std::size_t>(cells) + 1);
    m.connectivity.resize(static_cast<std::size_t>(cells) * per);
    const std::int64_t nx = dims.x, ny = dims.y;
    // The two in-plane steps of a quad, or x, y, z for a hexahedron.
    const std::int64_t step[3] = {1, nx, nx * ny};
    int u = 0, v = 1;
    if (flat == 0) u = 1, v = 2;
    if (flat == 1) u = 0, v = 2;
    std::size_t c = 0;
    for (std::int64_t k = 0; k < cz; ++k)
        for (std::int64_t j = 0; j < cy; ++j)
            for (std::int64_t i = 0; i < cx; ++i, ++c) {
                const std::int64_t base = (k * ny + j) * nx + i;
                std::int64_t* out = &m.connectivity[c * per];
                for (int q = 0; q < per; ++q) {
                    const double* corner = kHexCorner[q];
                    if (per == 8) {
                        out[q] = base + std::int64_t(corner[0]) * step[0] +
                                 std::int64_t(corner[1]) * step[1] +
                                 std::int64_t(corner[2]) * step[2];
                    } else {
                        out[q] = base + std::int64_t(corner[0]) * step[u] +
                                 std::int64_t(corner[1]) * step[v];
                    }
                }
                m.offsets[c + 1] = std::int64_t(c + 1) * per;
            }
    return m;
}

void check_mesh(const Mesh& mesh, const std::string& context) {
    const std::uint64_t np = mesh.num_points();
    for (std::uint64_t i = 0; i < mesh.points.size(); ++i) {
        if (!std::isfinite(mesh.points[i])) {
            throw Error(ErrorKind::Format, context,
                        "point " + std::to_string(i / 3) + " has a coordinate that is not finite");
        }
    }
    if (mesh.offsets.size() != mesh.types.size() + 1 || mesh.offsets.front() != 0 ||
        mesh.offsets.back() != std::int64_t(mesh.connectivity.size())) {
        throw Error(ErrorKind::Format, context,
                    "the cells' offsets do not match their connectivity (" +
                        std::to_string(mesh.connectivity.size()) + " point ids)");
    }
    for (std::size_t c = 0; c < mesh.types.size(); ++c) {
        const int type = mesh.types[c];
        const std::string cell = "cell " + std::to_string(c) + " (" + vtk_cell_name(type) + ")";
        if (type != kVtkEmptyCell && cell_dimension(type) < 0) {
            const bool poly = type == 42 || type == 41 || type == 15 || type == 16;
            throw Error(ErrorKind::Unsupported, context,
                        cell +
                            " is not supported: only linear cells are (vertices, lines, "
                            "triangles, quads, pixels, polygons, tetrahedra, voxels, "
                            "hexahedra, wedges, pyramids); " +
                            (poly ? std::string("split polyhedra into tetrahedra (ParaView: "
                                                "Filters > Tetrahedralize)")
                                  : std::string("subdivide higher-order cells into linear ones "
                                                "(ParaView: Filters > Tessellate)")) +
                            ", or resample in ParaView (Filters > Resample To Image) and save "
                            "the result as .vti");
        }
        const std::int64_t begin = mesh.offsets[c], end = mesh.offsets[c + 1];
        if (end < begin) {
            throw Error(ErrorKind::Format, context,
                        "the offsets decrease at " + cell + ": " + std::to_string(end) + " < " +
                            std::to_string(begin));
        }
        const std::int64_t n = end - begin;
        const int want = fixed_vertices(type);
        if ((want > 0 && n != want) || (want == 0 && type != kVtkEmptyCell && n < 1) ||
            ((type == kVtkTriangleStrip || type == kVtkPolygon) && n < 3)) {
            throw Error(ErrorKind::Format, context,
                        cell + " has " + std::to_string(n) + " points" +
                            (want > 0 ? "; it needs " + std::to_string(want) : std::string()));
        }
        for (std::int64_t i = begin; i < end; ++i) {
            const std::int64_t id = mesh.connectivity[i];
            if (id < 0 || std::uint64_t(id) >= np) {
                throw Error(ErrorKind::Format, context,
                            cell + " uses point " + std::to_string(id) + "; the mesh has " +
                                std::to_string(np) + " points");
            }
        }
    }
}

std::vector<float> mesh_cell_to_point(const Mesh& mesh, const std::vector<float>& cells,
                                      const std::vector<std::uint8_t>& cell_valid) {
    const std::size_t np = mesh.num_points();
    std::vector<double> sum(3 * np, 0.0);
    std::vector<std::uint32_t> count(np, 0);
    for (std::size_t c = 0; c < mesh.types.size(); ++c) {
        if (mesh.types[c] == kVtkEmptyCell || (!cell_valid.empty() && !cell_valid[c])) continue;
        for (std::int64_t i = mesh.offsets[c]; i < mesh.offsets[c + 1]; ++i) {
            const std::size_t p = static_cast<std::size_t>(mesh.connectivity[i]);
            for (int a = 0; a < 3; ++a) sum[3 * p + a] += cells[3 * c + a];
            ++count[p];
        }
    }
    std::vector<float> out(3 * np);
    for (std::size_t p = 0; p < np; ++p) {
        for (int a = 0; a < 3; ++a) {
            out[3 * p + a] = count[p] ? float(sum[3 * p + a] / count[p])
                                      : std::numeric_limits<float>::quiet_NaN();
        }
    }
    return out;
}

VectorField resample_mesh(const Mesh& input, const std::vector<float>& values,
                          const std::string& what, const ResampleOptions& options,
                          std::uint64_t memory_limit, const std::string& context) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::size_t np = input.num_points();
    if (np == 0) throw Error(ErrorKind::Format, context, "the " + what + " has no points");
    // Bounds of the points, and the axes along which the mesh is flat.
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) lo[a] = hi[a] = input.points[a];
    for (std::size_t p = 1; p < np; ++p) {
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], input.points[3 * p + a]);
            hi[a] = std::max(hi[a], input.points[3 * p + a]);
        }
    }
    const double diag =
        std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                  (hi[2] - lo[2]) * (hi[2] - lo[2]));
    Frame frame;
    frame.dim = 0;
    for (int a = 0; a < 3; ++a) {
        if (hi[a] - lo[a] > 1e-9 * diag) frame.axis[frame.dim++] = a;
    }
    if (frame.dim < 2) {
        throw Error(ErrorKind::Format, context,
                    "the " + what + "'s points lie on a line or a point (bounds " + num(lo[0]) +
                        ".." + num(hi[0]) + ", " + num(lo[1]) + ".." + num(hi[1]) + ", " +
                        num(lo[2]) + ".." + num(hi[2]) + "): a field needs an area to trace in");
    }
    const int dim = frame.dim;
    // A flat mesh's polygons and strips as triangles (2-D solvers write them).
    Mesh split;
    std::uint64_t polygons = 0, strips = 0;
    if (dim == 2) {
        check_memory_limit(context, 2 * input.bytes() + values.size() * 4, memory_limit);
    }
    const bool was_split =
        dim == 2 && split_flat_cells(input, frame, context, &split, &polygons, &strips);
    const Mesh& mesh = was_split ? split : input;
    const std::size_t nc = mesh.num_cells();
    // The cells that take part: those of the frame's dimension.
    std::vector<std::uint32_t> used;
    std::uint64_t skipped = 0;
    std::array<std::uint64_t, 16> by_type{};
    if (nc >= std::numeric_limits<std::uint32_t>::max()) {
        throw Error(ErrorKind::LimitExceeded, context,
                    "the " + what + " has " + std::to_string(nc) + " cells; at most 2^32 - 1");
    }
    check_memory_limit(context, mesh.bytes() + values.size() * 4 + nc * (4 + 48), memory_limit);
    for (std::size_t c = 0; c < nc; ++c) {
        const int type = mesh.types[c];
        if (type == kVtkEmptyCell) continue;
        if (cell_dimension(type) != dim) {
            ++skipped;
            continue;
        }
        used.push_back(std::uint32_t(c));
        ++by_type[type];
    }
    if (used.empty() && dim == 3 && skipped > 0) {
        // Only 2-D cells, in a plane through the box that is not perpendicular to an axis.
        bool faces = false;
        for (std::uint8_t t : mesh.types) faces = faces || cell_dimension(t) == 2;
        if (faces) {
            throw Error(ErrorKind::Unsupported, context,
                        "the " + what + " is a 2-D slice in a tilted plane (its points span " +
                            num(lo[0]) + ".." + num(hi[0]) + ", " + num(lo[1]) + ".." + num(hi[1]) +
                            ", " + num(lo[2]) + ".." + num(hi[2]) +
                            "): a 2-D field must lie in a plane of constant x, y or z; rotate "
                            "it into one (ParaView: Filters > Transform, rotating the vectors "
                            "too) and save the result");
        }
    }
    if (used.empty()) {
        throw Error(ErrorKind::Format, context,
                    "the " + what + " has no " + std::to_string(dim) + "-D cells to sample " +
                        (dim == 3 ? "(tetrahedra, hexahedra, wedges, pyramids, voxels)"
                                  : "(triangles, quads, pixels, polygons, triangle strips): its "
                                    "points lie in a plane"));
    }
    // Each used cell's bounding box, in frame coordinates.
    Locator loc(mesh, frame);
    std::vector<double> box(used.size() * 6);
    std::vector<double> sizes(used.size());
    for (std::size_t u = 0; u < used.size(); ++u) {
        const std::size_t c = used[u];
        double* b = &box[6 * u];
        for (int a = 0; a < 3; ++a) {
            b[a] = std::numeric_limits<double>::infinity();
            b[3 + a] = -std::numeric_limits<double>::infinity();
        }
        for (std::int64_t i = mesh.offsets[c]; i < mesh.offsets[c + 1]; ++i) {
            double v[3];
            loc.vertex(mesh.connectivity[i], v);
            for (int a = 0; a < dim; ++a) {
                b[a] = std::min(b[a], v[a]);
                b[3 + a] = std::max(b[3 + a], v[a]);
            }
        }
        // The cell's finest extent, as the rectilinear path takes the finest spacing: a grid
        // that fine samples every typical cell along its thinnest axis.
        double side = std::numeric_limits<double>::infinity();
        for (int a = 0; a < dim; ++a) {
            if (b[3 + a] > b[a]) side = std::min(side, b[3 + a] - b[a]);
        }
        sizes[u] = std::isfinite(side) ? side : 0;
    }
    // The typical cell size: the median over the cells of their boxes' shortest side.
    std::vector<double> sorted = sizes;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    double h = sorted[sorted.size() / 2];
    const double median_cell = h;
    release(sorted);
    if (!(h > 0)) h = diag / 64;  // degenerate median cell: a coarse default

    // The grid: fixed, or at spacing h grown until it fits max_points and the memory limit.
    int n[3] = {1, 1, 1};
    bool capped = false;
    const bool fixed = options.dims.x > 0 || options.dims.y > 0 || options.dims.z > 0;
    const double held = double(mesh.bytes() + values.size() * 4 + box.size() * 8);
    if (fixed) {
        for (int a = 0; a < 3; ++a) {
            const bool flat = std::find(frame.axis, frame.axis + dim, a) == frame.axis + dim;
            n[a] = flat ? 1 : options.dims[a];
            if (!flat && n[a] < 2) {
                throw Error(ErrorKind::InvalidArgument, context,
                            std::string("the resample grid needs at least 2 points along ") +
                                "xyz"[a] + ", the " + what + " extends along it");
            }
        }
        const double count = double(n[0]) * n[1] * n[2];
        check_memory_limit(context, std::uint64_t(std::min(count * 13 + held, 1e19)), memory_limit);
    } else {
        for (;;) {
            double count = 1;
            for (int k = 0; k < dim; ++k) {
                const int a = frame.axis[k];
                const double m = std::max(2.0, std::floor((hi[a] - lo[a]) / h + 0.5) + 1);
                n[a] = m < 2e9 ? static_cast<int>(m) : 0;
                count *= m;
            }
            const bool fits = n[0] > 0 && n[1] > 0 && n[2] > 0 &&
                              count <= double(options.max_points) &&
                              count * 13 + held <= double(memory_limit);
            if (fits) break;
            if (count <= 8) {
                check_memory_limit(context, std::uint64_t(std::min(count * 13 + held, 1e19)),
                                   memory_limit);
                break;
            }
            h *= 1.1;
            capped = true;
        }
    }
    Vec3 spacing{1, 1, 1};
    for (int a = 0; a < 3; ++a) {
        if (n[a] > 1) spacing[a] = (hi[a] - lo[a]) / double(n[a] - 1);
    }

    // Bin grid over the frame's bounds, about one bin per cell, following the aspect.
    double flo[3] = {0, 0, 0}, fext[3] = {1, 1, 1};
    double vol = 1;
    for (int k = 0; k < dim; ++k) {
        flo[k] = lo[frame.axis[k]];
        fext[k] = hi[frame.axis[k]] - lo[frame.axis[k]];
        vol *= fext[k];
    }
    const double bin = std::pow(vol / double(used.size()), 1.0 / dim);
    int nb[3] = {1, 1, 1};
    for (int k = 0; k < dim; ++k) {
        nb[k] = int(std::clamp(std::ceil(fext[k] / bin), 1.0, 4096.0));
    }
    const std::size_t bins = std::size_t(nb[0]) * nb[1] * nb[2];
    const auto bin_range = [&](const double* b, int r[6]) {
        for (int k = 0; k < 3; ++k) {
            if (k >= dim) {
                r[k] = r[3 + k] = 0;
                continue;
            }
            const double s = nb[k] / fext[k];
            const double slack = kInsideTol * fext[k];
            r[k] = std::clamp(int(std::floor((b[k] - slack - flo[k]) * s)), 0, nb[k] - 1);
            r[3 + k] = std::clamp(int(std::floor((b[3 + k] + slack - flo[k]) * s)), 0, nb[k] - 1);
        }
    };
    std::vector<std::uint64_t> start(bins + 1, 0);
    check_memory_limit(context, std::uint64_t(held) + start.size() * 8, memory_limit);
    for (std::size_t u = 0; u < used.size(); ++u) {
        int r[6];
        bin_range(&box[6 * u], r);
        for (int z = r[2]; z <= r[5]; ++z)
            for (int y = r[1]; y <= r[4]; ++y)
                for (int x = r[0]; x <= r[3]; ++x)
                    ++start[(std::size_t(z) * nb[1] + y) * nb[0] + x + 1];
    }
    for (std::size_t b = 0; b < bins; ++b) start[b + 1] += start[b];
    check_memory_limit(context,
                       std::uint64_t(held) + start.size() * 8 + start.back() * 4 +
                           std::uint64_t(n[0]) * n[1] * n[2] * 13,
                       memory_limit);
    std::vector<std::uint32_t> entries(start.back());
    {
        std::vector<std::uint64_t> fill(start.begin(), start.end() - 1);
        for (std::size_t u = 0; u < used.size(); ++u) {
            int r[6];
            bin_range(&box[6 * u], r);
            for (int z = r[2]; z <= r[5]; ++z)
                for (int y = r[1]; y <= r[4]; ++y)
                    for (int x = r[0]; x <= r[3]; ++x) {
                        entries[fill[(std::size_t(z) * nb[1] + y) * nb[0] + x]++] =
                            std::uint32_t(u);
                    }
        }
    }

    // Each sample: the first cell (in file order) that holds it. Rows are independent, so the
    // bytes do not depend on the thread count.
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const Dims dims{n[0], n[1], n[2]};
    std::vector<float> out(3 * dims.count(), nan);
    std::vector<std::uint8_t> found(dims.count(), 0);
    const std::size_t rows = std::size_t(n[1]) * n[2];
    parallel_for(
        rows, options.threads,
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t row = begin; row < end; ++row) {
                const int j = int(row % n[1]), k = int(row / n[1]);
                for (int i = 0; i < n[0]; ++i) {
                    const int idx[3] = {i, j, k};
                    double world[3];
                    for (int a = 0; a < 3; ++a) {
                        world[a] =
                            idx[a] + 1 == n[a] && n[a] > 1 ? hi[a] : lo[a] + idx[a] * spacing[a];
                    }
                    double x[3] = {0, 0, 0};
                    int bi[3] = {0, 0, 0};
                    for (int q = 0; q < dim; ++q) {
                        x[q] = world[frame.axis[q]];
                        bi[q] = std::clamp(int(std::floor((x[q] - flo[q]) * nb[q] / fext[q])), 0,
                                           nb[q] - 1);
                    }
                    const std::size_t b = (std::size_t(bi[2]) * nb[1] + bi[1]) * nb[0] + bi[0];
                    const std::size_t p = (std::size_t(k) * n[1] + j) * n[0] + i;
                    for (std::uint64_t e = start[b]; e < start[b + 1]; ++e) {
                        const std::uint32_t u = entries[e];
                        const double* bx = &box[6 * u];
                        bool in_box = true;
                        for (int q = 0; q < dim && in_box; ++q) {
                            const double slack = kInsideTol * (bx[3 + q] - bx[q]);
                            in_box = x[q] >= bx[q] - slack && x[q] <= bx[3 + q] + slack;
                        }
                        if (!in_box) continue;
                        double w[8];
                        std::int64_t ids[8];
                        const int m = loc.weights(used[u], x, w, ids);
                        if (m == 0) continue;
                        found[p] = 1;
                        double acc[3] = {0, 0, 0};
                        bool ok = true;
                        for (int v = 0; v < m && ok; ++v) {
                            const float* s = &values[3 * ids[v]];
                            ok = std::isfinite(s[0]) && std::isfinite(s[1]) && std::isfinite(s[2]);
                            for (int a = 0; a < 3; ++a) acc[a] += w[v] * s[a];
                        }
                        if (ok) {
                            for (int a = 0; a < 3; ++a) out[3 * p + a] = float(acc[a]);
                        }
                        break;
                    }
                }
            }
        },
        4);
    const std::size_t outside = std::size_t(std::count(found.begin(), found.end(), 0));
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    std::string kinds;
    for (int t = 0; t < 16; ++t) {
        if (!by_type[t]) continue;
        kinds += (kinds.empty() ? "" : ", ") + std::to_string(by_type[t]) + " " +
                 vtk_cell_name(t).substr(4, vtk_cell_name(t).find(' ') - 4);
    }
    char note[600];
    std::snprintf(note, sizeof note,
                  "%s of %zu points and %zu cells (%s) resampled onto a uniform %d x %d x %d "
                  "grid over its bounds (spacing %g x %g x %g; %s), in %.0f ms; %zu of %zu "
                  "points lie outside the mesh and are invalid",
                  what.c_str(), np, nc, kinds.c_str(), n[0], n[1], n[2], spacing.x, spacing.y,
                  spacing.z,
                  fixed    ? "as field.resample.dims asks"
                  : capped ? ("coarser than the median cell size " + num(median_cell) +
                              " to fit the point cap and the memory limit")
                                 .c_str()
                           : ("the median cell size " + num(median_cell)).c_str(),
                  ms, outside, dims.count());
    VectorField field(dims, {lo[0], lo[1], lo[2]}, spacing, std::move(out));
    field.add_note(note);
    if (was_split) {
        field.add_note("the flat mesh's " + std::to_string(polygons) + " polygons and " +
                       std::to_string(strips) + " triangle strips are sampled as " +
                       std::to_string(by_type[kVtkTriangle]) +
                       " triangles (with the mesh's own; convex polygons fanned from their "
                       "first vertex)");
    }
    if (skipped > 0) {
        field.add_note(std::to_string(skipped) + " cells of lower dimension than the " +
                       std::to_string(dim) + "-D mesh (vertices, lines" +
                       (dim == 3 ? ", faces" : "") + ") take no part in the resampling");
    }
    return field;
}

}  // namespace tracevol
