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

// "a, b, c"
std::string join(const std::vector<std::string>& parts, const char* separator = ", ");

}  // namespace tracevol::render_detail
