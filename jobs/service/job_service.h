// The job service behind `tracevol serve`: takes render jobs (a spec, and a field file the
// client uploaded), keeps them in the SQLite job store (jobs/store), runs them on a fixed pool
// of workers, each with its own GL context, through run_pipeline(), and answers status,
// listings, cancellation, outputs and metrics as JSON or Prometheus text. It knows no HTTP:
// failures are ServiceErrors with a kind that the server maps to a status code. An upload never
// makes it open another file, and no message or report a client reads names a server path
// (docs/security.md).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "jobs/cluster/slurm_chain.h"
#include "jobs/spec/render_spec.h"

namespace tracevol {

// Where accepted jobs run: on the server's own workers, or on Slurm as the chain of
// `tracevol submit --to slurm` (jobs/cluster), its folder the job's out/ in the data dir.
enum class Executor { Local, Slurm };

struct SlurmExecutorOptions {
    SlurmOptions slurm;       // pass-through sbatch options, for every chain
    int tasks = 4;            // frame ranges per chain (array tasks) ...
    int frames_per_task = 0;  // ... or frames per task, when > 0
    std::string binary;       // the tracevol the jobs run; "" = this program
    double poll_s = 1;        // how often a followed chain is looked at (squeue, progress files)
};

struct ServiceOptions {
    std::string data_dir = "tracevol-data";             // jobs.sqlite, jobs/<id>/, uploads/, cache/
    int workers = 1;                                    // fixed pool; each keeps one GL context
    int threads_per_job = 0;                            // 0: the cores divided among the workers
    std::uint64_t max_upload = std::uint64_t(1) << 30;  // bytes of one field upload
    std::int64_t max_queue = 100;                       // queued jobs; more are refused
    std::uint64_t job_memory = kDefaultMemoryLimit;     // per-job memory estimate limit
    double job_timeout_s = 3600;                        // wall time of one run
    std::string cache_dir;                              // empty: data_dir/cache
    std::uint64_t cache_limit = std::uint64_t(2) << 30;
    std::string backend;  // GL backend of the workers; empty: $TRACEVOL_GL_BACKEND or auto
    Executor executor = Executor::Local;
    // Executor::Slurm: each worker submits one job's chain and follows it (so `workers` is how
    // many jobs are in Slurm at once); the workers make no GL context.
    SlurmExecutorOptions slurm;
};

// The chain id of a server job: "tv-" and the first 8 hex digits of its UUID. The Slurm jobs'
// names are "tracevol-<chain>-prepare" etc., their comment "tracevol:<chain> job=<UUID>
// user=<owner or ->".
std::string slurm_chain_id(const std::string& job_id);

// What went wrong, for the edge to translate (HTTP: 400, 404, 409, 413, 429, 500).
enum class ServiceErrorKind { BadRequest, NotFound, Conflict, TooLarge, QueueFull, Internal };

class ServiceError : public std::runtime_error {
public:
    ServiceError(ServiceErrorKind kind, std::string code, std::string detail,
                 std::string pointer = "");
    ServiceErrorKind kind() const { return kind_; }
    const std::string& code() const { return code_; }  // "bad_spec", "not_found", ...
    const std::string& pointer() const { return pointer_; }
    // {"error": code, "detail": ..., "pointer"?: ..., "errors"?: [{pointer, message}...]}
    std::string body_json() const;
    double retry_after_s = 0;  // QueueFull: when to try again
    std::string errors_json;   // a JSON array of every spec error, when there are several

private:
    ServiceErrorKind kind_;
    std::string code_, pointer_;
};

// Who asks: the name of the token the request came with, and whether that token is an admin's.
// A user sees, lists and cancels only the jobs they submitted (another's are not_found, as if
// they did not exist); an admin sees all. The default is the server itself (tests, `wait`):
// it sees every job, and what it submits belongs to '' (the owner without named tokens).
struct Caller {
    std::string name;
    bool admin = true;
};

// One file of an uploaded series: on disk (from new_upload_path()) and the client's name for it,
// the name the spec's field.series gives it.
struct SeriesUpload {
    std::string path;
    std::string filename;
};

struct SubmitRequest {
    std::string spec_text;
    std::string field_path;      // an upload on disk (from new_upload_path()); "" = none
    std::string field_filename;  // the client's name for it: its extension picks the reader
    // The files of a series (the 'series' parts): its steps and any .pvd, by their names.
    std::vector<SeriesUpload> series;
    std::uint64_t upload_bytes = 0;
    std::string idempotency_key;  // "" = none; a key is the submitter's own
    std::string owner;            // Caller::name of the submitter
};

struct SubmitResult {
    std::string id;
    bool created = false;  // false: an earlier submission with the same Idempotency-Key
    std::string job_json;
};

// One output file to send.
struct OutputFile {
    std::string path;  // on disk
    std::string name;  // relative to the job's output folder ("frames/frame_0000.png")
    std::string content_type;
    std::string etag;  // strong, quoted: "\"<content hash>\""
    std::uint64_t size = 0;
};

struct CancelOutcome {
    bool cancelled_now = false;  // this call cancelled a queued job; false: a running one was asked
    std::string job_json;
};

struct Readiness {
    bool ready = false;
    std::string json;  // {"ready":..., "workers":[{"gl": backend, "renderer": ...} | {"error"}]}
};

class JobService {
public:
    // Opens (or creates) the data folder and its job store, takes its lock (a second server
    // on the same folder is refused), recovers from a crash (running jobs go back to the
    // queue, stray uploads and half-made job folders are removed) and starts the workers.
    // Executor::Slurm: first checks that the data folder takes a file and that sbatch runs
    // (Error(InvalidArgument) saying which is not so); a job re-run after a restart follows its
    // chain (stored in the job store) instead of submitting it again.
    explicit JobService(const ServiceOptions& options);
    // Stops the workers; running jobs stop at their next check and are queued again at the
    // next start.
    ~JobService();
    JobService(const JobService&) = delete;
    JobService& operator=(const JobService&) = delete;

    const ServiceOptions& options() const;

    // A fresh file name under data_dir/uploads for the server to stream an upload into.
    std::string new_upload_path();
    // Checks the spec (all errors with their JSON pointers) and the field (read by the field
    // readers under their memory limit), then queues the job. Takes over req.field_path: it is
    // moved into the job's folder or removed. Throws ServiceError.
    SubmitResult submit(const SubmitRequest& req);

    // Every call about one job throws not_found, worded as for an unknown id, when `who` may
    // not see it.
    std::string job_json(const std::string& id, const Caller& who = {});
    // Jobs in submission order (only `who`'s own unless an admin); state "" = all; page_token from
    // the previous page's "next_page_token" ("" = first page); limit in [1, 1000].
    std::string list_json(const std::string& state, const std::string& page_token, int limit,
                          const Caller& who = {});
    // Cancels a queued job at once, or asks a running one to stop (it stops within about a
    // second and its partial outputs are removed). Conflict if it had already finished.
    CancelOutcome cancel(const std::string& id, const Caller& who = {});

    std::string frames_json(const std::string& id, const Caller& who = {});
    // The n-th frame (in report order) of format "png" or "exr" ("" = PNG if any, else EXR).
    OutputFile frame(const std::string& id, int n, const std::string& format,
                     const Caller& who = {});
    // A file the job wrote, by its name in report.json (checked: no path leaves the folder).
    OutputFile artifact(const std::string& id, const std::string& name, const Caller& who = {});
    // Every output of a finished job, report.json last.
    std::vector<OutputFile> outputs(const std::string& id, const Caller& who = {});

    void count_upload(std::uint64_t bytes);
    void count_request(int status);
    std::string metrics_text();
    Readiness readiness();

    // Waits until the job is final or the timeout passes; returns its state name. For tests
    // and the benchmark.
    std::string wait(const std::string& id, double timeout_s);

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace tracevol
