#include "jobs/service/job_service.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "core/field/builtin/analytic_field.h"
#include "core/field/field_series.h"
#include "core/field/load_field.h"
#include "core/io/atomic_file.h"
#include "core/render/gl_context.h"
#include "core/util/content_hash.h"
#include "core/util/error.h"
#include "core/util/utf8.h"
#include "jobs/cluster/queue_poller.h"
#include "jobs/cluster/slurm_chain.h"
#include "jobs/cluster/slurm_runner.h"
#include "jobs/pipeline/pipeline.h"
#include "jobs/service/service_metrics.h"
#include "jobs/spec/spec_json.h"
#include "jobs/store/job_store.h"
#include "jobs/store/uuid.h"

namespace tracevol {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

std::int64_t now_ms() {
    using namespace std::chrono;
    return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
}

// "2026-12-14T05:01:02.345Z"; null for 0 (not yet).
json iso_time(std::int64_t ms) {
    if (ms <= 0) return nullptr;
    const std::time_t s = std::time_t(ms / 1000);
    std::tm tm{};
    gmtime_r(&s, &tm);
    char b[80];
    std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                  tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, int(ms % 1000));
    return b;
}

// "20", "0.5": a limit as the operator gave it.
std::string seconds_text(double s) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", s);
    return b;
}

std::string error_body(const std::string& code, const std::string& detail,
                       const std::string& pointer = "") {
    json j = {{"error", code}, {"detail", detail}};
    if (!pointer.empty()) j["pointer"] = pointer;
    return json_text(j);
}

// The short code a failed job's error carries, by library error kind.
std::string error_code(ErrorKind kind) {
    switch (kind) {
        case ErrorKind::InvalidArgument:
            return "bad_spec";
        case ErrorKind::Format:
            return "bad_field";
        case ErrorKind::LimitExceeded:
            return "too_large";
        case ErrorKind::Unsupported:
            return "unsupported";
        case ErrorKind::Io:
            return "io_error";
        case ErrorKind::Cancelled:
            return "cancelled";
        case ErrorKind::Internal:
            return "internal";
    }
    return "internal";
}

// The kind a Slurm task's report names (to_string(ErrorKind)); none for an unknown name.
std::optional<ErrorKind> error_kind_named(const std::string& name) {
    for (ErrorKind k :
         {ErrorKind::InvalidArgument, ErrorKind::Io, ErrorKind::Format, ErrorKind::LimitExceeded,
          ErrorKind::Unsupported, ErrorKind::Cancelled, ErrorKind::Internal})
        if (name == to_string(k)) return k;
    return std::nullopt;
}

ServiceError spec_errors(const std::vector<SpecError>& errors) {
    std::string detail;
    json all = json::array();
    for (const SpecError& e : errors) {
        detail += (detail.empty() ? "" : "\n") + e.to_string();
        all.push_back({{"pointer", e.pointer}, {"message", e.message}});
    }
    ServiceError err(ServiceErrorKind::BadRequest, "bad_spec", detail, errors.front().pointer);
    err.errors_json = json_text(all);
    return err;
}

// Field files a client may upload: the formats whose one file holds the data (a detached
// .nhdr needs a second file; .raw needs a layout the spec cannot give).
const std::set<std::string> kUploadExtensions = {".vtk", ".vti",  ".vtr", ".vts",
                                                 ".vtu", ".nrrd", ".vec"};
// VTK files that name other files (multiblock, parallel pieces, collections): an upload is one
// self-contained file (docs/security.md), and the server has no archive upload.
const std::set<std::string> kReferencingExtensions = {".vtm",  ".pvti", ".pvtr",
                                                      ".pvts", ".pvtu", ".pvd"};

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

std::string content_type_of(const std::string& name) {
    const std::string ext = lower(fs::path(name).extension().string());
    if (ext == ".png") return "image/png";
    if (ext == ".exr") return "image/x-exr";
    if (ext == ".json") return "application/json";
    // Videos: a browser's <video> plays them and seeks with Range requests (docs/api.md).
    if (ext == ".mp4") return "video/mp4";
    if (ext == ".webm") return "video/webm";
    if (ext == ".vti" || ext == ".vtr" || ext == ".vts" || ext == ".vtu") return "application/xml";
    return "application/octet-stream";
}

// A name from report.json's file list, relative and inside the folder: no absolute path, no
// "..", no empty or odd components.
bool safe_relative_name(const std::string& name) {
    if (name.empty() || name.size() > 255 || name.front() == '/') return false;
    for (char c : name)
        if (c == '\\' || c == '\0' || static_cast<unsigned char>(c) < 0x20) return false;
    for (const auto& part : fs::path(name))
        if (part == ".." || part == "." || part.empty()) return false;
    return true;
}

// What a client reads instead of a path inside the server's folders.
constexpr std::string_view kServerPath = "<server path>";

// Ends a path inside a message: the paths the server makes (UUIDs, fixed names, hex hashes,
// hidden temporaries) hold none of these, while messages put them around paths
// ("PATH:line 3", "'PATH'", "[PATH]" from std::filesystem).
bool ends_path(char c) {
    return std::isspace(static_cast<unsigned char>(c)) || c == '\'' || c == '"' || c == ':' ||
           c == ',' || c == ';' || c == '(' || c == ')' || c == '[' || c == ']' || c == '<' ||
           c == '>';
}

// A message a client may read: each of `field_paths` (where the upload lies on the server)
// becomes `field_name` (the client's name for it), then any path that starts at one of
// `roots` (the server's folders) becomes kServerPath, up to where the path ends. Replacing
// too much (a sibling "/srv/data2") only hides more, so roots need no boundary check.
std::string redact_server_paths(std::string message, const std::vector<std::string>& roots,
                                const std::vector<std::string>& field_paths,
                                const std::string& field_name) {
    for (const std::string& p : field_paths) {
        if (p.empty()) continue;
        for (std::size_t at = 0; (at = message.find(p, at)) != std::string::npos;) {
            message.replace(at, p.size(), field_name);
            at += field_name.size();
        }
    }
    for (const std::string& root : roots) {
        for (std::size_t at = 0; (at = message.find(root, at)) != std::string::npos;) {
            std::size_t end = at + root.size();
            while (end < message.size() && !ends_path(message[end])) ++end;
            message.replace(at, end - at, kServerPath);
            at += kServerPath.size();
        }
    }
    return message;
}

// The same for every string in a JSON document (a stored error, a report).
void redact_json_strings(json* j, const std::vector<std::string>& roots,
                         const std::vector<std::string>& field_paths,
                         const std::string& field_name) {
    if (j->is_string()) {
        *j = redact_server_paths(j->get<std::string>(), roots, field_paths, field_name);
    } else if (j->is_structured()) {
        for (json& v : *j) redact_json_strings(&v, roots, field_paths, field_name);
    }
}

// The client's name for its upload, fit for messages and for report.json: the last component
// of the name it sent (a browser may send a whole path), at most 100 bytes cut at a character,
// control characters and bytes that are not UTF-8 each shown as '?'.
std::string upload_display_name(const std::string& filename) {
    const std::string_view last =
        std::string_view(filename).substr(filename.find_last_of("/\\") + 1);
    const std::string_view kept = prefix_of(last, 100);
    std::string name;
    for (std::size_t i = 0; i < kept.size();) {
        const std::size_t n = utf8_sequence(kept, i);
        const auto c = static_cast<unsigned char>(kept[i]);
        if (n == 0 || (n == 1 && (c < 0x20 || c == 0x7f))) {
            name += '?';
            ++i;
        } else {
            name.append(kept, i, n);
            i += n;
        }
    }
    if (kept.size() < last.size()) name += "...";
    return name.empty() ? "the uploaded field" : name;
}

// An absolute, normalised folder without a trailing separator, so that every path the server
// builds from it starts with the same text (what redact_server_paths looks for).
fs::path absolute_folder(const std::string& folder) {
    std::error_code ec;
    fs::path p = fs::absolute(folder, ec);
    if (ec) p = folder;
    p = p.lexically_normal();
    if (!p.has_filename() && p.has_parent_path() && p != p.root_path()) p = p.parent_path();
    return p;
}

// The job folder's file holding the client's name for the upload (for run-time messages).
constexpr const char* kUploadNameFile = "upload_name";

// That name, or a neutral one for a job submitted before it was kept.
std::string read_upload_name(const fs::path& folder) {
    std::ifstream in(folder / kUploadNameFile, std::ios::binary);
    std::string name(256, '\0');
    in.read(name.data(), std::streamsize(name.size()));
    name.resize(std::size_t(in.gcount()));
    return upload_display_name(name);
}

// Mesa's on-disk shader cache goes under the data folder rather than $HOME/.cache, so that
// what jobs write stays in the folder the operator gave. Mesa reads the variables when the
// first GL context is made, so this runs before the workers start; an operator's own setting
// (in the environment when the first service started) is kept.
void put_shader_cache_under(const fs::path& data) {
    static const bool operator_set = std::getenv("MESA_SHADER_CACHE_DIR") != nullptr ||
                                     std::getenv("MESA_GLSL_CACHE_DIR") != nullptr;
    if (operator_set) return;
    const std::string dir = (data / "mesa-shader-cache").string();
    ::setenv("MESA_SHADER_CACHE_DIR", dir.c_str(), 1);
    ::setenv("MESA_GLSL_CACHE_DIR", dir.c_str(), 1);  // its name before Mesa 21.3
}

enum class StopReason { None, User, Timeout, Shutdown };

// Runs of one job that may be cut short by a crash or a stop before it is given up.
constexpr int kMaxAttempts = 5;

struct RunningJob {
    std::atomic<bool> cancel{false};
    std::atomic<StopReason> reason{StopReason::None};
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
};

struct WorkerStatus {
    bool started = false;  // has tried to make its GL context
    bool busy = false;
    std::string gl_backend, gl_renderer, gl_version, gl_error;
};

}  // namespace

ServiceError::ServiceError(ServiceErrorKind kind, std::string code, std::string detail,
                           std::string pointer)
    : std::runtime_error(std::move(detail)),
      kind_(kind),
      code_(std::move(code)),
      pointer_(std::move(pointer)) {}

std::string ServiceError::body_json() const {
    // The error body must never fail to be written: a detail that quotes bytes that are not
    // UTF-8 has them replaced (U+FFFD), and unparsable errors_json is left out.
    json j = {{"error", code_}, {"detail", what()}};
    if (!pointer_.empty()) j["pointer"] = pointer_;
    if (!errors_json.empty()) {
        json errors = json::parse(errors_json, nullptr, false);
        if (!errors.is_discarded()) j["errors"] = std::move(errors);
    }
    if (retry_after_s > 0) j["retry_after_s"] = retry_after_s;
    return json_text(j);
}

struct JobService::Impl {
    ServiceOptions options;
    fs::path data, jobs_dir, uploads_dir;
    // The data and cache folders, absolute and with symlinks resolved, longest first: no
    // message a client reads contains them (client_message).
    std::vector<std::string> server_roots;
    int lock_fd = -1;
    std::unique_ptr<JobStore> store;
    ServiceMetrics metrics;

    std::mutex m;
    std::condition_variable work_cv;     // a job was queued, or stopping
    std::condition_variable monitor_cv;  // stopping
    std::uint64_t generation = 0;        // bumped on each submission
    bool stopping = false;
    std::map<std::string, std::shared_ptr<RunningJob>> running;
    std::set<std::string> early_cancels;  // cancelled between claim and registration
    std::vector<WorkerStatus> workers;
    std::vector<std::thread> threads;
    std::thread monitor;
    std::map<std::string, std::string> etags;  // path -> ETag of finished outputs
    // Executor::Slurm: one squeue per --slurm-poll interval for every chain the workers follow.
    std::unique_ptr<slurm::QueuePoller> poller;

    explicit Impl(const ServiceOptions& o);
    ~Impl();
    void lock_data_dir();
    void clean_after_restart();
    void worker_main(int index);
    void monitor_main();
    void run_job(const JobRecord& job, GlContext* gl);
    void check_slurm_executor();
    void run_slurm_job(const JobRecord& job, RunningJob& rj);
    // scancel of a job's stored chain (its ids, else its jobs found by name); logged, not thrown.
    void cancel_slurm_chain(const JobRecord& job);
    // The error body of a job that failed with a library Error: its code by kind, the message
    // for a client, and the JSON pointer when the context is one. The same for a job that ran
    // here and for a Slurm chain's task that failed (its report keeps kind and context).
    std::string failed_job_error(ErrorKind kind, const std::string& what,
                                 const std::string& context, const std::string& field_path,
                                 const std::string& field_name) const;
    JobRecord require(const std::string& id, const Caller& who = {});
    json job_view(const JobRecord& r, bool with_report) const;
    std::vector<std::string> output_names(const JobRecord& r);
    OutputFile output(const JobRecord& r, const std::string& name);
    double retry_after_s();
    // `message` with the upload's server paths replaced by the client's name for it and any
    // other server path by kServerPath; everything a client reads goes through it.
    std::string client_message(const std::string& message,
                               const std::vector<std::string>& field_paths = {},
                               const std::string& field_name = "") const;
    // In a public method's catch-all: rethrows the exception being handled for a client. A
    // ServiceError goes on with its detail passed through client_message; anything else (a
    // store or disk failure) becomes Internal, likewise.
    [[noreturn]] void rethrow_for_client() const;
};

JobService::Impl::Impl(const ServiceOptions& o) : options(o) {
    if (options.workers < 1) options.workers = 1;
    if (options.threads_per_job <= 0)
        options.threads_per_job =
            std::max(1, int(std::thread::hardware_concurrency()) / options.workers);
    data = absolute_folder(options.data_dir);
    jobs_dir = data / "jobs";
    uploads_dir = data / "uploads";
    options.cache_dir = options.cache_dir.empty() ? (data / "cache").string()
                                                  : absolute_folder(options.cache_dir).string();
    for (const fs::path& root : {data, fs::path(options.cache_dir)}) {
        server_roots.push_back(root.string());
        std::error_code ec;
        const fs::path resolved = fs::weakly_canonical(root, ec);
        if (!ec && resolved != root) server_roots.push_back(absolute_folder(resolved).string());
    }
    std::sort(server_roots.begin(), server_roots.end(),
              [](const std::string& a, const std::string& b) { return a.size() > b.size(); });
    std::error_code ec;
    fs::create_directories(jobs_dir, ec);
    fs::create_directories(uploads_dir, ec);
    if (ec)
        throw Error(ErrorKind::Io, data.string(), "cannot create the data folder: " + ec.message());
    if (options.executor == Executor::Slurm) check_slurm_executor();
    lock_data_dir();
    store = std::make_unique<JobStore>((data / "jobs.sqlite").string());
    clean_after_restart();
    put_shader_cache_under(fs::absolute(data));
    if (options.executor == Executor::Slurm) {
        poller = std::make_unique<slurm::QueuePoller>();
        poller->start(options.slurm.poll_s);
    }
    workers.resize(std::size_t(options.workers));
    for (int i = 0; i < options.workers; ++i) threads.emplace_back([this, i] { worker_main(i); });
    monitor = std::thread([this] { monitor_main(); });
}

JobService::Impl::~Impl() {
    {
        std::lock_guard lk(m);
        stopping = true;
        for (auto& [id, rj] : running) {
            rj->reason = StopReason::Shutdown;
            rj->cancel = true;
        }
    }
    work_cv.notify_all();
    monitor_cv.notify_all();
    for (std::thread& t : threads) t.join();
    monitor.join();
    if (poller) poller->stop();
    store.reset();
    if (lock_fd >= 0) ::close(lock_fd);
}

// One server per data folder: two would run each job twice.
void JobService::Impl::lock_data_dir() {
    const std::string path = (data / "lock").string();
    lock_fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd < 0) throw Error(ErrorKind::Io, path, "cannot open the lock file");
    if (::flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
        ::close(lock_fd);
        lock_fd = -1;
        throw Error(ErrorKind::InvalidArgument, data.string(),
                    "another tracevol serve is using this data folder");
    }
}

// After a crash: jobs that were running go back to the queue; uploads that never became a
// job and job folders whose submission never committed are removed; a re-run starts from an
// empty output folder (in run_job).
void JobService::Impl::clean_after_restart() {
    const std::vector<std::string> requeued = store->recover_after_restart(now_ms());
    if (!requeued.empty())
        std::fprintf(stderr, "tracevol serve: %zu interrupted job(s) queued again\n",
                     requeued.size());
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(uploads_dir, ec)) fs::remove_all(e.path(), ec);
    for (const auto& e : fs::directory_iterator(jobs_dir, ec)) {
        const std::string name = e.path().filename().string();
        if (!is_uuid(name) || !store->get(name)) fs::remove_all(e.path(), ec);
    }
}

void JobService::Impl::worker_main(int index) {
    std::unique_ptr<GlContext> gl;
    WorkerStatus status;
    // With Executor::Slurm the chain's tasks draw on the compute nodes; the workers only follow.
    if (options.executor != Executor::Slurm) {
        try {
            GlContextOptions go;
            go.backend = options.backend;
            gl = create_gl_context(go);
            status.gl_backend = gl->info().backend;
            status.gl_renderer = gl->info().renderer;
            status.gl_version = gl->info().version;
        } catch (const std::exception& e) {
            status.gl_error = e.what();  // jobs with frames will fail with the same error
        }
    }
    status.started = true;
    {
        std::lock_guard lk(m);
        workers[std::size_t(index)] = status;
    }
    for (;;) {
        std::uint64_t seen;
        {
            std::lock_guard lk(m);
            if (stopping) break;
            seen = generation;
        }
        std::optional<JobRecord> job;
        try {
            job = store->claim_next(now_ms());
        } catch (const std::exception& e) {
            // The store is unusable for now (disk full, locked): say so, wait, try again.
            std::fprintf(stderr, "tracevol serve: worker %d: %s\n", index, e.what());
            std::this_thread::sleep_for(std::chrono::seconds(1));
            continue;
        }
        if (!job) {
            std::unique_lock lk(m);
            work_cv.wait_for(lk, std::chrono::milliseconds(500),
                             [&] { return stopping || generation != seen; });
            continue;
        }
        {
            std::lock_guard lk(m);
            workers[std::size_t(index)].busy = true;
        }
        try {
            run_job(*job, gl.get());
        } catch (const std::exception& e) {  // the store failed while finishing the job
            std::fprintf(stderr, "tracevol serve: job %s: %s\n", job->id.c_str(), e.what());
            std::lock_guard lk(m);
            running.erase(job->id);
        }
        std::lock_guard lk(m);
        workers[std::size_t(index)].busy = false;
    }
    gl.reset();  // on the thread where it is current
}

// Enforces the wall-time limit: a job past it is stopped like a cancelled one.
void JobService::Impl::monitor_main() {
    std::unique_lock lk(m);
    const auto limit = std::chrono::duration<double>(options.job_timeout_s);
    while (!stopping) {
        monitor_cv.wait_for(lk, std::chrono::milliseconds(100));
        const auto now = std::chrono::steady_clock::now();
        for (auto& [id, rj] : running)
            if (!rj->cancel && now - rj->start > limit) {
                rj->reason = StopReason::Timeout;
                rj->cancel = true;
            }
    }
}

void JobService::Impl::run_job(const JobRecord& job, GlContext* gl) {
    auto rj = std::make_shared<RunningJob>();
    {
        std::lock_guard lk(m);
        running[job.id] = rj;
        if (early_cancels.erase(job.id)) {
            rj->reason = StopReason::User;
            rj->cancel = true;
        }
        if (stopping) {
            rj->reason = StopReason::Shutdown;
            rj->cancel = true;
        }
    }
    if (options.executor == Executor::Slurm) {
        // slurmctld unreachable, the store busy: the job stays this worker's, tried again (from
        // the store's latest word on its chain) until it is over or the server stops.
        for (;;) {
            try {
                const std::optional<JobRecord> now = store->get(job.id);
                if (now && is_final(now->state)) break;
                run_slurm_job(now.value_or(job), *rj);
                break;
            } catch (const std::exception& e) {
                std::fprintf(stderr, "tracevol serve: job %s: %s; trying again\n", job.id.c_str(),
                             e.what());
            }
            for (int i = 0; i < 40 && !(rj->cancel && rj->reason == StopReason::Shutdown); ++i)
                std::this_thread::sleep_for(std::chrono::milliseconds(50));
            if (rj->cancel && rj->reason == StopReason::Shutdown) break;
        }
        std::lock_guard lk(m);
        running.erase(job.id);
        return;
    }
    const fs::path folder = jobs_dir / job.id, out = folder / "out";
    std::error_code ec;
    fs::remove_all(out, ec);  // a re-run after a crash starts clean
    if (job.attempts > kMaxAttempts) {
        // A job that took the server down each time would otherwise do so forever.
        store->finish(job.id, JobState::Failed, now_ms(),
                      error_body("internal", "the server stopped during each of the last " +
                                                 std::to_string(kMaxAttempts) +
                                                 " runs of this job; not trying again"),
                      "");
        metrics.count_finished(JobState::Failed);
        std::lock_guard lk(m);
        running.erase(job.id);
        return;
    }
    std::string stage;
    // The upload as the pipeline reads it, and the client's name for it in messages.
    const std::string field_path = job.field_file.empty() ? "" : (folder / job.field_file).string();
    const std::string field_name = read_upload_name(folder);
    auto finish = [&](JobState state, const std::string& error, const std::string& report) {
        store->finish(job.id, state, now_ms(), error, report);
        metrics.count_finished(state);
    };
    try {
        RenderSpec spec = parse_render_spec(job.spec_json, "spec");
        if (spec.field.is_series() && spec.field.series.kind != SeriesKind::Builtin) {
            // The uploaded series' folder: its steps found in it again, confined to it.
            throw_spec_errors(resolve_field_series(&spec, field_path), "spec");
        } else if (spec.field.is_series()) {
            throw_spec_errors(resolve_field_series(&spec), "spec");
        } else if (!job.field_file.empty()) {
            spec.field.source = field_path;
        }
        PipelineOptions po;
        po.allow_external_files = false;  // an upload must not make the server open a file
        po.out_dir = out.string();
        po.backend = options.backend;
        po.gl_context = gl;
        po.threads = options.threads_per_job;
        po.cache_dir = options.cache_dir;
        po.cache_limit = options.cache_limit;
        po.memory_limit = options.job_memory;
        po.cancel = &rj->cancel;
        po.process_rss = false;  // the process's peak is every worker's, not this job's
        auto last_write = std::chrono::steady_clock::now();
        po.progress = [&](const PipelineProgress& p) {
            // At most a few writes a second, but every stage change.
            const auto now = std::chrono::steady_clock::now();
            if (p.stage == stage && p.fraction < 1 &&
                now - last_write < std::chrono::milliseconds(250))
                return;
            stage = p.stage;
            last_write = now;
            try {
                store->set_progress(job.id, p.stage, p.fraction);
            } catch (const std::exception&) {
                // Progress is advisory: a busy or full disk must not fail the job.
            }
        };
        const PipelineResult r = run_pipeline(spec, po);
        for (const StageReport& s : r.stages)
            if (s.run) metrics.add_stage(s.name, s.seconds);
        metrics.add_job_seconds(
            std::chrono::duration<double>(std::chrono::steady_clock::now() - rj->start).count());
        // The report's resolved spec names the field where the server keeps it: the client
        // reads its own file name instead, in the stored report and in report.json.
        std::string report = r.report_json;
        json doc = json::parse(report, nullptr, false);
        if (!doc.is_discarded()) {
            const json before = doc;
            redact_json_strings(&doc, server_roots, {field_path}, field_name);
            if (doc != before) {
                report = json_text(doc, 2) + "\n";
                write_file_atomically((out / "report.json").string(),
                                      [&](std::ostream& o) { o << report; });
            }
        }
        finish(JobState::Succeeded, "", report);
    } catch (const Error& e) {
        fs::remove_all(out, ec);  // no partial outputs
        if (e.kind() == ErrorKind::Cancelled) {
            // run_pipeline's Cancelled names the stage it stopped in (or was about to start),
            // also when no progress was reported yet.
            if (!e.context().empty()) stage = e.context();
            switch (rj->reason.load()) {
                case StopReason::Shutdown:
                    break;  // stays running: queued again at next start
                case StopReason::Timeout:
                    finish(JobState::Failed,
                           error_body("timeout", "stopped after the wall-time limit of " +
                                                     seconds_text(options.job_timeout_s) +
                                                     " s (in stage " + stage + ")"),
                           "");
                    break;
                default:
                    finish(JobState::Cancelled,
                           error_body("cancelled", "cancelled while running (stage " + stage + ")"),
                           "");
            }
        } else {
            finish(JobState::Failed,
                   failed_job_error(e.kind(), e.what(), e.context(), field_path, field_name), "");
        }
    } catch (const std::exception& e) {
        fs::remove_all(out, ec);
        finish(JobState::Failed,
               error_body("internal", client_message(e.what(), {field_path}, field_name)), "");
    }
    std::lock_guard lk(m);
    running.erase(job.id);
}

// ---- Executor::Slurm: the job as the chain of `tracevol submit --to slurm` ----------------

std::string slurm_chain_id(const std::string& job_id) { return "tv-" + job_id.substr(0, 8); }

namespace {

// The names sbatch_argv gives the chain's jobs.
std::vector<std::string> chain_job_names(const std::string& chain) {
    std::vector<std::string> names;
    for (ChainJob j : {ChainJob::Prepare, ChainJob::Frames, ChainJob::Finalize})
        names.push_back("tracevol-" + chain + "-" + to_string(j));
    return names;
}

}  // namespace

void JobService::Impl::check_slurm_executor() {
    // The compute nodes write the outputs into the data folder: it must take files (that they
    // see it too only a job on them can tell; docs/cluster.md).
    std::error_code ec;
    fs::create_directories(jobs_dir, ec);
    const fs::path probe = jobs_dir / (".write-test-" + random_uuid());
    {
        std::ofstream o(probe);
        o << "tracevol\n";
        o.close();
        if (!o)
            throw Error(ErrorKind::InvalidArgument, data.string(),
                        "--executor slurm: cannot write into the data folder; give a --data-dir "
                        "that this server can write and every compute node sees (NFS, Lustre, "
                        "GPFS, ...)");
    }
    fs::remove(probe, ec);
    const slurm::CommandResult r = slurm::run_command({"sbatch", "--version"});
    if (r.status != 0)
        throw Error(ErrorKind::InvalidArgument, "sbatch",
                    r.status == 127 ? "--executor slurm: sbatch is not on PATH: run the server on "
                                      "a Slurm login or submit node"
                                    : "--executor slurm: `sbatch --version` failed: " +
                                          slurm::trim(r.err.empty() ? r.out : r.err));
    if (options.slurm.binary.empty()) options.slurm.binary = slurm::self_binary();
}

void JobService::Impl::cancel_slurm_chain(const JobRecord& job) {
    try {
        std::vector<std::string> ids;
        const json rec =
            json::parse(job.slurm_json.empty() ? "{}" : job.slurm_json, nullptr, false);
        if (rec.is_object() && rec.contains("jobs"))
            for (const auto& [k, v] : rec["jobs"].items())
                if (v.is_string()) ids.push_back(v);
        if (ids.empty())  // submitted, its ids not stored yet: by the jobs' names
            for (const slurm::QueueEntry& e :
                 slurm::squeue_by_names(chain_job_names(slurm_chain_id(job.id))))
                if (slurm::active_state(e.state)) ids.push_back(slurm::base_job_id(e.id));
        slurm::scancel(ids);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "tracevol serve: job %s: scancel: %s\n", job.id.c_str(), e.what());
    }
}

void JobService::Impl::run_slurm_job(const JobRecord& job, RunningJob& rj) {
    const fs::path folder = jobs_dir / job.id, out = folder / "out";
    const std::string chain_id = slurm_chain_id(job.id);
    const std::string field_path = job.field_file.empty() ? "" : (folder / job.field_file).string();
    const std::string field_name = read_upload_name(folder);
    auto finish = [&](JobState state, const std::string& error, const std::string& report) {
        store->finish(job.id, state, now_ms(), error, report);
        metrics.count_finished(state);
    };
    auto fail = [&](const std::string& code, const std::string& detail) {
        finish(JobState::Failed, error_body(code, client_message(detail, {field_path}, field_name)),
               "");
    };
    auto report_is_ours = [&] {
        const auto r = slurm::read_json((out / "report.json").string());
        return r && r->contains("cluster") && (*r)["cluster"].value("id", "") == chain_id;
    };

    // 1. The chain: the stored one (a restart follows it), else what Slurm has under its names
    // (a crash between sbatch and the store's write), else a new one.
    json rec = json::parse(job.slurm_json.empty() ? "null" : job.slurm_json, nullptr, false);
    json jobs = rec.is_object() && rec.contains("jobs") ? rec["jobs"] : json();
    if (jobs.is_null() && rec.is_object()) {
        // chain.json has the ids once sbatch answered; the queue has them from the moment it did.
        if (auto c = slurm::read_json(slurm::chain_file(out.string()));
            c && c->value("id", "") == chain_id && !(*c)["submissions"].empty() &&
            !(*c)["submissions"][0]["jobs"].empty())
            jobs = (*c)["submissions"][0]["jobs"];
        if (jobs.is_null()) {
            std::map<std::string, std::string> found;  // part -> id
            for (const slurm::QueueEntry& e : slurm::squeue_by_names(chain_job_names(chain_id)))
                found[e.name.substr(e.name.rfind('-') + 1)] = slurm::base_job_id(e.id);
            if (found.count("finalize")) {
                jobs = json::object();
                for (const auto& [k, v] : found) jobs[k] = v;
            } else if (!found.empty()) {
                // Part of a chain (the crash came between two sbatch calls): end it, start over.
                std::vector<std::string> ids;
                for (const auto& [k, v] : found) ids.push_back(v);
                std::fprintf(stderr, "tracevol serve: job %s: ending a half-submitted chain (%s)\n",
                             job.id.c_str(), slurm::join(ids, " ").c_str());
                slurm::scancel(ids);
                for (int i = 0; i < 100; ++i) {
                    bool active = false;
                    for (const slurm::QueueEntry& e : slurm::squeue(ids))
                        active |= slurm::active_state(e.state);
                    if (!active) break;
                    std::this_thread::sleep_for(std::chrono::milliseconds(200));
                }
            } else if (report_is_ours()) {
                jobs = json::object();  // over long ago (gone from the queue): its report says how
            }
        }
        if (!jobs.is_null()) {
            rec["jobs"] = jobs;
            store->set_slurm(job.id, rec.dump());
        }
    }
    if (jobs.is_null() && rj.cancel) {  // cancelled before its chain was submitted
        if (rj.reason.load() != StopReason::Shutdown)
            finish(JobState::Cancelled, error_body("cancelled", "cancelled before it started"), "");
        return;
    }
    if (jobs.is_null()) {
        std::error_code ec;
        fs::remove_all(out, ec);  // a fresh chain starts from an empty folder
        RenderSpec spec;
        try {
            spec = parse_render_spec(job.spec_json, "spec");
            // A builtin series' frames follow from its times (uploaded series are refused).
            throw_spec_errors(resolve_field_series(&spec), "spec");
        } catch (const Error& e) {
            fail("bad_spec", e.what());
            return;
        }
        ChainPlan plan;
        plan.id = chain_id;
        plan.out_dir = out.string();
        plan.binary = options.slurm.binary;
        plan.workdir = folder.string();
        plan.slurm = options.slurm.slurm;
        plan.label = "job=" + job.id + " user=" + (job.owner.empty() ? "-" : job.owner);
        const std::vector<FrameRange> tasks =
            split_frames(spec.animation.frames, std::max(1, options.slurm.tasks),
                         std::max(0, options.slurm.frames_per_task));
        // Stored before sbatch runs: a crash from here on is found again by the jobs' names.
        rec = {{"chain", chain_id}};
        store->set_slurm(job.id, rec.dump());
        try {
            jobs = slurm::submit_new_chain(
                plan, (folder / "spec.json").string(),
                field_path.empty() ? std::nullopt : std::optional<std::string>(field_path), tasks,
                {{"allow_external_files", false},
                 {"server_job", job.id},
                 {"owner", job.owner},
                 {"memory_limit", options.job_memory}});  // --job-memory, as a local run
        } catch (const std::exception& e) {
            // Nothing of it is in the queue (sbatch_chain cancelled what it had submitted).
            store->set_slurm(job.id, "");
            fail("slurm_refused", e.what());
            return;
        }
        rec["jobs"] = jobs;
        store->set_slurm(job.id, rec.dump());
        std::fprintf(stderr, "tracevol serve: job %s: Slurm chain %s, jobs %s\n", job.id.c_str(),
                     chain_id.c_str(), jobs.dump().c_str());
    }

    // 2. Follow it until no job of it is pending or running: the queue from the shared poller
    // (one squeue for every chain the server follows), each of its polls once.
    const std::string out_s = out.string();
    std::string stage;
    double fraction = -1;
    std::uint64_t seen_poll = 0;
    struct Untrack {
        slurm::QueuePoller& p;
        const std::string& key;
        ~Untrack() { p.untrack(key); }
    } untrack{*poller, job.id};
    for (;;) {
        if (rj.cancel) {
            const StopReason why = rj.reason.load();
            if (why == StopReason::Shutdown) return;  // stays running: followed again at next start
            cancel_slurm_chain(store->get(job.id).value_or(job));
            if (why == StopReason::Timeout)
                fail("timeout", "stopped after the wall-time limit of " +
                                    seconds_text(options.job_timeout_s) +
                                    " s (Slurm jobs cancelled)");
            else
                finish(JobState::Cancelled,
                       error_body("cancelled",
                                  "cancelled while running (stage " +
                                      (stage.empty() ? std::string("queued in Slurm") : stage) +
                                      "; Slurm jobs cancelled)"),
                       "");
            return;
        }
        bool over = false;
        std::optional<json> report;
        std::string line;
        try {
            const slurm::Json chain = slurm::load_chain(out_s);
            poller->track(job.id, slurm::chain_job_ids(chain, true));
            const auto polled = poller->next(job.id, seen_poll, [&] { return rj.cancel.load(); });
            if (!polled) continue;  // cancelled: the top of the loop ends the chain
            seen_poll = polled->generation;
            if (polled->error) {  // slurmctld restarting: say so, look again at the next poll
                std::fprintf(stderr, "tracevol serve: job %s: squeue: %s\n", job.id.c_str(),
                             polled->error->c_str());
                continue;
            }
            const slurm::ChainState st = slurm::chain_state(chain, out_s, polled->entries);
            if (!st.stage.empty() && (st.stage != stage || st.fraction != fraction)) {
                stage = st.stage;
                fraction = st.fraction;
                store->set_progress(job.id, stage, fraction);
            }
            over = !st.active;
            line = st.line;
            if (st.report) report = json::parse(st.report->dump());
        } catch (const std::exception& e) {
            // The chain's folder unreadable (a file server's hiccup): say so, look again.
            std::fprintf(stderr, "tracevol serve: job %s: %s\n", job.id.c_str(), e.what());
            const auto until = std::chrono::steady_clock::now() +
                               std::chrono::duration<double>(std::max(0.05, options.slurm.poll_s));
            while (!rj.cancel && std::chrono::steady_clock::now() < until)
                std::this_thread::sleep_for(std::chrono::milliseconds(50));
            continue;
        }
        if (over && !(report && report->value("status", "") == "ok")) {
            // DELETE scancels the chain before it flags this follower: its end is the cancel's.
            const auto now = store->get(job.id);
            if (rj.cancel || (now && now->cancel_requested)) {
                if (!rj.cancel) rj.reason = StopReason::User;
                rj.cancel = true;
                continue;
            }
        }
        if (over) {
            if (report && report->value("status", "") == "ok") {
                // The report names the field where the server keeps it: the client's name instead.
                redact_json_strings(&*report, server_roots, {field_path}, field_name);
                const std::string text = json_text(*report, 2) + "\n";
                write_file_atomically((out / "report.json").string(),
                                      [&](std::ostream& o) { o << text; });
                finish(JobState::Succeeded, "", text);
            } else if (report) {
                // A task that failed with a library error: the error a local run gives (a bad
                // field's byte, a limit), as the task's report kept it. Else (finalize found
                // frames missing, a report without a kind) the chain's own failure.
                const json failed = report->value("failed", json::object());
                const std::optional<ErrorKind> kind =
                    error_kind_named(failed.value("error_kind", std::string()));
                if (kind)
                    finish(JobState::Failed,
                           failed_job_error(*kind, report->value("error", std::string()),
                                            failed.value("error_context", std::string()),
                                            field_path, field_name),
                           "");
                else
                    fail("chain_failed",
                         "the Slurm chain failed: " + report->value("error", std::string()));
            } else {
                fail("chain_failed",
                     "the Slurm jobs ended without a report (cancelled outside the server, or a "
                     "node failed): " +
                         line);
            }
            return;
        }
    }
}

std::string JobService::Impl::failed_job_error(ErrorKind kind, const std::string& what,
                                               const std::string& context,
                                               const std::string& field_path,
                                               const std::string& field_name) const {
    // A context that starts with '/' is a JSON pointer unless it is a server path.
    const bool pointer =
        context.rfind('/', 0) == 0 && client_message(context, {field_path}, field_name) == context;
    return error_body(error_code(kind), client_message(what, {field_path}, field_name),
                      pointer ? context : "");
}

JobRecord JobService::Impl::require(const std::string& id, const Caller& who) {
    std::optional<JobRecord> r;
    if (is_uuid(id)) r = store->get(id);
    // Another user's job is "no job", word for word: its id must not leak that it exists.
    if (r && !who.admin && r->owner != who.name) r.reset();
    if (!r) throw ServiceError(ServiceErrorKind::NotFound, "not_found", "no job " + id);
    return *r;
}

json JobService::Impl::job_view(const JobRecord& r, bool with_report) const {
    const std::string url = "/v1/jobs/" + r.id;
    json j = {{"id", r.id},
              {"url", url},
              {"state", std::string(to_string(r.state))},
              {"stage", r.stage.empty() ? json(nullptr) : json(r.stage)},
              {"progress", r.progress},
              {"created", iso_time(r.created_ms)},
              {"started", iso_time(r.started_ms)},
              {"finished", iso_time(r.finished_ms)},
              {"attempts", r.attempts},
              {"upload_bytes", r.upload_bytes}};
    if (!r.owner.empty()) j["owner"] = r.owner;  // with named tokens: who submitted it
    if (r.cancel_requested && !is_final(r.state)) j["cancel_requested"] = true;
    if (!r.error_json.empty()) j["error"] = json::parse(r.error_json);
    if (r.state == JobState::Succeeded) {
        j["links"] = {{"frames", url + "/frames"},
                      {"archive", url + "/archive"},
                      {"report", url + "/artifacts/report.json"}};
        if (with_report && !r.report_json.empty()) j["report"] = json::parse(r.report_json);
    }
    return j;
}

std::vector<std::string> JobService::Impl::output_names(const JobRecord& r) {
    if (r.state != JobState::Succeeded) {
        throw ServiceError(
            ServiceErrorKind::Conflict, "no_outputs",
            "job " + r.id + " is " + std::string(to_string(r.state)) +
                (is_final(r.state) ? " and has no outputs" : ": outputs come when it succeeds"));
    }
    std::vector<std::string> names;
    const json report = json::parse(r.report_json, nullptr, false);
    if (report.is_object() && report.contains("files") && report["files"].is_array())
        for (const json& f : report["files"])
            if (f.is_string() && safe_relative_name(f.get<std::string>()))
                names.push_back(f.get<std::string>());
    names.push_back("report.json");  // the report lists what it describes, not itself
    return names;
}

OutputFile JobService::Impl::output(const JobRecord& r, const std::string& name) {
    OutputFile f;
    f.name = name;
    f.path = (jobs_dir / r.id / "out" / name).string();
    f.content_type = content_type_of(name);
    std::error_code ec;
    f.size = fs::file_size(f.path, ec);
    if (ec)
        throw ServiceError(ServiceErrorKind::NotFound, "not_found", "output " + name + " is gone");
    {
        std::lock_guard lk(m);
        if (auto it = etags.find(f.path); it != etags.end()) {
            f.etag = it->second;
            return f;
        }
    }
    // Hashed outside the lock (an EXR can be large); outputs of a finished job never change.
    f.etag = "\"" + ContentHash().add_file(f.path).hex() + "\"";
    std::lock_guard lk(m);
    if (etags.size() >= 100000) etags.clear();  // a bound, not a policy: they are cheap to redo
    etags.emplace(f.path, f.etag);
    return f;
}

// When a refused client should try again: when the first running job is expected to end
// (the mean run time so far, less how long it has run), which frees a place in the queue.
double JobService::Impl::retry_after_s() {
    const double mean = metrics.mean_job_seconds(5.0);
    double soonest = mean;
    {
        std::lock_guard lk(m);
        const auto now = std::chrono::steady_clock::now();
        for (const auto& [id, rj] : running)
            soonest =
                std::min(soonest, mean - std::chrono::duration<double>(now - rj->start).count());
    }
    return std::clamp(std::ceil(soonest), 1.0, 3600.0);
}

std::string JobService::Impl::client_message(const std::string& message,
                                             const std::vector<std::string>& field_paths,
                                             const std::string& field_name) const {
    return redact_server_paths(message, server_roots, field_paths, field_name);
}

void JobService::Impl::rethrow_for_client() const {
    try {
        throw;
    } catch (const ServiceError& e) {
        const std::string detail = client_message(e.what());
        if (detail == e.what()) throw;
        ServiceError redacted(e.kind(), e.code(), detail, e.pointer());
        redacted.retry_after_s = e.retry_after_s;
        redacted.errors_json = e.errors_json;
        throw redacted;
    } catch (const std::exception& e) {
        throw ServiceError(ServiceErrorKind::Internal, "internal", client_message(e.what()));
    }
}

namespace {

// The folder an uploaded series stays in: in the job's folder once submitted.
constexpr const char* kSeriesFolder = "series";

// Whether the client's name of a series file may name it in the job's folder: one plain
// component (no folder, no '..', not hidden), printable, of an uploadable format or a .pvd.
std::string series_name_problem(const std::string& name) {
    if (name.empty()) return "has no file name";
    if (name.size() > 255) return "is longer than 255 characters";
    for (char c : name)
        if (c == '/' || c == '\\' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
            return "is not a plain file name (no folders, no control characters)";
    // The spec names the files, and a spec is UTF-8; so is everything report.json holds.
    if (first_invalid_utf8(name) != std::string_view::npos) return "is not UTF-8";
    if (name.front() == '.') return "starts with '.'";
    const std::string ext = lower(fs::path(name).extension().string());
    if (ext != ".pvd" && !kUploadExtensions.count(ext))
        return "is not a .vtk, .vti, .vtr, .vts, .vtu, .nrrd (data attached), .vec or .pvd file";
    return "";
}

// An uploaded series' files, moved under their names into a folder of their own (removed again
// unless release()d: the submission failed).
struct StagedSeries {
    fs::path folder;
    bool keep = false;
    ~StagedSeries() {
        std::error_code ec;
        if (!keep && !folder.empty()) fs::remove_all(folder, ec);
    }
};

}  // namespace

JobService::JobService(const ServiceOptions& options) : impl_(std::make_unique<Impl>(options)) {}
JobService::~JobService() = default;

const ServiceOptions& JobService::options() const { return impl_->options; }

std::string JobService::new_upload_path() {
    return (impl_->uploads_dir / (random_uuid() + ".part")).string();
}

SubmitResult JobService::submit(const SubmitRequest& req) try {
    Impl& s = *impl_;
    std::string field_path = req.field_path;
    struct RemoveOnExit {
        std::string* path;
        ~RemoveOnExit() {
            std::error_code ec;
            if (!path->empty()) fs::remove(*path, ec);
        }
    } remove_upload{&field_path};
    // The series' uploads not yet staged (staged ones go with the staging folder).
    std::vector<std::string> series_uploads;
    for (const SeriesUpload& u : req.series) series_uploads.push_back(u.path);
    struct RemoveAllOnExit {
        std::vector<std::string>* paths;
        ~RemoveAllOnExit() {
            std::error_code ec;
            for (const std::string& p : *paths) fs::remove(p, ec);
        }
    } remove_series{&series_uploads};
    StagedSeries staged;

    // 1. The spec: every error at once, each with its pointer.
    std::vector<SpecError> errors;
    json doc;
    try {
        doc = parse_spec_text(req.spec_text, "spec", &errors);
    } catch (const Error& e) {
        throw ServiceError(ServiceErrorKind::BadRequest, "bad_spec", e.what());
    }
    RenderSpec spec;
    for (SpecError& e : check_render_spec(doc, &spec)) errors.push_back(std::move(e));
    if (!errors.empty()) throw spec_errors(errors);

    // 2. The server reads no file a spec names, only what was uploaded with it.
    const bool uploaded = !field_path.empty();
    // A series of files names the files uploaded with it ('series' parts); a builtin series
    // needs none.
    const bool file_series =
        spec.field.is_series() && spec.field.series.kind != SeriesKind::Builtin;
    if (!req.series.empty() && !file_series)
        errors.push_back({"/field",
                          "the request uploads a series ('series' parts); name its files "
                          "in field.series"});
    if (file_series && (uploaded || req.series.empty()))
        errors.push_back(
            {"/field/series", uploaded ? "upload a series' files as 'series' parts, not as 'field'"
                                       : "names files; upload each as a 'series' part of a "
                                         "multipart/form-data request"});
    if (file_series && s.options.executor == Executor::Slurm)
        errors.push_back({"/field/series",
                          "this server runs its jobs through Slurm, which does not take an "
                          "uploaded series yet; use a builtin field, or render the series with "
                          "tracevol submit --to slurm"});
    if (file_series) {
        // Errors above first: nothing is staged for a request that is refused anyway.
    } else if (!uploaded && !is_builtin_name(spec.field.source))
        errors.push_back({"/field/source",
                          "names a file; upload the field as the 'field' part of a "
                          "multipart/form-data request, or name a builtin field"});
    if (spec.lines.source == LinesSource::File)
        errors.push_back(
            {"/lines/file", "the server reads no lines files; use automatic seeding or seeds"});
    for (std::size_t i = 0; i < spec.views.size(); ++i)
        if (!spec.views[i].appearance.file.empty())
            errors.push_back({"/views/" + std::to_string(i) + "/appearance",
                              "the server reads no texture files; use a builtin appearance"});
    if (!errors.empty()) throw spec_errors(errors);

    // 3. The field, read here so that a bad one is refused now, not after a wait in the queue.
    Box box;
    Dims dims{0, 0, 0};
    std::string ext;
    const std::string field_name =
        file_series ? std::string(kSeriesFolder) : upload_display_name(req.field_filename);
    if (file_series) {
        // Each file under its own name in a folder of the request's own; the series is found
        // there, confined to it (no folder, '..' or link leads out), and every step read.
        staged.folder = s.uploads_dir / (random_uuid() + ".series");
        fs::create_directories(staged.folder);
        for (std::size_t i = 0; i < req.series.size(); ++i) {
            const std::string& name = req.series[i].filename;
            const std::string problem = series_name_problem(name);
            if (!problem.empty())
                throw ServiceError(ServiceErrorKind::BadRequest, "bad_field",
                                   "series file '" + upload_display_name(name) + "' " + problem);
            if (fs::exists(staged.folder / name))
                throw ServiceError(ServiceErrorKind::BadRequest, "bad_field",
                                   "series file '" + name + "' is uploaded twice");
            fs::rename(req.series[i].path, staged.folder / name);
            series_uploads[i].clear();
        }
        const std::vector<std::string> staged_paths{staged.folder.string()};
        try {
            errors = resolve_field_series(&spec, staged.folder.string());
            if (!errors.empty()) {
                for (SpecError& e : errors)
                    e.message = s.client_message(e.message, staged_paths, field_name);
                throw spec_errors(errors);
            }
            ReadOptions ro;
            ro.memory_limit = std::min(spec.field.max_memory, s.options.job_memory);
            ro.array_name = spec.field.array;
            ro.resample = spec.field.resample;
            ro.allow_external_files = false;  // an upload must not make the server open a file
            const FieldSeries series(spec.field.steps, ro);
            box = series.bounds();
            dims = series.dims();
        } catch (const Error& e) {
            const bool big = e.kind() == ErrorKind::LimitExceeded;
            throw ServiceError(big ? ServiceErrorKind::TooLarge : ServiceErrorKind::BadRequest,
                               big ? "field_too_large" : "bad_field",
                               s.client_message(e.what(), staged_paths, field_name));
        }
    } else if (uploaded) {
        ext = lower(fs::path(req.field_filename).extension().string());
        if (kReferencingExtensions.count(ext))
            throw ServiceError(
                ServiceErrorKind::BadRequest, "bad_field",
                "field file '" + field_name + "': a " + ext +
                    " file names its pieces in other files, and an upload is one "
                    "self-contained file; merge the pieces (ParaView: Filters > Merge Blocks) "
                    "and upload the .vtu, or upload one piece (.vti, .vtr, .vts, .vtu), or "
                    "resample onto an image (Resample To Image) and upload the .vti");
        if (!kUploadExtensions.count(ext))
            throw ServiceError(
                ServiceErrorKind::BadRequest, "bad_field",
                "field file '" + field_name +
                    "': upload a .vtk, .vti, .vtr, .vts, .vtu, .nrrd (data attached) or .vec "
                    "file");
        const std::string named = field_path.substr(0, field_path.size() - 5) + ext;  // .part
        fs::rename(field_path, named);
        field_path = named;
        try {
            ReadOptions ro;
            ro.memory_limit = std::min(spec.field.max_memory, s.options.job_memory);
            ro.array_name = spec.field.array;
            ro.resample = spec.field.resample;
            ro.allow_external_files = false;  // an upload must not make the server open a file
            const VectorField f = read_field_file(field_path, ro);
            box = f.bounds();
            dims = f.dims();
        } catch (const Error& e) {
            // Name the client's file, not the server's upload path.
            const bool big = e.kind() == ErrorKind::LimitExceeded;
            throw ServiceError(big ? ServiceErrorKind::TooLarge : ServiceErrorKind::BadRequest,
                               big ? "field_too_large" : "bad_field",
                               s.client_message(e.what(), {field_path}, field_name));
        }
    } else {
        try {
            const BuiltinSpec b = parse_builtin_spec(spec.field.source);
            const auto f = make_analytic_field(b.name, b.params);
            box = f->bounds();
            const int n = f->default_resolution();
            dims = b.dims == Dims{} ? Dims{n, n, n} : b.dims;
        } catch (const Error& e) {
            throw ServiceError(ServiceErrorKind::BadRequest, "bad_spec", e.what(), "/field/source");
        }
    }
    if (spec.field.is_series() && !file_series) {  // a builtin series: its steps and frames
        errors = resolve_field_series(&spec);
        if (!errors.empty()) throw spec_errors(errors);
    }
    errors = resolve_field_box(&spec, box, dims);
    if (!errors.empty()) throw spec_errors(errors);
    const MemoryEstimate need = estimate_memory(spec, dims, box);
    if (need.peak() > s.options.job_memory)
        throw ServiceError(ServiceErrorKind::TooLarge, "job_too_large",
                           "the spec needs about " + need.describe() + ", more than the server's " +
                               std::to_string(s.options.job_memory >> 20) + " MiB per job");

    // 4. Into the job's folder, then into the store: a crash between the two leaves a folder
    // without a job, which the next start removes; the client got no answer and retries.
    JobRecord rec;
    rec.id = random_uuid();
    rec.created_ms = now_ms();
    rec.spec_json = req.spec_text;
    rec.upload_bytes = req.upload_bytes;
    rec.idempotency_key = req.idempotency_key;
    rec.owner = req.owner;
    ContentHash h;
    h.add(req.spec_text);
    if (uploaded) h.add_file(field_path);
    for (const SeriesUpload& u : req.series)
        h.add(u.filename).add_file((staged.folder / u.filename).string());
    rec.request_hash = h.hex();
    const fs::path folder = s.jobs_dir / rec.id;
    fs::create_directories(folder);
    write_file_atomically((folder / "spec.json").string(),
                          [&](std::ostream& o) { o << req.spec_text; });
    if (file_series) {
        // field_file names the series' folder; the run finds the steps in it again.
        rec.field_file = kSeriesFolder;
        write_file_atomically((folder / kUploadNameFile).string(),
                              [&](std::ostream& o) { o << field_name; });
        fs::rename(staged.folder, folder / kSeriesFolder);
        staged.folder.clear();
    } else if (uploaded) {
        rec.field_file = "field" + ext;
        write_file_atomically((folder / kUploadNameFile).string(),
                              [&](std::ostream& o) { o << field_name; });
        fs::rename(field_path, folder / rec.field_file);
        field_path.clear();
    }
    std::optional<JobStore::InsertResult> r = s.store->insert_if_room(rec, s.options.max_queue);
    std::error_code ec;
    if (!r || !r->inserted) fs::remove_all(folder, ec);
    if (!r) {
        ServiceError e(
            ServiceErrorKind::QueueFull, "queue_full",
            "the queue holds " + std::to_string(s.options.max_queue) + " jobs; try again later");
        e.retry_after_s = s.retry_after_s();
        throw e;
    }
    if (!r->inserted && r->job.request_hash != rec.request_hash)
        throw ServiceError(ServiceErrorKind::Conflict, "idempotency_key_reused",
                           "Idempotency-Key '" + req.idempotency_key +
                               "' was used for a different request (job " + r->job.id + ")");
    if (r->inserted) {
        std::lock_guard lk(s.m);
        ++s.generation;
    }
    s.work_cv.notify_one();
    return {r->job.id, r->inserted, json_text(s.job_view(r->job, false))};
} catch (...) {
    impl_->rethrow_for_client();
}

std::string JobService::job_json(const std::string& id, const Caller& who) try {
    return json_text(impl_->job_view(impl_->require(id, who), true));
} catch (...) {
    impl_->rethrow_for_client();
}

std::string JobService::list_json(const std::string& state, const std::string& page_token,
                                  int limit, const Caller& who) try {
    std::optional<JobState> filter;
    if (!state.empty()) {
        filter = job_state_from_string(state);
        if (!filter)
            throw ServiceError(
                ServiceErrorKind::BadRequest, "bad_query",
                "state '" + state + "' is not queued, running, succeeded, failed or cancelled");
    }
    std::int64_t after = 0;
    if (!page_token.empty()) {
        const bool digits =
            page_token.size() < 19 && std::all_of(page_token.begin(), page_token.end(), ::isdigit);
        if (!digits)
            throw ServiceError(ServiceErrorKind::BadRequest, "bad_query",
                               "page_token '" + page_token + "' is not one this server gave");
        after = std::stoll(page_token);
    }
    if (limit < 1 || limit > 1000)
        throw ServiceError(ServiceErrorKind::BadRequest, "bad_query", "limit must be in [1, 1000]");
    std::vector<JobRecord> rows = impl_->store->list(
        filter, after, limit + 1, who.admin ? std::nullopt : std::optional<std::string>(who.name));
    json j = {{"jobs", json::array()}, {"next_page_token", nullptr}};
    const bool more = int(rows.size()) > limit;
    if (more) rows.resize(std::size_t(limit));
    for (const JobRecord& r : rows) j["jobs"].push_back(impl_->job_view(r, false));
    if (more) j["next_page_token"] = std::to_string(rows.back().seq);
    return json_text(j);
} catch (...) {
    impl_->rethrow_for_client();
}

CancelOutcome JobService::cancel(const std::string& id, const Caller& who) try {
    Impl& s = *impl_;
    const JobRecord before = s.require(id, who);
    CancelOutcome out;
    switch (s.store->cancel(before.id, now_ms())) {
        case JobStore::CancelResult::NotFound:
            throw ServiceError(ServiceErrorKind::NotFound, "not_found", "no job " + id);
        case JobStore::CancelResult::AlreadyFinished: {
            const JobRecord r = s.require(id);
            throw ServiceError(ServiceErrorKind::Conflict, "already_finished",
                               "job " + id + " already " + std::string(to_string(r.state)));
        }
        case JobStore::CancelResult::Requested: {
            // At once, not only when the follower next looks: a server that dies now must not
            // leave the chain running.
            if (s.options.executor == Executor::Slurm) s.cancel_slurm_chain(s.require(id));
            std::lock_guard lk(s.m);
            auto it = s.running.find(id);
            if (it == s.running.end()) {
                s.early_cancels.insert(id);
            } else {
                it->second->reason = StopReason::User;
                it->second->cancel = true;
            }
            break;
        }
        case JobStore::CancelResult::Cancelled: {
            // Queued again after a restart, its chain may be in Slurm: scancel it first.
            if (s.options.executor == Executor::Slurm && !before.slurm_json.empty())
                s.cancel_slurm_chain(before);
            std::error_code ec;  // it never ran: its upload is not needed any more
            for (const auto& e : fs::directory_iterator(s.jobs_dir / id, ec))
                if (e.path().filename() != "spec.json") fs::remove_all(e.path(), ec);
            out.cancelled_now = true;
            break;
        }
    }
    out.job_json = job_json(id, who);
    return out;
} catch (...) {
    impl_->rethrow_for_client();
}

std::string JobService::frames_json(const std::string& id, const Caller& who) try {
    const JobRecord r = impl_->require(id, who);
    json frames = json::array();
    std::map<std::string, int> index;  // per format
    for (const std::string& name : impl_->output_names(r)) {
        if (name.rfind("frames/", 0) != 0) continue;
        const OutputFile f = impl_->output(r, name);
        const std::string format = lower(fs::path(name).extension().string()).substr(1);
        const int n = index[format]++;
        frames.push_back({{"index", n},
                          {"format", format},
                          {"name", name},
                          {"url", "/v1/jobs/" + id + "/frames/" + std::to_string(n) +
                                      (format == "exr" ? "?format=exr" : "")},
                          {"content_type", f.content_type},
                          {"bytes", f.size},
                          {"etag", f.etag}});
    }
    return json({{"id", id}, {"frames", frames}}).dump();
} catch (...) {
    impl_->rethrow_for_client();
}

OutputFile JobService::frame(const std::string& id, int n, const std::string& format,
                             const Caller& who) try {
    const JobRecord r = impl_->require(id, who);
    if (!format.empty() && format != "png" && format != "exr")
        throw ServiceError(ServiceErrorKind::BadRequest, "bad_query", "format must be png or exr");
    std::map<std::string, std::vector<std::string>> by_format;
    for (const std::string& name : impl_->output_names(r))
        if (name.rfind("frames/", 0) == 0)
            by_format[lower(fs::path(name).extension().string()).substr(1)].push_back(name);
    const std::string f = !format.empty() ? format : by_format.count("png") ? "png" : "exr";
    const std::vector<std::string>& list = by_format[f];
    if (n < 0 || n >= int(list.size()))
        throw ServiceError(ServiceErrorKind::NotFound, "not_found",
                           "job " + id + " has " + std::to_string(list.size()) + " " + f +
                               " frames; there is no frame " + std::to_string(n));
    return impl_->output(r, list[std::size_t(n)]);
} catch (...) {
    impl_->rethrow_for_client();
}

OutputFile JobService::artifact(const std::string& id, const std::string& name,
                                const Caller& who) try {
    const JobRecord r = impl_->require(id, who);
    const std::vector<std::string> names = impl_->output_names(r);
    if (!safe_relative_name(name) || std::find(names.begin(), names.end(), name) == names.end())
        throw ServiceError(ServiceErrorKind::NotFound, "not_found",
                           "job " + id + " wrote no file named '" + name + "'");
    return impl_->output(r, name);
} catch (...) {
    impl_->rethrow_for_client();
}

std::vector<OutputFile> JobService::outputs(const std::string& id, const Caller& who) try {
    const JobRecord r = impl_->require(id, who);
    std::vector<OutputFile> files;
    for (const std::string& name : impl_->output_names(r)) files.push_back(impl_->output(r, name));
    return files;
} catch (...) {
    impl_->rethrow_for_client();
}

void JobService::count_upload(std::uint64_t bytes) { impl_->metrics.add_upload(bytes); }
void JobService::count_request(int status) { impl_->metrics.count_request(status); }

std::string JobService::metrics_text() try {
    Impl& s = *impl_;
    int busy = 0;
    {
        std::lock_guard lk(s.m);
        for (const WorkerStatus& w : s.workers) busy += w.busy;
    }
    return s.metrics.text(s.store->count_by_state(), int(s.workers.size()), busy);
} catch (...) {
    impl_->rethrow_for_client();
}

Readiness JobService::readiness() {
    Impl& s = *impl_;
    std::lock_guard lk(s.m);
    json workers = json::array();
    bool all_started = true, any_gl = false;
    const bool slurm = s.options.executor == Executor::Slurm;
    for (const WorkerStatus& w : s.workers) {
        all_started &= w.started;
        any_gl |= !w.gl_backend.empty() || slurm;  // on Slurm the compute nodes draw
        if (slurm)
            workers.push_back({{"state", !w.started ? "starting"
                                         : w.busy   ? "busy"
                                                    : "idle"},
                               {"executor", "slurm"}});
        else if (!w.started)
            workers.push_back({{"state", "starting"}});
        else if (!w.gl_error.empty())
            workers.push_back({{"state", "no_gl"}, {"error", s.client_message(w.gl_error)}});
        else
            workers.push_back({{"state", w.busy ? "busy" : "idle"},
                               {"gl",
                                {{"backend", w.gl_backend},
                                 {"renderer", w.gl_renderer},
                                 {"version", w.gl_version}}}});
    }
    Readiness r;
    r.ready = all_started && any_gl && !s.stopping;
    r.json = json({{"ready", r.ready}, {"workers", workers}}).dump();
    return r;
}

std::string JobService::wait(const std::string& id, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
        const JobRecord r = impl_->require(id);
        if (is_final(r.state) || std::chrono::steady_clock::now() > end)
            return std::string(to_string(r.state));
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
}

}  // namespace tracevol
