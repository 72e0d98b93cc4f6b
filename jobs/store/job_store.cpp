#include "jobs/store/job_store.h"

#include <sqlite3.h>

#include <cmath>
#include <limits>
#include <mutex>

#include "core/util/error.h"
#include "jobs/store/uuid.h"

namespace tracevol {

std::string_view to_string(JobState state) {
    switch (state) {
        case JobState::Queued:
            return "queued";
        case JobState::Running:
            return "running";
        case JobState::Succeeded:
            return "succeeded";
        case JobState::Failed:
            return "failed";
        case JobState::Cancelled:
            return "cancelled";
    }
    return "unknown";
}

std::optional<JobState> job_state_from_string(std::string_view text) {
    for (JobState s : {JobState::Queued, JobState::Running, JobState::Succeeded, JobState::Failed,
                       JobState::Cancelled}) {
        if (to_string(s) == text) return s;
    }
    return std::nullopt;
}

bool is_final(JobState state) {
    return state == JobState::Succeeded || state == JobState::Failed ||
           state == JobState::Cancelled;
}

namespace {

// Version 1. seq is AUTOINCREMENT so that a seq is never reused, even if old jobs are deleted
// one day: it is the paging cursor clients hold. The partial unique index makes one job per
// idempotency key a database invariant, not only a property of insert()'s transaction.
constexpr const char* kSchemaV1 = R"sql(
CREATE TABLE jobs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    state TEXT NOT NULL
        CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    stage TEXT NOT NULL DEFAULT '',
    progress REAL NOT NULL DEFAULT 0,
    created_ms INTEGER NOT NULL DEFAULT 0,
    started_ms INTEGER NOT NULL DEFAULT 0,
    finished_ms INTEGER NOT NULL DEFAULT 0,
    attempts INTEGER NOT NULL DEFAULT 0,
    spec_json TEXT NOT NULL DEFAULT '',
    field_file TEXT NOT NULL DEFAULT '',
    upload_bytes INTEGER NOT NULL DEFAULT 0 CHECK (upload_bytes >= 0),
    idempotency_key TEXT NOT NULL DEFAULT '',
    request_hash TEXT NOT NULL DEFAULT '',
    cancel_requested INTEGER NOT NULL DEFAULT 0 CHECK (cancel_requested IN (0, 1)),
    error_json TEXT NOT NULL DEFAULT '',
    report_json TEXT NOT NULL DEFAULT ''
);
CREATE INDEX jobs_state_seq ON jobs (state, seq);
CREATE UNIQUE INDEX jobs_idempotency_key ON jobs (idempotency_key) WHERE idempotency_key <> '';
PRAGMA user_version = 1;
)sql";

// Version 2: each job belongs to the token name that submitted it ('' without named tokens),
// and an idempotency key is one user's: another user's equal key makes another job, and the
// first user's job is not revealed to them.
constexpr const char* kUpgradeV1ToV2 = R"sql(
ALTER TABLE jobs ADD COLUMN owner TEXT NOT NULL DEFAULT '';
DROP INDEX jobs_idempotency_key;
CREATE UNIQUE INDEX jobs_owner_idempotency_key ON jobs (owner, idempotency_key)
    WHERE idempotency_key <> '';
CREATE INDEX jobs_owner_seq ON jobs (owner, seq);
PRAGMA user_version = 2;
)sql";

// Version 3: a job run by `serve --executor slurm` keeps its Slurm chain here (chain id, then
// the job ids of each submission), written before sbatch runs and again once it answered, so
// that a restart follows the chain instead of submitting it again.
constexpr const char* kUpgradeV2ToV3 = R"sql(
ALTER TABLE jobs ADD COLUMN slurm_json TEXT NOT NULL DEFAULT '';
PRAGMA user_version = 3;
)sql";

// The order read_job() expects.
const std::string kColumns =
    "id, seq, state, stage, progress, created_ms, started_ms, finished_ms, attempts, spec_json, "
    "field_file, upload_bytes, idempotency_key, request_hash, cancel_requested, error_json, "
    "report_json, owner, slurm_json";

const std::string kSelectById = "SELECT " + kColumns + " FROM jobs WHERE id = ?1";
const std::string kSelectBySeq = "SELECT " + kColumns + " FROM jobs WHERE seq = ?1";
const std::string kSelectByKey =
    "SELECT " + kColumns + " FROM jobs WHERE idempotency_key = ?1 AND owner = ?2";
const std::string kListAll =
    "SELECT " + kColumns + " FROM jobs WHERE seq > ?1 ORDER BY seq LIMIT ?2";
const std::string kListState =
    "SELECT " + kColumns + " FROM jobs WHERE state = ?1 AND seq > ?2 ORDER BY seq LIMIT ?3";
const std::string kListOwner =
    "SELECT " + kColumns + " FROM jobs WHERE owner = ?1 AND seq > ?2 ORDER BY seq LIMIT ?3";
const std::string kListOwnerState = "SELECT " + kColumns +
                                    " FROM jobs WHERE owner = ?1 AND state = ?2 AND seq > ?3 "
                                    "ORDER BY seq LIMIT ?4";

struct StatementFinalizer {
    void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
struct DatabaseCloser {
    void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};

std::string state_text(JobState state) { return std::string(to_string(state)); }

std::string column_text(sqlite3_stmt* s, int col) {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s, col));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(s, col)))
             : std::string();
}

}  // namespace

struct JobStore::Impl {
    std::string path;
    std::unique_ptr<sqlite3, DatabaseCloser> db;
    // Prepared once, keyed by their SQL text; declared after db so they are finalized first.
    std::map<std::string, std::unique_ptr<sqlite3_stmt, StatementFinalizer>, std::less<>>
        statements;
    std::mutex mutex;  // guards db and statements

    [[noreturn]] void fail() const {
        throw Error(ErrorKind::Io, path, db ? sqlite3_errmsg(db.get()) : "out of memory");
    }

    // For constant SQL only (no values). Also for pragmas that act when they are prepared, such
    // as synchronous, which a cached statement would not apply again.
    void exec(const char* sql) {
        if (sqlite3_exec(db.get(), sql, nullptr, nullptr, nullptr) != SQLITE_OK) fail();
    }

    sqlite3_stmt* statement(std::string_view sql) {
        auto it = statements.find(sql);
        if (it != statements.end()) return it->second.get();
        sqlite3_stmt* raw = nullptr;
        if (sqlite3_prepare_v3(db.get(), sql.data(), static_cast<int>(sql.size()),
                               SQLITE_PREPARE_PERSISTENT, &raw, nullptr) != SQLITE_OK) {
            fail();
        }
        statements.emplace(std::string(sql), raw);
        return raw;
    }

    JobRecord read_job(sqlite3_stmt* s) const;
    int user_version();
    std::optional<InsertResult> insert(const JobRecord& job, std::optional<std::int64_t> room);
};

namespace {

// One use of a prepared statement: binds, steps, reads columns, and resets it on the way out so
// that the next user finds it clean (and no read lock outlives the call).
class Query {
public:
    Query(JobStore::Impl& impl, std::string_view sql) : impl_(impl), s_(impl.statement(sql)) {}
    ~Query() {
        sqlite3_reset(s_);
        sqlite3_clear_bindings(s_);
    }
    Query(const Query&) = delete;
    Query& operator=(const Query&) = delete;

    Query& bind_int(int i, std::int64_t v) {
        check(sqlite3_bind_int64(s_, i, v));
        return *this;
    }
    Query& bind_real(int i, double v) {
        check(sqlite3_bind_double(s_, i, v));
        return *this;
    }
    Query& bind_text(int i, std::string_view v) {
        check(sqlite3_bind_text64(s_, i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
        return *this;
    }
    // True while there is a row to read; false once the statement is done.
    bool step() {
        const int rc = sqlite3_step(s_);
        if (rc == SQLITE_ROW) return true;
        if (rc == SQLITE_DONE) return false;
        impl_.fail();
    }
    void run() {
        while (step()) {
        }
    }
    std::int64_t int_at(int col) const { return sqlite3_column_int64(s_, col); }
    std::string text_at(int col) const { return column_text(s_, col); }
    sqlite3_stmt* get() const { return s_; }

private:
    void check(int rc) const {
        if (rc != SQLITE_OK) impl_.fail();
    }
    JobStore::Impl& impl_;
    sqlite3_stmt* s_;
};

// BEGIN IMMEDIATE takes the write lock up front, so a read-modify-write sees no other writer
// between its read and its write, and waits (busy timeout) instead of failing with
// SQLITE_BUSY_SNAPSHOT halfway. Rolled back unless committed.
class Transaction {
public:
    explicit Transaction(JobStore::Impl& impl) : impl_(impl) {
        Query(impl_, "BEGIN IMMEDIATE").run();
    }
    ~Transaction() {
        if (open_) sqlite3_exec(impl_.db.get(), "ROLLBACK", nullptr, nullptr, nullptr);
    }
    Transaction(const Transaction&) = delete;
    Transaction& operator=(const Transaction&) = delete;
    void commit() {
        Query(impl_, "COMMIT").run();
        open_ = false;
    }

private:
    JobStore::Impl& impl_;
    bool open_ = true;
};

std::optional<JobRecord> select_one(JobStore::Impl& impl, const std::string& sql,
                                    std::string_view text) {
    Query q(impl, sql);
    q.bind_text(1, text);
    if (!q.step()) return std::nullopt;
    return impl.read_job(q.get());
}

std::optional<JobRecord> select_by_seq(JobStore::Impl& impl, std::int64_t seq) {
    Query q(impl, kSelectBySeq);
    q.bind_int(1, seq);
    if (!q.step()) return std::nullopt;
    return impl.read_job(q.get());
}

}  // namespace

JobRecord JobStore::Impl::read_job(sqlite3_stmt* s) const {
    auto text = [s](int col) { return column_text(s, col); };
    JobRecord j;
    j.id = text(0);
    j.seq = sqlite3_column_int64(s, 1);
    const std::string state = text(2);
    const std::optional<JobState> parsed = job_state_from_string(state);
    if (!parsed) throw Error(ErrorKind::Format, path, "job " + j.id + ": unknown state " + state);
    j.state = *parsed;
    j.stage = text(3);
    j.progress = sqlite3_column_double(s, 4);
    j.created_ms = sqlite3_column_int64(s, 5);
    j.started_ms = sqlite3_column_int64(s, 6);
    j.finished_ms = sqlite3_column_int64(s, 7);
    j.attempts = sqlite3_column_int(s, 8);
    j.spec_json = text(9);
    j.field_file = text(10);
    j.upload_bytes = static_cast<std::uint64_t>(sqlite3_column_int64(s, 11));
    j.idempotency_key = text(12);
    j.request_hash = text(13);
    j.cancel_requested = sqlite3_column_int(s, 14) != 0;
    j.error_json = text(15);
    j.report_json = text(16);
    j.owner = text(17);
    j.slurm_json = text(18);
    return j;
}

int JobStore::Impl::user_version() {
    Query q(*this, "PRAGMA user_version");
    return q.step() ? static_cast<int>(q.int_at(0)) : 0;
}

std::optional<JobStore::InsertResult> JobStore::Impl::insert(const JobRecord& job,
                                                             std::optional<std::int64_t> room) {
    // The id names the job's folder and its URLs, which only accept is_uuid() text.
    if (!is_uuid(job.id)) {
        throw Error(ErrorKind::InvalidArgument, "job id", "not a random_uuid(): " + job.id);
    }
    if (job.upload_bytes > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
        throw Error(ErrorKind::InvalidArgument, "upload_bytes", "too large for the job store");
    }
    Transaction tx(*this);
    if (!job.idempotency_key.empty()) {
        Query q(*this, kSelectByKey);
        q.bind_text(1, job.idempotency_key).bind_text(2, job.owner);
        if (q.step()) {
            JobRecord existing = read_job(q.get());
            tx.commit();
            return InsertResult{std::move(existing), false};
        }
    }
    if (room) {
        Query count(*this, "SELECT COUNT(*) FROM jobs WHERE state = ?1");
        count.bind_text(1, to_string(JobState::Queued));
        if (count.step() && count.int_at(0) >= *room) return std::nullopt;  // rolled back
    }
    {
        Query q(*this,
                "INSERT INTO jobs (id, state, created_ms, spec_json, field_file, upload_bytes, "
                "idempotency_key, request_hash, owner) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, "
                "?9)");
        q.bind_text(1, job.id)
            .bind_text(2, to_string(JobState::Queued))
            .bind_int(3, job.created_ms)
            .bind_text(4, job.spec_json)
            .bind_text(5, job.field_file)
            .bind_int(6, static_cast<std::int64_t>(job.upload_bytes))
            .bind_text(7, job.idempotency_key)
            .bind_text(8, job.request_hash)
            .bind_text(9, job.owner);
        q.run();
    }
    std::optional<JobRecord> stored = select_by_seq(*this, sqlite3_last_insert_rowid(db.get()));
    if (!stored) throw Error(ErrorKind::Internal, path, "inserted job " + job.id + " not found");
    tx.commit();  // durable once this returns (WAL + synchronous=FULL)
    return InsertResult{std::move(*stored), true};
}

JobStore::JobStore(const std::string& path) : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.path = path;
    sqlite3* raw = nullptr;
    const int rc =
        sqlite3_open_v2(path.c_str(), &raw,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
    m.db.reset(raw);  // closed by the deleter also when opening failed
    if (rc != SQLITE_OK) m.fail();
    sqlite3_extended_result_codes(m.db.get(), 1);
    // Other connections (a second store, the CLI) hold the write lock only for one short
    // transaction; wait for it rather than fail.
    sqlite3_busy_timeout(m.db.get(), 5000);

    // Checked before the journal mode changes anything in the file. Reading the header is also
    // where a file that is not a database fails (SQLITE_NOTADB).
    auto refuse_newer = [&m](int version) {
        if (version > kSchemaVersion) {
            throw Error(ErrorKind::Unsupported, m.path,
                        "job store schema version " + std::to_string(version) +
                            " is newer than this build knows (" + std::to_string(kSchemaVersion) +
                            "); use a newer tracevol");
        }
    };
    refuse_newer(m.user_version());

    {
        Query q(m, "PRAGMA journal_mode = WAL");
        const std::string mode = q.step() ? q.text_at(0) : "";
        if (mode != "wal") {
            throw Error(ErrorKind::Io, path, "cannot use WAL journal mode (got '" + mode + "')");
        }
    }
    // In WAL mode FULL syncs the log at every commit: a committed job survives a crash.
    m.exec("PRAGMA synchronous = FULL");

    // Another process may be creating the schema at the same moment: decide inside the lock.
    Transaction tx(m);
    const int version = m.user_version();
    refuse_newer(version);
    if (version == 0) m.exec(kSchemaV1);
    if (version <= 1) m.exec(kUpgradeV1ToV2);  // in the same transaction: all or nothing
    if (version <= 2) m.exec(kUpgradeV2ToV3);
    tx.commit();
}

JobStore::~JobStore() = default;

const std::string& JobStore::path() const { return impl_->path; }

JobStore::InsertResult JobStore::insert(const JobRecord& job) {
    std::lock_guard lock(impl_->mutex);
    return *impl_->insert(job, std::nullopt);
}

std::optional<JobStore::InsertResult> JobStore::insert_if_room(const JobRecord& job,
                                                               std::int64_t max_queued) {
    std::lock_guard lock(impl_->mutex);
    return impl_->insert(job, max_queued);
}

std::optional<JobRecord> JobStore::get(const std::string& id) const {
    std::lock_guard lock(impl_->mutex);
    return select_one(*impl_, kSelectById, id);
}

std::vector<JobRecord> JobStore::list(std::optional<JobState> state, std::int64_t after_seq,
                                      int limit, const std::optional<std::string>& owner) const {
    std::vector<JobRecord> jobs;
    if (limit <= 0) return jobs;  // SQLite reads a negative LIMIT as "no limit"
    std::lock_guard lock(impl_->mutex);
    // Two statements rather than "state = ?1 OR ?1 IS NULL", so that the filtered one can walk
    // the (state, seq) index.
    Query q(*impl_, owner ? (state ? kListOwnerState : kListOwner) : state ? kListState : kListAll);
    int i = 1;
    if (owner) q.bind_text(i++, *owner);
    if (state) q.bind_text(i++, to_string(*state));
    q.bind_int(i, after_seq);
    q.bind_int(i + 1, limit);
    while (q.step()) jobs.push_back(impl_->read_job(q.get()));
    return jobs;
}

std::optional<JobRecord> JobStore::claim_next(std::int64_t now_ms) {
    std::lock_guard lock(impl_->mutex);
    Impl& m = *impl_;
    Transaction tx(m);
    std::int64_t seq = 0;
    {
        Query q(m,
                "SELECT seq FROM jobs WHERE state = ?1 AND cancel_requested = 0 "
                "ORDER BY seq LIMIT 1");
        q.bind_text(1, to_string(JobState::Queued));
        if (!q.step()) {
            tx.commit();
            return std::nullopt;
        }
        seq = q.int_at(0);
    }
    Query(m,
          "UPDATE jobs SET state = ?1, started_ms = ?2, attempts = attempts + 1, stage = '', "
          "progress = 0 WHERE seq = ?3")
        .bind_text(1, to_string(JobState::Running))
        .bind_int(2, now_ms)
        .bind_int(3, seq)
        .run();
    std::optional<JobRecord> job = select_by_seq(m, seq);
    tx.commit();
    return job;
}

void JobStore::set_slurm(const std::string& id, const std::string& slurm_json) {
    std::lock_guard lock(impl_->mutex);
    Query(*impl_, "UPDATE jobs SET slurm_json = ?1 WHERE id = ?2")
        .bind_text(1, slurm_json)
        .bind_text(2, id)
        .run();
}

void JobStore::set_progress(const std::string& id, const std::string& stage, double progress) {
    if (!(progress >= 0)) progress = 0;  // also NaN
    if (progress > 1) progress = 1;
    std::lock_guard lock(impl_->mutex);
    Impl& m = *impl_;
    // Progress is the one frequent write and losing the last few in a crash is harmless
    // (recovery resets it), so these commits skip the fsync. The next FULL commit syncs the
    // whole log, so the order and durability of the other writes are unchanged.
    m.exec("PRAGMA synchronous = NORMAL");
    try {
        Query(m, "UPDATE jobs SET stage = ?1, progress = ?2 WHERE id = ?3 AND state = ?4")
            .bind_text(1, stage)
            .bind_real(2, progress)
            .bind_text(3, id)
            .bind_text(4, to_string(JobState::Running))
            .run();
    } catch (...) {
        sqlite3_exec(m.db.get(), "PRAGMA synchronous = FULL", nullptr, nullptr, nullptr);
        throw;
    }
    m.exec("PRAGMA synchronous = FULL");
}

bool JobStore::finish(const std::string& id, JobState state, std::int64_t now_ms,
                      const std::string& error_json, const std::string& report_json) {
    if (!is_final(state)) {
        throw Error(ErrorKind::InvalidArgument, "job " + id,
                    "finish() needs a final state, not " + state_text(state));
    }
    std::lock_guard lock(impl_->mutex);
    // One statement: its write lock is taken before it reads the state, so no transaction is
    // needed to make "only from running" atomic.
    Query(*impl_,
          "UPDATE jobs SET state = ?1, finished_ms = ?2, error_json = ?3, report_json = ?4 "
          "WHERE id = ?5 AND state = ?6")
        .bind_text(1, to_string(state))
        .bind_int(2, now_ms)
        .bind_text(3, error_json)
        .bind_text(4, report_json)
        .bind_text(5, id)
        .bind_text(6, to_string(JobState::Running))
        .run();
    return sqlite3_changes(impl_->db.get()) > 0;
}

JobStore::CancelResult JobStore::cancel(const std::string& id, std::int64_t now_ms) {
    std::lock_guard lock(impl_->mutex);
    Impl& m = *impl_;
    Transaction tx(m);
    std::optional<JobState> state;
    {
        Query q(m, "SELECT state FROM jobs WHERE id = ?1");
        q.bind_text(1, id);
        if (q.step()) state = job_state_from_string(q.text_at(0));
    }
    CancelResult result = CancelResult::NotFound;
    if (!state) {
        result = CancelResult::NotFound;
    } else if (*state == JobState::Queued) {
        Query(m, "UPDATE jobs SET state = ?1, finished_ms = ?2, error_json = ?3 WHERE id = ?4")
            .bind_text(1, to_string(JobState::Cancelled))
            .bind_int(2, now_ms)
            .bind_text(3, kCancelledBeforeStartJson)
            .bind_text(4, id)
            .run();
        result = CancelResult::Cancelled;
    } else if (*state == JobState::Running) {
        Query(m, "UPDATE jobs SET cancel_requested = 1 WHERE id = ?1").bind_text(1, id).run();
        result = CancelResult::Requested;
    } else {
        result = CancelResult::AlreadyFinished;
    }
    tx.commit();
    return result;
}

std::vector<std::string> JobStore::recover_after_restart(std::int64_t now_ms) {
    std::lock_guard lock(impl_->mutex);
    Impl& m = *impl_;
    Transaction tx(m);
    std::vector<std::string> requeued;
    {
        Query q(m, "SELECT id FROM jobs WHERE state = ?1 AND cancel_requested = 0 ORDER BY seq");
        q.bind_text(1, to_string(JobState::Running));
        while (q.step()) requeued.push_back(q.text_at(0));
    }
    Query(m,
          "UPDATE jobs SET state = ?1, finished_ms = ?2, error_json = ?3 "
          "WHERE state = ?4 AND cancel_requested = 1")
        .bind_text(1, to_string(JobState::Cancelled))
        .bind_int(2, now_ms)
        .bind_text(3, kCancelledByRestartJson)
        .bind_text(4, to_string(JobState::Running))
        .run();
    // started_ms back to 0 as for any queued job; attempts keeps counting the runs.
    Query(m,
          "UPDATE jobs SET state = ?1, stage = '', progress = 0, started_ms = 0 WHERE state = ?2")
        .bind_text(1, to_string(JobState::Queued))
        .bind_text(2, to_string(JobState::Running))
        .run();
    tx.commit();
    return requeued;
}

std::map<JobState, std::int64_t> JobStore::count_by_state() const {
    std::map<JobState, std::int64_t> counts;
    for (JobState s : {JobState::Queued, JobState::Running, JobState::Succeeded, JobState::Failed,
                       JobState::Cancelled}) {
        counts[s] = 0;
    }
    std::lock_guard lock(impl_->mutex);
    Query q(*impl_, "SELECT state, COUNT(*) FROM jobs GROUP BY state");
    while (q.step()) {
        const std::string state = q.text_at(0);
        const std::optional<JobState> parsed = job_state_from_string(state);
        if (!parsed) throw Error(ErrorKind::Format, impl_->path, "unknown job state " + state);
        counts[*parsed] = q.int_at(1);
    }
    return counts;
}

}  // namespace tracevol
