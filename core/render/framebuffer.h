// Framebuffer: an offscreen render target (FBO) of WxH with an RGBA8 / RGBA16F / RGBA32F colour
// attachment, optionally a depth texture and an R32F "first-hit depth" attachment, and
// read-back into std::vector in top-row-first order. Needs the context that made it current.
// Depends on gl_functions.h and core/util/error.h.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/render/gl_functions.h"

namespace tracevol {

enum class ColorFormat { Rgba8, Rgba16f, Rgba32f };

struct FramebufferOptions {
    int width = 0;
    int height = 0;
    ColorFormat color = ColorFormat::Rgba8;
    // GL_DEPTH_COMPONENT32F texture, for rasterised proxy geometry (bounding boxes).
    bool depth = false;
    // R32F texture at GL_COLOR_ATTACHMENT1 (fragment output location 1): the ray parameter or
    // eye distance of the first hit, for compositing and picking.
    bool first_hit = false;
};

// All attachments are textures (GL_NEAREST, no mipmaps), so a later pass can sample them.
// Every member function needs the owning context current on the calling thread; so does the
// destructor, which must run before the context is destroyed.
class Framebuffer {
public:
    // Throws Error(InvalidArgument) for a size <= 0, Error(LimitExceeded) above
    // GL_MAX_TEXTURE_SIZE, Error(Unsupported) if the driver calls the FBO incomplete.
    Framebuffer(const GlFunctions& gl, const FramebufferOptions& options);
    ~Framebuffer();
    Framebuffer(Framebuffer&& other) noexcept;
    Framebuffer& operator=(Framebuffer&& other) noexcept;
    Framebuffer(const Framebuffer&) = delete;
    Framebuffer& operator=(const Framebuffer&) = delete;

    // Binds as draw and read framebuffer, sets its draw buffers and a full-frame viewport.
    void bind() const;
    // bind(), then clears colour to `rgba`, first hit to `first_hit` and depth to 1. Honours
    // glColorMask / glDepthMask like any clear.
    void clear(const std::array<float, 4>& rgba = {0, 0, 0, 0},
               float first_hit = std::numeric_limits<float>::infinity()) const;

    // Pixels, top row first (GL reads bottom-up; rows are flipped here). glReadPixels
    // converts: read_rgba8 clamps and rounds float formats to 0..255, read_rgba_f32 gives
    // RGBA8 as value/255. Each waits for rendering to finish and leaves the FBO bound for reading.
    std::vector<std::uint8_t> read_rgba8() const;  // width * height * 4
    std::vector<float> read_rgba_f32() const;      // width * height * 4
    std::vector<float> read_first_hit() const;     // width * height; needs options.first_hit
    std::vector<float> read_depth() const;         // width * height, window depth in [0, 1]

    int width() const { return options_.width; }
    int height() const { return options_.height; }
    const FramebufferOptions& options() const { return options_; }
    GLuint id() const { return fbo_; }
    GLuint color_texture() const { return color_; }
    GLuint first_hit_texture() const { return first_hit_; }  // 0 without options.first_hit
    GLuint depth_texture() const { return depth_; }          // 0 without options.depth

private:
    void release() noexcept;

    const GlFunctions* gl_ = nullptr;
    FramebufferOptions options_;
    GLuint fbo_ = 0, color_ = 0, first_hit_ = 0, depth_ = 0;
};

}  // namespace tracevol
