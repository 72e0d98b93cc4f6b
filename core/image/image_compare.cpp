#include "core/image/image_compare.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <vector>

#include "core/image/image_io.h"
#include "core/util/error.h"

namespace tracevol {

namespace fs = std::filesystem;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string size_text(const Image& image) {
    return std::to_string(image.width) + "x" + std::to_string(image.height);
}

// Equal values (infinities included) differ by 0; NaN on either side differs by +inf.
double difference(float a, float b) {
    if (a == b) return 0.0;
    const double d = std::fabs(double(a) - double(b));
    return std::isnan(d) ? kInf : d;
}

// A value in [0, 1] units as 8-bit levels, e.g. "2.00/255".
std::string levels(double v) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.2f/255", v * 255.0);
    return buf;
}

// The normalised 1-D Gaussian of the SSIM window, `size` taps centred on the middle one; the
// 2-D window is its outer product (also normalised, as the 2-D Gaussian is separable).
std::vector<double> ssim_weights(int size) {
    constexpr double kSigma = 1.5;
    std::vector<double> w(static_cast<std::size_t>(size));
    double sum = 0;
    for (int i = 0; i < size; ++i) {
        const double t = i - (size - 1) / 2.0;
        sum += w[std::size_t(i)] = std::exp(-t * t / (2 * kSigma * kSigma));
    }
    for (double& v : w) v /= sum;
    return w;
}

}  // namespace

double ssim(const Image& a, const Image& b) {
    check_image(a, "ssim: first image");
    check_image(b, "ssim: second image");
    if (a.width != b.width || a.height != b.height)
        throw Error(ErrorKind::InvalidArgument, "ssim",
                    "sizes differ: " + size_text(a) + " and " + size_text(b));
    constexpr double kC1 = 0.01 * 0.01, kC2 = 0.03 * 0.03;  // (K L)^2 with L = 1
    const int width = a.width, height = a.height;
    const int wx = std::min(11, width), wy = std::min(11, height);
    const std::vector<double> gx = ssim_weights(wx), gy = ssim_weights(wy);
    const int out_w = width - wx + 1, out_h = height - wy + 1;
    const std::vector<float> pa = premultiplied_rgba(a);
    const std::vector<float> pb = premultiplied_rgba(b);

    // Per window, the weighted means of x, y, x y and (x - y)^2: four quantities, filtered along
    // each row and then down the columns through a ring of the last wy filtered rows, so memory
    // stays O(width) whatever the image size.
    enum { kX, kY, kXY, kD2, kQuantities };
    const std::size_t ring_row = std::size_t(out_w) * kQuantities;
    std::vector<double> ring(ring_row * std::size_t(wy));
    double total = 0;
    for (int c = 0; c < 4; ++c) {
        for (int row = 0; row < height; ++row) {
            double* h = &ring[ring_row * std::size_t(row % wy)];
            const std::size_t base = std::size_t(row) * std::size_t(width);
            for (int x0 = 0; x0 < out_w; ++x0) {
                double sx = 0, sy = 0, sxy = 0, sd2 = 0;
                for (int k = 0; k < wx; ++k) {
                    const std::size_t i = (base + std::size_t(x0 + k)) * 4 + std::size_t(c);
                    const double x = pa[i], y = pb[i], d = x - y, g = gx[std::size_t(k)];
                    sx += g * x;
                    sy += g * y;
                    sxy += g * (x * y);
                    sd2 += g * (d * d);
                }
                double* q = &h[std::size_t(x0) * kQuantities];
                q[kX] = sx, q[kY] = sy, q[kXY] = sxy, q[kD2] = sd2;
            }
            if (row < wy - 1) continue;
            const int top = row - wy + 1;
            for (int x0 = 0; x0 < out_w; ++x0) {
                double m[kQuantities] = {};
                for (int k = 0; k < wy; ++k) {
                    const double* q = &ring[ring_row * std::size_t((top + k) % wy) +
                                            std::size_t(x0) * kQuantities];
                    for (int j = 0; j < kQuantities; ++j) m[j] += gy[std::size_t(k)] * q[j];
                }
                // Eq. (13) rewritten with mu_x^2 + mu_y^2 = 2 mu_x mu_y + (mu_x - mu_y)^2 and
                // sigma_x^2 + sigma_y^2 = 2 sigma_xy + var(x - y): both correction terms are
                // exactly 0 for identical windows, so identical images give exactly 1 (and the
                // value is exactly symmetric) however the compiler contracts the arithmetic.
                const double mu_d = m[kX] - m[kY];
                const double sigma_xy = m[kXY] - m[kX] * m[kY];
                double var_d = m[kD2] - mu_d * mu_d;
                if (var_d < 0) var_d = 0;  // rounding; written so that NaN stays NaN
                const double luminance = 2 * m[kX] * m[kY] + kC1;
                const double structure = 2 * sigma_xy + kC2;
                total +=
                    (luminance * structure) / ((luminance + mu_d * mu_d) * (structure + var_d));
            }
        }
    }
    return total / (4.0 * double(out_w) * double(out_h));
}

CompareResult compare_images(const Image& rendered, const Image& golden,
                             const CompareOptions& options) {
    check_image(rendered, "rendered image");
    check_image(golden, "golden image");
    CompareResult r;
    if (rendered.width != golden.width || rendered.height != golden.height) {
        r.max_abs = r.rmse = kInf;
        r.bad_fraction = 1.0;
        r.bad_pixels = pixel_count(rendered);
        r.summary = "FAIL: size mismatch: rendered " + size_text(rendered) + ", golden " +
                    size_text(golden);
        return r;
    }
    r.same_size = true;
    const std::vector<float> a = premultiplied_rgba(rendered);
    const std::vector<float> b = premultiplied_rgba(golden);
    const std::size_t n = pixel_count(rendered);
    double sum_sq = 0;
    for (std::size_t p = 0; p < n; ++p) {
        double pixel_max = 0;
        for (int c = 0; c < 4; ++c) {
            const double d = difference(a[p * 4 + c], b[p * 4 + c]);
            sum_sq += d * d;
            pixel_max = std::max(pixel_max, d);
        }
        if (pixel_max > r.max_abs || (r.max_x < 0 && pixel_max == r.max_abs)) {
            r.max_abs = pixel_max;
            r.max_x = int(p % std::size_t(rendered.width));
            r.max_y = int(p / std::size_t(rendered.width));
        }
        if (pixel_max > options.pixel_threshold) ++r.bad_pixels;
    }
    r.rmse = std::sqrt(sum_sq / double(n * 4));
    r.psnr = r.rmse == 0 ? kInf : 20.0 * std::log10(1.0 / r.rmse);
    r.bad_fraction = double(r.bad_pixels) / double(n);
    r.pass = r.bad_fraction <= options.max_bad_fraction;
    r.ssim = ssim(rendered, golden);

    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%s: %zu of %zu pixels (%.3f%%) differ by more than %s (limit %.3f%%); "
                  "max %s at (%d, %d), RMSE %s, PSNR %.1f dB, SSIM %.4f [premultiplied RGBA, %s]",
                  r.pass ? "PASS" : "FAIL", r.bad_pixels, n, 100.0 * r.bad_fraction,
                  levels(options.pixel_threshold).c_str(), 100.0 * options.max_bad_fraction,
                  levels(r.max_abs).c_str(), r.max_x, r.max_y, levels(r.rmse).c_str(), r.psnr,
                  r.ssim, size_text(rendered).c_str());
    r.summary = buf;
    return r;
}

Image diff_image(const Image& a, const Image& b, double gain) {
    check_image(a, "diff_image: first image");
    check_image(b, "diff_image: second image");
    if (a.width != b.width || a.height != b.height)
        throw Error(ErrorKind::InvalidArgument, "diff_image",
                    "sizes differ: " + size_text(a) + " and " + size_text(b));
    const std::vector<float> pa = premultiplied_rgba(a);
    const std::vector<float> pb = premultiplied_rgba(b);
    Image out = make_image(a.width, a.height);
    for (std::size_t i = 0; i < out.rgba.size(); i += 4) {
        const double da = difference(pa[i + 3], pb[i + 3]);
        for (int c = 0; c < 3; ++c) {
            const double d = std::max(difference(pa[i + c], pb[i + c]), da);
            out.rgba[i + c] = float(std::min(1.0, gain * d));
        }
        out.rgba[i + 3] = 1.0f;
    }
    return out;
}

bool golden_update_requested() {
    const char* v = std::getenv("TRACEVOL_UPDATE_GOLDEN");
    return v != nullptr && std::string(v) == "1";
}

GoldenCheck check_golden(const Image& rendered, const std::string& golden_path,
                         const CompareOptions& options, bool update,
                         const std::string& output_dir) {
    check_image(rendered, "rendered image for " + golden_path);
    std::string out_dir = output_dir;
    if (out_dir.empty()) {
        const char* env = std::getenv("TRACEVOL_GOLDEN_OUT");
        out_dir = env && *env ? env : "golden_out";
    }
    const std::string stem = fs::path(golden_path).stem().string();
    const std::string rendered_out = (fs::path(out_dir) / (stem + "_rendered.png")).string();
    const std::string diff_out = (fs::path(out_dir) / (stem + "_diff.png")).string();
    const auto remove_stale = [&] {
        std::error_code ec;
        fs::remove(rendered_out, ec);
        fs::remove(diff_out, ec);
    };

    GoldenCheck result;
    if (update) {
        write_image(golden_path, rendered);
        remove_stale();
        result.pass = result.updated = true;
        result.message = "updated golden " + golden_path;
        return result;
    }

    std::string ext = fs::path(golden_path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    const Image candidate = ext == ".png" ? quantized_8bit(rendered) : rendered;

    std::string failure;
    Image golden;
    bool have_golden = false;
    try {
        golden = read_image(golden_path);
        have_golden = true;
    } catch (const Error& e) {
        failure = std::string("cannot read golden: ") + e.what();
    }
    if (have_golden) {
        result.compare = compare_images(candidate, golden, options);
        if (result.compare.pass) {
            remove_stale();
            result.pass = true;
            result.message = golden_path + ": " + result.compare.summary;
            return result;
        }
        failure = golden_path + ": " + result.compare.summary;
    }

    // Failed: leave the evidence beside each other in the output folder.
    try {
        remove_stale();
        write_png(rendered_out, candidate);
        result.rendered_path = rendered_out;
        failure += "\n  rendered: " + rendered_out;
        if (have_golden && result.compare.same_size) {
            write_png(diff_out, diff_image(candidate, golden, options.diff_gain));
            result.diff_path = diff_out;
            char gain[32];
            std::snprintf(gain, sizeof gain, "%g", options.diff_gain);
            failure += std::string("\n  diff (x") + gain + "): " + diff_out;
        }
    } catch (const Error& e) {
        failure += std::string("\n  (could not write the failure images: ") + e.what() + ")";
    }
    failure += "\n  to accept the render as the new golden, rerun with TRACEVOL_UPDATE_GOLDEN=1";
    result.message = failure;
    return result;
}

}  // namespace tracevol
