#include "core/field/readers/solver_arrays.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tracevol {

Dims cell_dims(Dims points) {
    return {std::max(points.x - 1, 1), std::max(points.y - 1, 1), std::max(points.z - 1, 1)};
}

std::vector<float> to_three_components(std::vector<float> values, std::uint64_t components) {
    if (components == 3) return values;
    const std::size_t tuples = values.size() / components;
    std::vector<float> out(3 * tuples);
    for (std::size_t t = 0; t < tuples; ++t) {
        out[3 * t] = values[components * t];
        out[3 * t + 1] = components > 1 ? values[components * t + 1] : 0.0f;
        out[3 * t + 2] = 0.0f;
    }
    return out;
}

std::vector<float> cell_to_point(const std::vector<float>& cells, Dims points,
                                 const std::vector<std::uint8_t>& cell_valid) {
    const Dims c = cell_dims(points);
    std::vector<float> out(3 * points.count());
    const auto cell_range = [](int p, int n_points, int n_cells, int* lo, int* hi) {
        // Point p is used by cells p - 1 and p (those that exist); a flat axis has cell 0.
        if (n_points == 1) {
            *lo = *hi = 0;
            return;
        }
        *lo = std::max(p - 1, 0);
        *hi = std::min(p, n_cells - 1);
    };
    for (int k = 0; k < points.z; ++k) {
        int k0, k1;
        cell_range(k, points.z, c.z, &k0, &k1);
        for (int j = 0; j < points.y; ++j) {
            int j0, j1;
            cell_range(j, points.y, c.y, &j0, &j1);
            for (int i = 0; i < points.x; ++i) {
                int i0, i1;
                cell_range(i, points.x, c.x, &i0, &i1);
                double acc[3] = {0, 0, 0};
                int n = 0;
                for (int ck = k0; ck <= k1; ++ck) {
                    for (int cj = j0; cj <= j1; ++cj) {
                        for (int ci = i0; ci <= i1; ++ci) {
                            const std::size_t idx =
                                (static_cast<std::size_t>(ck) * c.y + cj) * c.x + ci;
                            if (!cell_valid.empty() && cell_valid[idx] == 0) continue;
                            for (int a = 0; a < 3; ++a) acc[a] += cells[3 * idx + a];
                            ++n;
                        }
                    }
                }
                const std::size_t p = (static_cast<std::size_t>(k) * points.y + j) * points.x + i;
                for (int a = 0; a < 3; ++a) {
                    out[3 * p + a] = n > 0 ? static_cast<float>(acc[a] / n)
                                           : std::numeric_limits<float>::quiet_NaN();
                }
            }
        }
    }
    return out;
}

std::vector<std::uint8_t> valid_from_mask(const std::vector<float>& mask) {
    std::vector<std::uint8_t> valid(mask.size());
    for (std::size_t i = 0; i < mask.size(); ++i) valid[i] = mask[i] != 0;
    return valid;
}

std::vector<std::uint8_t> valid_from_ghosts(const std::vector<float>& ghosts, unsigned hidden) {
    std::vector<std::uint8_t> valid(ghosts.size());
    for (std::size_t i = 0; i < ghosts.size(); ++i) {
        const float g = ghosts[i];
        const unsigned bits = g >= 0 && g < 256 ? static_cast<unsigned>(g) : 0;
        valid[i] = (bits & hidden) == 0;
    }
    return valid;
}

std::vector<std::uint8_t> points_of_valid_cells(const std::vector<std::uint8_t>& cell_valid,
                                                Dims points) {
    const Dims c = cell_dims(points);
    std::vector<std::uint8_t> valid(points.count(), 0);
    for (int ck = 0; ck < c.z; ++ck) {
        for (int cj = 0; cj < c.y; ++cj) {
            for (int ci = 0; ci < c.x; ++ci) {
                if (!cell_valid[(static_cast<std::size_t>(ck) * c.y + cj) * c.x + ci]) continue;
                for (int corner = 0; corner < 8; ++corner) {
                    const int i = std::min(ci + (corner & 1), points.x - 1);
                    const int j = std::min(cj + ((corner >> 1) & 1), points.y - 1);
                    const int k = std::min(ck + ((corner >> 2) & 1), points.z - 1);
                    valid[(static_cast<std::size_t>(k) * points.y + j) * points.x + i] = 1;
                }
            }
        }
    }
    return valid;
}

std::uint64_t mask_points(std::vector<float>* vectors, const std::vector<std::uint8_t>& valid) {
    std::uint64_t masked = 0;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (std::size_t i = 0; i < valid.size(); ++i) {
        if (valid[i]) continue;
        float* v = &(*vectors)[3 * i];
        if (std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2])) ++masked;
        v[0] = v[1] = v[2] = nan;
    }
    return masked;
}

std::string masked_note(const std::string& array, std::uint64_t masked, std::uint64_t points) {
    return array + " marks " + std::to_string(masked) + " of " + std::to_string(points) +
           " points invalid (NaN: lines end there with invalid_value)";
}

}  // namespace tracevol
