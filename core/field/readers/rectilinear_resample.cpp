#include "core/field/readers/rectilinear_resample.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/field/readers/mesh_resample.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"
#include "core/util/large_array.h"

namespace tracevol {

namespace {

bool evenly_spaced(const std::vector<double>& c) {
    if (c.size() < 3) return true;
    const double h = (c.back() - c.front()) / double(c.size() - 1);
    for (std::size_t i = 1; i + 1 < c.size(); ++i) {
        if (std::abs(c[i] - (c.front() + double(i) * h)) > 1e-6 * h) return false;
    }
    return true;
}

double finest(const std::vector<double>& c) {
    double h = std::numeric_limits<double>::infinity();
    for (std::size_t i = 1; i < c.size(); ++i) h = std::min(h, c[i] - c[i - 1]);
    return h;
}

// For each uniform sample along an axis: the source cell and the fraction within it.
struct AxisMap {
    std::vector<int> cell;
    std::vector<double> f;
};

AxisMap map_axis(const std::vector<double>& c, int n, double spacing) {
    AxisMap m;
    m.cell.resize(n);
    m.f.resize(n);
    if (c.size() == 1) return m;  // zeros
    for (int i = 0; i < n; ++i) {
        const double x = i + 1 == n ? c.back() : c.front() + i * spacing;
        const auto it = std::upper_bound(c.begin(), c.end(), x);
        int cell = static_cast<int>(it - c.begin()) - 1;
        cell = std::clamp(cell, 0, static_cast<int>(c.size()) - 2);
        m.cell[i] = cell;
        m.f[i] = std::clamp((x - c[cell]) / (c[cell + 1] - c[cell]), 0.0, 1.0);
    }
    return m;
}

}  // namespace

void check_coordinates(const AxisCoordinates& coords, const std::string& context) {
    for (int a = 0; a < 3; ++a) {
        const std::vector<double>& c = coords[a];
        const std::string axis = std::string(1, "xyz"[a]) + " coordinates";
        if (c.empty()) throw Error(ErrorKind::Format, context, axis + ": none given");
        for (std::size_t i = 0; i < c.size(); ++i) {
            if (!std::isfinite(c[i])) {
                throw Error(ErrorKind::Format, context,
                            axis + ": value " + std::to_string(i) + " is not finite");
            }
            if (i > 0 && !(c[i] > c[i - 1])) {
                throw Error(ErrorKind::Unsupported, context,
                            axis + " must increase: value " + std::to_string(i) + " (" +
                                std::to_string(c[i]) + ") is not above the one before (" +
                                std::to_string(c[i - 1]) +
                                "); a mirrored or degenerate axis is not supported (ParaView: "
                                "Resample To Image, then save as .vti)");
            }
        }
    }
}

VectorField resample_rectilinear(const AxisCoordinates& coords, std::vector<float> values,
                                 std::uint64_t memory_limit, const std::string& context,
                                 const ResampleOptions& resample) {
    const Dims target = resample.dims;
    check_coordinates(coords, context);
    const Dims src{int(coords[0].size()), int(coords[1].size()), int(coords[2].size())};
    Vec3 origin{coords[0].front(), coords[1].front(), coords[2].front()};
    const bool fixed = target.count() > 0;
    if (!fixed && evenly_spaced(coords[0]) && evenly_spaced(coords[1]) &&
        evenly_spaced(coords[2])) {
        Vec3 spacing{1, 1, 1};
        for (int a = 0; a < 3; ++a) {
            if (coords[a].size() > 1) {
                spacing[a] = (coords[a].back() - coords[a].front()) / double(coords[a].size() - 1);
            }
        }
        VectorField f(src, origin, spacing, std::move(values));
        f.add_note("rectilinear coordinates are evenly spaced: read as image data");
        return f;
    }
    const auto t0 = std::chrono::steady_clock::now();
    double h = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
        if (coords[a].size() > 1) h = std::min(h, finest(coords[a]));
    }
    const double finest_source = h;
    // Points per axis at spacing h (the finest), grown until the grid and the source fit.
    const double source_bytes = double(values.size()) * sizeof(float);
    const double limit = double(memory_limit);
    int n[3];
    bool capped = false;
    for (; fixed;) {
        double count = 1;
        for (int a = 0; a < 3; ++a) {
            n[a] = coords[a].size() > 1 ? std::max(2, target[a]) : 1;
            count *= n[a];
        }
        check_memory_limit(context, std::uint64_t(std::min(count * 13 + source_bytes, 1e19)),
                           memory_limit);
        break;
    }
    for (; !fixed;) {
        double count = 1;
        for (int a = 0; a < 3; ++a) {
            const double extent = coords[a].back() - coords[a].front();
            const double k =
                coords[a].size() > 1 ? std::max(2.0, std::floor(extent / h + 0.5) + 1) : 1.0;
            n[a] = k < 2e9 ? static_cast<int>(k) : 0;
            count *= k;
        }
        // The samples, their validity mask, and the source still held; the point cap.
        if (n[0] > 0 && n[1] > 0 && n[2] > 0 && count * 13 + source_bytes <= limit &&
            count <= double(resample.max_points))
            break;
        if (count <= double(src.count())) {
            // Not even a grid as fine as the source's point count fits.
            check_memory_limit(context, std::uint64_t(std::min(count * 13 + source_bytes, 1e19)),
                               memory_limit);
        }
        if (count <= 8) {  // 2 points an axis: max_points is at least 8
            check_memory_limit(context, std::uint64_t(count * 13 + source_bytes), memory_limit);
            break;
        }
        h *= 1.25;
        capped = true;
    }
    const Dims dims{n[0], n[1], n[2]};
    Vec3 spacing{1, 1, 1};
    for (int a = 0; a < 3; ++a) {
        if (n[a] > 1) spacing[a] = (coords[a].back() - coords[a].front()) / double(n[a] - 1);
    }
    const AxisMap mx = map_axis(coords[0], n[0], spacing.x);
    const AxisMap my = map_axis(coords[1], n[1], spacing.y);
    const AxisMap mz = map_axis(coords[2], n[2], spacing.z);
    std::vector<float> out(3 * dims.count());
    const int di = src.x > 1, dj = src.y > 1, dk = src.z > 1;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::size_t p = 0;
    for (int k = 0; k < n[2]; ++k)
        for (int j = 0; j < n[1]; ++j)
            for (int i = 0; i < n[0]; ++i, ++p) {
                const double f[3] = {mx.f[i], my.f[j], mz.f[k]};
                double acc[3] = {0, 0, 0};
                bool ok = true;
                for (int c = 0; c < 8 && ok; ++c) {
                    const int ci = mx.cell[i] + ((c & 1) ? di : 0);
                    const int cj = my.cell[j] + ((c & 2) ? dj : 0);
                    const int ck = mz.cell[k] + ((c & 4) ? dk : 0);
                    const double w = ((c & 1) ? f[0] : 1 - f[0]) * ((c & 2) ? f[1] : 1 - f[1]) *
                                     ((c & 4) ? f[2] : 1 - f[2]);
                    const float* s =
                        &values[3 * ((static_cast<std::size_t>(ck) * src.y + cj) * src.x + ci)];
                    if (!(std::isfinite(s[0]) && std::isfinite(s[1]) && std::isfinite(s[2]))) {
                        ok = false;
                        break;
                    }
                    for (int a = 0; a < 3; ++a) acc[a] += w * s[a];
                }
                for (int a = 0; a < 3; ++a) out[3 * p + a] = ok ? float(acc[a]) : nan;
            }
    release(values);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    double coarsest = 0;
    for (int a = 0; a < 3; ++a) {
        for (std::size_t i = 1; i < coords[a].size(); ++i) {
            coarsest = std::max(coarsest, coords[a][i] - coords[a][i - 1]);
        }
    }
    char note[400];
    std::snprintf(note, sizeof note,
                  "rectilinear grid of %d x %d x %d points (spacing %g to %g) resampled onto a "
                  "uniform %d x %d x %d grid (spacing %g x %g x %g%s), trilinear, in %.0f ms",
                  src.x, src.y, src.z, finest_source, coarsest, n[0], n[1], n[2], spacing.x,
                  spacing.y, spacing.z,
                  fixed    ? ", as field.resample.dims asks"
                  : capped ? ", coarser than the finest source cell to fit --max-memory "
                             "and field.resample.max_points"
                           : "",
                  ms);
    VectorField field(dims, origin, spacing, std::move(out));
    field.add_note(note);
    return field;
}

VectorField resample_oriented(Dims dims, Vec3 origin, const std::array<Vec3, 3>& axes,
                              std::vector<float> values, std::uint64_t memory_limit,
                              const std::string& context, const ResampleOptions& resample) {
    const Dims target = resample.dims;
    const bool fixed = target.count() > 0;
    const auto t0 = std::chrono::steady_clock::now();
    if (dims.x < 2 || dims.y < 2 || dims.z < 2) {
        // A rotated slice: its points as a structured mesh of quads, which resample_mesh takes
        // as a 2-D field when the plane is perpendicular to an axis.
        const std::uint64_t np = dims.count();
        check_memory_limit(context, np * (24 + 12) + np * 8 * 5, memory_limit);
        std::vector<double> pts(3 * np);
        std::size_t p = 0;
        for (int k = 0; k < dims.z; ++k)
            for (int j = 0; j < dims.y; ++j)
                for (int i = 0; i < dims.x; ++i, ++p) {
                    const Vec3 w =
                        origin + axes[0] * double(i) + axes[1] * double(j) + axes[2] * double(k);
                    for (int a = 0; a < 3; ++a) pts[3 * p + a] = w[a];
                }
        const Mesh mesh = structured_mesh(dims, std::move(pts));
        return resample_mesh(mesh, values, "rotated slice", resample, memory_limit, context);
    }
    // Inverse of the 3 x 3 matrix whose columns are the axes.
    const Vec3 c0 = cross(axes[1], axes[2]), c1 = cross(axes[2], axes[0]),
               c2 = cross(axes[0], axes[1]);
    const double det = dot(axes[0], c0);
    if (!(std::abs(det) > 0) || !std::isfinite(det)) {
        throw Error(ErrorKind::Format, context, "the Direction matrix is singular");
    }
    Vec3 lo = origin, hi = origin;
    for (int c = 1; c < 8; ++c) {
        const Vec3 p = origin + axes[0] * double((c & 1) ? dims.x - 1 : 0) +
                       axes[1] * double((c & 2) ? dims.y - 1 : 0) +
                       axes[2] * double((c & 4) ? dims.z - 1 : 0);
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], p[a]);
            hi[a] = std::max(hi[a], p[a]);
        }
    }
    double h = std::min({length(axes[0]), length(axes[1]), length(axes[2])});
    const double finest_source = h;
    const double source_bytes = double(values.size()) * sizeof(float);
    int n[3];
    bool capped = false;
    for (; fixed;) {
        double count = 1;
        for (int a = 0; a < 3; ++a) {
            n[a] = std::max(2, target[a]);
            count *= n[a];
        }
        check_memory_limit(context, std::uint64_t(std::min(count * 13 + source_bytes, 1e19)),
                           memory_limit);
        break;
    }
    for (; !fixed;) {
        double count = 1;
        for (int a = 0; a < 3; ++a) {
            const double k = std::max(2.0, std::floor((hi[a] - lo[a]) / h + 0.5) + 1);
            n[a] = k < 2e9 ? static_cast<int>(k) : 0;
            count *= k;
        }
        if (n[0] > 0 && n[1] > 0 && n[2] > 0 && count * 13 + source_bytes <= double(memory_limit) &&
            count <= double(resample.max_points))
            break;
        if (count <= double(dims.count())) {
            check_memory_limit(context, std::uint64_t(std::min(count * 13 + source_bytes, 1e19)),
                               memory_limit);
        }
        if (count <= 8) {
            check_memory_limit(context, std::uint64_t(count * 13 + source_bytes), memory_limit);
            break;
        }
        h *= 1.25;
        capped = true;
    }
    Vec3 spacing;
    for (int a = 0; a < 3; ++a) spacing[a] = (hi[a] - lo[a]) / double(n[a] - 1);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::vector<float> out(3 * std::size_t(n[0]) * n[1] * n[2]);
    std::size_t p = 0, outside = 0;
    const double slack = 1e-9;
    for (int k = 0; k < n[2]; ++k)
        for (int j = 0; j < n[1]; ++j)
            for (int i = 0; i < n[0]; ++i, ++p) {
                const Vec3 w{lo.x + i * spacing.x, lo.y + j * spacing.y, lo.z + k * spacing.z};
                const Vec3 d = w - origin;
                // Grid coordinates: the inverse through the cofactors.
                const double u[3] = {dot(d, c0) / det, dot(d, c1) / det, dot(d, c2) / det};
                int i0[3];
                double f[3];
                bool inside = true;
                for (int a = 0; a < 3; ++a) {
                    const int na = dims[a];
                    if (!(u[a] >= -slack) || !(u[a] <= na - 1 + slack)) {
                        inside = false;
                        break;
                    }
                    i0[a] = std::clamp(static_cast<int>(std::floor(u[a])), 0, na - 2);
                    f[a] = std::clamp(u[a] - i0[a], 0.0, 1.0);
                }
                bool ok = inside;
                double acc[3] = {0, 0, 0};
                for (int c = 0; c < 8 && ok; ++c) {
                    const int ci = i0[0] + (c & 1), cj = i0[1] + ((c >> 1) & 1),
                              ck = i0[2] + ((c >> 2) & 1);
                    const double wgt = ((c & 1) ? f[0] : 1 - f[0]) * ((c & 2) ? f[1] : 1 - f[1]) *
                                       ((c & 4) ? f[2] : 1 - f[2]);
                    const float* s =
                        &values[3 * ((static_cast<std::size_t>(ck) * dims.y + cj) * dims.x + ci)];
                    if (!(std::isfinite(s[0]) && std::isfinite(s[1]) && std::isfinite(s[2]))) {
                        ok = false;
                        break;
                    }
                    for (int a = 0; a < 3; ++a) acc[a] += wgt * s[a];
                }
                if (!inside) ++outside;
                for (int a = 0; a < 3; ++a) out[3 * p + a] = ok ? float(acc[a]) : nan;
            }
    release(values);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    char note[400];
    std::snprintf(note, sizeof note,
                  "rotated image of %d x %d x %d points (step %g) resampled onto an axis-aligned "
                  "%d x %d x %d grid over its bounding box (spacing %g x %g x %g%s), trilinear, "
                  "in %.0f ms; %zu points outside the rotated grid are invalid; the vectors are "
                  "taken to be in the world frame",
                  dims.x, dims.y, dims.z, finest_source, n[0], n[1], n[2], spacing.x, spacing.y,
                  spacing.z,
                  fixed    ? ", as field.resample.dims asks"
                  : capped ? ", coarser to fit --max-memory and field.resample.max_points"
                           : "",
                  ms, outside);
    VectorField field({n[0], n[1], n[2]}, lo, spacing, std::move(out));
    field.add_note(note);
    return field;
}

}  // namespace tracevol
