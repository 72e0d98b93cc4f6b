// Tests of Framebuffer and ShaderProgram on each backend: float colour formats hold the smoke
// scene's interpolated uv to their precision, the first-hit and depth attachments read back
// their closed-form values, sizes are checked, and shader and GL errors carry their logs.
#include "core/render/framebuffer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/render/gl_context.h"
#include "core/render/render_test_support.h"
#include "core/render/shader_program.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

using test_support::draw_uv_scene;
using test_support::error_of;
using test_support::uv_u;
using test_support::uv_v;

constexpr int kWidth = 64;
constexpr int kHeight = 48;

class FramebufferTest : public ::testing::TestWithParam<std::string> {
protected:
    void SetUp() override {
        GlContextOptions options;
        options.backend = GetParam();
        context_ = create_gl_context(options);
    }
    const GlFunctions& gl() const { return context_->gl(); }
    std::unique_ptr<GlContext> context_;
};

// Every pixel against uv at its centre. Tolerances: the varyings are interpolated in float32
// (relative error ~1e-7 on values <= 1, so 1e-5 is loose); half floats keep 11 significant
// bits, so values <= 1 are within 2^-11 ~ 4.9e-4 of the truth.
void expect_uv_float_image(const std::vector<float>& rgba, float tolerance, int width = kWidth,
                           int height = kHeight) {
    ASSERT_EQ(rgba.size(), std::size_t(width) * height * 4);
    for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
            const float* p = &rgba[(std::size_t(y) * width + std::size_t(x)) * 4];
            ASSERT_NEAR(p[0], uv_u(x, width), tolerance) << x << "," << y;
            ASSERT_NEAR(p[1], uv_v(y, height), tolerance) << x << "," << y;
            ASSERT_EQ(p[2], 0.25f) << x << "," << y;  // exact in half and single precision
            ASSERT_EQ(p[3], 1.0f) << x << "," << y;
        }
    }
}

TEST_P(FramebufferTest, Rgba32fHoldsInterpolatedUv) {
    Framebuffer fb(gl(), {kWidth, kHeight, ColorFormat::Rgba32f});
    draw_uv_scene(*context_, fb);
    expect_uv_float_image(fb.read_rgba_f32(), 1e-5f);
}

// The rows are flipped in place on read-back: an odd height keeps its middle row where it is.
TEST_P(FramebufferTest, AnOddHeightReadsBackTopRowFirst) {
    Framebuffer fb(gl(), {kWidth, kHeight - 1, ColorFormat::Rgba32f});
    draw_uv_scene(*context_, fb);
    expect_uv_float_image(fb.read_rgba_f32(), 1e-5f, kWidth, kHeight - 1);
}

TEST_P(FramebufferTest, Rgba16fHoldsInterpolatedUvToHalfPrecision) {
    Framebuffer fb(gl(), {kWidth, kHeight, ColorFormat::Rgba16f});
    draw_uv_scene(*context_, fb);
    expect_uv_float_image(fb.read_rgba_f32(), 5e-4f);
}

TEST_P(FramebufferTest, FirstHitAndDepthAttachments) {
    FramebufferOptions options{kWidth, kHeight, ColorFormat::Rgba8};
    options.depth = true;
    options.first_hit = true;
    Framebuffer fb(gl(), options);
    EXPECT_NE(fb.first_hit_texture(), 0u);
    EXPECT_NE(fb.depth_texture(), 0u);
    draw_uv_scene(*context_, fb);

    const auto hit = fb.read_first_hit();
    const auto depth = fb.read_depth();
    ASSERT_EQ(hit.size(), std::size_t(kWidth) * kHeight);
    ASSERT_EQ(depth.size(), hit.size());
    for (int y = 0; y < kHeight; ++y) {
        for (int x = 0; x < kWidth; ++x) {
            const std::size_t i = std::size_t(y) * kWidth + std::size_t(x);
            // first_hit = u + 2 v, float32 as above (values <= 3, so 3e-5).
            ASSERT_NEAR(hit[i], uv_u(x, kWidth) + 2 * uv_v(y, kHeight), 3e-5f) << x << "," << y;
            // NDC z = 0 maps to window depth 0.5 exactly (default glDepthRange 0..1).
            ASSERT_EQ(depth[i], 0.5f) << x << "," << y;
        }
    }
    // Colour still reads from attachment 0 after reading attachment 1.
    const auto rgba = fb.read_rgba8();
    EXPECT_EQ(rgba[3], 255);
    EXPECT_EQ(rgba[2], 64);
}

TEST_P(FramebufferTest, ClearSetsEveryAttachment) {
    FramebufferOptions options{8, 4, ColorFormat::Rgba32f};
    options.depth = true;
    options.first_hit = true;
    Framebuffer fb(gl(), options);
    fb.clear({0.125f, 0.25f, 0.5f, 0.75f});
    const auto rgba = fb.read_rgba_f32();
    ASSERT_EQ(rgba.size(), 8u * 4u * 4u);
    for (std::size_t i = 0; i < rgba.size(); i += 4) {
        ASSERT_EQ(rgba[i + 0], 0.125f);
        ASSERT_EQ(rgba[i + 1], 0.25f);
        ASSERT_EQ(rgba[i + 2], 0.5f);
        ASSERT_EQ(rgba[i + 3], 0.75f);
    }
    for (float h : fb.read_first_hit()) ASSERT_TRUE(std::isinf(h) && h > 0) << h;
    for (float d : fb.read_depth()) ASSERT_EQ(d, 1.0f);
}

TEST_P(FramebufferTest, MovedFramebufferKeepsItsAttachments) {
    Framebuffer a(gl(), {kWidth, kHeight});
    const GLuint id = a.id();
    Framebuffer b = std::move(a);
    EXPECT_EQ(a.id(), 0u);
    EXPECT_EQ(b.id(), id);
    draw_uv_scene(*context_, b);
    EXPECT_EQ(b.read_rgba8()[3], 255);
}

TEST_P(FramebufferTest, SizesAreChecked) {
    error_of([&] { Framebuffer(gl(), {0, 10}); }, ErrorKind::InvalidArgument);
    error_of([&] { Framebuffer(gl(), {10, -1}); }, ErrorKind::InvalidArgument);
    const std::string what = error_of(
        [&] {
            Framebuffer(gl(), {1 << 20, 4});
        },
        ErrorKind::LimitExceeded);
    EXPECT_NE(what.find("GL_MAX_TEXTURE_SIZE"), std::string::npos) << what;
    const std::string missing = error_of(
        [&] {
            Framebuffer(gl(), {4, 4}).read_first_hit();
        },
        ErrorKind::InvalidArgument);
    EXPECT_NE(missing.find("first-hit"), std::string::npos) << missing;
}

TEST_P(FramebufferTest, ShaderCompileErrorCarriesTheLog) {
    const char* broken = "#version 450 core\nout vec4 color;\nvoid main() { color = vec4(1.0) }\n";
    const std::string what =
        error_of([&] { ShaderProgram(gl(), "broken", test_support::kUvVertex, broken); },
                 ErrorKind::Internal);
    EXPECT_NE(what.find("shader program broken, fragment shader"), std::string::npos) << what;
    EXPECT_NE(what.find("compile failed"), std::string::npos) << what;
    EXPECT_NE(what.find("error"), std::string::npos) << what;  // the driver's own log
}

TEST_P(FramebufferTest, ShaderLinkErrorCarriesTheLog) {
    // The fragment stage reads a varying no vertex stage writes.
    const char* fragment =
        "#version 450 core\nin vec3 never_written;\nout vec4 color;\n"
        "void main() { color = vec4(never_written, 1.0); }\n";
    const std::string what =
        error_of([&] { ShaderProgram(gl(), "unlinked", test_support::kUvVertex, fragment); },
                 ErrorKind::Internal);
    EXPECT_NE(what.find("link failed"), std::string::npos) << what;
    EXPECT_NE(what.find("never_written"), std::string::npos) << what;
}

TEST_P(FramebufferTest, GlErrorsAreNamed) {
    gl().glEnable(0xFFFF);
    const std::string what =
        error_of([&] { check_gl_error(gl(), "provoked"); }, ErrorKind::Internal);
    EXPECT_EQ(what, "provoked: OpenGL: GL_INVALID_ENUM");
    check_gl_error(gl(), "after");  // drained
}

INSTANTIATE_TEST_SUITE_P(Backends, FramebufferTest, ::testing::Values("egl", "osmesa"),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace tracevol
