#include "core/render/dynamic_library.h"

#include <dlfcn.h>

#include <mutex>

#include "core/util/error.h"

namespace tracevol::render_detail {

namespace {

std::mutex& library_mutex() {
    static std::mutex m;
    return m;
}

}  // namespace

DynamicLibrary DynamicLibrary::open(const std::vector<std::string>& names,
                                    const std::string& install_hint) {
    // dlerror() is per thread but dlopen's own reference counting makes a cache unnecessary;
    // the lock only keeps the dlopen/dlerror pair together.
    std::lock_guard<std::mutex> lock(library_mutex());
    std::vector<std::string> failures;
    for (const std::string& name : names) {
        dlerror();
        // RTLD_LOCAL: the GL stack's symbols must not leak into (or be resolved from) ours.
        if (void* handle = dlopen(name.c_str(), RTLD_NOW | RTLD_LOCAL)) {
            return DynamicLibrary(handle, name);
        }
        const char* why = dlerror();
        std::string reason = why != nullptr ? why : "cannot be loaded";
        // dlerror starts with the name already: "libEGL.so.1: cannot open shared object ...".
        if (reason.rfind(name + ": ", 0) != 0) reason = name + ": " + reason;
        failures.push_back(reason);
    }
    throw Error(ErrorKind::Unsupported, join(names, " or "),
                "cannot load (" + join(failures, "; ") + "); " + install_hint);
}

void* DynamicLibrary::symbol(const char* name) const { return dlsym(handle_, name); }

std::string join(const std::vector<std::string>& parts, const char* separator) {
    std::string out;
    for (const std::string& p : parts) {
        if (!out.empty()) out += separator;
        out += p;
    }
    return out;
}

}  // namespace tracevol::render_detail
