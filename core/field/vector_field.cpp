#include "core/field/vector_field.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "core/util/error.h"

namespace tracevol {

namespace {

std::string shown(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v);
    return buf;
}

}  // namespace

std::string grid_geometry_problem(Dims dims, Vec3 origin, Vec3 spacing) {
    for (int a = 0; a < 3; ++a) {
        const std::string axis = std::string("axis ") + "xyz"[a] + ": ";
        const double o = origin[a], s = spacing[a];
        if (!(s > 0) || !std::isfinite(s)) {
            return axis + "spacing " + shown(s) + " is not positive and finite";
        }
        if (!std::isfinite(o)) return axis + "origin " + shown(o) + " is not finite";
        if (dims[a] < 2) continue;
        const double last = o + double(dims[a] - 1) * s;
        if (!std::isfinite(last) || !std::isfinite(last - o)) {
            return axis + "the last of " + std::to_string(dims[a]) + " samples from origin " +
                   shown(o) + " at spacing " + shown(s) + " lies beyond the range of double";
        }
        // Where coordinates are largest, their precision is coarsest.
        if (!(o + s > o) || !(last - s < last)) {
            return axis + "spacing " + shown(s) + " is below the precision of coordinates near " +
                   shown(std::abs(o) > std::abs(last) ? o : last) +
                   ": neighbouring samples would share a coordinate";
        }
    }
    return "";
}

VectorField::VectorField(Dims dims, Vec3 origin, Vec3 spacing, std::vector<float> data)
    : dims_(dims), origin_(origin), spacing_(spacing), data_(std::move(data)) {
    if (dims.x < 1 || dims.y < 1 || dims.z < 1) {
        throw Error(ErrorKind::InvalidArgument, "field",
                    "dimensions must be positive, got " + std::to_string(dims.x) + " x " +
                        std::to_string(dims.y) + " x " + std::to_string(dims.z));
    }
    if (const std::string problem = grid_geometry_problem(dims, origin, spacing);
        !problem.empty()) {
        throw Error(ErrorKind::InvalidArgument, "field", problem);
    }
    if (data_.size() != 3 * dims.count()) {
        throw Error(ErrorKind::InvalidArgument, "field",
                    "expected " + std::to_string(3 * dims.count()) + " floats, got " +
                        std::to_string(data_.size()));
    }
    const std::size_t n = dims.count();
    double sum = 0;
    double lo = INFINITY, hi = 0;
    std::size_t invalid = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const float* v = &data_[3 * i];
        const bool ok = std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
        if (!ok) {
            if (mask_.empty()) mask_.assign(n, 1);
            mask_[i] = 0;
            ++invalid;
            continue;
        }
        const double s = std::sqrt(double(v[0]) * v[0] + double(v[1]) * v[1] + double(v[2]) * v[2]);
        sum += s;
        lo = std::min(lo, s);
        hi = std::max(hi, s);
    }
    stats_.invalid_count = invalid;
    if (invalid < n) {
        stats_.min_speed = lo;
        stats_.max_speed = hi;
        stats_.mean_speed = sum / double(n - invalid);
    }
}

std::size_t VectorField::memory_bytes() const {
    return data_.size() * sizeof(float) + mask_.size();
}

int VectorField::flat_axis() const {
    for (int a = 0; a < 3; ++a) {
        if (dims_[a] == 1 && dims_[(a + 1) % 3] > 1 && dims_[(a + 2) % 3] > 1) return a;
    }
    return -1;
}

Box VectorField::bounds() const {
    return {origin_, position(dims_.x - 1, dims_.y - 1, dims_.z - 1)};
}

double VectorField::distance_to_cell_face(const Vec3& p, const Vec3& d) const {
    double t = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0 || spacing_[a] <= 0) continue;
        const double u = (p[a] - origin_[a]) / spacing_[a];
        // The next face strictly ahead: a point on a face belongs to the cell it moves into.
        const double face = d[a] > 0 ? std::floor(u) + 1 : std::ceil(u) - 1;
        t = std::min(t, (origin_[a] + face * spacing_[a] - p[a]) / d[a]);
    }
    return t;
}

SampleStatus VectorField::sample(const Vec3& p, Vec3* v) const {
    if (data_.empty()) return SampleStatus::OutOfDomain;
    if (mask_.empty() && dims_.x > 1 && dims_.y > 1 && dims_.z > 1) {
        // The common case (every sample valid, no flat axis) with the same arithmetic as the
        // general one below, in the same order, so the same bits: the three axes at once and
        // the corners unrolled, without the per-corner tests (a third of a tracer's time).
        const double ux = (p.x - origin_.x) / spacing_.x;
        const double uy = (p.y - origin_.y) / spacing_.y;
        const double uz = (p.z - origin_.z) / spacing_.z;
        if (!(ux >= -1e-9) || !(ux <= (dims_.x - 1) + 1e-9) || !(uy >= -1e-9) ||
            !(uy <= (dims_.y - 1) + 1e-9) || !(uz >= -1e-9) || !(uz <= (dims_.z - 1) + 1e-9)) {
            return SampleStatus::OutOfDomain;
        }
        const int cx = std::clamp(static_cast<int>(std::floor(ux)), 0, dims_.x - 2);
        const int cy = std::clamp(static_cast<int>(std::floor(uy)), 0, dims_.y - 2);
        const int cz = std::clamp(static_cast<int>(std::floor(uz)), 0, dims_.z - 2);
        const double fx = std::clamp(ux - cx, 0.0, 1.0);
        const double fy = std::clamp(uy - cy, 0.0, 1.0);
        const double fz = std::clamp(uz - cz, 0.0, 1.0);
        const double gx[2] = {1 - fx, fx}, gy[2] = {1 - fy, fy}, gz[2] = {1 - fz, fz};
        const float* base = &data_[3 * index(cx, cy, cz)];
        const std::size_t sy = 3 * static_cast<std::size_t>(dims_.x);
        const std::size_t sz = sy * static_cast<std::size_t>(dims_.y);
        double acc[3] = {0, 0, 0};
        for (int c = 0; c < 8; ++c) {
            const double w = gx[c & 1] * gy[(c >> 1) & 1] * gz[c >> 2];
            const float* s = base + ((c & 1) ? 3 : 0) + ((c & 2) ? sy : 0) + ((c & 4) ? sz : 0);
            acc[0] += w * s[0];
            acc[1] += w * s[1];
            acc[2] += w * s[2];
        }
        *v = {acc[0], acc[1], acc[2]};
        return SampleStatus::Ok;
    }
    int i0[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
        const double u = (p[a] - origin_[a]) / spacing_[a];
        const int n = dims_[a];
        // A small slack absorbs round-off at the far face (origin + (n-1) * spacing).
        if (!(u >= -1e-9) || !(u <= (n - 1) + 1e-9)) return SampleStatus::OutOfDomain;
        if (n == 1) {
            i0[a] = 0;
            f[a] = 0;
            continue;
        }
        int c = static_cast<int>(std::floor(u));
        c = std::clamp(c, 0, n - 2);
        i0[a] = c;
        f[a] = std::clamp(u - c, 0.0, 1.0);
    }
    const int di = dims_.x > 1 ? 1 : 0;
    const int dj = dims_.y > 1 ? 1 : 0;
    const int dk = dims_.z > 1 ? 1 : 0;
    double acc[3] = {0, 0, 0};
    for (int c = 0; c < 8; ++c) {
        const int ci = (c & 1) ? di : 0, cj = (c & 2) ? dj : 0, ck = (c & 4) ? dk : 0;
        const double w =
            ((c & 1) ? f[0] : 1 - f[0]) * ((c & 2) ? f[1] : 1 - f[1]) * ((c & 4) ? f[2] : 1 - f[2]);
        const std::size_t idx = index(i0[0] + ci, i0[1] + cj, i0[2] + ck);
        if (!mask_.empty() && mask_[idx] == 0) {
            // A zero-weight invalid corner still makes the cell invalid: the data there is
            // undefined, and a line must not skim along a NaN face.
            return SampleStatus::Invalid;
        }
        const float* s = &data_[3 * idx];
        acc[0] += w * s[0];
        acc[1] += w * s[1];
        acc[2] += w * s[2];
    }
    *v = {acc[0], acc[1], acc[2]};
    return SampleStatus::Ok;
}

}  // namespace tracevol
