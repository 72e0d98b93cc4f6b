// GlContext: a headless OpenGL 4.5 core context behind a name-keyed factory ("egl", "osmesa",
// "auto"), OSPRay-style. The GL stacks are opened with dlopen at run time, so one binary
// serves hosts with and without GL; a host without them gets a tracevol::Error saying what to
// install. Rendering goes to an FBO (core/render/framebuffer.h). Depends on gl_functions.h.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/render/gl_functions.h"

namespace tracevol {

// Which EGL platform the egl backend may use; Any tries the device platform, then surfaceless.
enum class EglPlatform { Any, Device, Surfaceless };

struct GlContextOptions {
    // "egl", "osmesa" or "auto" (EGL, then OSMesa). Empty: $TRACEVOL_GL_BACKEND, else "auto".
    std::string backend;
    // Library to dlopen. Empty: $TRACEVOL_EGL_LIBRARY, else "libEGL.so.1".
    std::string egl_library;
    // Empty: $TRACEVOL_OSMESA_LIBRARY, else "libOSMesa.so.8" (Debian 12), then "libOSMesa.so".
    std::string osmesa_library;
    EglPlatform egl_platform = EglPlatform::Any;
    // Ask for a debug context (KHR_debug messages are then complete; slower). EGL only.
    bool debug = false;
};

// What a render report says about where it ran.
struct GlInfo {
    std::string backend;  // "egl" or "osmesa"
    // How it was reached, e.g. "EGL 1.5 (Mesa Project), EGL device platform, device 1 of 1
    // (software, EGL_MESA_device_software)" or "OSMesa (libOSMesa.so.8)".
    std::string platform;
    // Which device draws and what chose it, for report.json: "EGL device 1 (/dev/dri/card1,
    // CUDA device 0), chosen by CUDA device 0 (CUDA_VISIBLE_DEVICES=2)", "EGL device 0
    // (software, EGL_MESA_device_software), default order", "OSMesa: Mesa's CPU rasteriser".
    std::string device;
    std::string renderer;  // GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
    std::string vendor;    // GL_VENDOR
    std::string version;   // GL_VERSION, e.g. "4.5 (Core Profile) Mesa 22.3.6"
    std::string glsl_version;
    int major = 0, minor = 0;  // GL_MAJOR_VERSION / GL_MINOR_VERSION
};

// One context per thread: a context is current on at most one thread at a time, and gl() is
// valid only on the thread where this context is current. A worker pool gives each worker its
// own context (contexts share no objects); a context may move between threads by
// release_current() on one and make_current() on the other. Creating a context makes it
// current on the calling thread. Objects made in it (Framebuffer, ShaderProgram) must be
// destroyed first, with it current; destroying the context frees whatever the driver still
// holds for it, and releases it if it is current on the calling thread.
class GlContext {
public:
    virtual ~GlContext() = default;
    GlContext(const GlContext&) = delete;
    GlContext& operator=(const GlContext&) = delete;

    // Binds this context to the calling thread (no-op if already current here).
    virtual void make_current() = 0;
    // Unbinds it from the calling thread, so that another thread may make it current.
    virtual void release_current() = 0;

    const GlFunctions& gl() const { return gl_; }
    const GlInfo& info() const { return info_; }
    const std::string& backend() const { return info_.backend; }

protected:
    GlContext() = default;
    // Backends call this once the new context is current: loads gl() through `loader`, reads
    // the GL strings and refuses a context older than 4.5 core. `device`: GlInfo::device.
    void load_gl(const std::string& backend, const std::string& platform,
                 const GlProcLoader& loader, const std::string& device);

private:
    GlFunctions gl_;
    GlInfo info_;
};

// The factory. Throws Error(InvalidArgument) for an unknown backend name or a
// TRACEVOL_EGL_DEVICE that names no EGL device (also with "auto": a device asked for is never
// replaced by OSMesa), Error(Unsupported) when the chosen backend (for "auto": every backend,
// each attempt listed) cannot give a 4.5 core context here.
std::unique_ptr<GlContext> create_gl_context(const GlContextOptions& options = {});

// The backend names create_gl_context knows, in the order "auto" tries them.
std::vector<std::string> gl_backend_names();

// The name create_gl_context would use for `backend` ("" = $TRACEVOL_GL_BACKEND, else "auto"):
// a known name or "auto". Throws the factory's Error(InvalidArgument) for an unknown one, so a
// job can refuse it before doing any work; it opens no library.
std::string resolve_gl_backend(const std::string& backend);

// The backends themselves; create_gl_context is the usual entry.
std::unique_ptr<GlContext> create_egl_context(const GlContextOptions& options);
std::unique_ptr<GlContext> create_osmesa_context(const GlContextOptions& options);

}  // namespace tracevol
