// Tests of compare_images, diff_image and check_golden: the metric's numbers on hand-made
// differences (one level, a block, transparent colour, NaN, a size mismatch), and the golden
// workflow: update writes the golden, a match passes quietly, a mismatch leaves _rendered and
// _diff images in the output folder and names them.
#include "core/image/image_compare.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <limits>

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
