#include "core/video/video_module.h"

#include <chrono>
#include <mutex>

#include "core/util/error.h"
#include "core/util/loadable_module.h"

namespace tracevol {

namespace {

std::string what_to_do() {
    return std::string("install ") + kVideoModuleName +
           " beside the tracevol binary or in ../lib/tracevol/ (cmake --install puts it there),"
           " or build it (cmake --build BUILD --target tracevol_video_ffmpeg); it needs FFmpeg's "
           "libraries (Debian 12: libavformat59, libavcodec59, libswscale6)";
}

struct Loader {
    std::mutex m;
    video_codec::Codec* codec = nullptr;
    VideoModuleLoad info;
};

Loader& loader() {
    static Loader l;
    return l;
}

}  // namespace

std::vector<std::string> video_module_candidates() {
#ifdef TRACEVOL_VIDEO_MODULE_BUILD_PATH
    return module_candidates(kVideoModuleName, TRACEVOL_VIDEO_MODULE_BUILD_PATH,
                             TRACEVOL_BUILD_DIR);
#else
    return module_candidates(kVideoModuleName);
#endif
}

video_codec::Codec& load_video_module_at(const std::string& path) {
    auto entry = reinterpret_cast<video_codec::EntryFunction>(
        open_module_entry(path, video_codec::kEntrySymbol, "video module", what_to_do()));
    video_codec::Codec* codec = entry(video_codec::kAbiVersion);
    if (codec == nullptr)
        throw Error(ErrorKind::Io, path,
                    "the video module was built for another version of tracevol (this one "
                    "speaks video codec ABI " +
                        std::to_string(video_codec::kAbiVersion) +
                        "): install the module built with this binary");
    return *codec;
}

std::string video_module_path() {
    return first_existing_module(kVideoModuleName, video_module_candidates(), "video module",
                                 what_to_do());
}

video_codec::Codec& video_codec_module() {
    Loader& l = loader();
    std::lock_guard<std::mutex> lock(l.m);
    if (l.codec) return *l.codec;
    const std::string path = video_module_path();
    const auto t0 = std::chrono::steady_clock::now();
    video_codec::Codec& codec = load_video_module_at(path);
    l.info.library = codec.library_version();
    l.info.load_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    l.info.path = path;
    l.info.loaded = true;
    l.codec = &codec;
    return codec;
}

VideoModuleLoad video_module_load() {
    Loader& l = loader();
    std::lock_guard<std::mutex> lock(l.m);
    return l.info;
}

}  // namespace tracevol
