#include "core/image/image_io_module.h"

#include <dlfcn.h>

#include <chrono>
#include <condition_variable>
#include <exception>
#include <fstream>
#include <mutex>
#include <thread>

#include "core/util/error.h"
#include "core/util/loadable_module.h"

namespace tracevol {

namespace {

std::string what_to_do() {
    return std::string("install ") + kImageModuleName +
           " beside the tracevol binary or in ../lib/tracevol/ (cmake --install puts it there),"
           " or build it (cmake --build BUILD --target tracevol_image_oiio); it needs "
           "OpenImageIO (Debian 12: libopenimageio2.4)";
}

// The process's one load. Its destructor (at exit) waits for a load still running, rather than
// let exit() run static destructors under a thread inside dlopen.
struct Loader {
    std::mutex m;
    std::condition_variable cv;
    bool done = false;
    image_codec::Codec* codec = nullptr;
    std::exception_ptr error;
    ImageModuleLoad info;
    std::thread thread;
    ~Loader() {
        if (thread.joinable()) thread.join();
    }
};

Loader& loader() {
    static Loader l;
    return l;
}

std::string first_existing_candidate() {
    return first_existing_module(kImageModuleName, image_module_candidates(), "image I/O module",
                                 what_to_do());
}

// The module's libraries, one dlopen each, in the order of MODULE.libs (written at build time
// by oiio/library_order.sh: each after its own dependencies). The dynamic loader holds its lock
// through a whole dlopen, and pthread_create waits for it, so a single dlopen of ~260
// libraries would hold back every thread the CPU stages start meanwhile; this way they wait
// for one library at most. Only bare sonames are taken (the loader's own search, as for the
// module's DT_NEEDED); a failure is left to the module's dlopen, which loads what is missing.
void preload_libraries(const std::string& module_path) {
    std::ifstream list(module_path + ".libs");
    for (std::string name; std::getline(list, name);) {
        if (name.empty() || name.find('/') != std::string::npos) continue;
        if (dlopen(name.c_str(), RTLD_LAZY | RTLD_LOCAL | RTLD_NODELETE) == nullptr) dlerror();
    }
}

// The load itself, run once per process: by the loader thread or by the first user.
void load_into(Loader& l, const std::string& path) {
    image_codec::Codec* codec = nullptr;
    std::exception_ptr error;
    std::string library;
    const auto t0 = std::chrono::steady_clock::now();
    try {
        preload_libraries(path);
        codec = &load_image_module_at(path);
        library = codec->library_version();
    } catch (...) {
        error = std::current_exception();
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::lock_guard<std::mutex> lock(l.m);
    l.codec = codec;
    l.error = error;
    l.info.loaded = codec != nullptr;
    l.info.library = library;
    l.info.load_seconds = seconds;
    if (error) {
        try {
            std::rethrow_exception(error);
        } catch (const std::exception& e) {
            l.info.error = e.what();
        }
    }
    l.done = true;
    l.cv.notify_all();
}

}  // namespace

std::vector<std::string> image_module_candidates() {
#ifdef TRACEVOL_IMAGE_MODULE_BUILD_PATH
    return module_candidates(kImageModuleName, TRACEVOL_IMAGE_MODULE_BUILD_PATH,
                             TRACEVOL_BUILD_DIR);
#else
    return module_candidates(kImageModuleName);
#endif
}

image_codec::Codec& load_image_module_at(const std::string& path) {
    // OpenImageIO's symbols (and its libraries', FFmpeg's and OpenCV's among them) stay out of
    // the global namespace; the module is never unloaded (loadable_module.h).
    auto entry = reinterpret_cast<image_codec::EntryFunction>(
        open_module_entry(path, image_codec::kEntrySymbol, "image I/O module", what_to_do()));
    image_codec::Codec* codec = entry(image_codec::kAbiVersion);
    if (codec == nullptr)
        throw Error(ErrorKind::Io, path,
                    "the image I/O module was built for another version of tracevol (this one "
                    "speaks image codec ABI " +
                        std::to_string(image_codec::kAbiVersion) +
                        "): install the module built with this binary");
    return *codec;
}

std::string image_module_path() { return first_existing_candidate(); }

void start_image_io_load() {
    Loader& l = loader();
    std::lock_guard<std::mutex> lock(l.m);
    if (l.info.started) return;
    const std::string path = first_existing_candidate();  // throws before anything starts
    l.info.started = true;
    l.info.path = path;
    l.thread = std::thread([&l, path] { load_into(l, path); });
}

void wait_for_image_io_load() noexcept {
    Loader& l = loader();
    std::unique_lock<std::mutex> lock(l.m);
    if (l.info.started) l.cv.wait(lock, [&] { return l.done; });
}

image_codec::Codec& image_codec_module(double* waited_seconds) {
    Loader& l = loader();
    const auto t0 = std::chrono::steady_clock::now();
    std::unique_lock<std::mutex> lock(l.m);
    if (!l.info.started) {
        l.info.path = first_existing_candidate();
        l.info.started = true;
        const std::string path = l.info.path;
        lock.unlock();
        load_into(l, path);  // others arriving now wait below
        lock.lock();
    }
    l.cv.wait(lock, [&] { return l.done; });
    if (waited_seconds != nullptr)
        *waited_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (l.error) std::rethrow_exception(l.error);
    return *l.codec;
}

ImageModuleLoad image_module_load() {
    Loader& l = loader();
    std::lock_guard<std::mutex> lock(l.m);
    return l.info;
}

}  // namespace tracevol
