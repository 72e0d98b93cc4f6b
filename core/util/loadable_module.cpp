#include "core/util/loadable_module.h"

#include <dlfcn.h>

#include <filesystem>

#include "core/util/error.h"

namespace tracevol {

namespace fs = std::filesystem;

std::vector<std::string> module_candidates(const std::string& file_name,
                                           const std::string& build_copy,
                                           const std::string& build_dir) {
    std::vector<std::string> out;
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec && exe.is_absolute()) {
        const fs::path dir = exe.parent_path();
        out.push_back((dir / file_name).string());
        out.push_back((dir.parent_path() / "lib" / "tracevol" / file_name).string());
    }
    // Only for executables of this build tree: a copy of the binary elsewhere never reaches
    // back into it.
    if (!build_copy.empty() && !ec && exe.string().rfind(build_dir + "/", 0) == 0)
        out.push_back(build_copy);
    return out;
}

std::string first_existing_module(const std::string& file_name,
                                  const std::vector<std::string>& candidates,
                                  const std::string& what, const std::string& what_to_do) {
    std::string searched;
    for (const std::string& c : candidates) {
        std::error_code ec;
        if (fs::is_regular_file(c, ec)) return c;
        searched += (searched.empty() ? "" : ", ") + c;
    }
    throw Error(
        ErrorKind::Io, file_name,
        what + " not found (searched " +
            (candidates.empty() ? std::string("nothing: /proc/self/exe is unreadable") : searched) +
            "); " + what_to_do);
}

void* open_module_entry(const std::string& path, const char* entry_symbol, const std::string& what,
                        const std::string& what_to_do) {
    dlerror();
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (handle == nullptr) {
        const char* why = dlerror();
        throw Error(ErrorKind::Io, path,
                    "cannot load the " + what + " (" + (why != nullptr ? why : "dlopen failed") +
                        "); " + what_to_do);
    }
    void* entry = dlsym(handle, entry_symbol);
    if (entry == nullptr)
        throw Error(ErrorKind::Io, path,
                    "not a tracevol " + what + " (no symbol " + entry_symbol + "); " + what_to_do);
    return entry;
}

}  // namespace tracevol
