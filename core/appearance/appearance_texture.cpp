#include "core/appearance/appearance_texture.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

constexpr int kAcross = 32;  // texels across the tube, per axis

struct Rgba {
    double r, g, b, a;
};

std::uint8_t to_byte(double v) { return std::uint8_t(std::lround(std::clamp(v, 0.0, 1.0) * 255)); }

double smooth(double e0, double e1, double x) {
    const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
    return t * t * (3 - 2 * t);
}

// A reproducible hash of a lattice point to [0, 1).
double lattice(int i, int j, int k) {
    std::uint32_t h =
        std::uint32_t(i) * 73856093u ^ std::uint32_t(j) * 19349663u ^ std::uint32_t(k) * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return double(h & 0xffffff) / double(0x1000000);
}

// Value noise on a lattice with `n` cells across x, y and `nz` along z, periodic in z.
double value_noise(double x, double y, double z, int n, int nz) {
    const double fx = x * n, fy = y * n, fz = z * nz;
    const int ix = int(std::floor(fx)), iy = int(std::floor(fy)), iz = int(std::floor(fz));
    const double tx = smooth(0, 1, fx - ix), ty = smooth(0, 1, fy - iy), tz = smooth(0, 1, fz - iz);
    double v = 0;
    for (int c = 0; c < 8; ++c) {
        const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
        const double w = (dx ? tx : 1 - tx) * (dy ? ty : 1 - ty) * (dz ? tz : 1 - tz);
        v += w * lattice(ix + dx, iy + dy, (iz + dz) % nz);
    }
    return v;
}

// The pattern at cross-section coordinates x, y in [-1, 1] (U/T, V/T) and r in [0, 1) along l.
Rgba pattern(Appearance a, double x, double y, double r) {
    switch (a) {
        case Appearance::Strips: {
            // Four strips across U, light and dark gray with soft edges.
            const double s = 0.5 + 0.5 * std::cos(2 * M_PI * (x + 1));
            const double g = 0.42 + 0.45 * smooth(0.35, 0.65, s);
            return {g, g, g, 1};
        }
        case Appearance::Lines: {
            static constexpr std::array<Rgba, 4> kColours = {{{0.9, 0.15, 0.1, 1},
                                                              {0.15, 0.75, 0.2, 1},
                                                              {0.15, 0.3, 0.95, 1},
                                                              {0.95, 0.8, 0.1, 1}}};
            const double phi = std::atan2(y, x);  // (-pi, pi]
            Rgba c{0.85, 0.85, 0.85, 1};
            for (int q = 0; q < 4; ++q) {
                double d = std::remainder(phi - q * M_PI / 2, 2 * M_PI);
                const double w = 1 - smooth(0.18, 0.3, std::abs(d));
                c = {c.r + w * (kColours[q].r - c.r), c.g + w * (kColours[q].g - c.g),
                     c.b + w * (kColours[q].b - c.b), 1};
            }
            return c;
        }
        case Appearance::Noise: {
            const double g = 0.2 + 0.75 * value_noise(0.5 * (x + 1), 0.5 * (y + 1), r, 4, 16);
            return {g, g, g, 1};
        }
        case Appearance::Arrows: {
            // Eight chevrons per texture length, their tips pointing to increasing l.
            const double u = r * 8 + 0.35 * std::abs(x);
            const double f = u - std::floor(u);
            const double dark = smooth(0.0, 0.06, f) * (1 - smooth(0.3, 0.36, f));
            const double g = 0.9 - 0.7 * dark;
            return {g, g * 0.95, g * 0.85, 1};
        }
        case Appearance::Bands: {
            const double f = r * 8 - std::floor(r * 8);
            const double w = smooth(0.22, 0.28, f) * (1 - smooth(0.72, 0.78, f));
            const double g = 0.05 + 0.9 * w;
            return {g, g, g, 1};
        }
        case Appearance::Particles: {
            // Eight soft blobs along the texture on the tube's axis, faint tube between.
            double best = 0;
            for (int j = 0; j < 8; ++j) {
                const double dz = std::remainder(r - (j + 0.5) / 8, 1.0) / 0.03;
                best = std::max(best, std::exp(-(x * x + y * y) / 0.25 - dz * dz));
            }
            return {1.0, 0.85 + 0.15 * best, 0.5 + 0.5 * best, 0.12 + 0.88 * best};
        }
        case Appearance::Solid:
            return {1, 1, 1, 1};
    }
    return {1, 1, 1, 1};
}

}  // namespace

std::string_view to_string(Appearance a) {
    switch (a) {
        case Appearance::Strips:
            return "strips";
        case Appearance::Lines:
            return "lines";
        case Appearance::Noise:
            return "noise";
        case Appearance::Arrows:
            return "arrows";
        case Appearance::Bands:
            return "bands";
        case Appearance::Particles:
            return "particles";
        case Appearance::Solid:
            return "solid";
    }
    return "?";
}

Appearance parse_appearance(std::string_view name, const std::string& context) {
    for (Appearance a :
         {Appearance::Strips, Appearance::Lines, Appearance::Noise, Appearance::Arrows,
          Appearance::Bands, Appearance::Particles, Appearance::Solid}) {
        if (to_string(a) == name) return a;
    }
    throw Error(ErrorKind::InvalidArgument, context,
                "'" + std::string(name) +
                    "' is not one of strips, lines, noise, arrows, bands, particles, solid");
}

AppearanceTexture make_appearance(Appearance a, int along) {
    if (along < 1 || along > 4096) {
        throw Error(ErrorKind::InvalidArgument, "appearance",
                    "resolution along l must be in [1, 4096]");
    }
    AppearanceTexture t;
    t.dims = {kAcross, kAcross, along};
    t.rgba.resize(t.dims.count() * 4);
    std::size_t o = 0;
    for (int k = 0; k < along; ++k) {
        const double r = (k + 0.5) / along;
        for (int j = 0; j < kAcross; ++j) {
            const double y = 2 * (j + 0.5) / kAcross - 1;
            for (int i = 0; i < kAcross; ++i) {
                const double x = 2 * (i + 0.5) / kAcross - 1;
                const Rgba c = pattern(a, x, y, r);
                t.rgba[o++] = to_byte(c.r);
                t.rgba[o++] = to_byte(c.g);
                t.rgba[o++] = to_byte(c.b);
                t.rgba[o++] = to_byte(c.a);
            }
        }
    }
    return t;
}

AppearanceTexture read_appearance_raw(const std::string& path, Dims dims,
                                      std::uint64_t header_bytes) {
    if (dims.x < 1 || dims.y < 1 || dims.z < 1 || dims.x > 4096 || dims.y > 4096 || dims.z > 4096) {
        throw Error(ErrorKind::InvalidArgument, path,
                    "appearance texture sizes must be in [1, 4096]");
    }
    const std::uint64_t bytes =
        checked_product(path, kDefaultMemoryLimit,
                        {std::uint64_t(dims.x), std::uint64_t(dims.y), std::uint64_t(dims.z), 4});
    const std::uint64_t size = file_size(path);
    if (size != header_bytes + bytes) {
        throw Error(ErrorKind::Format, path,
                    "an RGBA8 texture of " + std::to_string(dims.x) + " x " +
                        std::to_string(dims.y) + " x " + std::to_string(dims.z) + " needs " +
                        std::to_string(bytes) + " bytes after a header of " +
                        std::to_string(header_bytes) + "; the file has " + std::to_string(size));
    }
    AppearanceTexture t;
    t.dims = dims;
    t.rgba = read_file_range(path, header_bytes, bytes, kDefaultMemoryLimit);
    return t;
}

}  // namespace tracevol
