// The "osmesa" backend: Mesa's off-screen library (llvmpipe on the CPU) opened with dlopen;
// an OpenGL 4.5 core context made current on a 1x1 client buffer (rendering uses an FBO).
// <GL/osmesa.h> is not included: it pulls in <GL/gl.h>, which clashes with glcorearb.h, so
// the few constants and signatures it declares are restated below.
#include <cstdlib>
#include <mutex>

#include "core/render/dynamic_library.h"
#include "core/render/gl_context.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

using render_detail::DynamicLibrary;

// From <GL/osmesa.h> (Mesa 11.2+; unchanged since).
constexpr int kOsmesaFormat = 0x22;
constexpr int kOsmesaRgba = GL_RGBA;
constexpr int kOsmesaDepthBits = 0x30;
constexpr int kOsmesaStencilBits = 0x31;
constexpr int kOsmesaAccumBits = 0x32;
constexpr int kOsmesaProfile = 0x33;
constexpr int kOsmesaCoreProfile = 0x34;
constexpr int kOsmesaContextMajorVersion = 0x36;
constexpr int kOsmesaContextMinorVersion = 0x37;

struct osmesa_context;
using OSMesaContext = osmesa_context*;
using PfnCreateContextAttribs = OSMesaContext (*)(const int* attribs, OSMesaContext share);
using PfnDestroyContext = void (*)(OSMesaContext);
using PfnMakeCurrent = GLboolean (*)(OSMesaContext, void* buffer, GLenum type, GLsizei width,
                                     GLsizei height);
using PfnGetCurrentContext = OSMesaContext (*)();
using PfnGetProcAddress = GlProc (*)(const char* name);

constexpr const char* kInstallHint =
    "install libosmesa6 (Mesa's off-screen renderer), or use the egl backend (libegl1 and "
    "libegl-mesa0)";

std::vector<std::string> library_names(const GlContextOptions& options) {
    if (!options.osmesa_library.empty()) return {options.osmesa_library};
    const char* env = std::getenv("TRACEVOL_OSMESA_LIBRARY");
    if (env != nullptr && *env != '\0') return {env};
    // libOSMesa.so.8 is Debian 12's soname; the unversioned name is the -dev symlink.
    return {"libOSMesa.so.8", "libOSMesa.so"};
}

// Mesa's OSMesa keeps process-wide state (the gallium screen, the list of client buffers);
// whether each entry point locks it is not documented, so context creation, make-current
// and destruction are serialised here (GL calls are not: they touch only their own context).
std::mutex& osmesa_mutex() {
    static std::mutex m;
    return m;
}

class OsmesaContext final : public GlContext {
public:
    explicit OsmesaContext(const std::vector<std::string>& names)
        : lib_(DynamicLibrary::open(names, kInstallHint)) {
        load(create_, "OSMesaCreateContextAttribs");
        load(destroy_, "OSMesaDestroyContext");
        load(make_current_, "OSMesaMakeCurrent");
        load(get_current_, "OSMesaGetCurrentContext");
        load(get_proc_, "OSMesaGetProcAddress");

        // No depth, stencil or accumulation buffer: the default framebuffer is never drawn to.
        const int attribs[] = {kOsmesaFormat,
                               kOsmesaRgba,
                               kOsmesaDepthBits,
                               0,
                               kOsmesaStencilBits,
                               0,
                               kOsmesaAccumBits,
                               0,
                               kOsmesaProfile,
                               kOsmesaCoreProfile,
                               kOsmesaContextMajorVersion,
                               4,
                               kOsmesaContextMinorVersion,
                               5,
                               0};
        {
            std::lock_guard<std::mutex> lock(osmesa_mutex());
            context_ = create_(attribs, nullptr);
        }
        if (context_ == nullptr) {
            throw Error(ErrorKind::Unsupported, "osmesa backend, " + lib_.name(),
                        "OSMesaCreateContextAttribs (OpenGL 4.5 core profile) failed; this "
                        "OSMesa is too old or was built without gallium llvmpipe; " +
                            std::string(kInstallHint));
        }
        try {
            make_current();
            load_gl(
                "osmesa", "OSMesa (" + lib_.name() + ")",
                [get = get_proc_](const char* name) { return get(name); },
                "OSMesa: Mesa's CPU rasteriser (no GPU)");
        } catch (...) {
            destroy();
            throw;
        }
    }

    ~OsmesaContext() override { destroy(); }

    void make_current() override {
        if (get_current_() == context_) return;
        std::lock_guard<std::mutex> lock(osmesa_mutex());  // it edits a global buffer list
        if (!make_current_(context_, buffer_, GL_UNSIGNED_BYTE, 1, 1)) {
            throw Error(ErrorKind::Internal, "osmesa backend", "OSMesaMakeCurrent failed");
        }
    }

    void release_current() override {
        if (get_current_() != context_) return;
        // OSMesaMakeCurrent(NULL, NULL, ...) unbinds (Mesa's osmesa.c).
        std::lock_guard<std::mutex> lock(osmesa_mutex());
        make_current_(nullptr, nullptr, GL_UNSIGNED_BYTE, 0, 0);
    }

private:
    template <typename F>
    void load(F& f, const char* name) {
        f = reinterpret_cast<F>(lib_.symbol(name));
        if (f == nullptr) {
            throw Error(ErrorKind::Unsupported, lib_.name(),
                        std::string("is not a usable OSMesa library: it has no ") + name + "; " +
                            kInstallHint);
        }
    }

    void destroy() noexcept {
        if (context_ == nullptr) return;
        std::lock_guard<std::mutex> lock(osmesa_mutex());
        if (get_current_() == context_) make_current_(nullptr, nullptr, GL_UNSIGNED_BYTE, 0, 0);
        destroy_(context_);
        context_ = nullptr;
    }

    DynamicLibrary lib_;
    PfnCreateContextAttribs create_ = nullptr;
    PfnDestroyContext destroy_ = nullptr;
    PfnMakeCurrent make_current_ = nullptr;
    PfnGetCurrentContext get_current_ = nullptr;
    PfnGetProcAddress get_proc_ = nullptr;
    OSMesaContext context_ = nullptr;
    // The 1x1 RGBA8 "window" OSMesaMakeCurrent insists on; must outlive the context.
    unsigned char buffer_[4] = {0, 0, 0, 0};
};

}  // namespace

std::unique_ptr<GlContext> create_osmesa_context(const GlContextOptions& options) {
    return std::make_unique<OsmesaContext>(library_names(options));
}

}  // namespace tracevol
