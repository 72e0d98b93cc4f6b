// Where image I/O's codec module (libtracevol_image_oiio.so, OpenImageIO) is found and when it
// is loaded: with dlopen, once per process, on first use or earlier on a thread of its own
// (start_image_io_load), so that a render's CPU stages hide the loader's ~0.3 s. Depends on
// core/image/image_codec.h and core/util/error.h.
#pragma once

#include <string>
#include <vector>

#include "core/image/image_codec.h"

namespace tracevol {

// The file name of the module, and the folders searched for it, in order: the folder of the
// running executable (/proc/self/exe: the build tree, or a copy beside the binary), then
// <that folder>/../lib/tracevol (an installed layout, bin/ and lib/tracevol/), and, in a build
// with the tests (TRACEVOL_BUILD_TESTS) and for an executable inside that build tree, the build
// tree's own copy (for the test binaries in its subfolders). No environment variable, relative
// path or working directory is consulted: whoever can set those cannot make tracevol load
// another library.
constexpr const char* kImageModuleName = "libtracevol_image_oiio.so";
std::vector<std::string> image_module_candidates();

// What loading the module cost; for report.json.
struct ImageModuleLoad {
    bool started = false;  // someone asked for it (start_image_io_load or a first use)
    bool loaded = false;
    std::string path;         // the file loaded (or tried)
    std::string library;      // "OpenImageIO 2.4.7"
    double load_seconds = 0;  // dlopen and the entry call, on whichever thread loaded it
    std::string error;        // why it failed, when it did
};

// The module's path, or Error(Io) naming every place searched, as start_image_io_load throws
// when none exists; starts nothing (for a caller that starts the load later).
std::string image_module_path();

// Starts loading the module on a thread of its own, if nothing has yet; returns at once.
// Throws Error(Io) now, naming every place searched, when no candidate exists; a
// module that exists but does not load fails at first use (image_codec_module).
void start_image_io_load();

// Waits until a load that start_image_io_load began has ended (loaded or failed); returns at
// once when none was started. Whoever starts a load calls it before the process may exit
// (ImageIoLoadWait): exit() runs the destructors that the module's libraries registered while
// the loader thread still initialises others (DCMTK asserts and aborts), so no process may
// leave main with a load half done.
void wait_for_image_io_load() noexcept;

// Calls wait_for_image_io_load when it goes out of scope, however that scope is left.
struct ImageIoLoadWait {
    ImageIoLoadWait() = default;
    ImageIoLoadWait(const ImageIoLoadWait&) = delete;
    ImageIoLoadWait& operator=(const ImageIoLoadWait&) = delete;
    ~ImageIoLoadWait() { wait_for_image_io_load(); }
};

// The codec, loaded by now: waits for a load start_image_io_load began, or loads it here.
// `waited_seconds` (optional) gets how long this call waited. Throws Error(Io) naming
// the module and what to do when it is missing, does not load, or is of another version: an
// installation problem, so the CLI exits 1 (a failed job), not 2 (bad input).
image_codec::Codec& image_codec_module(double* waited_seconds = nullptr);

// The state of the process's one load so far (never blocks).
ImageModuleLoad image_module_load();

// Loads the module at `path` into this process without keeping it as the process's codec: the
// checks of image_codec_module (the file loads, has the entry, speaks kAbiVersion), for tests.
// Throws Error(Io) as image_codec_module does.
image_codec::Codec& load_image_module_at(const std::string& path);

}  // namespace tracevol
