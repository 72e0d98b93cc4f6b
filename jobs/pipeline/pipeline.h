// The render pipeline: field -> lines -> coherence volume -> trace volume -> frames -> outputs,
// running only the stages a spec needs, reusing cached lines and trace volumes (keyed by a
// content hash of their inputs), reporting progress, honouring cancellation within every long
// stage and holding the job to its memory limit (an estimate before it starts, a budget its
// stages charge as they grow). Every output is written to a temporary name and renamed.
// Depends on jobs/spec and the core stages.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "jobs/spec/render_spec.h"

namespace tracevol {

class GlContext;

struct PipelineProgress {
    std::string stage;
    double fraction = 0;         // of that stage, in [0, 1]
    double eta_seconds = -1;     // for that stage; -1 when unknown
    std::optional<double> time;  // a time animation's stages: the frame time they work at
};

// Which stages of a spec a run does. All stages run in every part, in the same order; a part
// skips (with its reason in the report) what another part does, so the parts of a job on a
// cluster are the stages of one render in another order (docs/cluster.md):
//   Prepare   field, lines, trace volume, normals, and the coherence a view draws, into the
//             cache (no GL, no frames);
//   Frames    the frames of PipelineOptions::frames, reading lines and volumes from the cache;
//   Finalize  lines.vtk, coherence.vti and trace.vti, reading the cache, and the videos, from
//             the frame files the frames tasks left.
// Frames and Finalize never build a cached artifact: one missing from the cache is an error.
enum class PipelinePart { All, Prepare, Frames, Finalize };

struct PipelineOptions {
    std::string out_dir = "out/render";
    PipelinePart part = PipelinePart::All;  // all but All need cache_dir
    // Where report.json goes; empty = out_dir/report.json (listed in PipelineResult::files).
    std::string report_path;
    // Frames [first, last] of the animation; empty = all. Frames equal those of a full run.
    std::optional<std::pair<int, int>> frames;
    std::string backend;  // GL backend; empty = $TRACEVOL_GL_BACKEND or auto
    // A context to render with (a server worker keeps one for its life); it is made current
    // on the calling thread. Null: the frames stage creates its own from `backend`.
    GlContext* gl_context = nullptr;
    int threads = 0;
    std::string cache_dir;                               // empty = no cache
    std::uint64_t cache_limit = std::uint64_t(2) << 30;  // bytes kept in cache_dir
    // Specs estimated above it are refused before any line is traced; the stages charge what
    // they hold to a budget of this size and stop with LimitExceeded when it would pass it.
    std::uint64_t memory_limit = kDefaultMemoryLimit;
    // Whether the field and texture files may name other files to read (NRRD detached data);
    // off for the server's jobs (ReadOptions::allow_external_files).
    bool allow_external_files = true;
    std::function<void(const PipelineProgress&)> progress;
    // Set (from any thread) to stop with Cancelled at the next check: between stages, every
    // traced line (and every 1024 steps of one), every block of a volume build, every seeding
    // iteration and every band of rows of a frame (about 0.1 s each), so within a fraction of
    // a second (docs/api.md gives measured latencies).
    const std::atomic<bool>* cancel = nullptr;
    // Report the process's peak resident memory so far after each stage (VmHWM): right for a
    // process that runs one job, as `tracevol render` does; a server running several jobs at
    // once turns it off. The kernel's high-water mark is not reset (/proc/self/clear_refs):
    // that made /usr/bin/time, and anything else reading it, see only the last stage's peak.
    bool process_rss = true;
};

struct StageReport {
    std::string name;
    bool run = false;
    bool cached = false;
    std::string why;  // why it ran, was cached or was skipped
    // In a time animation, the frame time the stage worked at (each such stage runs per time).
    std::optional<double> time;
    double seconds = 0;
    // What the job's own accounting (the memory budget) held after the stage, and the most
    // it held during it: the stages' volumes, lines and scratch, not the process's.
    std::uint64_t memory_bytes = 0, peak_memory_bytes = 0;
    // With PipelineOptions::process_rss: the process's peak resident memory up to the end of
    // the stage (VmHWM, never reset); 0 when off or unreadable.
    std::uint64_t process_peak_rss_bytes = 0;
};

// What the frames stage spent before its first pixel, part by part (report.json's frames stage,
// "parts"): the GL context, each shader variant its views draw with, the volumes made ready
// and uploaded, the appearances, and the first frame (draw and read-back).
struct FramesSetupReport {
    // The context was created on a thread while the CPU stages ran; `waited_seconds` is how
    // long the frames stage then waited for it (and for the compiles done there).
    bool context_on_thread = false;
    double context_seconds = 0, waited_seconds = 0;
    std::vector<std::pair<std::string, double>> compile_seconds;  // shader_variant_name, s
    // Mesa's on-disk cache (core/render/shader_cache.h) before the compiles: who chose its
    // folder and how many files it held (0: cold).
    std::string shader_cache;
    std::size_t shader_cache_files = 0;
    // Making or reading each view's appearance texture and its mip levels (a built-in one is
    // made once per process: 0 for a server's later jobs).
    double appearance_seconds = 0;
    double staging_seconds = 0;     // binary16 trace volume, empty-space grid, resampling
    double upload_seconds = 0;      // set_volumes: textures, l_rate and seams
    double first_frame_seconds = -1;
};

struct PipelineResult {
    std::vector<StageReport> stages;
    FramesSetupReport frames_setup;  // when the frames stage ran
    std::vector<std::string> files;  // written, relative to out_dir
    // What the field's reader did (VectorField::notes), also in the report's field.notes.
    std::vector<std::string> field_notes;
    // What the spec allows but draws badly (spec_warnings), also in the report's warnings.
    std::vector<std::string> warnings;
    std::string report_json;  // as written to report.json
};

// What each part of a spec's job would hold at most, in bytes, and which parts are held at
// once (the formulas are in docs/spec.md, "Memory"). Lines are counted at their longest; a job
// is refused when peak() passes its memory limit.
struct MemoryEstimate {
    std::uint64_t field = 0, lines = 0, coherence = 0, trace_volume = 0, normals = 0, frames = 0;
    std::uint64_t video = 0;        // the encoder's frames and lookahead (kVideoBytesPerPixel)
    std::uint64_t seeding = 0;      // automatic seeding's candidates and masks, gone with its stage
    std::uint64_t drawn_lines = 0;  // the lines refined for drawing (refine_for_drawing)
    // The stages that run, each as the parts it holds (the ones before it left, the ones after
    // it not yet made): what is alive at its most.
    struct Stage {
        const char* name;
        std::uint64_t field, lines, seeding, drawn_lines, coherence, trace_volume, normals, frames,
            video;
        std::uint64_t bytes() const;
    };
    std::vector<Stage> stages;
    // The most any stage holds, and that stage (an empty job: 0, none).
    std::uint64_t peak() const;
    const Stage* peak_stage() const;
    // "1318 MiB at the frames stage (field 3, lines 10, seeding 0, drawn lines 10, ...)"
    std::string describe() const;
};
MemoryEstimate estimate_memory(const RenderSpec& spec, Dims field_dims, const Box& field_box);

// The files of frame `frame` of the spec, relative to out_dir ("frames/frame_0007.png", or one
// per view: "frames/frame_0007_NAME.png"), PNG before EXR: those the frames stage writes
// (Written: PNG for png or a video, whose source they are; EXR for exr), or those still there
// once the outputs stage has written the videos (Kept: a video's PNG frames go unless the spec
// keeps PNG frames, output.png with output.frames).
enum class FrameFiles { Written, Kept };
std::vector<std::string> frame_files(const RenderSpec& spec, int frame,
                                     FrameFiles which = FrameFiles::Written);

// The videos of the spec, one per view, relative to out_dir: "video.mp4", or with several views
// "video_NAME.mp4" (NAME as in the frame files); none without output.video.
std::vector<std::string> video_files(const RenderSpec& spec);

// Runs the spec. Throws Error: InvalidArgument for a spec the data cannot satisfy or an
// unknown GL backend (before any stage runs), LimitExceeded for the memory estimate or when a
// stage's budget runs out (naming the stage and the amounts), Cancelled when options.cancel
// was set.
PipelineResult run_pipeline(const RenderSpec& spec, const PipelineOptions& options);

}  // namespace tracevol
