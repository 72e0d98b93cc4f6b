// The render pipeline: field -> lines -> coherence volume -> trace volume -> frames -> outputs,
// running only the stages a spec needs, reusing cached lines and trace volumes (keyed by a
// content hash of their inputs), reporting progress and honouring cancellation. Every output
// is written to a temporary name and renamed. Depends on jobs/spec and the core stages.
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
    double fraction = 0;      // of that stage, in [0, 1]
    double eta_seconds = -1;  // for that stage; -1 when unknown
};

struct PipelineOptions {
    std::string out_dir = "out/render";
    // Frames [first, last] of the animation; empty = all. Frames equal those of a full run.
    std::optional<std::pair<int, int>> frames;
    std::string backend;  // GL backend; empty = $TRACEVOL_GL_BACKEND or auto
    // A context to render with (a server worker keeps one for its life); it is made current
    // on the calling thread. Null: the frames stage creates its own from `backend`.
    GlContext* gl_context = nullptr;
    int threads = 0;
    std::string cache_dir;                               // empty = no cache
    std::uint64_t cache_limit = std::uint64_t(2) << 30;  // bytes kept in cache_dir
    std::uint64_t memory_limit = kDefaultMemoryLimit;    // refuse specs estimated above it
    // Whether the field and texture files may name other files to read (NRRD detached data);
    // off for the server's jobs (ReadOptions::allow_external_files).
    bool allow_external_files = true;
    std::function<void(const PipelineProgress&)> progress;
    // Set to stop at the next check: between stages, at every seeding iteration and before
    // every frame (a trace-volume build or one batch of candidates runs to its end).
    const std::atomic<bool>* cancel = nullptr;
};

struct StageReport {
    std::string name;
    bool run = false;
    bool cached = false;
    std::string why;  // why it ran, was cached or was skipped
    double seconds = 0;
    std::uint64_t peak_rss_bytes = 0;  // of the process after the stage
};

struct PipelineResult {
    std::vector<StageReport> stages;
    std::vector<std::string> files;  // written, relative to out_dir
    std::string report_json;         // as written to report.json
};

// What the spec's volumes and frames need, in bytes (refused above options.memory_limit).
std::uint64_t estimate_memory(const RenderSpec& spec, Dims field_dims);

// Runs the spec. Throws Error: InvalidArgument for a spec the data cannot satisfy,
// LimitExceeded for the memory estimate, Cancelled when options.cancel was set.
PipelineResult run_pipeline(const RenderSpec& spec, const PipelineOptions& options);

}  // namespace tracevol
