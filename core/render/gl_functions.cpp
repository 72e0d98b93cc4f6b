#include "core/render/gl_functions.h"

#include <cstdio>

#include "core/util/error.h"

namespace tracevol {

GlFunctions load_gl_functions(const GlProcLoader& loader, const std::string& context) {
    GlFunctions gl;
    // A GetProcAddress answer is a generic pointer; the PFN type is what the GL registry
    // declares for that name.
#define TRACEVOL_GL_LOAD_REQUIRED(name, type)                                                  \
    gl.name = reinterpret_cast<type>(loader(#name));                                           \
    if (gl.name == nullptr) {                                                                  \
        throw Error(ErrorKind::Unsupported, context,                                           \
                    "the OpenGL driver does not provide " #name                                \
                    ", which tracevol needs (OpenGL 4.5 core); update the GL driver (Mesa >= " \
                    "20 or a vendor driver)");                                                 \
    }
#define TRACEVOL_GL_LOAD_OPTIONAL(name, type) gl.name = reinterpret_cast<type>(loader(#name));
    TRACEVOL_GL_REQUIRED_FUNCTIONS(TRACEVOL_GL_LOAD_REQUIRED)
    TRACEVOL_GL_OPTIONAL_FUNCTIONS(TRACEVOL_GL_LOAD_OPTIONAL)
#undef TRACEVOL_GL_LOAD_REQUIRED
#undef TRACEVOL_GL_LOAD_OPTIONAL
    return gl;
}

std::string gl_error_name(GLenum error) {
    switch (error) {
        case GL_NO_ERROR:
            return "GL_NO_ERROR";
        case GL_INVALID_ENUM:
            return "GL_INVALID_ENUM";
        case GL_INVALID_VALUE:
            return "GL_INVALID_VALUE";
        case GL_INVALID_OPERATION:
            return "GL_INVALID_OPERATION";
        case GL_INVALID_FRAMEBUFFER_OPERATION:
            return "GL_INVALID_FRAMEBUFFER_OPERATION";
        case GL_OUT_OF_MEMORY:
            return "GL_OUT_OF_MEMORY";
        case GL_STACK_UNDERFLOW:
            return "GL_STACK_UNDERFLOW";
        case GL_STACK_OVERFLOW:
            return "GL_STACK_OVERFLOW";
        case GL_CONTEXT_LOST:
            return "GL_CONTEXT_LOST";
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "GL error 0x%04X", static_cast<unsigned>(error));
    return buf;
}

void check_gl_error(const GlFunctions& gl, std::string_view where) {
    std::string errors;
    // glGetError keeps one flag per error kind; a lost context may report forever, hence a cap.
    for (int i = 0; i < 16; ++i) {
        const GLenum e = gl.glGetError();
        if (e == GL_NO_ERROR) break;
        if (!errors.empty()) errors += ", ";
        errors += gl_error_name(e);
        if (e == GL_CONTEXT_LOST) break;
    }
    if (!errors.empty()) throw Error(ErrorKind::Internal, std::string(where), "OpenGL: " + errors);
}

}  // namespace tracevol
