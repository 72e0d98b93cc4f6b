#include "core/render/framebuffer.h"

#include <algorithm>
#include <string>
#include <utility>

#include "core/util/error.h"
#include "core/util/large_array.h"

namespace tracevol {

namespace {

GLenum internal_format(ColorFormat f) {
    switch (f) {
        case ColorFormat::Rgba8:
            return GL_RGBA8;
        case ColorFormat::Rgba16f:
            return GL_RGBA16F;
        case ColorFormat::Rgba32f:
            return GL_RGBA32F;
    }
    return GL_RGBA8;
}

const char* format_name(ColorFormat f) {
    switch (f) {
        case ColorFormat::Rgba8:
            return "RGBA8";
        case ColorFormat::Rgba16f:
            return "RGBA16F";
        case ColorFormat::Rgba32f:
            return "RGBA32F";
    }
    return "?";
}

std::string status_name(GLenum status) {
    switch (status) {
        case GL_FRAMEBUFFER_UNDEFINED:
            return "GL_FRAMEBUFFER_UNDEFINED";
        case GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT:
            return "GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT";
        case GL_FRAMEBUFFER_INCOMPLETE_MISSING_ATTACHMENT:
            return "GL_FRAMEBUFFER_INCOMPLETE_MISSING_ATTACHMENT";
        case GL_FRAMEBUFFER_INCOMPLETE_DRAW_BUFFER:
            return "GL_FRAMEBUFFER_INCOMPLETE_DRAW_BUFFER";
        case GL_FRAMEBUFFER_INCOMPLETE_READ_BUFFER:
            return "GL_FRAMEBUFFER_INCOMPLETE_READ_BUFFER";
        case GL_FRAMEBUFFER_UNSUPPORTED:
            return "GL_FRAMEBUFFER_UNSUPPORTED";
        case GL_FRAMEBUFFER_INCOMPLETE_MULTISAMPLE:
            return "GL_FRAMEBUFFER_INCOMPLETE_MULTISAMPLE";
        case GL_FRAMEBUFFER_INCOMPLETE_LAYER_TARGETS:
            return "GL_FRAMEBUFFER_INCOMPLETE_LAYER_TARGETS";
    }
    return "framebuffer status 0x" + std::to_string(status);
}

std::string describe(const FramebufferOptions& o) {
    std::string d = "framebuffer " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                    " " + format_name(o.color);
    if (o.depth) d += " + depth";
    if (o.first_hit) d += " + first hit";
    return d;
}

GLuint make_texture(const GlFunctions& gl, GLenum format, int width, int height) {
    GLuint t = 0;
    gl.glGenTextures(1, &t);
    gl.glBindTexture(GL_TEXTURE_2D, t);
    gl.glTexStorage2D(GL_TEXTURE_2D, 1, format, width, height);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    gl.glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    gl.glBindTexture(GL_TEXTURE_2D, 0);
    return t;
}

// glReadPixels into a top-row-first vector of `channels` values of T per pixel.
template <typename T>
std::vector<T> read_pixels(const GlFunctions& gl, GLuint fbo, GLenum read_buffer, GLenum format,
                           GLenum type, int channels, int width, int height) {
    gl.glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
    if (read_buffer != GL_NONE) gl.glReadBuffer(read_buffer);
    // Pack state a renderer may have changed: a bound pixel-pack buffer would turn the
    // pointer into an offset, and a row length or alignment would pad the rows.
    gl.glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    gl.glPixelStorei(GL_PACK_ALIGNMENT, 1);
    gl.glPixelStorei(GL_PACK_ROW_LENGTH, 0);
    const std::size_t row = std::size_t(width) * std::size_t(channels);
    // One buffer, its rows swapped in place: a 1080p float frame is 33 MB of fresh pages, and
    // a second buffer for the flip cost as many page faults again.
    std::vector<T> out;
    assign_large(out, row * std::size_t(height), T{});
    gl.glReadPixels(0, 0, width, height, format, type, out.data());
    check_gl_error(gl, "framebuffer read-back");
    for (int y = 0; y < height / 2; ++y) {
        const auto top = out.begin() + std::ptrdiff_t(row * std::size_t(y));
        std::swap_ranges(top, top + std::ptrdiff_t(row),
                         out.begin() + std::ptrdiff_t(row * std::size_t(height - 1 - y)));
    }
    return out;
}

}  // namespace

Framebuffer::Framebuffer(const GlFunctions& gl, const FramebufferOptions& options)
    : gl_(&gl), options_(options) {
    const std::string where = describe(options);
    if (options.width <= 0 || options.height <= 0) {
        throw Error(ErrorKind::InvalidArgument, where, "width and height must be positive");
    }
    GLint max_size = 0;
    gl.glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
    if (options.width > max_size || options.height > max_size) {
        throw Error(ErrorKind::LimitExceeded, where,
                    "exceeds this driver's GL_MAX_TEXTURE_SIZE of " + std::to_string(max_size));
    }
    try {
        gl.glGenFramebuffers(1, &fbo_);
        gl.glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
        color_ = make_texture(gl, internal_format(options.color), options.width, options.height);
        gl.glFramebufferTexture(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, color_, 0);
        if (options.first_hit) {
            first_hit_ = make_texture(gl, GL_R32F, options.width, options.height);
            gl.glFramebufferTexture(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, first_hit_, 0);
        }
        if (options.depth) {
            depth_ = make_texture(gl, GL_DEPTH_COMPONENT32F, options.width, options.height);
            gl.glFramebufferTexture(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, depth_, 0);
        }
        bind();
        const GLenum status = gl.glCheckFramebufferStatus(GL_FRAMEBUFFER);
        if (status != GL_FRAMEBUFFER_COMPLETE) {
            throw Error(ErrorKind::Unsupported, where,
                        "the driver calls it incomplete: " + status_name(status));
        }
        check_gl_error(gl, where);
    } catch (...) {
        release();
        throw;
    }
}

Framebuffer::~Framebuffer() { release(); }

Framebuffer::Framebuffer(Framebuffer&& other) noexcept
    : gl_(other.gl_),
      options_(other.options_),
      fbo_(std::exchange(other.fbo_, 0)),
      color_(std::exchange(other.color_, 0)),
      first_hit_(std::exchange(other.first_hit_, 0)),
      depth_(std::exchange(other.depth_, 0)) {}

Framebuffer& Framebuffer::operator=(Framebuffer&& other) noexcept {
    if (this != &other) {
        release();
        gl_ = other.gl_;
        options_ = other.options_;
        fbo_ = std::exchange(other.fbo_, 0);
        color_ = std::exchange(other.color_, 0);
        first_hit_ = std::exchange(other.first_hit_, 0);
        depth_ = std::exchange(other.depth_, 0);
    }
    return *this;
}

void Framebuffer::release() noexcept {
    if (gl_ == nullptr) return;
    if (fbo_ != 0) gl_->glDeleteFramebuffers(1, &fbo_);
    for (GLuint* t : {&color_, &first_hit_, &depth_}) {
        if (*t != 0) gl_->glDeleteTextures(1, t);
        *t = 0;
    }
    fbo_ = 0;
}

void Framebuffer::bind() const {
    gl_->glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
    const GLenum buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
    gl_->glDrawBuffers(options_.first_hit ? 2 : 1, buffers);
    gl_->glReadBuffer(GL_COLOR_ATTACHMENT0);
    gl_->glViewport(0, 0, options_.width, options_.height);
}

void Framebuffer::clear(const std::array<float, 4>& rgba, float first_hit) const {
    bind();
    gl_->glClearBufferfv(GL_COLOR, 0, rgba.data());
    if (options_.first_hit) {
        const float v[4] = {first_hit, 0, 0, 0};
        gl_->glClearBufferfv(GL_COLOR, 1, v);
    }
    if (options_.depth) {
        const float one = 1.0f;
        gl_->glClearBufferfv(GL_DEPTH, 0, &one);
    }
}

std::vector<std::uint8_t> Framebuffer::read_rgba8() const {
    return read_pixels<std::uint8_t>(*gl_, fbo_, GL_COLOR_ATTACHMENT0, GL_RGBA, GL_UNSIGNED_BYTE, 4,
                                     options_.width, options_.height);
}

std::vector<float> Framebuffer::read_rgba_f32() const {
    return read_pixels<float>(*gl_, fbo_, GL_COLOR_ATTACHMENT0, GL_RGBA, GL_FLOAT, 4,
                              options_.width, options_.height);
}

std::vector<float> Framebuffer::read_first_hit() const {
    if (!options_.first_hit) {
        throw Error(ErrorKind::InvalidArgument, describe(options_), "has no first-hit attachment");
    }
    auto out = read_pixels<float>(*gl_, fbo_, GL_COLOR_ATTACHMENT1, GL_RED, GL_FLOAT, 1,
                                  options_.width, options_.height);
    gl_->glReadBuffer(GL_COLOR_ATTACHMENT0);
    return out;
}

std::vector<float> Framebuffer::read_depth() const {
    if (!options_.depth) {
        throw Error(ErrorKind::InvalidArgument, describe(options_), "has no depth attachment");
    }
    return read_pixels<float>(*gl_, fbo_, GL_NONE, GL_DEPTH_COMPONENT, GL_FLOAT, 1, options_.width,
                              options_.height);
}

}  // namespace tracevol
