// End-to-end: `tracevol compare` as a golden-image script runs it. The images are written with
// the library (write_png) into a per-test temp folder; the checks are on exit codes (0 pass,
// 1 fail, 2 error), the diff file, stderr naming the bad path, and the JSON output.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "core/image/image.h"
#include "core/image/image_io.h"
#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::tracevol;
using tracevol::e2e::work_dir;

// Runs `tracevol compare ARGS`.
Result compare(const std::string& args) { return tracevol("compare " + args); }

// 48x40 opaque gradient; `changed` adds a white 12x12 square (every metric far from its default).
tracevol::Image test_image(bool changed) {
    tracevol::Image im = tracevol::make_image(48, 40);
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            float* px = &im.rgba[std::size_t(y * im.width + x) * 4];
            px[0] = float(x) / 47.0f;
            px[1] = float(y) / 39.0f;
            px[2] = 0.4f;
            px[3] = 1.0f;
            if (changed && x >= 10 && x < 22 && y >= 8 && y < 20) px[0] = px[1] = px[2] = 1.0f;
        }
    return im;
}

class CompareCli : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() / (std::string("tracevol_e2e_CompareCli_") + info->name() +
                                            "_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        golden_ = (dir_ / "golden.png").string();
        changed_ = (dir_ / "changed.png").string();
        tracevol::write_png(golden_, test_image(false));
        tracevol::write_png(changed_, test_image(true));
    }
    void TearDown() override {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }
    fs::path dir_;
    std::string golden_, changed_;
};

TEST_F(CompareCli, SameFilePasses) {
    const Result r = compare(golden_ + " " + golden_);
    EXPECT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_EQ(r.out.rfind("PASS: bad-fraction 0 ", 0), 0u) << r.out;
    EXPECT_NE(r.out.find("ssim 1.000000"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("psnr inf dB"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "one line: " << r.out;
}

TEST_F(CompareCli, ChangedImageFailsAndWritesTheDiff) {
    const std::string diff = (dir_ / "out" / "diff.png").string();
    const Result r = compare(changed_ + " " + golden_ + " --diff " + diff);
    EXPECT_EQ(r.status, 1) << r.out << r.err;
    EXPECT_EQ(r.out.rfind("FAIL: bad-fraction 0.075 ", 0), 0u) << r.out;  // 144 of 1920
    EXPECT_NE(r.out.find(diff), std::string::npos) << r.out;
    ASSERT_TRUE(fs::exists(diff));
    const tracevol::Image d = tracevol::read_image(diff);
    EXPECT_EQ(d.width, 48);
    EXPECT_EQ(d.rgba[std::size_t(10 * 48 + 15) * 4], 1.0f);  // inside the square: saturated
    EXPECT_EQ(d.rgba[std::size_t(30 * 48 + 40) * 4], 0.0f);  // outside: black
}

TEST_F(CompareCli, EachMetricAppliesItsThreshold) {
    const std::string pair = changed_ + " " + golden_;
    // A 12x12 square of 1 - (x, y, 0.4) over 48x40: far beyond every default.
    for (const char* metric : {"ssim", "psnr", "rmse", "bad-fraction"})
        EXPECT_EQ(compare(pair + " --metric " + metric).status, 1) << metric;
    // Loosened until the same pair passes, on each side of the comparison.
    EXPECT_EQ(compare(pair + " --metric ssim --threshold 0.1").status, 0);
    EXPECT_EQ(compare(pair + " --metric psnr --threshold 5").status, 0);
    EXPECT_EQ(compare(pair + " --metric rmse --threshold 0.5").status, 0);
    EXPECT_EQ(compare(pair + " --metric bad-fraction --threshold 0.1").status, 0);
    EXPECT_EQ(compare(pair + " --metric bad-fraction --threshold 0.1 --pixel-threshold 1").status,
              0);
}

TEST_F(CompareCli, MissingFileExitsTwoNamingThePath) {
    const std::string missing = (dir_ / "no_such.png").string();
    const Result r = compare(golden_ + " " + missing);
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find(missing), std::string::npos) << r.err;
    // Not an image at all.
    const std::string text = (dir_ / "text.png").string();
    std::ofstream(text) << "not a png\n";
    const Result t = compare(text + " " + golden_);
    EXPECT_EQ(t.status, 2);
    EXPECT_NE(t.err.find(text), std::string::npos) << t.err;
}

TEST_F(CompareCli, BadArgumentsExitTwo) {
    const Result r = compare(golden_ + " " + golden_ + " --metric mse");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("unknown metric 'mse'"), std::string::npos) << r.err;
    EXPECT_EQ(compare(golden_).status, 2);                                       // one image
    EXPECT_EQ(compare(golden_ + " " + golden_ + " --threshold 1.5").status, 2);  // a fraction
    EXPECT_EQ(compare(golden_ + " " + golden_ + " --metric ssim --threshold 1.5").status, 2);
    EXPECT_EQ(compare(golden_ + " " + golden_ + " --metric rmse --threshold -1").status, 2);
    EXPECT_EQ(compare(golden_ + " " + golden_ + " --threshold abc").status, 2);
    EXPECT_EQ(compare(golden_ + " " + golden_ + " --diff d.jpg").status, 2);
    EXPECT_EQ(compare(golden_ + " " + golden_ + " --frobnicate").status, 2);
    EXPECT_EQ(compare("--help").status, 0);
}

TEST_F(CompareCli, DiffMakesItsMissingFoldersAndAPathThroughAFileExitsTwo) {
    // The help says so: --diff makes missing folders, as render's --out and bench's --csv do.
    const fs::path diff = dir_ / "new" / "deeper" / "diff.png";
    Result r = compare(changed_ + " " + golden_ + " --diff " + diff.string());
    EXPECT_EQ(r.status, 1) << r.err;  // the images differ; the diff is still written
    EXPECT_TRUE(fs::is_regular_file(diff));
    EXPECT_NE(compare("--help").out.find("missing folders are made"), std::string::npos);
    // A folder that cannot be made (a file is in the way) is "cannot be written": exit 2.
    std::ofstream(dir_ / "plain") << "a file";
    r = compare(changed_ + " " + golden_ + " --diff " + (dir_ / "plain" / "diff.png").string());
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("plain"), std::string::npos) << r.err;
    // NaN and infinite thresholds are refused, naming the option.
    for (const char* bad : {"nan", "-nan", "inf", "1e400"}) {
        r = compare(golden_ + " " + golden_ + " --metric psnr --threshold " + bad);
        EXPECT_EQ(r.status, 2) << bad;
        EXPECT_NE(r.err.find("--threshold"), std::string::npos) << r.err;
        r = compare(golden_ + " " + golden_ + " --pixel-threshold " + bad);
        EXPECT_EQ(r.status, 2) << bad;
        EXPECT_NE(r.err.find("--pixel-threshold"), std::string::npos) << r.err;
    }
}

TEST_F(CompareCli, SizeMismatchFails) {
    const std::string small = (dir_ / "small.png").string();
    tracevol::write_png(small, tracevol::make_image(16, 16));
    const std::string diff = (dir_ / "diff.png").string();
    const Result r = compare(small + " " + golden_ + " --diff " + diff);
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.out.find("size mismatch"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(diff));
}

TEST_F(CompareCli, JsonHasEveryMetric) {
    const Result r = compare(changed_ + " " + golden_ + " --json --metric rmse --threshold 0.5");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    for (const char* key : {"rmse", "psnr", "ssim", "max_abs", "bad_fraction"})
        ASSERT_TRUE(j[key].is_number()) << key << " in " << r.out;
    EXPECT_EQ(j["pass"], true);
    EXPECT_EQ(j["metric"], "rmse");
    EXPECT_EQ(j["threshold"], 0.5);
    EXPECT_EQ(j["value"], j["rmse"]);
    EXPECT_EQ(j["bad_pixels"], 144);  // the 12x12 square
    EXPECT_EQ(j["max_at"], nlohmann::json::array({10, 8}));
    EXPECT_NEAR(j["psnr"].get<double>(), 20 * std::log10(1 / j["rmse"].get<double>()), 1e-9);
    EXPECT_LT(j["ssim"].get<double>(), 0.99);
    EXPECT_GT(j["ssim"].get<double>(), 0.0);

    // Identical: psnr is infinite, which JSON writes as null.
    const auto same = nlohmann::json::parse(compare(golden_ + " " + golden_ + " --json").out);
    EXPECT_EQ(same["ssim"], 1.0);
    EXPECT_EQ(same["rmse"], 0.0);
    EXPECT_TRUE(same["psnr"].is_null());
    EXPECT_EQ(same["metric"], "bad-fraction");  // the default, with its default threshold
    EXPECT_EQ(same["threshold"], 0.001);
    EXPECT_EQ(same["pass"], true);
    const auto ssim =
        nlohmann::json::parse(compare(golden_ + " " + golden_ + " --json --metric ssim").out);
    EXPECT_EQ(ssim["threshold"], 0.99);
    EXPECT_EQ(ssim["value"], 1.0);
}

}  // namespace
