#include "core/appearance/appearance_texture.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <map>
#include <mutex>

#include "core/field/readers/nrrd_array.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

// Texels across the tube, per axis, and along l. Carved shapes (arrows) get twice the default:
// the raycaster finds and lights their surface where the filtered alpha crosses 1/2 (raycast.frag),
// and bilinear filtering rounds a circle only where its edge ramp spans a few texels; with 32
// the shaft's circle lit as a polygon (helical streaks on twisting lines), with 256 along, the
// cone as a stack of rings.
int across_texels(Appearance a) { return a == Appearance::Arrows ? 64 : 32; }
int along_texels(Appearance a) { return a == Appearance::Arrows ? 512 : 256; }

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
            // Eight solid arrows per texture length along the tube's axis, pointing to increasing
            // l: a shaft of radius 0.3 T, then a cone from 0.95 T down to its tip. Round in (U,
            // V), so they read as arrows from every side (paper Fig. 4a); clear around them.
            const double f = r * 8 - std::floor(r * 8);
            const double radius = f < 0.45 ? 0.3 : 0.95 * (1 - f) / 0.55;
            const double rho = std::sqrt(x * x + y * y);
            // Soft over 2.5 texels (0.08 T) across the arrow's surface.
            const double inside = 1 - smooth(radius - 0.04, radius + 0.04, rho);
            return {0.15, 0.3, 0.7, inside};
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
            // Amber blobs that keep their contrast on the default white background (a pale
            // cream, 1 / 0.85..1 / 0.5..1, vanished into it), a faint gray tube between.
            return {0.35 + 0.55 * best, 0.35 + 0.2 * best, 0.35 - 0.25 * best, 0.12 + 0.88 * best};
        }
        case Appearance::Solid:
            // A mid steel blue: readable on the default white background and on black, and
            // light enough for lighting and halos to show (white was invisible on white).
            return {0.45, 0.58, 0.78, 1};
    }
    return {1, 1, 1, 1};
}

// The cross-section coordinates and l that pattern(a, ...) reads; the others it ignores, so
// make_appearance evaluates it once per distinct value of those it reads and copies the rest.
struct PatternReads {
    bool x, y, r;
};
PatternReads pattern_reads(Appearance a) {
    switch (a) {
        case Appearance::Strips:
            return {true, false, false};
        case Appearance::Lines:
            return {true, true, false};
        case Appearance::Bands:
            return {false, false, true};
        case Appearance::Solid:
            return {false, false, false};
        case Appearance::Noise:
        case Appearance::Arrows:
        case Appearance::Particles:
            break;
    }
    return {true, true, true};
}

// An NRRD texture's header, checked: how many channels, the texel grid and the sample layout.
struct NrrdTexture {
    NrrdHeader header;
    int channels = 4;
    Dims dims;
    NrrdLayout layout;
};

NrrdTexture nrrd_texture(const std::string& path, bool allow_external_files) {
    NrrdTexture t{read_nrrd_header(path, kDefaultMemoryLimit, allow_external_files), 4, {}, {}};
    const NrrdHeader& h = t.header;
    const int dimension = nrrd_dimension(h);
    if (dimension != 3 && dimension != 4) {
        throw Error(ErrorKind::Unsupported, h.where(h.require("dimension")),
                    "dimension " + std::to_string(dimension) +
                        ": an appearance texture is 4-D with the channels first (sizes: 4 X Y Z "
                        "for RGBA, 3 X Y Z for RGB, 1 X Y Z for gray) or 3-D gray (sizes: X Y Z)");
    }
    const std::vector<std::int64_t> sizes = nrrd_sizes(h, dimension);
    const std::string sizes_at = h.where(h.require("sizes"));
    t.channels = dimension == 4 ? int(std::min<std::int64_t>(sizes[0], 1 << 20)) : 1;
    if (t.channels != 1 && t.channels != 3 && t.channels != 4) {
        throw Error(ErrorKind::Unsupported, sizes_at,
                    "the first axis holds the channels and must have 4 (RGBA), 3 (RGB) or 1 "
                    "(gray) samples, found " +
                        std::to_string(sizes[0]));
    }
    const int first = dimension - 3;
    for (int a = 0; a < 3; ++a) {
        if (sizes[first + a] > kMaxNrrdAppearanceAxis) {
            throw Error(ErrorKind::LimitExceeded, sizes_at,
                        "axis " + std::to_string(first + a) + " has " +
                            std::to_string(sizes[first + a]) +
                            " texels; an appearance texture has at most " +
                            std::to_string(kMaxNrrdAppearanceAxis) + " per axis");
        }
    }
    t.dims = {int(sizes[first]), int(sizes[first + 1]), int(sizes[first + 2])};
    if (t.dims.count() > kMaxNrrdAppearanceTexels) {
        throw Error(ErrorKind::LimitExceeded, sizes_at,
                    std::to_string(t.dims.x) + " x " + std::to_string(t.dims.y) + " x " +
                        std::to_string(t.dims.z) + " texels are more than the " +
                        std::to_string(kMaxNrrdAppearanceTexels) +
                        " (512^3) an appearance texture may have");
    }
    t.layout = nrrd_layout(h);
    if (t.layout.type != SampleType::UInt8 && t.layout.type != SampleType::Float32 &&
        t.layout.type != SampleType::Float64) {
        throw Error(ErrorKind::Unsupported, h.where(h.require("type")),
                    "type " + std::string(to_string(t.layout.type)) +
                        ": an appearance texture is uchar (0..255) or float or double (0..1)");
    }
    return t;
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
    if (along == 0) along = along_texels(a);
    if (along < 1 || along > 4096) {
        throw Error(ErrorKind::InvalidArgument, "appearance",
                    "resolution along l must be in [1, 4096]");
    }
    AppearanceTexture t;
    const int across = across_texels(a);
    t.dims = {across, across, along};
    t.rgba.resize(t.dims.count() * 4);
    const PatternReads reads = pattern_reads(a);
    std::uint8_t* texel = t.rgba.data();
    for (int k = 0; k < along; ++k) {
        const double r = (k + 0.5) / along;
        for (int j = 0; j < across; ++j) {
            const double y = 2 * (j + 0.5) / across - 1;
            for (int i = 0; i < across; ++i, texel += 4) {
                // A texel that differs only in what the pattern ignores repeats one made before
                // it (x runs fastest): strips are made from one row, lines from one slice.
                const int si = reads.x ? i : 0, sj = reads.y ? j : 0, sk = reads.r ? k : 0;
                if (si != i || sj != j || sk != k) {
                    const std::size_t from = (std::size_t(sk) * across + sj) * across + si;
                    std::copy_n(t.rgba.data() + 4 * from, 4, texel);
                    continue;
                }
                const double x = 2 * (i + 0.5) / across - 1;
                const Rgba c = pattern(a, x, y, r);
                texel[0] = to_byte(c.r);
                texel[1] = to_byte(c.g);
                texel[2] = to_byte(c.b);
                texel[3] = to_byte(c.a);
            }
        }
    }
    return t;
}

namespace {

// Box filtering of a run of `n` values (stride `stride`) onto m = max(1, n / 2): target i
// averages source [i n / m, (i + 1) n / m), weighting the source texels it covers in part.
void downsample_axis(const std::vector<double>& src, Dims sd, int axis, int channels,
                     std::vector<double>* dst, Dims* dd) {
    const int n = axis == 0 ? sd.x : axis == 1 ? sd.y : sd.z;
    const int m = std::max(1, n / 2);
    Dims out = sd;
    (axis == 0 ? out.x : axis == 1 ? out.y : out.z) = m;
    dst->assign(out.count() * channels, 0.0);
    const double ratio = double(n) / m;
    if (n == 2 * m) {
        // Pairs: each weight is exactly 1/2, so 0.5 a + 0.5 b in this order is the general
        // loop's sum, bit for bit, without its bounds and weights per texel.
        const std::size_t stride = (axis == 0   ? 1
                                    : axis == 1 ? std::size_t(sd.x)
                                                : std::size_t(sd.x) * sd.y) *
                                   channels;
        for (int k = 0; k < out.z; ++k)
            for (int j = 0; j < out.y; ++j)
                for (int i = 0; i < out.x; ++i) {
                    const int si = axis == 0 ? 2 * i : i, sj = axis == 1 ? 2 * j : j,
                              sk = axis == 2 ? 2 * k : k;
                    double* o = dst->data() + ((std::size_t(k) * out.y + j) * out.x + i) * channels;
                    const double* a =
                        src.data() + ((std::size_t(sk) * sd.y + sj) * sd.x + si) * channels;
                    const double* b = a + stride;
                    for (int c = 0; c < channels; ++c) o[c] = 0.5 * a[c] + 0.5 * b[c];
                }
        *dd = out;
        return;
    }
    for (int k = 0; k < out.z; ++k)
        for (int j = 0; j < out.y; ++j)
            for (int i = 0; i < out.x; ++i) {
                const int target = axis == 0 ? i : axis == 1 ? j : k;
                const double lo = target * ratio, hi = (target + 1) * ratio;
                double* o = dst->data() + ((std::size_t(k) * out.y + j) * out.x + i) * channels;
                for (int s = int(std::floor(lo)); s < n && s < hi; ++s) {
                    const double w = (std::min(hi, s + 1.0) - std::max(lo, double(s))) / ratio;
                    const int si = axis == 0 ? s : i, sj = axis == 1 ? s : j,
                              sk = axis == 2 ? s : k;
                    const double* v =
                        src.data() + ((std::size_t(sk) * sd.y + sj) * sd.x + si) * channels;
                    for (int c = 0; c < channels; ++c) o[c] += w * v[c];
                }
            }
    *dd = out;
}

// Per texel of a level being made: alpha-weighted r, g, b, alpha, then plain r, g, b (for where
// alpha is 0).
constexpr int kLevelChannels = 7;

// b / 255.0 for every byte b: the same doubles without a division per channel.
const std::array<double, 256>& unit_bytes() {
    static const std::array<double, 256> table = [] {
        std::array<double, 256> t{};
        for (int b = 0; b < 256; ++b) t[b] = b / 255.0;
        return t;
    }();
    return table;
}

// Channel c of texel `i` of the texture itself, as a level's doubles.
double texture_channel(const AppearanceTexture& t, std::size_t i, int c) {
    const std::array<double, 256>& unit = unit_bytes();
    const std::uint8_t* texel = t.rgba.data() + 4 * i;
    if (c < 3) return unit[texel[3]] * unit[texel[c]];
    return unit[c == 3 ? texel[3] : texel[c - 4]];
}

// The three passes of downsample_axis in one, where each axis is even or 1 (every built-in and
// most textures, at every level): x pairs, then pairs of those along y, then along z, each
// 0.5 a + 0.5 b as there and in that order, so the same bits without the passes' buffers; an
// axis of 1 is copied, as downsample_axis's general loop does (0 + 1 v). `value(texel, c)` is
// the level above, which each output reads once: the first level reads the bytes directly.
// Returns false, doing nothing, for an odd axis above 1.
template <class Value>
bool halve_all_axes(const Value& value, Dims sd, std::vector<double>* dst, Dims* dd) {
    const auto halves = [](int n) { return n == 1 || n % 2 == 0; };
    if (!halves(sd.x) || !halves(sd.y) || !halves(sd.z)) return false;
    const Dims out{std::max(1, sd.x / 2), std::max(1, sd.y / 2), std::max(1, sd.z / 2)};
    const std::size_t sx = sd.x > 1 ? 1 : 0, sy = sd.y > 1 ? std::size_t(sd.x) : 0,
                      sz = sd.z > 1 ? std::size_t(sd.x) * sd.y : 0;
    dst->resize(out.count() * kLevelChannels);
    double* o = dst->data();
    for (int k = 0; k < out.z; ++k)
        for (int j = 0; j < out.y; ++j)
            for (int i = 0; i < out.x; ++i, o += kLevelChannels) {
                // Texel (2i, 2j, 2k) above: index 0 along an axis of 1.
                const std::size_t first = (std::size_t(2 * k) * sd.y + 2 * j) * sd.x + 2 * i;
                for (int c = 0; c < kLevelChannels; ++c) {
                    double q[2][2];
                    for (int dz = 0; dz < 2; ++dz)
                        for (int dy = 0; dy < 2; ++dy) {
                            const std::size_t v = first + dz * sz + dy * sy;
                            q[dz][dy] =
                                sx ? 0.5 * value(v, c) + 0.5 * value(v + sx, c) : value(v, c);
                        }
                    const double y0 = sy ? 0.5 * q[0][0] + 0.5 * q[0][1] : q[0][0];
                    const double y1 = sy ? 0.5 * q[1][0] + 0.5 * q[1][1] : q[1][0];
                    o[c] = sz ? 0.5 * y0 + 0.5 * y1 : y0;
                }
            }
    *dd = out;
    return true;
}

}  // namespace

std::vector<AppearanceTexture> appearance_mip_levels(const AppearanceTexture& t) {
    if (t.dims.x < 1 || t.dims.y < 1 || t.dims.z < 1 || t.rgba.size() != t.dims.count() * 4) {
        throw Error(ErrorKind::InvalidArgument, "appearance",
                    "texture size does not match its dims");
    }
    constexpr int kChannels = kLevelChannels;
    Dims dims = t.dims;
    std::vector<double> cur, next;
    const auto from_texture = [&t](std::size_t i, int c) { return texture_channel(t, i, c); };
    const auto from_level = [&cur](std::size_t i, int c) { return cur[kChannels * i + c]; };
    std::vector<AppearanceTexture> levels;
    while (dims.x > 1 || dims.y > 1 || dims.z > 1) {
        const bool first = levels.empty();
        if (first ? halve_all_axes(from_texture, dims, &next, &dims)
                  : halve_all_axes(from_level, dims, &next, &dims)) {
            cur.swap(next);
        } else {
            if (first) {  // the texture as doubles, for the passes one axis at a time
                cur.resize(dims.count() * kChannels);
                for (std::size_t i = 0; i < dims.count(); ++i)
                    for (int c = 0; c < kChannels; ++c)
                        cur[kChannels * i + c] = texture_channel(t, i, c);
            }
            for (int axis = 0; axis < 3; ++axis) {
                downsample_axis(cur, dims, axis, kChannels, &next, &dims);
                cur.swap(next);
            }
        }
        AppearanceTexture level;
        level.dims = dims;
        level.rgba.resize(dims.count() * 4);
        for (std::size_t i = 0; i < dims.count(); ++i) {
            const double* v = cur.data() + kChannels * i;
            const double a = v[3];
            // Below a 255th of alpha the weighted colour is mostly rounding: take the plain one.
            for (int c = 0; c < 3; ++c)
                level.rgba[4 * i + c] = to_byte(a > 0.5 / 255 ? v[c] / a : v[4 + c]);
            level.rgba[4 * i + 3] = to_byte(a);
        }
        levels.push_back(std::move(level));
    }
    return levels;
}

MippedAppearance with_mip_levels(AppearanceTexture t) {
    MippedAppearance m;
    m.levels = appearance_mip_levels(t);
    m.texture = std::move(t);
    return m;
}

std::shared_ptr<const MippedAppearance> builtin_appearance(Appearance a) {
    static std::mutex mutex;
    static std::map<Appearance, std::shared_ptr<const MippedAppearance>> made;
    // Made under the lock: two jobs that want the same one at once make it once.
    const std::lock_guard<std::mutex> lock(mutex);
    std::shared_ptr<const MippedAppearance>& m = made[a];
    if (!m) m = std::make_shared<const MippedAppearance>(with_mip_levels(make_appearance(a)));
    return m;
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

bool is_nrrd_appearance(const std::string& path) {
    std::string ext = path.size() >= 5 ? path.substr(path.size() - 5) : "";
    for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return ext == ".nrrd" || ext == ".nhdr";
}

Dims read_appearance_nrrd_dims(const std::string& path, bool allow_external_files) {
    return nrrd_texture(path, allow_external_files).dims;
}

AppearanceTexture read_appearance_nrrd(const std::string& path, bool allow_external_files) {
    const NrrdTexture n = nrrd_texture(path, allow_external_files);
    const std::uint64_t texels = n.dims.count();
    // Under the limits above: at most 2 GiB of float samples and 512 MiB of texels, inside the
    // default limit that read_nrrd_samples checks (with its decoding buffers) before allocating.
    const std::vector<float> samples =
        read_nrrd_samples(n.header, n.layout, texels * n.channels, kDefaultMemoryLimit);
    const bool bytes = n.layout.type == SampleType::UInt8;
    AppearanceTexture t;
    t.dims = n.dims;
    t.rgba.resize(texels * 4);
    for (std::uint64_t i = 0; i < texels; ++i) {
        std::uint8_t c[4] = {0, 0, 0, 255};
        for (int ch = 0; ch < n.channels; ++ch) {
            const float v = samples[i * n.channels + ch];
            // uchar samples are exact in float; ascii data can still hold anything.
            const bool ok = bytes ? (v >= 0 && v <= 255 && v == std::floor(v)) : (v >= 0 && v <= 1);
            if (!ok) {
                const std::uint64_t x = i % n.dims.x, y = i / n.dims.x % n.dims.y,
                                    z = i / n.dims.x / n.dims.y;
                throw Error(ErrorKind::Format, path,
                            "texel (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
                                std::to_string(z) + ") channel " + std::to_string(ch) + " is " +
                                std::to_string(v) + ", not in " +
                                (bytes ? "0..255 (uchar)" : "[0, 1] (float data)"));
            }
            c[ch] = bytes ? std::uint8_t(v) : std::uint8_t(std::lround(double(v) * 255));
        }
        if (n.channels == 1) c[1] = c[2] = c[0];
        std::copy(c, c + 4, t.rgba.begin() + 4 * i);
    }
    return t;
}

}  // namespace tracevol
