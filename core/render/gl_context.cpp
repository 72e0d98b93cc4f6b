#include "core/render/gl_context.h"

#include <cstdlib>

#include "core/render/dynamic_library.h"
#include "core/render/shader_cache.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

using BackendFactory = std::unique_ptr<GlContext> (*)(const GlContextOptions&);

struct BackendEntry {
    const char* name;
    BackendFactory create;
};

// "auto" tries these in order: EGL reaches a GPU when there is one; OSMesa is the fallback
// for hosts with Mesa but no EGL vendor library.
constexpr BackendEntry kBackends[] = {
    {"egl", &create_egl_context},
    {"osmesa", &create_osmesa_context},
};

std::string gl_string(const GlFunctions& gl, GLenum name) {
    const GLubyte* s = gl.glGetString(name);
    return s != nullptr ? std::string(reinterpret_cast<const char*>(s)) : std::string();
}

}  // namespace

void GlContext::load_gl(const std::string& backend, const std::string& platform,
                        const GlProcLoader& loader, const std::string& device) {
    const std::string where = backend + " backend";
    gl_ = load_gl_functions(loader, where);
    info_.backend = backend;
    info_.platform = platform;
    info_.device = device;
    info_.renderer = gl_string(gl_, GL_RENDERER);
    info_.vendor = gl_string(gl_, GL_VENDOR);
    info_.version = gl_string(gl_, GL_VERSION);
    info_.glsl_version = gl_string(gl_, GL_SHADING_LANGUAGE_VERSION);
    gl_.glGetIntegerv(GL_MAJOR_VERSION, &info_.major);
    gl_.glGetIntegerv(GL_MINOR_VERSION, &info_.minor);
    GLint profile = 0;
    gl_.glGetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
    // A driver may hand out a lower version than asked for; GetProcAddress answers for any
    // name it knows, so the version is the only trustworthy check that the table is usable.
    if (info_.major * 10 + info_.minor < 45 || (profile & GL_CONTEXT_CORE_PROFILE_BIT) == 0) {
        throw Error(ErrorKind::Unsupported, where,
                    "got OpenGL " + info_.version + " (" + info_.renderer +
                        "), tracevol needs 4.5 core; update the GL driver (Mesa >= 20)");
    }
    check_gl_error(gl_, where + ": context set-up");
}

std::vector<std::string> gl_backend_names() {
    std::vector<std::string> names;
    for (const BackendEntry& b : kBackends) names.emplace_back(b.name);
    return names;
}

std::string resolve_gl_backend(const std::string& backend) {
    std::string name = backend;
    std::string context = "backend";
    if (name.empty()) {
        const char* env = std::getenv("TRACEVOL_GL_BACKEND");
        if (env != nullptr && *env != '\0') {
            name = env;
            context = "TRACEVOL_GL_BACKEND";
        } else {
            name = "auto";
        }
    }
    if (name == "auto") return name;
    for (const BackendEntry& b : kBackends) {
        if (name == b.name) return name;
    }
    throw Error(ErrorKind::InvalidArgument, context,
                "unknown GL backend '" + name + "'; expected auto, " +
                    render_detail::join(gl_backend_names()));
}

std::unique_ptr<GlContext> create_gl_context(const GlContextOptions& options) {
    const std::string name = resolve_gl_backend(options.backend);
    make_shader_cache_dir();  // Mesa reads its cache folder when it opens the screen
    if (name == "auto") {
        std::vector<std::string> attempts;
        for (const BackendEntry& b : kBackends) {
            try {
                return b.create(options);
            } catch (const Error& e) {
                // A bad request (TRACEVOL_EGL_DEVICE naming no device) is the user's to fix:
                // another backend drawing on the CPU instead would hide it.
                if (e.kind() == ErrorKind::InvalidArgument) throw;
                attempts.push_back(std::string(b.name) + ": " + e.what());
            }
        }
        // Each attempt says what to install for its backend.
        throw Error(ErrorKind::Unsupported, "gl backend auto",
                    "no backend gave a headless OpenGL 4.5 core context; tried " +
                        render_detail::join(attempts, "; then "));
    }
    for (const BackendEntry& b : kBackends) {
        if (name == b.name) return b.create(options);
    }
    throw Error(ErrorKind::Internal, "backend", "resolve_gl_backend let '" + name + "' through");
}

}  // namespace tracevol
