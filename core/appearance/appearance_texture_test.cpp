#include "core/appearance/appearance_texture.h"

#include <gtest/gtest.h>

#include <fstream>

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
        EXPECT_EQ(t.dims, (Dims{32, 32, 64}));
        EXPECT_EQ(t.rgba.size(), 32u * 32 * 64 * 4);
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
    EXPECT_EQ(texel(a, 5, 9, 40), texel(a, 26, 9, 40));
    bool asymmetric = false;
    for (int k = 0; k < 16 && !asymmetric; ++k)
        asymmetric = texel(a, 2, 16, k) != texel(a, 2, 16, 15 - k);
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

}  // namespace
}  // namespace tracevol
