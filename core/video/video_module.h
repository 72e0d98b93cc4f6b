// Where the video encoder module (libtracevol_video_ffmpeg.so, FFmpeg) is found and when it is
// loaded: with dlopen, once per process, the first time a video is written, so that a process
// that writes none never maps libavcodec through it. Depends on core/video/video_codec.h and
// core/util/loadable_module.h.
#pragma once

#include <string>
#include <vector>

#include "core/video/video_codec.h"

namespace tracevol {

// The module's file name; searched as loadable_module.h's module_candidates says (beside the
// executable, ../lib/tracevol, and in a build with the tests this build tree's copy).
constexpr const char* kVideoModuleName = "libtracevol_video_ffmpeg.so";
std::vector<std::string> video_module_candidates();

// What loading the module cost; for report.json.
struct VideoModuleLoad {
    bool loaded = false;
    std::string path;         // the file loaded
    std::string library;      // "libavformat 59.27.100, libavcodec 59.37.100, libswscale 6.7.100"
    double load_seconds = 0;  // dlopen and the entry call
};

// The file video_codec_module would load, without loading it: for a job to fail at its start,
// not after its frames, when the module is missing. Throws as video_codec_module does.
std::string video_module_path();

// The codec, loading it on the first call (others wait for that one). Throws Error(Io) naming
// the module and what to do when it is missing, does not load, or is of another version: an
// installation problem, so the CLI exits 1 (a failed job), not 2 (bad input). A failed load is
// tried again by the next call.
video_codec::Codec& video_codec_module();

// The process's load so far (never blocks); loaded is false until one succeeded.
VideoModuleLoad video_module_load();

// Loads the module at `path` without keeping it as the process's codec: the checks of
// video_codec_module (the file loads, has the entry, speaks kAbiVersion), for tests.
video_codec::Codec& load_video_module_at(const std::string& path);

}  // namespace tracevol
