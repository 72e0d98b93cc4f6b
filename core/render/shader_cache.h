// Mesa's on-disk shader cache, used deliberately: tracevol points it at a folder of its own
// (under the artifact cache, or a server's data dir) instead of Mesa's default under $HOME, so
// a second render of the same views links and JIT-compiles nothing again. Mesa reads the
// variables when it opens a screen (the first context), so they are set before that.
// Depends on nothing but the C++ library.
#pragma once

#include <cstddef>
#include <string>

namespace tracevol {

// Sets MESA_SHADER_CACHE_DIR (and MESA_GLSL_CACHE_DIR, its name before Mesa 20) to `dir`,
// unless the user set either. Empty `dir`: nothing. Call it once, before any thread starts
// (setenv is not safe against another thread's getenv) and before the first GL context; a
// later call changes nothing.
void use_shader_cache_dir(const std::string& dir);

// Makes the folder use_shader_cache_dir set, with its parents (Mesa makes only the last
// level); nothing where the user chose the folder or none was set. create_gl_context calls it
// before every context; it works once per process and is safe from any thread.
void make_shader_cache_dir();

// Where the cache is and what it held, for a report. `who`: "tracevol" (use_shader_cache_dir
// set it), "user" (the environment named a folder), "mesa default" or "disabled"
// (MESA_SHADER_CACHE_DISABLE). `files`: the entries under its folder (regular files but Mesa's
// index, which a context makes before it stores anything), up to 100000; 0 for "disabled". No path: a server's report goes to clients.
struct ShaderCacheState {
    std::string who;
    std::size_t files = 0;
};
ShaderCacheState shader_cache_state();

}  // namespace tracevol
