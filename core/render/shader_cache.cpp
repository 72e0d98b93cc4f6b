#include "core/render/shader_cache.h"

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>

namespace tracevol {

namespace {

bool set_by_tracevol = false;
std::once_flag made_once;

const char* env(const char* name) {
    const char* v = std::getenv(name);
    return v && *v ? v : nullptr;
}

// Mesa's own default: $XDG_CACHE_HOME/mesa_shader_cache, else ~/.cache/mesa_shader_cache.
std::string mesa_default_dir() {
    if (const char* x = env("XDG_CACHE_HOME")) return std::string(x) + "/mesa_shader_cache";
    if (const char* h = env("HOME")) return std::string(h) + "/.cache/mesa_shader_cache";
    return "";
}

}  // namespace

void use_shader_cache_dir(const std::string& dir) {
    if (dir.empty() || set_by_tracevol) return;
    if (env("MESA_SHADER_CACHE_DIR") || env("MESA_GLSL_CACHE_DIR")) return;
    // Not created here but before the first context (make_shader_cache_dir), so that a run
    // that stops before loading GL (a bad option) leaves no folder behind.
    ::setenv("MESA_SHADER_CACHE_DIR", dir.c_str(), 0);
    ::setenv("MESA_GLSL_CACHE_DIR", dir.c_str(), 0);
    set_by_tracevol = true;
}

void make_shader_cache_dir() {
    if (!set_by_tracevol) return;
    std::call_once(made_once, [] {
        // Mesa 22 makes only the last level of the folder it is given, and renders without a
        // cache where the parents are missing (a --no-cache run on a fresh machine, whose
        // artifact cache was never made). Where this fails, Mesa says so and renders anyway.
        if (const char* d = env("MESA_SHADER_CACHE_DIR")) {
            std::error_code ec;
            std::filesystem::create_directories(d, ec);
        }
    });
}

ShaderCacheState shader_cache_state() {
    ShaderCacheState s;
    if (const char* d = env("MESA_SHADER_CACHE_DISABLE");
        d && (std::strcmp(d, "true") == 0 || std::strcmp(d, "1") == 0)) {
        s.who = "disabled";
        return s;
    }
    std::string dir;
    if (const char* d = env("MESA_SHADER_CACHE_DIR"); d || (d = env("MESA_GLSL_CACHE_DIR"))) {
        dir = d;
        s.who = set_by_tracevol ? "tracevol" : "user";
    } else {
        dir = mesa_default_dir();
        s.who = "mesa default";
    }
    std::error_code ec;
    for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
         !ec && it != std::filesystem::recursive_directory_iterator() && s.files < 100000;
         it.increment(ec)) {
        // Not Mesa's index, which it makes when it opens the cache, before any entry.
        if (it->is_regular_file(ec) && it->path().filename() != "index") ++s.files;
    }
    return s;
}

}  // namespace tracevol
