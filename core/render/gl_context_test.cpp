// Tests of the headless GL backends on this host's GL stack (Mesa llvmpipe on a CPU-only host):
// each backend gives a 4.5 core context that renders the smoke triangle with its closed-form
// colours; two contexts in one process, and one per thread, render independently; a missing
// library, an unknown backend and "auto" with nothing usable give Errors that say what to do.
#include "core/render/gl_context.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <thread>

#include "core/render/dynamic_library.h"
#include "core/render/render_test_support.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

using test_support::error_of;
using test_support::render_uv_rgba8;
using test_support::ScopedEnv;
using test_support::uv_u;
using test_support::uv_v;

constexpr int kWidth = 64;
constexpr int kHeight = 48;
constexpr const char* kMissingEgl = "/nonexistent/tracevol-test/libEGL_missing.so.1";
constexpr const char* kMissingOsmesa = "/nonexistent/tracevol-test/libOSMesa_missing.so.8";

// The variables a user's shell may set would change what these tests choose.
class GlTest : public ::testing::Test {
protected:
    ScopedEnv backend_{"TRACEVOL_GL_BACKEND", std::nullopt};
    ScopedEnv egl_{"TRACEVOL_EGL_LIBRARY", std::nullopt};
    ScopedEnv osmesa_{"TRACEVOL_OSMESA_LIBRARY", std::nullopt};
    // And which EGL device (egl_device_choice.h): a test run inside a Slurm job has them.
    ScopedEnv device_{"TRACEVOL_EGL_DEVICE", std::nullopt};
    ScopedEnv cuda_{"CUDA_VISIBLE_DEVICES", std::nullopt};
    ScopedEnv step_gpus_{"SLURM_STEP_GPUS", std::nullopt};
    ScopedEnv job_gpus_{"SLURM_JOB_GPUS", std::nullopt};

    static std::unique_ptr<GlContext> egl_context() {
        GlContextOptions options;
        options.backend = "egl";
        return create_gl_context(options);
    }
};

class BackendTest : public GlTest, public ::testing::WithParamInterface<std::string> {
protected:
    std::unique_ptr<GlContext> create() const {
        GlContextOptions options;
        options.backend = GetParam();
        return create_gl_context(options);
    }
};

// Exact pixel values of the smoke scene in RGBA8: channel = round(255 * value). The GL spec
// lets float -> unorm8 conversion land on either neighbour of a .5 tie, hence +-1.
void expect_uv_pixel(const std::vector<std::uint8_t>& rgba, int x, int y) {
    const std::size_t i = (std::size_t(y) * kWidth + std::size_t(x)) * 4;
    const auto expect = [](float f) { return int(std::lround(f * 255.0f)); };
    EXPECT_NEAR(rgba[i + 0], expect(uv_u(x, kWidth)), 1) << "red at " << x << "," << y;
    EXPECT_NEAR(rgba[i + 1], expect(uv_v(y, kHeight)), 1) << "green at " << x << "," << y;
    EXPECT_NEAR(rgba[i + 2], 64, 1) << "blue at " << x << "," << y;  // 0.25 * 255 = 63.75
    EXPECT_EQ(rgba[i + 3], 255) << "alpha at " << x << "," << y;
}

void expect_uv_image(const std::vector<std::uint8_t>& rgba) {
    ASSERT_EQ(rgba.size(), std::size_t(kWidth) * kHeight * 4);
    // The corners pin both axes and the row order: top-left is (u, v) ~ (0, 1).
    for (int x : {0, kWidth - 1}) {
        for (int y : {0, kHeight - 1}) expect_uv_pixel(rgba, x, y);
    }
    expect_uv_pixel(rgba, kWidth / 2, kHeight / 3);
    EXPECT_LE(rgba[0], 2);
    EXPECT_GE(rgba[1], 250);
}

TEST_P(BackendTest, CreatesOpenGl45CoreContext) {
    auto context = create();
    const GlInfo& info = context->info();
    EXPECT_EQ(context->backend(), GetParam());
    EXPECT_EQ(info.backend, GetParam());
    EXPECT_FALSE(info.renderer.empty());
    EXPECT_FALSE(info.vendor.empty());
    EXPECT_FALSE(info.version.empty());
    EXPECT_FALSE(info.platform.empty());
    EXPECT_FALSE(info.device.empty());
    EXPECT_GE(info.major * 10 + info.minor, 45) << info.version;
    std::cout << "[ info     ] " << info.backend << ": GL_RENDERER=\"" << info.renderer
              << "\" GL_VENDOR=\"" << info.vendor << "\" GL_VERSION=\"" << info.version
              << "\" GLSL=\"" << info.glsl_version << "\" via " << info.platform << "\n";
}

TEST_P(BackendTest, RendersTheSmokeTriangle) {
    auto context = create();
    expect_uv_image(render_uv_rgba8(*context, kWidth, kHeight));
}

// llvmpipe rasterises in a fixed order with fixed-point setup: the same inputs give the same
// bytes, run to run and context to context, so golden images can be compared exactly here.
TEST_P(BackendTest, RenderingIsDeterministic) {
    auto a = create();
    const auto first = render_uv_rgba8(*a, kWidth, kHeight);
    const auto again = render_uv_rgba8(*a, kWidth, kHeight);
    a.reset();
    auto b = create();
    const auto other = render_uv_rgba8(*b, kWidth, kHeight);
    EXPECT_EQ(first, again);
    EXPECT_EQ(first, other);
}

TEST_P(BackendTest, TwoContextsInOneThreadKeepTheirOwnObjects) {
    auto a = create();
    Framebuffer fb_a(a->gl(), {kWidth, kHeight});
    test_support::draw_uv_scene(*a, fb_a);

    auto b = create();  // now current instead of a
    {
        Framebuffer fb_b(b->gl(), {kWidth / 2, kHeight / 2});
        fb_b.clear({1, 0, 0, 1});
        const auto red = fb_b.read_rgba8();
        ASSERT_EQ(red.size(), std::size_t(kWidth / 2) * (kHeight / 2) * 4);
        EXPECT_EQ(red[0], 255);
        EXPECT_EQ(red[1], 0);
        expect_uv_image(render_uv_rgba8(*b, kWidth, kHeight));
    }

    a->make_current();  // a's framebuffer is untouched by b's work
    expect_uv_image(fb_a.read_rgba8());
    expect_uv_image(render_uv_rgba8(*a, kWidth, kHeight));
    b->make_current();
    expect_uv_image(render_uv_rgba8(*b, kWidth, kHeight));
    a->make_current();  // fb_a dies before a, with a current
}

// The worker-pool model: each thread creates, uses and destroys its own context.
TEST_P(BackendTest, OneContextPerThread) {
    constexpr int kThreads = 3;
    std::vector<std::vector<std::uint8_t>> images(kThreads);
    std::vector<std::string> errors(kThreads);
    std::vector<std::thread> threads;
    for (int t = 0; t < kThreads; ++t) {
        threads.emplace_back([&, t] {
            try {
                auto context = create();
                for (int i = 0; i < 3; ++i) images[t] = render_uv_rgba8(*context, kWidth, kHeight);
            } catch (const std::exception& e) {
                errors[t] = e.what();
            }
        });
    }
    for (auto& th : threads) th.join();
    for (int t = 0; t < kThreads; ++t) {
        EXPECT_EQ(errors[t], "") << "thread " << t;
        expect_uv_image(images[t]);
    }
}

// A context handed from one thread to another: release here, make current there.
TEST_P(BackendTest, ContextMovesBetweenThreads) {
    auto context = create();
    context->release_current();
    std::vector<std::uint8_t> image;
    std::string error;
    std::thread worker([&] {
        try {
            context->make_current();
            image = render_uv_rgba8(*context, kWidth, kHeight);
            context->release_current();
        } catch (const std::exception& e) {
            error = e.what();
        }
    });
    worker.join();
    EXPECT_EQ(error, "");
    expect_uv_image(image);
    context->make_current();
    expect_uv_image(render_uv_rgba8(*context, kWidth, kHeight));
}

INSTANTIATE_TEST_SUITE_P(Backends, BackendTest, ::testing::Values("egl", "osmesa"),
                         [](const auto& info) { return info.param; });

// Both EGL routes work on Mesa; a host without Mesa's EGL has only the device platform.
TEST_F(GlTest, EglDevicePlatformAndSurfacelessPlatformBothRender) {
    for (EglPlatform platform : {EglPlatform::Device, EglPlatform::Surfaceless}) {
        GlContextOptions options;
        options.backend = "egl";
        options.egl_platform = platform;
        auto context = create_gl_context(options);
        const std::string& used = context->info().platform;
        EXPECT_NE(used.find(platform == EglPlatform::Device ? "EGL device platform"
                                                            : "surfaceless platform"),
                  std::string::npos)
            << used;
        std::cout << "[ info     ] egl via " << used << "\n";
        expect_uv_image(render_uv_rgba8(*context, kWidth, kHeight));
    }
}

// TRACEVOL_EGL_DEVICE picks a device of EGL's list by index (here Mesa's software device, the
// only one of a GPU-less host): a working context, and the report's device says so.
TEST_F(GlTest, TracevolEglDeviceGivesAContextOnTheDeviceItNames) {
    ScopedEnv device{"TRACEVOL_EGL_DEVICE", "0"};
    auto context = egl_context();
    const std::string& device_used = context->info().device;
    EXPECT_EQ(device_used.rfind("EGL device 0 (", 0), 0u) << device_used;
    EXPECT_NE(device_used.find("chosen by TRACEVOL_EGL_DEVICE=0"), std::string::npos)
        << device_used;
    EXPECT_NE(context->info().platform.find("device index 0 of "), std::string::npos)
        << context->info().platform;
    std::cout << "[ info     ] TRACEVOL_EGL_DEVICE=0: " << device_used << "\n";
    expect_uv_image(render_uv_rgba8(*context, kWidth, kHeight));
}

// One it does not name is an error that lists the devices, with "auto" too: OSMesa drawing
// instead would hide the mistake.
TEST_F(GlTest, ATracevolEglDeviceThatNamesNoDeviceIsAClearError) {
    ScopedEnv device{"TRACEVOL_EGL_DEVICE", "7"};
    for (const std::string backend : {"egl", "auto"}) {
        GlContextOptions options;
        options.backend = backend;
        const std::string what =
            error_of([&] { create_gl_context(options); }, ErrorKind::InvalidArgument);
        EXPECT_EQ(what.rfind("TRACEVOL_EGL_DEVICE: '7' is not an EGL device index; this host's "
                             "EGL devices: 0: ",
                             0),
                  0u)
            << what;
    }
    ScopedEnv malformed{"TRACEVOL_EGL_DEVICE", "gpu1"};
    GlContextOptions options;
    options.egl_library = kMissingEgl;  // said before libEGL is even looked for
    const std::string what =
        error_of([&] { create_gl_context(options); }, ErrorKind::InvalidArgument);
    EXPECT_EQ(what.rfind("TRACEVOL_EGL_DEVICE: 'gpu1' names no EGL device", 0), 0u) << what;
}

// A GPU given by Slurm that EGL cannot map (Mesa has no EGL_NV_device_cuda): the default
// device draws, and the report's device says why.
TEST_F(GlTest, ACudaDeviceEglCannotMapFallsBackToTheDefaultSayingWhy) {
    ScopedEnv cuda{"CUDA_VISIBLE_DEVICES", "0"};
    auto context = egl_context();
    const std::string& device_used = context->info().device;
    if (device_used.find("chosen by") != std::string::npos)
        GTEST_SKIP() << "this host's EGL maps CUDA devices: " << device_used;
    EXPECT_NE(device_used.find("default order; CUDA_VISIBLE_DEVICES=0: no EGL device has a "
                               "CUDA number"),
              std::string::npos)
        << device_used;
    expect_uv_image(render_uv_rgba8(*context, kWidth, kHeight));
}

// Mesa's EGL unloads its driver when the last context's display is terminated, and the
// driver's leftovers then belong to no module (dynamic_library.h); everything the context
// loaded must still be there after it is gone, and a second context must work as the first.
TEST_F(GlTest, EglDriverStaysLoadedAfterTheLastContext) {
    GlContextOptions options;
    options.backend = "egl";
    std::vector<std::string> with_context;
    {
        auto context = create_gl_context(options);
        with_context = render_detail::loaded_objects();
    }
    const std::vector<std::string> after = render_detail::loaded_objects();
    for (const std::string& path : with_context) {
        EXPECT_TRUE(std::binary_search(after.begin(), after.end(), path)) << path << " unloaded";
    }
    auto again = create_gl_context(options);
    expect_uv_image(render_uv_rgba8(*again, kWidth, kHeight));
}

TEST_F(GlTest, EglDebugContextDeliversDebugMessages) {
    GlContextOptions options;
    options.backend = "egl";
    options.debug = true;
    auto context = create_gl_context(options);
    const GlFunctions& gl = context->gl();
    GLint flags = 0;
    gl.glGetIntegerv(GL_CONTEXT_FLAGS, &flags);
    EXPECT_NE(flags & GL_CONTEXT_FLAG_DEBUG_BIT, 0);
    ASSERT_NE(gl.glDebugMessageCallback, nullptr);
    ASSERT_NE(gl.glDebugMessageInsert, nullptr);
    std::vector<std::string> messages;
    gl.glDebugMessageCallback(
        [](GLenum, GLenum, GLuint, GLenum, GLsizei length, const GLchar* text, const void* user) {
            static_cast<std::vector<std::string>*>(const_cast<void*>(user))
                ->emplace_back(text, std::size_t(length));
        },
        &messages);
    gl.glEnable(GL_DEBUG_OUTPUT_SYNCHRONOUS);
    gl.glDebugMessageInsert(GL_DEBUG_SOURCE_APPLICATION, GL_DEBUG_TYPE_MARKER, 1,
                            GL_DEBUG_SEVERITY_NOTIFICATION, -1, "tracevol marker");
    gl.glDebugMessageCallback(nullptr, nullptr);
    EXPECT_EQ(messages, std::vector<std::string>{"tracevol marker"});
}

TEST_F(GlTest, BackendNamesInAutoOrder) {
    EXPECT_EQ(gl_backend_names(), (std::vector<std::string>{"egl", "osmesa"}));
}

TEST_F(GlTest, AutoGivesAContext) {
    auto context = create_gl_context();
    EXPECT_TRUE(context->backend() == "egl" || context->backend() == "osmesa");
    expect_uv_image(render_uv_rgba8(*context, kWidth, kHeight));
}

TEST_F(GlTest, MissingEglLibraryNamesItAndWhatToInstall) {
    GlContextOptions options;
    options.backend = "egl";
    options.egl_library = kMissingEgl;
    const std::string what = error_of([&] { create_gl_context(options); }, ErrorKind::Unsupported);
    EXPECT_NE(what.find(kMissingEgl), std::string::npos) << what;
    EXPECT_NE(what.find("libegl1"), std::string::npos) << what;
    EXPECT_NE(what.find("libegl-mesa0"), std::string::npos) << what;
}

TEST_F(GlTest, MissingOsmesaLibraryNamesItAndWhatToInstall) {
    GlContextOptions options;
    options.backend = "osmesa";
    options.osmesa_library = kMissingOsmesa;
    const std::string what = error_of([&] { create_gl_context(options); }, ErrorKind::Unsupported);
    EXPECT_NE(what.find(kMissingOsmesa), std::string::npos) << what;
    EXPECT_NE(what.find("libosmesa6"), std::string::npos) << what;
}

TEST_F(GlTest, AutoWithNoGlListsEveryAttempt) {
    GlContextOptions options;
    options.backend = "auto";
    options.egl_library = kMissingEgl;
    options.osmesa_library = kMissingOsmesa;
    const std::string what = error_of([&] { create_gl_context(options); }, ErrorKind::Unsupported);
    EXPECT_NE(what.find(std::string("egl: ") + kMissingEgl), std::string::npos) << what;
    EXPECT_NE(what.find(std::string("osmesa: ") + kMissingOsmesa), std::string::npos) << what;
    EXPECT_NE(what.find("install libegl1 and libegl-mesa0"), std::string::npos) << what;
    EXPECT_NE(what.find("libosmesa6"), std::string::npos) << what;
}

TEST_F(GlTest, AutoFallsBackToOsmesaWithoutEgl) {
    GlContextOptions options;
    options.egl_library = kMissingEgl;
    auto context = create_gl_context(options);
    EXPECT_EQ(context->backend(), "osmesa");
}

// A library that loads but is not EGL (zlib is there wherever tracevol builds).
TEST_F(GlTest, NonEglLibraryIsRefused) {
    GlContextOptions options;
    options.backend = "egl";
    options.egl_library = "libz.so.1";
    const std::string what = error_of([&] { create_gl_context(options); }, ErrorKind::Unsupported);
    EXPECT_NE(what.find("not a usable EGL library"), std::string::npos) << what;
}

TEST_F(GlTest, UnknownBackendIsInvalidArgument) {
    GlContextOptions options;
    options.backend = "vulkan";
    const std::string what =
        error_of([&] { create_gl_context(options); }, ErrorKind::InvalidArgument);
    EXPECT_NE(what.find("'vulkan'"), std::string::npos) << what;
    EXPECT_NE(what.find("egl, osmesa"), std::string::npos) << what;
}

TEST_F(GlTest, EnvironmentChoosesBackendUnlessOptionsDo) {
    ScopedEnv env("TRACEVOL_GL_BACKEND", "osmesa");
    EXPECT_EQ(create_gl_context()->backend(), "osmesa");
    GlContextOptions options;
    options.backend = "egl";
    EXPECT_EQ(create_gl_context(options)->backend(), "egl");
}

TEST_F(GlTest, UnknownBackendInEnvironmentNamesTheVariable) {
    ScopedEnv env("TRACEVOL_GL_BACKEND", "glx");
    const std::string what = error_of([] { create_gl_context(); }, ErrorKind::InvalidArgument);
    EXPECT_EQ(what.rfind("TRACEVOL_GL_BACKEND: ", 0), 0u) << what;
}

TEST_F(GlTest, EnvironmentOverridesLibraryNames) {
    ScopedEnv egl("TRACEVOL_EGL_LIBRARY", kMissingEgl);
    ScopedEnv osmesa("TRACEVOL_OSMESA_LIBRARY", kMissingOsmesa);
    const std::string what = error_of([] { create_gl_context(); }, ErrorKind::Unsupported);
    EXPECT_NE(what.find(kMissingEgl), std::string::npos) << what;
    EXPECT_NE(what.find(kMissingOsmesa), std::string::npos) << what;
}

}  // namespace
}  // namespace tracevol
