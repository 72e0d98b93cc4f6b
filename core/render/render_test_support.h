// Test support for the render tests: the smoke scene (one fullscreen triangle whose colour is
// vec4(uv, 0.25, 1)) with its closed-form pixel values, a scoped environment variable and an
// Error matcher. Header-only, for `*_test.cpp`. Depends on gl_context.h, framebuffer.h,
// shader_program.h and core/util/error.h.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <optional>
#include <string>

#include "core/render/framebuffer.h"
#include "core/render/gl_context.h"
#include "core/render/shader_program.h"
#include "core/util/error.h"

namespace tracevol::test_support {

inline constexpr const char* kUvVertex = R"(#version 450 core
out vec2 uv;
void main() {
    const vec2 corners[3] = vec2[3](vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
    uv = corners[gl_VertexID] * 0.5 + 0.5;
    gl_Position = vec4(corners[gl_VertexID], 0.0, 1.0);
}
)";

inline constexpr const char* kUvFragment = R"(#version 450 core
in vec2 uv;
layout(location = 0) out vec4 color;
layout(location = 1) out float first_hit;
void main() {
    color = vec4(uv, 0.25, 1.0);
    first_hit = uv.x + 2.0 * uv.y;
}
)";

// The interpolated uv at the centre of pixel (column x, row y counted from the top): the
// triangle maps NDC [-1, 1] linearly onto uv [0, 1], and GL's rows run bottom-up.
inline float uv_u(int x, int width) { return (float(x) + 0.5f) / float(width); }
inline float uv_v(int y, int height) { return (float(height - y) - 0.5f) / float(height); }

// Draws the smoke scene into `fb` with the context current; depth test on (depth 0.5 < 1).
inline void draw_uv_scene(const GlContext& context, const Framebuffer& fb) {
    const GlFunctions& gl = context.gl();
    ShaderProgram program(gl, "uv smoke", kUvVertex, kUvFragment);
    GLuint vao = 0;
    gl.glGenVertexArrays(1, &vao);  // core profile draws need a VAO, even an empty one
    fb.clear({0, 0, 0, 0});
    gl.glEnable(GL_DEPTH_TEST);
    gl.glDepthFunc(GL_LESS);
    program.use();
    gl.glBindVertexArray(vao);
    gl.glDrawArrays(GL_TRIANGLES, 0, 3);
    gl.glBindVertexArray(0);
    gl.glUseProgram(0);
    gl.glDisable(GL_DEPTH_TEST);
    gl.glDeleteVertexArrays(1, &vao);
    check_gl_error(gl, "draw_uv_scene");
}

// Renders the smoke scene at WxH RGBA8 and returns the top-row-first pixels.
inline std::vector<std::uint8_t> render_uv_rgba8(const GlContext& context, int width, int height) {
    Framebuffer fb(context.gl(), {width, height, ColorFormat::Rgba8});
    draw_uv_scene(context, fb);
    return fb.read_rgba8();
}

// Expects `f` to throw a tracevol::Error of `kind`; returns what() for further checks.
template <typename F>
std::string error_of(F&& f, ErrorKind kind) {
    try {
        f();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), kind) << e.what();
        return e.what();
    }
    ADD_FAILURE() << "no tracevol::Error thrown";
    return "";
}

// Sets (or unsets, with nullopt) an environment variable for one scope.
class ScopedEnv {
public:
    ScopedEnv(const char* name, std::optional<std::string> value) : name_(name) {
        if (const char* old = std::getenv(name)) old_ = old;
        if (value) {
            setenv(name, value->c_str(), 1);
        } else {
            unsetenv(name);
        }
    }
    ~ScopedEnv() {
        if (old_) {
            setenv(name_, old_->c_str(), 1);
        } else {
            unsetenv(name_);
        }
    }
    ScopedEnv(const ScopedEnv&) = delete;
    ScopedEnv& operator=(const ScopedEnv&) = delete;

private:
    const char* name_;
    std::optional<std::string> old_;
};

}  // namespace tracevol::test_support
