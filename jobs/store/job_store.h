// The job server's persistent job store: one SQLite database (WAL, synchronous=FULL) in the
// data dir holding every job's state, so that a server killed at any moment loses no submitted
// job. Depends on SQLite (private to the .cpp) and core/util/error.h.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tracevol {

enum class JobState { Queued, Running, Succeeded, Failed, Cancelled };

std::string_view to_string(JobState state);                            // "queued", "running", ...
std::optional<JobState> job_state_from_string(std::string_view text);  // nullopt if unknown
bool is_final(JobState state);  // succeeded, failed, cancelled

struct JobRecord {
    std::string id;        // random_uuid()
    std::int64_t seq = 0;  // insertion order, set by insert(); the paging cursor
    JobState state = JobState::Queued;
    std::string stage;    // current pipeline stage, "" before it starts
    double progress = 0;  // fraction of that stage, [0, 1]
    std::int64_t created_ms = 0, started_ms = 0, finished_ms = 0;  // Unix ms; 0 = not yet
    int attempts = 0;        // times a worker has started it (a re-run after a crash counts)
    std::string spec_json;   // the spec text as submitted
    std::string field_file;  // uploaded field's file name inside the job folder; "" = builtin/none
    std::uint64_t upload_bytes = 0;
    std::string idempotency_key;  // "" = none
    std::string request_hash;     // hash of what was submitted, to tell a retry from a new request
    bool cancel_requested = false;
    std::string error_json;   // {"error":..., "detail":..., "pointer":...} when failed/cancelled
    std::string report_json;  // report.json text when succeeded; "" otherwise
    std::string owner;        // the token name that submitted it; "" = no named tokens
    std::string slurm_json;   // serve --executor slurm: {"chain": id, "jobs": {...}}; "" = none

    bool operator==(const JobRecord&) const = default;
};

// error_json of a job cancelled while still queued.
inline constexpr std::string_view kCancelledBeforeStartJson =
    R"({"error":"cancelled","detail":"cancelled before it started"})";
// error_json of a running job whose cancel was requested but which the server's restart stopped
// before the worker finished it.
inline constexpr std::string_view kCancelledByRestartJson =
    R"({"error":"cancelled","detail":"the server restarted before the cancelled job stopped"})";

class JobStore {
public:
    // The schema version this build writes and reads (PRAGMA user_version).
    static constexpr int kSchemaVersion = 3;

    // Opens or creates the database at path (journal_mode=WAL, synchronous=FULL, 5 s busy
    // timeout); a version-1 database gains the owner column (its jobs owned by ''), a version-2
    // one the slurm_json column (empty). A database with
    // a newer schema than this build knows is refused with Error(Unsupported, path, ...) before
    // anything in it is changed. SQLite failures (also a file that is not a database) are Error(Io,
    // path, sqlite message), here and in every method.
    explicit JobStore(const std::string& path);
    ~JobStore();
    JobStore(const JobStore&) = delete;
    JobStore& operator=(const JobStore&) = delete;

    // Every method may be called from any thread: one connection behind a mutex. Several stores
    // (or processes) may open the same file; read-modify-write steps take BEGIN IMMEDIATE.

    const std::string& path() const;

    struct InsertResult {
        JobRecord job;
        bool inserted = false;
    };
    // Inserts a queued job (id, created_ms, spec_json, field_file, upload_bytes, idempotency_key,
    // request_hash and owner come from the argument; the rest start fresh). If idempotency_key
    // is not empty and a job of the same owner with that key exists, nothing is inserted and
    // that job is returned with inserted=false (the caller compares request_hash). Atomic: two
    // threads or processes inserting the same key get one job. Returns once the insert is durable.
    InsertResult insert(const JobRecord& job);
    // Inserts only if fewer than max_queued jobs are queued (checked in the same transaction);
    // nullopt when the queue is full. An existing idempotency key is returned even when full.
    std::optional<InsertResult> insert_if_room(const JobRecord& job, std::int64_t max_queued);

    std::optional<JobRecord> get(const std::string& id) const;
    // Jobs in insertion order with seq > after_seq, at most limit (none if limit <= 0),
    // optionally only those in one state, and only those of one owner.
    std::vector<JobRecord> list(std::optional<JobState> state, std::int64_t after_seq, int limit,
                                const std::optional<std::string>& owner = std::nullopt) const;

    // Atomically takes the oldest queued job that is not cancel_requested: state running,
    // started_ms = now_ms, attempts + 1, stage "" and progress 0. nullopt when none is queued.
    std::optional<JobRecord> claim_next(std::int64_t now_ms);
    // The Slurm chain of a job (any state), durable when it returns.
    void set_slurm(const std::string& id, const std::string& slurm_json);
    // Progress of a running job, clamped to [0, 1] (no-op for a job that is not running).
    void set_progress(const std::string& id, const std::string& stage, double progress);
    // Running -> final state (succeeded, failed or cancelled; anything else is
    // Error(InvalidArgument)) with finished_ms, error_json, report_json. Returns false if the
    // job was not running (e.g. it was already finished, or is unknown).
    bool finish(const std::string& id, JobState state, std::int64_t now_ms,
                const std::string& error_json, const std::string& report_json);

    enum class CancelResult { Cancelled, Requested, AlreadyFinished, NotFound };
    // Queued -> cancelled at once (Cancelled; finished_ms = now_ms, error_json
    // kCancelledBeforeStartJson); running -> cancel_requested (Requested, also when asked again:
    // the worker stops it and calls finish(Cancelled)); final -> AlreadyFinished; unknown ->
    // NotFound.
    CancelResult cancel(const std::string& id, std::int64_t now_ms);

    // Startup crash recovery: every running job goes back to queued (stage "", progress 0,
    // started_ms 0; attempts keeps its count), except one with cancel_requested, which becomes
    // cancelled (finished_ms = now_ms, error_json kCancelledByRestartJson). Returns the ids
    // requeued, oldest first.
    std::vector<std::string> recover_after_restart(std::int64_t now_ms);

    // Number of jobs in each state; all five states are present (zero if none).
    std::map<JobState, std::int64_t> count_by_state() const;

    // The connection, defined in job_store.cpp (declared public only so that the helpers there
    // can name it).
    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace tracevol
