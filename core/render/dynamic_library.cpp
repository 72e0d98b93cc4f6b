#include "core/render/dynamic_library.h"

#include <dlfcn.h>
#include <link.h>

#include <algorithm>
#include <iterator>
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

std::vector<std::string> loaded_objects() {
    std::vector<std::string> out;
    dl_iterate_phdr(
        [](dl_phdr_info* info, std::size_t, void* data) {
            // The executable and the vDSO have no path.
            if (info->dlpi_name != nullptr && info->dlpi_name[0] == '/') {
                static_cast<std::vector<std::string>*>(data)->push_back(info->dlpi_name);
            }
            return 0;
        },
        &out);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

void keep_loaded_since(const std::vector<std::string>& before) {
    const std::vector<std::string> now = loaded_objects();
    std::vector<std::string> added;
    std::set_difference(now.begin(), now.end(), before.begin(), before.end(),
                        std::back_inserter(added));
    for (const std::string& path : added) {
        // RTLD_NOLOAD: only a reference to what is already there, now never unloaded. The
        // handle is dropped on purpose; a failure leaves the object as it was.
        (void)dlopen(path.c_str(), RTLD_LAZY | RTLD_NOLOAD | RTLD_NODELETE);
    }
}

std::string join(const std::vector<std::string>& parts, const char* separator) {
    std::string out;
    for (const std::string& p : parts) {
        if (!out.empty()) out += separator;
        out += p;
    }
    return out;
}

}  // namespace tracevol::render_detail
