#include "core/appearance/appearance_texture.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "core/io/file_bytes.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

// Texel (i, j, k) as r, g, b, a bytes.
std::array<int, 4> texel(const AppearanceTexture& t, int i, int j, int k) {
    const std::size_t o = 4 * ((std::size_t(k) * t.dims.y + j) * t.dims.x + i);
    return {t.rgba[o], t.rgba[o + 1], t.rgba[o + 2], t.rgba[o + 3]};
}

TEST(Appearance, EveryBuiltInIsDeterministicAndNamed) {
    for (Appearance a :
         {Appearance::Strips, Appearance::Lines, Appearance::Noise, Appearance::Arrows,
          Appearance::Bands, Appearance::Particles, Appearance::Solid}) {
        const AppearanceTexture t = make_appearance(a, 64);
        const int across = a == Appearance::Arrows ? 64 : 32;  // carved: finer across
        EXPECT_EQ(t.dims, (Dims{across, across, 64}));
        EXPECT_EQ(t.rgba.size(), std::size_t(across) * across * 64 * 4);
        EXPECT_EQ(make_appearance(a).dims.z, a == Appearance::Arrows ? 512 : 256);
        EXPECT_EQ(t.rgba, make_appearance(a, 64).rgba);
        EXPECT_EQ(parse_appearance(to_string(a), "x"), a);
    }
    try {
        parse_appearance("plaid", "/views/0/appearance");
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/views/0/appearance"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("strips"), std::string::npos);
    }
}

TEST(Appearance, ABuiltInIsMadeOncePerProcessWithItsLevels) {
    // Two threads asking at once get the one texture; it is make_appearance's, and its levels
    // are appearance_mip_levels' of it.
    std::shared_ptr<const MippedAppearance> a, b;
    std::thread other([&] { a = builtin_appearance(Appearance::Particles); });
    b = builtin_appearance(Appearance::Particles);
    other.join();
    ASSERT_NE(a, nullptr);
    EXPECT_EQ(a, b);
    EXPECT_EQ(builtin_appearance(Appearance::Particles), a);
    const AppearanceTexture t = make_appearance(Appearance::Particles);
    EXPECT_EQ(a->texture.dims, t.dims);
    EXPECT_EQ(a->texture.rgba, t.rgba);
    const std::vector<AppearanceTexture> levels = appearance_mip_levels(t);
    ASSERT_EQ(a->levels.size(), levels.size());
    for (std::size_t i = 0; i < levels.size(); ++i) {
        EXPECT_EQ(a->levels[i].dims, levels[i].dims) << i;
        EXPECT_EQ(a->levels[i].rgba, levels[i].rgba) << i;
    }
    EXPECT_NE(builtin_appearance(Appearance::Strips), a);
    const MippedAppearance m = with_mip_levels(t);
    EXPECT_EQ(m.texture.rgba, t.rgba);
    EXPECT_EQ(m.levels.size(), levels.size());
    // Bytes that do not fill the dims are refused, not read past.
    AppearanceTexture short_texture = t;
    short_texture.rgba.pop_back();
    EXPECT_THROW(appearance_mip_levels(short_texture), Error);
    EXPECT_THROW(with_mip_levels(AppearanceTexture{{4, 4, 4}, {}}), Error);
}

// FNV-1a of a texture's bytes, then its levels', then the levels' of the same appearance
// made 37 texels along l (odd: the levels' general path where an axis does not halve).
std::uint64_t appearance_hash(Appearance a) {
    std::uint64_t h = 1469598103934665603ull;
    const auto add = [&h](const AppearanceTexture& t) {
        for (std::uint8_t b : t.rgba) h = (h ^ b) * 1099511628211ull;
    };
    const AppearanceTexture t = make_appearance(a);
    add(t);
    for (const AppearanceTexture& level : appearance_mip_levels(t)) add(level);
    for (const AppearanceTexture& level : appearance_mip_levels(make_appearance(a, 37))) add(level);
    return h;
}

TEST(Appearance, BuiltInsAndTheirLevelsKeepTheirBytes) {
    // Golden frames and users' images are made from these bytes: a faster way to make a
    // texture or its levels must give the same ones (these are from before the levels were
    // made in one pass and a pattern once per value it reads). A pattern changed on purpose
    // changes its hash here, with its golden frames.
    const std::vector<std::pair<Appearance, std::uint64_t>> expected = {
        {Appearance::Strips, 0x87a18768da5962b3ull}, {Appearance::Lines, 0xc48276caea77495dull},
        {Appearance::Noise, 0x0841cb4002fad1f5ull},  {Appearance::Arrows, 0x0c6e129c306e9a46ull},
        {Appearance::Bands, 0x8af18774ab9a92c3ull},  {Appearance::Particles, 0xacb9b2b8d2984343ull},
        {Appearance::Solid, 0xc27d9c660da81c83ull}};
    for (const auto& [a, hash] : expected) EXPECT_EQ(appearance_hash(a), hash) << to_string(a);
}

TEST(Appearance, EachLevelIsTheBoxAverageWeightedByAlpha) {
    // Textures of varying colour and alpha, all axes even (the levels made in one pass) and one
    // odd (one axis at a time), against a plain box average of the texels each texel of the
    // first level covers (in part where an axis does not halve), computed here.
    for (const Dims dims : {Dims{8, 4, 6}, Dims{8, 6, 5}}) {
        AppearanceTexture t;
        t.dims = dims;
        t.rgba.resize(dims.count() * 4);
        for (std::size_t i = 0; i < dims.count(); ++i)
            for (int c = 0; c < 4; ++c) t.rgba[4 * i + c] = std::uint8_t((i * 37 + c * 91) % 256);
        const std::vector<AppearanceTexture> levels = appearance_mip_levels(t);
        ASSERT_FALSE(levels.empty());
        const AppearanceTexture& l0 = levels[0];
        ASSERT_EQ(l0.dims, (Dims{dims.x / 2, dims.y / 2, dims.z / 2}));
        EXPECT_EQ(levels.back().dims, (Dims{1, 1, 1}));
        // How much of source texel s target t covers along an axis of n halved to m.
        const auto weight = [](int n, int m, int target, int s) {
            const double ratio = double(n) / m;
            return std::max(
                0.0, std::min(s + 1.0, (target + 1) * ratio) - std::max(double(s), target * ratio));
        };
        for (int k = 0; k < l0.dims.z; ++k)
            for (int j = 0; j < l0.dims.y; ++j)
                for (int i = 0; i < l0.dims.x; ++i) {
                    double sum[4] = {}, total = 0;
                    for (int z = 0; z < dims.z; ++z)
                        for (int y = 0; y < dims.y; ++y)
                            for (int x = 0; x < dims.x; ++x) {
                                const double w = weight(dims.x, l0.dims.x, i, x) *
                                                 weight(dims.y, l0.dims.y, j, y) *
                                                 weight(dims.z, l0.dims.z, k, z);
                                if (w == 0) continue;
                                const std::array<int, 4> v = texel(t, x, y, z);
                                const double alpha = v[3] / 255.0;
                                for (int c = 0; c < 3; ++c) sum[c] += w * alpha * v[c] / 255.0;
                                sum[3] += w * alpha;
                                total += w;
                            }
                    const std::array<int, 4> got = texel(l0, i, j, k);
                    const double alpha = sum[3] / total;
                    for (int c = 0; c < 3; ++c)
                        EXPECT_NEAR(got[c], sum[c] / sum[3] * 255, 0.51)
                            << dims.z << ": " << i << j << k << c;
                    EXPECT_NEAR(got[3], alpha * 255, 0.51) << dims.z << ": " << i << j << k;
                }
    }
}

TEST(Appearance, PatternsVaryAsDocumented) {
    // Strips vary across U only.
    const AppearanceTexture s = make_appearance(Appearance::Strips, 16);
    EXPECT_EQ(texel(s, 3, 0, 0), texel(s, 3, 31, 15));
    EXPECT_NE(texel(s, 0, 5, 5)[0], texel(s, 4, 5, 5)[0]);
    // Bands vary along l only: black, then white, then black within one of eight periods.
    const AppearanceTexture b = make_appearance(Appearance::Bands, 64);
    EXPECT_LT(texel(b, 16, 16, 0)[0], 40);
    EXPECT_GT(texel(b, 16, 16, 4)[0], 220);
    EXPECT_EQ(texel(b, 0, 0, 4), texel(b, 31, 31, 4));
    // Particles: opaque on a blob, faint between.
    const AppearanceTexture p = make_appearance(Appearance::Particles, 256);
    EXPECT_GT(texel(p, 16, 16, 16)[3], 230);  // blob 0 sits at l = 1/16
    EXPECT_LT(texel(p, 16, 16, 32)[3], 60);
    // Arrows are symmetric across U and point along l (not symmetric in l).
    const AppearanceTexture a = make_appearance(Appearance::Arrows, 128);
    ASSERT_EQ(a.dims.x, 64);  // carved: twice the resolution across
    EXPECT_EQ(texel(a, 10, 18, 40), texel(a, 53, 18, 40));
    bool asymmetric = false;
    for (int k = 0; k < 16 && !asymmetric; ++k)
        asymmetric = texel(a, 4, 32, k) != texel(a, 4, 32, 15 - k);
    EXPECT_TRUE(asymmetric);
    // Lines: four distinct colours around the tube.
    const AppearanceTexture l = make_appearance(Appearance::Lines, 8);
    EXPECT_GT(texel(l, 31, 16, 0)[0], 200);  // +U: red
    EXPECT_GT(texel(l, 16, 31, 0)[1], 160);  // +V: green
    EXPECT_GT(texel(l, 0, 16, 0)[2], 200);   // -U: blue
    EXPECT_LT(texel(l, 16, 0, 0)[2], 60);    // -V: yellow
}

class AppearanceFile : public test_support::ScratchDirTest {};

TEST_F(AppearanceFile, RawRgba8RoundTripsAndSizesAreChecked) {
    std::string bytes = "HEAD";
    for (int i = 0; i < 2 * 3 * 4 * 4; ++i) bytes.push_back(char(i));
    const std::string path = write("tex.raw", bytes);
    const AppearanceTexture t = read_appearance_raw(path, {2, 3, 4}, 4);
    EXPECT_EQ(t.dims, (Dims{2, 3, 4}));
    EXPECT_EQ(t.rgba[0], 0);
    EXPECT_EQ(t.rgba.back(), 95);
    try {
        read_appearance_raw(path, {2, 3, 5}, 4);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("tex.raw"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("needs 120 bytes"), std::string::npos);
    }
    EXPECT_THROW(read_appearance_raw(path, {0, 3, 4}), Error);
    EXPECT_THROW(read_appearance_raw(path, {100000, 3, 4}), Error);
}

// ---- NRRD textures -------------------------------------------------------------------------

// A 3 x 2 x 2 RGBA8 texture whose every byte differs: texel t channel c holds 4t + c + 7.
constexpr Dims kSmall{3, 2, 2};
std::string small_rgba() {
    std::string out;
    for (int i = 0; i < 3 * 2 * 2 * 4; ++i) out.push_back(char(i + 7));
    return out;
}

std::string nrrd_header(const std::string& type, const std::string& sizes, int dimension = 4,
                        const std::string& extra = "endian: little\nencoding: raw\n") {
    return "NRRD0004\n# written by appearance_texture_test\ntype: " + type +
           "\ndimension: " + std::to_string(dimension) + "\nsizes: " + sizes + "\n" + extra;
}

template <typename T>
std::string little_endian(const std::vector<T>& values) {
    std::string out(values.size() * sizeof(T), '\0');
    std::memcpy(out.data(), values.data(), out.size());  // the test host is little-endian
    return out;
}

template <typename T>
std::string big_endian(const std::vector<T>& values) {
    std::string out = little_endian(values);
    for (std::size_t i = 0; i < out.size(); i += sizeof(T))
        std::reverse(out.begin() + i, out.begin() + i + sizeof(T));
    return out;
}

std::string gzip(const std::string& bytes) {
    z_stream z{};
    EXPECT_EQ(deflateInit2(&z, 9, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);  // gzip
    std::string out(bytes.size() + 1024, '\0');
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
    z.avail_in = uInt(bytes.size());
    z.next_out = reinterpret_cast<Bytef*>(out.data());
    z.avail_out = uInt(out.size());
    EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
    out.resize(z.total_out);
    deflateEnd(&z);
    return out;
}

class AppearanceNrrd : public test_support::ScratchDirTest {
protected:
    void SetUp() override {
        ScratchDirTest::SetUp();
        ASSERT_TRUE(host_is_little_endian());
    }
    // Reads `path` expecting an Error of `kind` whose text names the file and holds `needle`.
    Error expect_error(const std::string& path, ErrorKind kind, const std::string& needle) {
        try {
            read_appearance_nrrd(path);
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), kind) << e.what();
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
                << "expected '" << needle << "' in: " << e.what();
            return e;
        }
        ADD_FAILURE() << "no error reading " << path;
        return Error(ErrorKind::Internal, "", "");
    }
};

TEST_F(AppearanceNrrd, RgbaUcharEqualsTheSameBytesAsRaw) {
    const std::string raw = write("t.raw", small_rgba());
    const AppearanceTexture expected = read_appearance_raw(raw, kSmall);
    const std::string header = nrrd_header("uchar", "4 3 2 2", 4, "encoding: raw\n");
    for (const std::string& path :
         {write("attached.nrrd", header + "\n" + small_rgba()),
          write("detached.nhdr", header + "data file: t.raw\n"),
          write("gzip.NRRD",
                nrrd_header("uchar", "4 3 2 2", 4, "encoding: gzip\n") + "\n" + gzip(small_rgba())),
          write("skip.nrrd",
                nrrd_header("unsigned char", "4 3 2 2", 4, "encoding: raw\nbyte skip: 5\n") +
                    "\nHELLO" + small_rgba())}) {
        SCOPED_TRACE(path);
        EXPECT_EQ(read_appearance_nrrd_dims(path), kSmall);
        const AppearanceTexture t = read_appearance_nrrd(path);
        EXPECT_EQ(t.dims, kSmall);
        EXPECT_EQ(t.rgba, expected.rgba);
    }
}

TEST_F(AppearanceNrrd, WithoutExternalFilesADetachedHeaderIsRefusedAtItsLine) {
    write("t.raw", small_rgba());
    const std::string header = nrrd_header("uchar", "4 3 2 2", 4, "encoding: raw\n");
    // Lines 1-6 are the header above; line 7 names the data.
    for (const std::string& line :
         {std::string("data file: t.raw"), std::string("data file: /etc/passwd"),
          std::string("data file: LIST\nt.raw")}) {
        SCOPED_TRACE(line);
        const std::string path = write("detached.nhdr", header + line + "\n");
        EXPECT_NO_THROW(read_appearance_nrrd_dims(path));  // allowed by default (the CLI)
        for (int dims_only = 0; dims_only < 2; ++dims_only) {
            try {
                if (dims_only) {
                    read_appearance_nrrd_dims(path, false);
                } else {
                    read_appearance_nrrd(path, false);
                }
                ADD_FAILURE() << "read " << path;
            } catch (const Error& e) {
                EXPECT_EQ(e.kind(), ErrorKind::Unsupported) << e.what();
                EXPECT_EQ(e.context(), path + ":line 7");
                EXPECT_NE(std::string(e.what()).find("names another file"), std::string::npos)
                    << e.what();
            }
        }
    }
    // Attached data is not affected.
    const std::string attached = write("attached.nrrd", header + "\n" + small_rgba());
    EXPECT_EQ(read_appearance_nrrd(attached, false).dims, kSmall);
}

TEST_F(AppearanceNrrd, RgbAndGrayGetOpaqueAlpha) {
    std::string rgb;
    for (int i = 0; i < 12 * 3; ++i) rgb.push_back(char(3 * i));
    const AppearanceTexture c =
        read_appearance_nrrd(write("rgb.nrrd", nrrd_header("uchar", "3 3 2 2") + "\n" + rgb));
    ASSERT_EQ(c.dims, kSmall);
    EXPECT_EQ(texel(c, 0, 0, 0), (std::array<int, 4>{0, 3, 6, 255}));
    EXPECT_EQ(texel(c, 2, 1, 1), (std::array<int, 4>{99, 102, 105, 255}));  // texel 11

    std::string gray;
    for (int i = 0; i < 12; ++i) gray.push_back(char(20 * i));
    for (const std::string& path :
         {write("gray4.nrrd", nrrd_header("uchar", "1 3 2 2") + "\n" + gray),
          write("gray3.nrrd", nrrd_header("uchar", "3 2 2", 3) + "\n" + gray)}) {
        SCOPED_TRACE(path);
        const AppearanceTexture g = read_appearance_nrrd(path);
        ASSERT_EQ(g.dims, kSmall);
        EXPECT_EQ(texel(g, 1, 0, 0), (std::array<int, 4>{20, 20, 20, 255}));
        EXPECT_EQ(texel(g, 2, 1, 1), (std::array<int, 4>{220, 220, 220, 255}));
    }
}

TEST_F(AppearanceNrrd, FloatAndDoubleInUnitRangeAreScaledAndRounded) {
    // v * 255 rounded to the nearest byte: 0.5 -> 127.5 -> 128, 0.2 -> 51, 0.001 -> 0.255 -> 0.
    const std::vector<double> v = {0, 1, 0.5, 0.2, 0.001, 0.999, 1.0 / 255, 0.998};
    const std::array<int, 8> expected = {0, 255, 128, 51, 0, 255, 1, 254};
    const std::vector<float> f(v.begin(), v.end());
    const std::string sizes = "4 2 1 1";
    for (const std::string& path :
         {write("f.nrrd", nrrd_header("float", sizes) + "\n" + little_endian(f)),
          write("d.nrrd", nrrd_header("double", sizes) + "\n" + little_endian(v)),
          write("dbe.nrrd", nrrd_header("double", sizes, 4, "endian: big\nencoding: raw\n") + "\n" +
                                big_endian(v)),
          write("a.nrrd", nrrd_header("float", sizes, 4, "encoding: ascii\n") +
                              "\n0 1 0.5 0.2\n0.001 0.999 0.00392156862745098 0.998\n")}) {
        SCOPED_TRACE(path);
        const AppearanceTexture t = read_appearance_nrrd(path);
        ASSERT_EQ(t.dims, (Dims{2, 1, 1}));
        for (int i = 0; i < 8; ++i) EXPECT_EQ(t.rgba[i], expected[i]) << "byte " << i;
    }
}

TEST_F(AppearanceNrrd, BadSamplesNameTheTexel) {
    const std::vector<float> f = {0, 0, 0, 1, 0.5f, 1.5f, 0, 1};
    expect_error(write("over.nrrd", nrrd_header("float", "4 2 1 1") + "\n" + little_endian(f)),
                 ErrorKind::Format, "texel (1, 0, 0) channel 1 is 1.5");
    const std::vector<float> nan = {0, 0, std::nanf(""), 1};
    expect_error(write("nan.nrrd", nrrd_header("float", "4 1 1 1") + "\n" + little_endian(nan)),
                 ErrorKind::Format, "texel (0, 0, 0) channel 2");
    expect_error(
        write("big.nrrd", nrrd_header("uchar", "1 2 1 1", 4, "encoding: ascii\n") + "\n12 300\n"),
        ErrorKind::Format, "texel (1, 0, 0) channel 0 is 300");
    // Short data names the byte where it ends.
    const std::string header = nrrd_header("uchar", "4 3 2 2") + "\n";
    const Error e = expect_error(write("short.nrrd", header + small_rgba().substr(0, 40)),
                                 ErrorKind::Format, "");
    EXPECT_NE(e.context().find(":byte"), std::string::npos) << e.what();
}

TEST_F(AppearanceNrrd, BadHeadersNameTheLine) {
    struct Case {
        std::string header, needle;
        ErrorKind kind;
        int line;
    };
    // The header's lines: 1 magic, 2 comment, 3 type, 4 dimension, 5 sizes.
    const Case cases[] = {
        {nrrd_header("uchar", "2 3 2 2"), "4 (RGBA), 3 (RGB) or 1 (gray)", ErrorKind::Unsupported,
         5},
        {nrrd_header("uchar", "3 2", 2), "dimension 2", ErrorKind::Unsupported, 4},
        {nrrd_header("uchar", "4 3 2 2 1", 5), "dimension 5", ErrorKind::Unsupported, 4},
        {nrrd_header("short", "4 3 2 2"), "type int16", ErrorKind::Unsupported, 3},
        {nrrd_header("uchar", "4 3 2"), "4 values", ErrorKind::Format, 5},
        {nrrd_header("uchar", "4 3 2 2", 4, "encoding: bzip2\n"), "bzip2", ErrorKind::Unsupported,
         6},
        {"NRRD0004\ntype: uchar\nsizes: 4 3 2 2\n", "'dimension'", ErrorKind::Format, 0},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.header);
        const Error e =
            expect_error(write("bad.nrrd", c.header + "\n" + small_rgba()), c.kind, c.needle);
        if (c.line > 0) {
            EXPECT_NE(e.context().find(":line " + std::to_string(c.line)), std::string::npos)
                << e.context();
        }
    }
    expect_error(write("vtk.nrrd", "# vtk DataFile Version 3.0\n"), ErrorKind::Format, "magic");
}

TEST_F(AppearanceNrrd, SizesAreRefusedBeforeAnythingIsRead) {
    // No data follows these headers: a reader that tried to allocate or read would fail
    // differently (or run out of memory) instead of naming the limit.
    for (const char* sizes : {"4 4096 4 4", "4 1024 1024 1024", "4 99999999999 2 2"}) {
        SCOPED_TRACE(sizes);
        const std::string path = write("huge.nrrd", nrrd_header("uchar", sizes) + "\n");
        expect_error(path, ErrorKind::LimitExceeded, ":line 5");
        EXPECT_THROW(read_appearance_nrrd_dims(path), Error);
    }
    // 2048 per axis is allowed (the header alone is checked here), 2049 is not.
    EXPECT_EQ(read_appearance_nrrd_dims(write("ok.nrrd", nrrd_header("uchar", "4 2048 2 2"))),
              (Dims{2048, 2, 2}));
    expect_error(write("wide.nrrd", nrrd_header("uchar", "4 2049 2 2") + "\n"),
                 ErrorKind::LimitExceeded, "at most 2048 per axis");
}

TEST(Appearance, NrrdIsChosenByExtension) {
    EXPECT_TRUE(is_nrrd_appearance("a/b.nrrd"));
    EXPECT_TRUE(is_nrrd_appearance("B.NHDR"));
    EXPECT_FALSE(is_nrrd_appearance("t.raw"));
    EXPECT_FALSE(is_nrrd_appearance("nrrd"));
    EXPECT_FALSE(is_nrrd_appearance("t.nrrd.raw"));
}

}  // namespace
}  // namespace tracevol
