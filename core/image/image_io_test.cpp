// Tests of write_png / write_exr / read_image: round trips (exact after 8-bit quantisation for
// PNG, within half precision for EXR, depth exact as float), straight alpha kept, repeat writes
// byte-identical, and atomic writes that leave neither a temporary nor a partial target.
#include "core/image/image_io.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <stdexcept>

#include "core/image/image.h"
#include "core/io/atomic_file.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;
constexpr float kInf = std::numeric_limits<float>::infinity();

std::string read_bytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<std::string> listing(const fs::path& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
}

// 16x8: red ramps left to right, green top to bottom, blue is a checker, alpha ramps in
// (0, 1] with the top-left pixel (1, 0, 0, 0.5); depth grows with x and is +inf in column 0.
Image gradient(bool with_depth) {
    Image im = make_image(16, 8, with_depth);
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            float* px = &im.rgba[std::size_t(y * im.width + x) * 4];
            px[0] = float(x) / 15.0f;
            px[1] = float(y) / 7.0f;
            px[2] = (x + y) % 2 ? 0.8f : 0.1f;
            px[3] = 0.25f + 0.75f * float(y * im.width + x) / 127.0f;
            if (with_depth) im.depth[std::size_t(y * im.width + x)] = x == 0 ? kInf : 1.5f * x;
        }
    float* first = im.rgba.data();
    first[0] = 1, first[1] = 0, first[2] = 0, first[3] = 0.5f;
    return im;
}

class ImageIoTest : public test_support::ScratchDirTest {
protected:
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
};

TEST(ImageIo, QuantisationRoundsHalfUpClampsAndMapsNanToZero) {
    EXPECT_EQ(quantize_unorm8(0.0f), 0);
    EXPECT_EQ(quantize_unorm8(1.0f), 255);
    EXPECT_EQ(quantize_unorm8(-0.3f), 0);
    EXPECT_EQ(quantize_unorm8(7.0f), 255);
    EXPECT_EQ(quantize_unorm8(kInf), 255);
    EXPECT_EQ(quantize_unorm8(-kInf), 0);
    EXPECT_EQ(quantize_unorm8(std::numeric_limits<float>::quiet_NaN()), 0);
    EXPECT_EQ(quantize_unorm8(0.5f), 128);  // 127.5 exactly: half goes up
    EXPECT_EQ(quantize_unorm8(0.25f), 64);  // 63.75
    EXPECT_EQ(quantize_unorm8(0.49f / 255.0f), 0);
    EXPECT_EQ(quantize_unorm8(0.51f / 255.0f), 1);
    for (int q = 0; q < 256; ++q) EXPECT_EQ(quantize_unorm8(unorm8_to_float(std::uint8_t(q))), q);
}

TEST(ImageIo, PremultipliedConversionsInvertEachOther) {
    const Image im = from_premultiplied(2, 1, {0.25f, 0.5f, 0, 0.5f, 0.3f, 0.3f, 0.3f, 0});
    EXPECT_EQ(im.rgba, (std::vector<float>{0.5f, 1, 0, 0.5f, 0, 0, 0, 0}));  // alpha 0: black
    EXPECT_EQ(premultiplied_rgba(im), (std::vector<float>{0.25f, 0.5f, 0, 0.5f, 0, 0, 0, 0}));
    EXPECT_THROW(from_premultiplied(2, 2, {0, 0, 0, 0}), Error);
}

TEST_F(ImageIoTest, PngRoundTripIsExactAfterQuantisationAndKeepsStraightAlpha) {
    const Image im = gradient(true);
    write_png(path("g.png"), im);
    const Image back = read_image(path("g.png"));
    ASSERT_EQ(back.width, 16);
    ASSERT_EQ(back.height, 8);
    EXPECT_TRUE(back.depth.empty());  // PNG stores no depth
    EXPECT_EQ(back.rgba, quantized_8bit(im).rgba);
    // Straight alpha: full red at half alpha stays full red, not 128/255 red.
    EXPECT_EQ(back.rgba[0], 1.0f);
    EXPECT_EQ(back.rgba[1], 0.0f);
    EXPECT_EQ(back.rgba[2], 0.0f);
    EXPECT_EQ(back.rgba[3], 128.0f / 255.0f);
    // Row 0 is the top: the bottom-left pixel has full green.
    EXPECT_EQ(back.rgba[std::size_t(7 * 16) * 4 + 1], 1.0f);

    const ImageFileInfo info = read_image_info(path("g.png"));
    EXPECT_EQ(info.format, "png");
    EXPECT_EQ(info.channel_names, (std::vector<std::string>{"R", "G", "B", "A"}));
    EXPECT_EQ(info.channel_types, (std::vector<std::string>(4, "uint8")));
}

// The filter type byte of every row of an 8-bit RGBA PNG: its IDAT chunks joined and inflated.
std::vector<int> png_row_filters(const std::string& png, int width, int height) {
    std::string idat;
    for (std::size_t at = 8;
         at + 12 <= png.size();) {  // after the signature: length, type, data, CRC
        const auto byte = [&](std::size_t i) { return std::uint32_t(std::uint8_t(png[i])); };
        const std::uint32_t length =
            byte(at) << 24 | byte(at + 1) << 16 | byte(at + 2) << 8 | byte(at + 3);
        if (png.compare(at + 4, 4, "IDAT") == 0) idat += png.substr(at + 8, length);
        at += 12 + std::size_t(length);
    }
    const std::size_t row = 1 + std::size_t(width) * 4;
    std::string rows(row * height, '\0');
    uLongf size = uLongf(rows.size());
    EXPECT_EQ(uncompress(reinterpret_cast<Bytef*>(rows.data()), &size,
                         reinterpret_cast<const Bytef*>(idat.data()), uLong(idat.size())),
              Z_OK);
    EXPECT_EQ(size, rows.size());
    std::vector<int> filters;
    for (int y = 0; y < height; ++y) filters.push_back(std::uint8_t(rows[y * row]));
    return filters;
}

TEST_F(ImageIoTest, PngRowsAreAllFilteredBySub) {
    // Sub on every row (type 1): about as small as libpng's choice per row for tracevol's
    // frames, a third faster to write (docs/performance.md). libpng's own choice gives other
    // types to most of these rows (Paeth, here).
    const Image im = gradient(false);
    write_png(path("g.png"), im);
    EXPECT_EQ(png_row_filters(read_bytes(dir_ / "g.png"), 16, 8), std::vector<int>(8, 1));
}

TEST_F(ImageIoTest, ExrRoundTripWithinHalfPrecisionWithFloatDepth) {
    Image im = gradient(true);
    // A transparent pixel: EXR stores premultiplied colour, so its colour reads back as 0.
    const std::size_t last = pixel_count(im) - 1;
    im.rgba[last * 4 + 3] = 0;
    write_exr(path("g.exr"), im);

    const ImageFileInfo info = read_image_info(path("g.exr"));
    EXPECT_EQ(info.format, "openexr");
    EXPECT_EQ(info.channel_names, (std::vector<std::string>{"R", "G", "B", "A", "Z"}));
    EXPECT_EQ(info.channel_types,
              (std::vector<std::string>{"half", "half", "half", "half", "float"}));

    const Image back = read_image(path("g.exr"));
    ASSERT_EQ(back.width, im.width);
    ASSERT_EQ(back.height, im.height);
    ASSERT_EQ(back.depth.size(), pixel_count(im));
    // Half keeps 11 significant bits: each of the premultiplied colour and alpha is within
    // 2^-11 relative, so colour / alpha is within about 2^-10 relative.
    for (std::size_t p = 0; p < last; ++p) {
        for (int c = 0; c < 4; ++c) {
            const float want = im.rgba[p * 4 + c], got = back.rgba[p * 4 + c];
            EXPECT_NEAR(got, want, std::ldexp(std::fabs(want), -10) + 1e-6)
                << "pixel " << p << " channel " << c;
        }
        EXPECT_EQ(back.depth[p], im.depth[p]) << "pixel " << p;  // float: exact, +inf too
    }
    EXPECT_EQ(back.depth[0], kInf);
    EXPECT_EQ(back.rgba[0], 1.0f);  // (1, 0, 0, 0.5): exact in half
    EXPECT_EQ(back.rgba[3], 0.5f);
    for (int c = 0; c < 4; ++c) EXPECT_EQ(back.rgba[last * 4 + c], 0.0f);
}

TEST_F(ImageIoTest, ExrWithoutDepthHasNoZChannel) {
    write_exr(path("nodepth.exr"), gradient(false));
    EXPECT_EQ(read_image_info(path("nodepth.exr")).channel_names,
              (std::vector<std::string>{"R", "G", "B", "A"}));
    EXPECT_TRUE(read_image(path("nodepth.exr")).depth.empty());
}

TEST_F(ImageIoTest, RepeatWritesAreByteIdenticalAndCarryNoTimestamp) {
    const Image im = gradient(true);
    for (const char* ext : {".png", ".exr"}) {
        write_image(path(std::string("a") + ext), im);
        write_image(path(std::string("b") + ext), im);
        write_image(path(std::string("a") + ext), im);  // over an existing file
        const std::string a = read_bytes(path(std::string("a") + ext));
        ASSERT_FALSE(a.empty()) << ext;
        EXPECT_EQ(a, read_bytes(path(std::string("b") + ext))) << ext;
    }
    // Timestamps have 1 s resolution, so equal bytes alone would not rule out the clock: the PNG
    // has no tIME chunk, and the EXR's capDate (which OIIO always writes) is the fixed one.
    const std::string png = read_bytes(path("a.png")), exr = read_bytes(path("a.exr"));
    EXPECT_EQ(png.find("tIME"), std::string::npos);
    EXPECT_EQ(png.find("DateTime"), std::string::npos);
    const std::size_t cap = exr.find("capDate");
    ASSERT_NE(cap, std::string::npos);
    EXPECT_EQ(exr.find("2000:01:01 00:00:00", cap), cap + 19);  // name, type "string", size
    EXPECT_EQ(read_bytes(path("a.png")).substr(1, 3), "PNG");
    EXPECT_EQ(read_bytes(path("a.exr")).substr(0, 4), "\x76\x2f\x31\x01");  // EXR magic
}

TEST_F(ImageIoTest, FailedWriteLeavesNoTemporaryAndExistingTargetUntouched) {
    const std::string target = write("frame.png", "old bytes");
    std::string seen_tmp;
    EXPECT_THROW(write_named_file_atomically(target,
                                             [&](const std::string& tmp) {
                                                 seen_tmp = tmp;
                                                 std::ofstream(tmp) << "half a fr";
                                                 throw std::runtime_error("disk full");
                                             }),
                 std::runtime_error);
    // The temporary sat beside the target, hidden, with the target's extension.
    EXPECT_EQ(fs::path(seen_tmp).parent_path(), dir_);
    EXPECT_EQ(fs::path(seen_tmp).filename().string().front(), '.');
    EXPECT_EQ(fs::path(seen_tmp).extension(), ".png");
    EXPECT_EQ(read_bytes(target), "old bytes");
    EXPECT_EQ(listing(dir_), (std::vector<std::string>{"frame.png"}));
}

TEST_F(ImageIoTest, UnwritableFolderFailsNamingThePathAndWritesNothing) {
    // The parent "folder" is a regular file (permissions would not stop root).
    write("blocker", "x");
    const std::string target = path("blocker/frame.png");
    try {
        write_png(target, gradient(false));
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Io);
        EXPECT_EQ(e.context(), target);
    }
    EXPECT_EQ(listing(dir_), (std::vector<std::string>{"blocker"}));
}

TEST_F(ImageIoTest, FailedRenameRemovesTheFinishedTemporary) {
    // A non-empty folder in the way: the EXR is written completely, then rename fails.
    fs::create_directories(dir_ / "frame.exr" / "inside");
    EXPECT_THROW(write_exr(path("frame.exr"), gradient(true)), Error);
    EXPECT_EQ(listing(dir_), (std::vector<std::string>{"frame.exr"}));
    EXPECT_TRUE(fs::is_directory(dir_ / "frame.exr" / "inside"));
}

TEST_F(ImageIoTest, BadImageOrNameIsRejectedBeforeTouchingTheTarget) {
    const std::string target = write("frame.png", "old bytes");
    Image bad = gradient(false);
    bad.rgba.pop_back();
    try {
        write_png(target, bad);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        EXPECT_EQ(e.context(), target);
    }
    Image bad_depth = gradient(false);
    bad_depth.depth.assign(3, 1.0f);
    EXPECT_THROW(write_exr(path("frame.exr"), bad_depth), Error);
    EXPECT_THROW(write_png(path("frame.jpg"), gradient(false)), Error);
    EXPECT_THROW(write_exr(path("frame.png"), gradient(false)), Error);
    try {
        write_image(path("frame.tga"), gradient(false));
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Unsupported);
    }
    EXPECT_EQ(read_bytes(target), "old bytes");
    EXPECT_EQ(listing(dir_), (std::vector<std::string>{"frame.png"}));
}

TEST_F(ImageIoTest, ReadErrorsNameThePath) {
    try {
        read_image(path("missing.png"));
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Io);
        EXPECT_EQ(e.context(), path("missing.png"));
    }
    const std::string junk = write("junk.png", "this is not a PNG file at all");
    try {
        read_image(junk);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Format);
        EXPECT_EQ(e.context(), junk);
        EXPECT_GT(e.message().size(), std::string("cannot read image: ").size());
    }
}

}  // namespace
}  // namespace tracevol
