// Where tracevol's run-time modules (libtracevol_image_oiio.so, libtracevol_video_ffmpeg.so:
// the libraries a process maps only when it needs them) are looked for, and how one is opened:
// dlopen with RTLD_LOCAL, then its one entry symbol. Depends on <dlfcn.h> and core/util/error.h.
#pragma once

#include <string>
#include <vector>

namespace tracevol {

// The folders searched for module `file_name`, in order: the folder of the running executable
// (/proc/self/exe: the build tree, or a copy beside the binary), then <that folder>/../lib/
// tracevol (an installed layout, bin/ and lib/tracevol/), and `build_copy` (the build tree's
// own file, for the test binaries in its subfolders) when it is not empty and the executable
// lies inside `build_dir`. No environment variable, relative path or working directory is
// consulted: whoever can set those cannot make tracevol load another library.
std::vector<std::string> module_candidates(const std::string& file_name,
                                           const std::string& build_copy = "",
                                           const std::string& build_dir = "");

// The first candidate that is a regular file; throws Error(Io, file_name) naming every place
// searched, then `what_to_do`, when there is none.
std::string first_existing_module(const std::string& file_name,
                                  const std::vector<std::string>& candidates,
                                  const std::string& what, const std::string& what_to_do);

// Opens the module at `path` (RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE: its libraries' symbols stay
// out of the global namespace, and it is never unloaded, so LeakSanitizer can still name it)
// and returns the address of `entry_symbol`. Throws Error(Io, path) saying "cannot load the
// WHAT (dlerror); WHAT_TO_DO", or "not a WHAT of tracevol (no symbol ...)".
void* open_module_entry(const std::string& path, const char* entry_symbol, const std::string& what,
                        const std::string& what_to_do);

}  // namespace tracevol
