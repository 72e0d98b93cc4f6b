// The "egl" backend: libEGL opened with dlopen; a display from the EGL device platform (the
// device the environment names, egl_device_choice.h: TRACEVOL_EGL_DEVICE or the GPU Slurm or
// CUDA gave the task; else a real GPU preferred, chosen by its extensions) or else Mesa's
// surfaceless platform; an OpenGL 4.5 core context made current without a surface. Never
// eglGetDisplay(DEFAULT): that guesses a window-system platform, and without an X server or
// Wayland compositor it fails.
#define EGL_EGL_PROTOTYPES 0  // every EGL call goes through a pointer from dlsym
#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "core/render/dynamic_library.h"
#include "core/render/egl_device_choice.h"
#include "core/render/gl_context.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

using render_detail::DynamicLibrary;
using render_detail::join;

constexpr const char* kInstallHint =
    "install libegl1 and libegl-mesa0 (Mesa; llvmpipe on the CPU) or the GPU vendor's EGL "
    "driver, or use the osmesa backend (libosmesa6)";

std::string egl_error_name(EGLint code) {
    switch (code) {
        case EGL_SUCCESS:
            return "EGL_SUCCESS";
        case EGL_NOT_INITIALIZED:
            return "EGL_NOT_INITIALIZED";
        case EGL_BAD_ACCESS:
            return "EGL_BAD_ACCESS";
        case EGL_BAD_ALLOC:
            return "EGL_BAD_ALLOC";
        case EGL_BAD_ATTRIBUTE:
            return "EGL_BAD_ATTRIBUTE";
        case EGL_BAD_CONFIG:
            return "EGL_BAD_CONFIG";
        case EGL_BAD_CONTEXT:
            return "EGL_BAD_CONTEXT";
        case EGL_BAD_CURRENT_SURFACE:
            return "EGL_BAD_CURRENT_SURFACE";
        case EGL_BAD_DISPLAY:
            return "EGL_BAD_DISPLAY";
        case EGL_BAD_MATCH:
            return "EGL_BAD_MATCH";
        case EGL_BAD_NATIVE_PIXMAP:
            return "EGL_BAD_NATIVE_PIXMAP";
        case EGL_BAD_NATIVE_WINDOW:
            return "EGL_BAD_NATIVE_WINDOW";
        case EGL_BAD_PARAMETER:
            return "EGL_BAD_PARAMETER";
        case EGL_BAD_SURFACE:
            return "EGL_BAD_SURFACE";
        case EGL_CONTEXT_LOST:
            return "EGL_CONTEXT_LOST";
        case EGL_BAD_DEVICE_EXT:
            return "EGL_BAD_DEVICE_EXT";
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "EGL error 0x%04X", static_cast<unsigned>(code));
    return buf;
}

bool has_extension(const char* list, const char* name) {
    if (list == nullptr) return false;
    const std::string_view all(list), want(name);
    for (std::size_t pos = 0; (pos = all.find(want, pos)) != std::string_view::npos; ++pos) {
        const bool starts = pos == 0 || all[pos - 1] == ' ';
        const std::size_t end = pos + want.size();
        if (starts && (end == all.size() || all[end] == ' ')) return true;
    }
    return false;
}

// The EGL entry points, from one dlopen of libEGL.
struct EglApi {
    explicit EglApi(const std::string& library)
        : lib(DynamicLibrary::open({library}, kInstallHint)) {
        GetProcAddress =
            reinterpret_cast<PFNEGLGETPROCADDRESSPROC>(lib.symbol("eglGetProcAddress"));
        if (GetProcAddress == nullptr) missing("eglGetProcAddress");
        load(GetError, "eglGetError");
        load(QueryString, "eglQueryString");
        load(Initialize, "eglInitialize");
        load(Terminate, "eglTerminate");
        load(BindAPI, "eglBindAPI");
        load(ChooseConfig, "eglChooseConfig");
        load(CreateContext, "eglCreateContext");
        load(DestroyContext, "eglDestroyContext");
        load(CreatePbufferSurface, "eglCreatePbufferSurface");
        load(DestroySurface, "eglDestroySurface");
        load(MakeCurrent, "eglMakeCurrent");
        load(GetCurrentContext, "eglGetCurrentContext");
        // Extensions: null where the EGL stack lacks them.
        GetPlatformDisplayEXT = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
            GetProcAddress("eglGetPlatformDisplayEXT"));
        QueryDevicesEXT =
            reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(GetProcAddress("eglQueryDevicesEXT"));
        QueryDeviceStringEXT = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
            GetProcAddress("eglQueryDeviceStringEXT"));
        QueryDeviceAttribEXT = reinterpret_cast<PFNEGLQUERYDEVICEATTRIBEXTPROC>(
            GetProcAddress("eglQueryDeviceAttribEXT"));
    }

    template <typename F>
    void load(F& f, const char* name) {
        void* p = lib.symbol(name);
        f = p != nullptr ? reinterpret_cast<F>(p) : reinterpret_cast<F>(GetProcAddress(name));
        if (f == nullptr) missing(name);
    }
    [[noreturn]] void missing(const char* name) const {
        throw Error(
            ErrorKind::Unsupported, lib.name(),
            std::string("is not a usable EGL library: it has no ") + name + "; " + kInstallHint);
    }
    std::string error() const { return egl_error_name(GetError()); }

    DynamicLibrary lib;
    PFNEGLGETPROCADDRESSPROC GetProcAddress = nullptr;
    PFNEGLGETERRORPROC GetError = nullptr;
    PFNEGLQUERYSTRINGPROC QueryString = nullptr;
    PFNEGLINITIALIZEPROC Initialize = nullptr;
    PFNEGLTERMINATEPROC Terminate = nullptr;
    PFNEGLBINDAPIPROC BindAPI = nullptr;
    PFNEGLCHOOSECONFIGPROC ChooseConfig = nullptr;
    PFNEGLCREATECONTEXTPROC CreateContext = nullptr;
    PFNEGLDESTROYCONTEXTPROC DestroyContext = nullptr;
    PFNEGLCREATEPBUFFERSURFACEPROC CreatePbufferSurface = nullptr;
    PFNEGLDESTROYSURFACEPROC DestroySurface = nullptr;
    PFNEGLMAKECURRENTPROC MakeCurrent = nullptr;
    PFNEGLGETCURRENTCONTEXTPROC GetCurrentContext = nullptr;
    PFNEGLGETPLATFORMDISPLAYEXTPROC GetPlatformDisplayEXT = nullptr;
    PFNEGLQUERYDEVICESEXTPROC QueryDevicesEXT = nullptr;
    PFNEGLQUERYDEVICESTRINGEXTPROC QueryDeviceStringEXT = nullptr;
    PFNEGLQUERYDEVICEATTRIBEXTPROC QueryDeviceAttribEXT = nullptr;
};

// eglGetPlatformDisplay gives every caller the same EGLDisplay for a device, and eglTerminate
// is not reference counted: terminating it for one context would kill every other context on
// it. So initialisations are counted here, and the last context out terminates.
std::mutex& display_mutex() {
    static std::mutex m;
    return m;
}
std::map<EGLDisplay, int>& display_refs() {
    static std::map<EGLDisplay, int> refs;
    return refs;
}

// Throws with the EGL error named; `what` is the failed call.
[[noreturn]] void fail(const EglApi& egl, const std::string& where, const std::string& what) {
    throw Error(ErrorKind::Unsupported, where, what + " failed: " + egl.error());
}

// A candidate display: how it was reached, for the report and for error messages, and which
// device it is and what chose it (GlInfo::device).
struct DisplayCandidate {
    EGLDisplay display = EGL_NO_DISPLAY;
    std::string description;
    std::string device;
};

class EglContext final : public GlContext {
public:
    EglContext(std::shared_ptr<const EglApi> egl, const DisplayCandidate& candidate,
               const GlContextOptions& options)
        : egl_(std::move(egl)) {
        try {
            create(candidate, options);
        } catch (...) {
            destroy();
            throw;
        }
    }
    ~EglContext() override { destroy(); }

    void make_current() override {
        egl_->BindAPI(EGL_OPENGL_API);  // the bound API is per thread; a new thread has GLES
        if (egl_->GetCurrentContext() == context_) return;
        if (!egl_->MakeCurrent(display_, surface_, surface_, context_)) {
            fail(*egl_, "egl backend", "eglMakeCurrent");
        }
    }

    void release_current() override {
        egl_->BindAPI(EGL_OPENGL_API);
        if (egl_->GetCurrentContext() != context_) return;
        if (!egl_->MakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT)) {
            fail(*egl_, "egl backend", "eglMakeCurrent(EGL_NO_CONTEXT)");
        }
    }

private:
    void create(const DisplayCandidate& candidate, const GlContextOptions& options) {
        const std::string where = "egl backend, " + candidate.description;
        {
            std::lock_guard<std::mutex> lock(display_mutex());
            EGLint major = 0, minor = 0;
            const std::vector<std::string> before = render_detail::loaded_objects();
            const bool initialized = egl_->Initialize(candidate.display, &major, &minor);
            render_detail::keep_loaded_since(before);  // the driver it loaded stays
            if (!initialized) fail(*egl_, where, "eglInitialize");
            ++display_refs()[candidate.display];
            display_ = candidate.display;
            version_ = major * 10 + minor;
        }
        const char* extensions = egl_->QueryString(display_, EGL_EXTENSIONS);
        const char* vendor = egl_->QueryString(display_, EGL_VENDOR);
        if (!egl_->BindAPI(EGL_OPENGL_API)) {
            throw Error(ErrorKind::Unsupported, where,
                        "eglBindAPI(EGL_OPENGL_API) failed (" + egl_->error() +
                            "): this EGL driver offers OpenGL ES only, tracevol needs desktop "
                            "OpenGL 4.5");
        }

        // A pbuffer-capable config if there is one (every driver has those); a context without
        // a config only where EGL_KHR_no_config_context allows it. Rendering uses an FBO.
        const EGLint config_attribs[] = {EGL_RENDERABLE_TYPE,
                                         EGL_OPENGL_BIT,
                                         EGL_SURFACE_TYPE,
                                         EGL_PBUFFER_BIT,
                                         EGL_RED_SIZE,
                                         8,
                                         EGL_GREEN_SIZE,
                                         8,
                                         EGL_BLUE_SIZE,
                                         8,
                                         EGL_NONE};
        EGLConfig config = nullptr;
        EGLint count = 0;
        if (!egl_->ChooseConfig(display_, config_attribs, &config, 1, &count) || count < 1) {
            if (!has_extension(extensions, "EGL_KHR_no_config_context")) {
                throw Error(ErrorKind::Unsupported, where,
                            "no EGL config with EGL_OPENGL_BIT and EGL_PBUFFER_BIT (" +
                                egl_->error() + ") and no EGL_KHR_no_config_context");
            }
            config = EGL_NO_CONFIG_KHR;
        }

        const bool khr_create_context = has_extension(extensions, "EGL_KHR_create_context");
        if (version_ < 15 && !khr_create_context) {
            throw Error(ErrorKind::Unsupported, where,
                        "EGL " + std::to_string(version_ / 10) + "." +
                            std::to_string(version_ % 10) +
                            " without EGL_KHR_create_context cannot ask for a 4.5 core context");
        }
        // 4.5, not 4.6: Mesa 22 refuses a 4.6 request on llvmpipe, and 4.5 has all we use.
        std::vector<EGLint> attribs = {
            EGL_CONTEXT_MAJOR_VERSION,       4,
            EGL_CONTEXT_MINOR_VERSION,       5,
            EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT};
        if (options.debug) {
            if (khr_create_context) {
                attribs.insert(attribs.end(),
                               {EGL_CONTEXT_FLAGS_KHR, EGL_CONTEXT_OPENGL_DEBUG_BIT_KHR});
            } else {
                attribs.insert(attribs.end(), {EGL_CONTEXT_OPENGL_DEBUG, EGL_TRUE});
            }
        }
        attribs.push_back(EGL_NONE);
        context_ = egl_->CreateContext(display_, config, EGL_NO_CONTEXT, attribs.data());
        if (context_ == EGL_NO_CONTEXT) {
            fail(*egl_, where, "eglCreateContext (OpenGL 4.5 core profile)");
        }

        if (!has_extension(extensions, "EGL_KHR_surfaceless_context")) {
            // Without surfaceless make-current, a 1x1 pbuffer stands in for "no surface".
            if (config == EGL_NO_CONFIG_KHR) {
                throw Error(ErrorKind::Unsupported, where,
                            "neither EGL_KHR_surfaceless_context nor a pbuffer config");
            }
            const EGLint pbuffer_attribs[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
            surface_ = egl_->CreatePbufferSurface(display_, config, pbuffer_attribs);
            if (surface_ == EGL_NO_SURFACE) fail(*egl_, where, "eglCreatePbufferSurface(1x1)");
        }
        make_current();

        std::string platform =
            "EGL " + std::to_string(version_ / 10) + "." + std::to_string(version_ % 10) + " (" +
            (vendor != nullptr ? vendor : "unknown vendor") + "), " + candidate.description;
        const EglApi* egl = egl_.get();
        load_gl(
            "egl", platform, [egl](const char* name) { return GlProc(egl->GetProcAddress(name)); },
            candidate.device);
    }

    void destroy() noexcept {
        if (context_ != EGL_NO_CONTEXT) {
            // Release only if current here; on another thread EGL defers the deletion until
            // that thread lets go.
            egl_->BindAPI(EGL_OPENGL_API);
            if (egl_->GetCurrentContext() == context_) {
                egl_->MakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
            }
            egl_->DestroyContext(display_, context_);
            context_ = EGL_NO_CONTEXT;
        }
        if (surface_ != EGL_NO_SURFACE) {
            egl_->DestroySurface(display_, surface_);
            surface_ = EGL_NO_SURFACE;
        }
        if (display_ != EGL_NO_DISPLAY) {
            std::lock_guard<std::mutex> lock(display_mutex());
            auto it = display_refs().find(display_);
            if (it != display_refs().end() && --it->second == 0) {
                display_refs().erase(it);
                egl_->Terminate(display_);
            }
            display_ = EGL_NO_DISPLAY;
        }
    }

    std::shared_ptr<const EglApi> egl_;
    EGLDisplay display_ = EGL_NO_DISPLAY;
    EGLSurface surface_ = EGL_NO_SURFACE;
    EGLContext context_ = EGL_NO_CONTEXT;
    int version_ = 0;  // 10 * major + minor
};

// Devices of the EGL device platform: the one the environment names (egl_device_choice.h),
// then the others, real GPUs first. The ranking is by extension, never by index: with NVIDIA's
// and Mesa's EGL both installed, glvnd lists the devices of both vendors (Mesa adds a software
// device, and a DRM device per render node, some of which its eglInitialize then refuses), in
// an order that differs between hosts. A strict request (TRACEVOL_EGL_DEVICE) gives only its
// device, and is an error where it names none. `reason` gets why the default order was used.
std::vector<DisplayCandidate> device_candidates(const EglApi& egl, const char* client_extensions,
                                                const EglDeviceRequest& request,
                                                std::vector<std::string>& attempts,
                                                std::string& reason) {
    std::vector<DisplayCandidate> out;
    auto unavailable = [&](const std::string& why) {
        if (request.strict)
            throw Error(ErrorKind::InvalidArgument, "TRACEVOL_EGL_DEVICE",
                        "'" + request.source.substr(request.source.find('=') + 1) +
                            "' needs EGL's device platform, and " + why);
        attempts.push_back("device platform: " + why);
        if (!request.source.empty())
            reason = request.source + ": the EGL device platform is not there (" + why + ")";
    };
    if (!has_extension(client_extensions, "EGL_EXT_platform_device")) {
        unavailable("this EGL has no EGL_EXT_platform_device");
        return out;
    }
    // NVIDIA's driver has the entry points but reports only EGL_EXT_device_base.
    if (egl.QueryDevicesEXT == nullptr || egl.QueryDeviceStringEXT == nullptr ||
        egl.GetPlatformDisplayEXT == nullptr) {
        unavailable("this EGL has no eglQueryDevicesEXT / eglGetPlatformDisplayEXT");
        return out;
    }
    EGLint n = 0;
    EGLDeviceEXT devices[32];
    if (!egl.QueryDevicesEXT(32, devices, &n) || n <= 0) {
        unavailable("eglQueryDevicesEXT found no device (" + egl.error() + ")");
        return out;
    }
    std::vector<EglDeviceFacts> facts(static_cast<std::size_t>(n));
    for (EGLint i = 0; i < n; ++i) {
        EglDeviceFacts& f = facts[std::size_t(i)];
        const char* ext = egl.QueryDeviceStringEXT(devices[i], EGL_EXTENSIONS);
        auto device_string = [&](const char* extension, EGLint name) {
            const char* v = has_extension(ext, extension)
                                ? egl.QueryDeviceStringEXT(devices[i], name)
                                : nullptr;
            return std::string(v != nullptr ? v : "");
        };
        f.software = has_extension(ext, "EGL_MESA_device_software");
        f.drm_file = device_string("EGL_EXT_device_drm", EGL_DRM_DEVICE_FILE_EXT);
        f.render_node =
            device_string("EGL_EXT_device_drm_render_node", EGL_DRM_RENDER_NODE_FILE_EXT);
        EGLAttrib cuda = -1;
        if (has_extension(ext, "EGL_NV_device_cuda") && egl.QueryDeviceAttribEXT != nullptr &&
            egl.QueryDeviceAttribEXT(devices[i], EGL_CUDA_DEVICE_NV, &cuda) && cuda >= 0)
            f.cuda = int(cuda);
        if (f.software) {
            f.description = "software, EGL_MESA_device_software";
        } else {
            f.description = !f.drm_file.empty() ? f.drm_file : "GPU";
            if (f.cuda) f.description += ", CUDA device " + std::to_string(*f.cuda);
        }
        const std::string name = device_string("EGL_EXT_device_query_name", EGL_RENDERER_EXT);
        if (!name.empty()) f.description += ", " + name;
    }
    const EglDeviceChoice choice = choose_egl_device(request, facts);  // throws if strict, unmet
    reason = choice.reason;
    std::vector<int> order;
    if (choice.index >= 0) order.push_back(choice.index);
    if (!request.strict) {
        for (int pass = 0; pass < 2; ++pass)  // real GPUs, then the software device
            for (int i = 0; i < n; ++i)
                if (i != choice.index && facts[std::size_t(i)].software == (pass == 1))
                    order.push_back(i);
    }
    for (const int i : order) {
        const std::string d = "EGL device platform, device index " + std::to_string(i) + " of " +
                              std::to_string(n) + " (" + facts[std::size_t(i)].description + ")";
        const std::string how =
            i == choice.index ? "chosen by " + choice.reason
            : choice.index >= 0
                ? "default order, after the device chosen by " + choice.reason + " failed"
                : "default order" + (choice.reason.empty() ? "" : "; " + choice.reason);
        EGLDisplay display =
            egl.GetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (display == EGL_NO_DISPLAY) {
            attempts.push_back(d + ": eglGetPlatformDisplayEXT failed: " + egl.error());
            continue;
        }
        out.push_back({display, d,
                       "EGL device " + std::to_string(i) + " (" +
                           facts[std::size_t(i)].description + "), " + how});
    }
    return out;
}

// Mesa's surfaceless platform: a render node if there is one, else llvmpipe.
void surfaceless_candidate(const EglApi& egl, const char* client_extensions,
                           const std::string& reason, std::vector<DisplayCandidate>& out,
                           std::vector<std::string>& attempts) {
    if (!has_extension(client_extensions, "EGL_MESA_platform_surfaceless") ||
        egl.GetPlatformDisplayEXT == nullptr) {
        attempts.push_back("surfaceless platform: no EGL_MESA_platform_surfaceless");
        return;
    }
    EGLDisplay d =
        egl.GetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (d == EGL_NO_DISPLAY) {
        attempts.push_back("surfaceless platform: eglGetPlatformDisplayEXT failed: " + egl.error());
        return;
    }
    out.push_back({d, "Mesa surfaceless platform",
                   "Mesa surfaceless platform (its render node, else llvmpipe), default order" +
                       (reason.empty() ? std::string() : "; " + reason)});
}

std::string library_name(const GlContextOptions& options) {
    if (!options.egl_library.empty()) return options.egl_library;
    const char* env = std::getenv("TRACEVOL_EGL_LIBRARY");
    return env != nullptr && *env != '\0' ? std::string(env) : std::string("libEGL.so.1");
}

}  // namespace

std::unique_ptr<GlContext> create_egl_context(const GlContextOptions& options) {
    // The device the environment asks for, first: a malformed TRACEVOL_EGL_DEVICE is an error
    // even where libEGL is missing (with "auto", OSMesa must not hide it).
    const EglDeviceRequest request =
        egl_device_request([](const char* n) { return std::getenv(n); });
    auto egl = std::make_shared<const EglApi>(library_name(options));
    // Client extensions (EGL_EXT_client_extensions): what can be asked without a display.
    const char* client = egl->QueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (client == nullptr) egl->GetError();  // EGL 1.4 without client extensions: EGL_BAD_DISPLAY

    std::vector<std::string> attempts;
    std::vector<DisplayCandidate> candidates;
    std::string reason;
    if (options.egl_platform != EglPlatform::Surfaceless) {
        candidates = device_candidates(*egl, client, request, attempts, reason);
    }
    // TRACEVOL_EGL_DEVICE names a device: that one or an error, never a stand-in.
    if (options.egl_platform != EglPlatform::Device && !request.strict) {
        surfaceless_candidate(*egl, client, reason, candidates, attempts);
    }

    for (const DisplayCandidate& c : candidates) {
        try {
            return std::make_unique<EglContext>(egl, c, options);
        } catch (const Error& e) {
            attempts.push_back(e.what());
        }
    }
    throw Error(ErrorKind::Unsupported, egl->lib.name(),
                "no EGL display gave an OpenGL 4.5 core context (" + join(attempts, "; ") + "); " +
                    kInstallHint);
}

}  // namespace tracevol
