// Run-time loading of the GL stacks (libEGL, libOSMesa) with dlopen, so that tracevol_render
// links none of them and a GL-less host gets a tracevol::Error, not a loader failure.
// Internal to core/render/. Depends on <dlfcn.h> and core/util/error.h.
#pragma once

#include <string>
#include <vector>

namespace tracevol::render_detail {

// A library opened once per process and never closed: Mesa and vendor drivers keep
// thread-local state and atexit handlers, and unloading them under live threads crashes.
class DynamicLibrary {
public:
    // Opens the first of `names` that loads (a name with '/' is a path, otherwise the
    // dynamic loader's search applies). Throws Error(Unsupported, <names>, "<each dlerror>;
    // <install_hint>") when none does.
    static DynamicLibrary open(const std::vector<std::string>& names,
                               const std::string& install_hint);

    // The symbol's address, or nullptr.
    void* symbol(const char* name) const;
    // The name that was loaded, e.g. "libEGL.so.1".
    const std::string& name() const { return name_; }

private:
    DynamicLibrary(void* handle, std::string name) : handle_(handle), name_(std::move(name)) {}
    void* handle_;
    std::string name_;
};

// The shared objects loaded in this process now, by path (dl_iterate_phdr), sorted.
std::vector<std::string> loaded_objects();

// Keeps every shared object loaded since `before` (an earlier loaded_objects()) in memory for
// the rest of the process (RTLD_NODELETE), as DynamicLibrary keeps its own: Mesa's EGL dlopens
// its driver (dri/swrast_dri.so, with LLVM) in eglInitialize and dlcloses it again in the
// eglTerminate of the last context, and what the driver never freed then belongs to no module,
// where LeakSanitizer can neither name nor suppress it (docs/testing.md).
void keep_loaded_since(const std::vector<std::string>& before);

// "a, b, c"
std::string join(const std::vector<std::string>& parts, const char* separator = ", ");

}  // namespace tracevol::render_detail
