// Tests of compare_images, ssim, diff_image and check_golden: the metric's numbers on hand-made
// differences (one level, a block, transparent colour, NaN, a size mismatch), SSIM against its
// closed form on constant images and against a direct reference implementation, and the golden
// workflow: update writes the golden, a match passes quietly, a mismatch leaves _rendered and
// _diff images in the output folder and names them.
#include "core/image/image_compare.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <vector>

#include "core/image/image.h"
#include "core/image/image_io.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

// 32x32 opaque image with smooth colour, values on the 8-bit grid so PNG stores them exactly.
Image base_image() {
    Image im = make_image(32, 32);
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) {
            float* px = &im.rgba[std::size_t(y * 32 + x) * 4];
            px[0] = unorm8_to_float(std::uint8_t(x * 8));
            px[1] = unorm8_to_float(std::uint8_t(y * 8));
            px[2] = unorm8_to_float(100);
            px[3] = 1.0f;
        }
    return im;
}

float* pixel(Image& im, int x, int y) { return &im.rgba[std::size_t(y * im.width + x) * 4]; }

TEST(ImageCompare, IdenticalImagesPassWithZeroDifference) {
    const CompareResult r = compare_images(base_image(), base_image(), {});
    EXPECT_TRUE(r.pass) << r.summary;
    EXPECT_TRUE(r.same_size);
    EXPECT_EQ(r.max_abs, 0.0);
    EXPECT_EQ(r.rmse, 0.0);
    EXPECT_EQ(r.psnr, std::numeric_limits<double>::infinity());
    EXPECT_EQ(r.bad_pixels, 0u);
    EXPECT_EQ(r.bad_fraction, 0.0);
    EXPECT_EQ(r.summary.rfind("PASS", 0), 0u) << r.summary;
}

TEST(ImageCompare, OnePixelOffByOneLevelPasses) {
    Image rendered = base_image();
    pixel(rendered, 5, 7)[2] = unorm8_to_float(101);
    const CompareResult r = compare_images(rendered, base_image(), {});
    EXPECT_TRUE(r.pass) << r.summary;
    EXPECT_NEAR(r.max_abs, 1.0 / 255, 1e-7);
    EXPECT_EQ(r.max_x, 5);
    EXPECT_EQ(r.max_y, 7);
    EXPECT_EQ(r.bad_pixels, 0u);
    EXPECT_NEAR(r.rmse, std::sqrt((1.0 / 255) * (1.0 / 255) / (32 * 32 * 4)), 1e-9);
}

TEST(ImageCompare, ChangedBlockFailsWithItsBadFraction) {
    Image rendered = base_image();
    for (int y = 10; y < 14; ++y)
        for (int x = 20; x < 24; ++x)
            for (int c = 0; c < 3; ++c) pixel(rendered, x, y)[c] += 0.5f;  // may exceed 1
    const CompareResult r = compare_images(rendered, base_image(), {});
    EXPECT_FALSE(r.pass) << r.summary;
    EXPECT_EQ(r.bad_pixels, 16u);
    EXPECT_DOUBLE_EQ(r.bad_fraction, 16.0 / 1024);
    EXPECT_NEAR(r.max_abs, 0.5, 1e-6);
    EXPECT_EQ(r.max_x, 20);
    EXPECT_EQ(r.max_y, 10);
    // 16 pixels x 3 channels differ by 0.5, out of 1024 x 4 values.
    EXPECT_NEAR(r.rmse, std::sqrt(16 * 3 * 0.25 / 4096), 1e-6);
    EXPECT_NEAR(r.psnr, 20 * std::log10(1 / r.rmse), 1e-9);
    EXPECT_EQ(r.summary.rfind("FAIL", 0), 0u) << r.summary;
    EXPECT_NE(r.summary.find("16 of 1024"), std::string::npos) << r.summary;

    // The limit is inclusive: allowing exactly 16 bad pixels passes.
    CompareOptions lenient;
    lenient.max_bad_fraction = 16.0 / 1024;
    EXPECT_TRUE(compare_images(rendered, base_image(), lenient).pass);
    // A threshold above the change makes no pixel bad.
    CompareOptions coarse;
    coarse.pixel_threshold = 0.6;
    EXPECT_EQ(compare_images(rendered, base_image(), coarse).bad_pixels, 0u);
}

TEST(ImageCompare, ColourUnderTransparentPixelsIsIgnored) {
    Image a = base_image(), b = base_image();
    pixel(a, 3, 3)[3] = pixel(b, 3, 3)[3] = 0;
    pixel(a, 3, 3)[0] = 1, pixel(b, 3, 3)[0] = 0;
    EXPECT_EQ(compare_images(a, b, {}).max_abs, 0.0);
    // An alpha difference on its own counts.
    pixel(a, 4, 4)[3] = 0.5f;
    EXPECT_EQ(compare_images(a, b, {}).bad_pixels, 1u);
}

TEST(ImageCompare, NanMakesItsPixelBad) {
    Image rendered = base_image();
    pixel(rendered, 0, 0)[1] = std::numeric_limits<float>::quiet_NaN();
    const CompareResult r = compare_images(rendered, base_image(), {});
    EXPECT_EQ(r.bad_pixels, 1u);
    EXPECT_EQ(r.max_abs, std::numeric_limits<double>::infinity());
    CompareOptions lenient;
    lenient.max_bad_fraction = 0.01;
    EXPECT_TRUE(compare_images(rendered, base_image(), lenient).pass);  // 1 of 1024
}

TEST(ImageCompare, SizeMismatchFailsWithAClearSummary) {
    const CompareResult r = compare_images(make_image(32, 16), base_image(), {});
    EXPECT_FALSE(r.pass);
    EXPECT_FALSE(r.same_size);
    EXPECT_EQ(r.bad_fraction, 1.0);
    EXPECT_NE(r.summary.find("size mismatch: rendered 32x16, golden 32x32"), std::string::npos)
        << r.summary;
    EXPECT_THROW(diff_image(make_image(32, 16), base_image()), Error);
}

TEST(ImageCompare, DiffImageAmplifiesDifferencesWithOpaqueAlpha) {
    Image a = base_image(), b = base_image();
    pixel(a, 1, 2)[0] += 0.01f;  // red only
    pixel(a, 2, 2)[3] = 0.95f;   // alpha only (premultiplied colour changes too)
    const Image d = diff_image(a, b, 10.0);
    ASSERT_EQ(d.width, 32);
    for (std::size_t p = 0; p < pixel_count(d); ++p) ASSERT_EQ(d.rgba[p * 4 + 3], 1.0f);
    const float* red = &d.rgba[std::size_t(2 * 32 + 1) * 4];
    EXPECT_NEAR(red[0], 0.1f, 1e-5);
    EXPECT_EQ(red[1], 0.0f);
    EXPECT_EQ(red[2], 0.0f);
    const float* alpha = &d.rgba[std::size_t(2 * 32 + 2) * 4];
    for (int c = 0; c < 3; ++c) EXPECT_GE(alpha[c], 0.5f - 1e-5f);  // >= 10 * 0.05
    EXPECT_EQ(d.rgba[0], 0.0f);
}

// SSIM straight from Wang et al. 2004 with nothing shared with the library's version: the 2-D
// Gaussian evaluated directly (not as a product of 1-D passes), means and (co)variances as
// centred weighted sums, eq. (13) as printed. Same window rule: 11x11, or the image's full width
// or height when that is smaller.
double reference_ssim(const Image& a, const Image& b) {
    const double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
    const std::vector<float> pa = premultiplied_rgba(a), pb = premultiplied_rgba(b);
    const int wx = std::min(11, a.width), wy = std::min(11, a.height);
    std::vector<double> w(std::size_t(wx * wy));
    double wsum = 0;
    for (int j = 0; j < wy; ++j)
        for (int i = 0; i < wx; ++i) {
            const double dx = i - (wx - 1) / 2.0, dy = j - (wy - 1) / 2.0;
            wsum += w[std::size_t(j * wx + i)] = std::exp(-(dx * dx + dy * dy) / (2 * 1.5 * 1.5));
        }
    for (double& v : w) v /= wsum;
    double total = 0;
    int windows = 0;
    for (int c = 0; c < 4; ++c)
        for (int y0 = 0; y0 + wy <= a.height; ++y0)
            for (int x0 = 0; x0 + wx <= a.width; ++x0) {
                const auto at = [&](const std::vector<float>& v, int i, int j) {
                    return double(v[std::size_t((y0 + j) * a.width + x0 + i) * 4 + c]);
                };
                double mx = 0, my = 0;
                for (int j = 0; j < wy; ++j)
                    for (int i = 0; i < wx; ++i) {
                        mx += w[std::size_t(j * wx + i)] * at(pa, i, j);
                        my += w[std::size_t(j * wx + i)] * at(pb, i, j);
                    }
                double vx = 0, vy = 0, cxy = 0;
                for (int j = 0; j < wy; ++j)
                    for (int i = 0; i < wx; ++i) {
                        const double g = w[std::size_t(j * wx + i)];
                        const double dx = at(pa, i, j) - mx, dy = at(pb, i, j) - my;
                        vx += g * dx * dx;
                        vy += g * dy * dy;
                        cxy += g * dx * dy;
                    }
                total += ((2 * mx * my + c1) * (2 * cxy + c2)) /
                         ((mx * mx + my * my + c1) * (vx + vy + c2));
                ++windows;
            }
    return total / windows;
}

// A width x height image of uniform noise in colour and alpha (so premultiplication matters).
Image noise_image(int width, int height, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    Image im = make_image(width, height);
    for (float& v : im.rgba) v = u(rng);
    return im;
}

// `im` plus Gaussian noise of standard deviation `sigma` on every value, clamped to [0, 1].
Image with_noise(Image im, double sigma, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, sigma);
    for (float& v : im.rgba) v = float(std::clamp(v + n(rng), 0.0, 1.0));
    return im;
}

Image constant_image(int width, int height, float colour, float alpha) {
    Image im = make_image(width, height);
    for (std::size_t i = 0; i < im.rgba.size(); i += 4) {
        im.rgba[i] = im.rgba[i + 1] = im.rgba[i + 2] = colour;
        im.rgba[i + 3] = alpha;
    }
    return im;
}

TEST(Ssim, IdenticalImagesGiveExactlyOne) {
    for (const Image& im : {base_image(), noise_image(37, 23, 1), noise_image(3, 2, 2),
                            constant_image(12, 12, 0.25f, 0.5f), make_image(16, 16)}) {
        const Image copy = im;
        EXPECT_EQ(ssim(im, copy), 1.0) << im.width << "x" << im.height;
    }
}

TEST(Ssim, ConstantImagesMatchTheClosedForm) {
    // Every window is flat: sigma_x = sigma_y = sigma_xy = 0, so eq. (13) reduces to the
    // luminance term (2 mu_x mu_y + C1) / (mu_x^2 + mu_y^2 + C1) for R, G, B, and alpha (1 in
    // both) contributes 1. Tolerance: the window means of a constant carry a few roundings, and
    // rounding leaves ~1e-16 in the (co)variances next to C2 = 9e-4.
    const double c1 = 1e-4, x = double(0.5f), y = double(0.6f);
    const double luminance = (2 * x * y + c1) / (x * x + y * y + c1);
    EXPECT_NEAR(ssim(constant_image(20, 14, 0.5f, 1.0f), constant_image(20, 14, 0.6f, 1.0f)),
                (3 * luminance + 1) / 4, 1e-12);
}

TEST(Ssim, NoiseMatchesTheReferenceImplementation) {
    // Both sum at most 121 O(1) terms in double per window; they differ only in summation order
    // and in computing variances as E[x^2] - mu^2 against centred sums, i.e. by ~1e-15 next to
    // C2 = 9e-4 in the denominators, so 1e-12 is generous.
    const Image a = noise_image(40, 30, 3);
    for (const double sigma : {0.01, 0.1, 0.5}) {
        const Image b = with_noise(a, sigma, 4);
        const double s = ssim(a, b);
        EXPECT_NEAR(s, reference_ssim(a, b), 1e-12) << "sigma " << sigma;
        EXPECT_LT(s, 1.0);
        EXPECT_GT(s, 0.0);
    }
    // Two unrelated noise images: near 0 (uncorrelated structure), still matching.
    const Image c = noise_image(40, 30, 5);
    EXPECT_NEAR(ssim(a, c), reference_ssim(a, c), 1e-12);
    EXPECT_LT(std::fabs(ssim(a, c)), 0.1);
    // Smaller than the window in both directions: the window shrinks to 7x5.
    const Image small = noise_image(7, 5, 6);
    EXPECT_NEAR(ssim(small, with_noise(small, 0.1, 7)),
                reference_ssim(small, with_noise(small, 0.1, 7)), 1e-12);
}

TEST(Ssim, DecreasesAsNoiseGrows) {
    const Image a = base_image();
    double previous = ssim(a, a);
    for (const double sigma : {0.005, 0.02, 0.1, 0.3}) {
        const double s = ssim(a, with_noise(a, sigma, 8));
        EXPECT_LT(s, previous) << "sigma " << sigma;
        previous = s;
    }
}

TEST(Ssim, IsSymmetric) {
    const Image a = noise_image(33, 17, 9), b = with_noise(a, 0.2, 10);
    EXPECT_EQ(ssim(a, b), ssim(b, a));
    EXPECT_EQ(ssim(base_image(), constant_image(32, 32, 0.3f, 0.7f)),
              ssim(constant_image(32, 32, 0.3f, 0.7f), base_image()));
}

TEST(Ssim, ColourUnderTransparentPixelsIsIgnoredButAlphaCounts) {
    Image a = base_image(), b = base_image();
    pixel(a, 3, 3)[3] = pixel(b, 3, 3)[3] = 0;
    pixel(a, 3, 3)[0] = 1, pixel(b, 3, 3)[0] = 0;
    EXPECT_EQ(ssim(a, b), 1.0);
    pixel(a, 20, 20)[3] = 0.5f;
    EXPECT_LT(ssim(a, b), 1.0);
}

TEST(Ssim, NanMakesItNan) {
    Image a = base_image();
    pixel(a, 16, 16)[1] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_TRUE(std::isnan(ssim(a, base_image())));
}

TEST(Ssim, SizeMismatchThrowsAndCompareReportsZero) {
    EXPECT_THROW(ssim(make_image(32, 16), base_image()), Error);
    EXPECT_EQ(compare_images(make_image(32, 16), base_image(), {}).ssim, 0.0);
}

TEST(ImageCompare, ResultAndSummaryCarrySsim) {
    const Image a = base_image(), b = with_noise(a, 0.05, 11);
    const CompareResult r = compare_images(a, b, {});
    EXPECT_EQ(r.ssim, ssim(a, b));
    EXPECT_NE(r.summary.find("SSIM 0."), std::string::npos) << r.summary;
    EXPECT_EQ(compare_images(a, a, {}).ssim, 1.0);
}

class ImageCompareGolden : public test_support::ScratchDirTest {
protected:
    std::string golden() const { return (dir_ / "golden" / "scene.png").string(); }
    std::string out() const { return (dir_ / "golden_out").string(); }
};

TEST_F(ImageCompareGolden, UpdateWritesTheGoldenAndThenItMatches) {
    Image rendered = base_image();
    pixel(rendered, 0, 0)[0] = 0.1234f;  // off the 8-bit grid: the golden stores it quantised
    const GoldenCheck up = check_golden(rendered, golden(), {}, true, out());
    EXPECT_TRUE(up.pass);
    EXPECT_TRUE(up.updated);
    ASSERT_TRUE(fs::exists(golden())) << up.message;
    EXPECT_EQ(read_image(golden()).rgba, quantized_8bit(rendered).rgba);

    const GoldenCheck check = check_golden(rendered, golden(), {}, false, out());
    EXPECT_TRUE(check.pass) << check.message;
    EXPECT_FALSE(check.updated);
    EXPECT_EQ(check.compare.max_abs, 0.0);  // the render is quantised as the golden was
    EXPECT_FALSE(fs::exists(out()));        // nothing written on success
}

TEST_F(ImageCompareGolden, FailureWritesRenderedAndDiffAndNamesThem) {
    check_golden(base_image(), golden(), {}, true, out());
    Image rendered = base_image();
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 8; ++x) pixel(rendered, x, y)[1] = 1.0f;
    const GoldenCheck r = check_golden(rendered, golden(), {}, false, out());
    EXPECT_FALSE(r.pass);
    EXPECT_FALSE(r.compare.pass);
    const std::string rendered_path = (fs::path(out()) / "scene_rendered.png").string();
    const std::string diff_path = (fs::path(out()) / "scene_diff.png").string();
    EXPECT_EQ(r.rendered_path, rendered_path);
    EXPECT_EQ(r.diff_path, diff_path);
    EXPECT_NE(r.message.find(rendered_path), std::string::npos) << r.message;
    EXPECT_NE(r.message.find(diff_path), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("TRACEVOL_UPDATE_GOLDEN=1"), std::string::npos) << r.message;
    EXPECT_EQ(read_image(rendered_path).rgba, quantized_8bit(rendered).rgba);
    const Image diff = read_image(diff_path);
    EXPECT_GT(diff.rgba[1], 0.5f);                                  // changed pixel shows
    EXPECT_EQ(diff.rgba[std::size_t(20 * 32 + 20) * 4 + 1], 0.0f);  // unchanged is black

    // The golden is untouched, and a later passing run clears the stale failure images.
    EXPECT_EQ(read_image(golden()).rgba, base_image().rgba);
    EXPECT_TRUE(check_golden(base_image(), golden(), {}, false, out()).pass);
    EXPECT_FALSE(fs::exists(rendered_path));
    EXPECT_FALSE(fs::exists(diff_path));
}

TEST_F(ImageCompareGolden, MissingGoldenFailsAndKeepsTheRender) {
    const GoldenCheck r = check_golden(base_image(), golden(), {}, false, out());
    EXPECT_FALSE(r.pass);
    EXPECT_NE(r.message.find("cannot read golden"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find(golden()), std::string::npos) << r.message;
    EXPECT_TRUE(fs::exists(r.rendered_path)) << r.message;
    EXPECT_TRUE(r.diff_path.empty());
    EXPECT_FALSE(fs::exists(golden()));
}

TEST_F(ImageCompareGolden, SizeMismatchWritesRenderedButNoDiff) {
    check_golden(base_image(), golden(), {}, true, out());
    const GoldenCheck r = check_golden(make_image(16, 16), golden(), {}, false, out());
    EXPECT_FALSE(r.pass);
    EXPECT_NE(r.message.find("size mismatch"), std::string::npos) << r.message;
    EXPECT_TRUE(fs::exists(r.rendered_path));
    EXPECT_TRUE(r.diff_path.empty());
}

TEST_F(ImageCompareGolden, UpdateIsRequestedByEnvironment) {
    ::unsetenv("TRACEVOL_UPDATE_GOLDEN");
    EXPECT_FALSE(golden_update_requested());
    ::setenv("TRACEVOL_UPDATE_GOLDEN", "0", 1);
    EXPECT_FALSE(golden_update_requested());
    ::setenv("TRACEVOL_UPDATE_GOLDEN", "1", 1);
    EXPECT_TRUE(golden_update_requested());
    ::unsetenv("TRACEVOL_UPDATE_GOLDEN");
}

}  // namespace
}  // namespace tracevol
