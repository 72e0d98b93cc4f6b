#include "jobs/store/job_store.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <ostream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/testing/scratch_dir.h"
#include "core/util/error.h"
#include "jobs/store/uuid.h"

namespace tracevol {

// So that a failed EXPECT_EQ on two records shows them.
void PrintTo(const JobRecord& j, std::ostream* os) {
    *os << "{id " << j.id << ", seq " << j.seq << ", " << to_string(j.state) << ", stage '"
        << j.stage << "' " << j.progress << ", created " << j.created_ms << ", started "
        << j.started_ms << ", finished " << j.finished_ms << ", attempts " << j.attempts
        << ", spec " << j.spec_json << ", field '" << j.field_file << "' " << j.upload_bytes
        << ", key '" << j.idempotency_key << "', hash '" << j.request_hash << "', cancel "
        << j.cancel_requested << ", error '" << j.error_json << "', report '" << j.report_json
        << "', owner '" << j.owner << "'}";
}

namespace {

namespace fs = std::filesystem;

JobRecord new_job(int n, std::string key = "") {
    JobRecord j;
    j.id = random_uuid();
    j.created_ms = 1'700'000'000'000 + n;
    j.spec_json = R"({"version": 1, "n": )" + std::to_string(n) + "}";
    j.idempotency_key = std::move(key);
    j.request_hash = "hash-" + std::to_string(n);
    return j;
}

std::vector<std::string> ids_of(const std::vector<JobRecord>& jobs) {
    std::vector<std::string> ids;
    for (const JobRecord& j : jobs) ids.push_back(j.id);
    return ids;
}

// Runs f, which must throw tracevol::Error, and returns that error.
Error error_from(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e;
    }
    ADD_FAILURE() << "no tracevol::Error was thrown";
    return Error(ErrorKind::Internal, "", "");
}

// Runs sql on the database file directly, bypassing the store (to fake other versions).
std::string sqlite_query(const std::string& path, const std::string& sql) {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    std::string result;
    char* message = nullptr;
    const int rc = sqlite3_exec(
        db, sql.c_str(),
        [](void* out, int, char** values, char**) {
            *static_cast<std::string*>(out) = values[0] ? values[0] : "";
            return 0;
        },
        &result, &message);
    EXPECT_EQ(rc, SQLITE_OK) << (message ? message : "");
    sqlite3_free(message);
    sqlite3_close(db);
    return result;
}

// Runs body(0) ... body(n - 1) on n threads at once and returns what they threw (an exception
// escaping a thread would end the whole test binary).
std::vector<std::string> run_threads(int n, const std::function<void(int)>& body) {
    std::mutex mutex;
    std::vector<std::string> errors;
    std::vector<std::thread> threads;
    for (int t = 0; t < n; ++t) {
        threads.emplace_back([&, t] {
            try {
                body(t);
            } catch (const std::exception& e) {
                std::lock_guard lock(mutex);
                errors.push_back(e.what());
            }
        });
    }
    for (std::thread& t : threads) t.join();
    return errors;
}

class JobStoreTest : public test_support::ScratchDirTest {
protected:
    std::string db_path() const { return (dir_ / "jobs.sqlite").string(); }
};

TEST_F(JobStoreTest, InsertAndGetRoundTripEveryField) {
    JobStore store(db_path());
    JobRecord job = new_job(1, "key-1");
    job.spec_json = "{\"version\": 1,\n \"title\": \"quote \\\" and ünïcödé\"}";
    job.field_file = "field.vti";
    job.upload_bytes = 5'000'000'000'000;  // beyond 32 bits
    job.request_hash = "sha256:0123abcd";
    // What insert() sets itself, whatever the argument says.
    job.seq = 77;
    job.state = JobState::Failed;
    job.stage = "lines";
    job.progress = 0.5;
    job.started_ms = 5;
    job.finished_ms = 6;
    job.attempts = 3;
    job.cancel_requested = true;
    job.error_json = "{}";
    job.report_json = "{}";

    const JobStore::InsertResult r = store.insert(job);
    EXPECT_TRUE(r.inserted);
    JobRecord expected = job;
    expected.seq = r.job.seq;
    expected.state = JobState::Queued;
    expected.stage = "";
    expected.progress = 0;
    expected.started_ms = expected.finished_ms = 0;
    expected.attempts = 0;
    expected.cancel_requested = false;
    expected.error_json = expected.report_json = "";
    EXPECT_GT(r.job.seq, 0);
    EXPECT_EQ(r.job, expected);
    EXPECT_EQ(store.get(job.id), expected);

    // The fields the later steps write round-trip too.
    ASSERT_TRUE(store.claim_next(2000));
    store.set_progress(job.id, "trace_volume", 0.25);
    EXPECT_EQ(store.cancel(job.id, 2500), JobStore::CancelResult::Requested);
    ASSERT_TRUE(store.finish(job.id, JobState::Cancelled, 3000, R"({"error":"cancelled"})", ""));
    expected.state = JobState::Cancelled;
    expected.stage = "trace_volume";
    expected.progress = 0.25;
    expected.started_ms = 2000;
    expected.finished_ms = 3000;
    expected.attempts = 1;
    expected.cancel_requested = true;
    expected.error_json = R"({"error":"cancelled"})";
    EXPECT_EQ(store.get(job.id), expected);

    JobRecord done = new_job(2);
    store.insert(done);
    ASSERT_TRUE(store.claim_next(4000));
    const std::string report = R"({"stages": [{"name": "lines", "seconds": 1.5}]})";
    ASSERT_TRUE(store.finish(done.id, JobState::Succeeded, 5000, "", report));
    const std::optional<JobRecord> got = store.get(done.id);
    ASSERT_TRUE(got);
    EXPECT_EQ(got->state, JobState::Succeeded);
    EXPECT_EQ(got->report_json, report);
    EXPECT_EQ(got->error_json, "");

    EXPECT_FALSE(store.get(random_uuid()));
    EXPECT_FALSE(store.get("../x"));
}

TEST_F(JobStoreTest, InsertRefusesAnIdThatIsNotAUuid) {
    JobStore store(db_path());
    JobRecord job = new_job(1);
    job.id = "../x";
    EXPECT_EQ(error_from([&] { store.insert(job); }).kind(), ErrorKind::InvalidArgument);
    EXPECT_EQ(store.list(std::nullopt, 0, 10).size(), 0u);
}

TEST_F(JobStoreTest, StateNamesRoundTrip) {
    for (JobState s : {JobState::Queued, JobState::Running, JobState::Succeeded, JobState::Failed,
                       JobState::Cancelled}) {
        EXPECT_EQ(job_state_from_string(to_string(s)), s);
    }
    EXPECT_EQ(to_string(JobState::Queued), "queued");
    EXPECT_EQ(to_string(JobState::Cancelled), "cancelled");
    EXPECT_FALSE(job_state_from_string("Queued"));
    EXPECT_FALSE(job_state_from_string(""));
    EXPECT_FALSE(is_final(JobState::Queued));
    EXPECT_FALSE(is_final(JobState::Running));
    EXPECT_TRUE(is_final(JobState::Succeeded));
    EXPECT_TRUE(is_final(JobState::Failed));
    EXPECT_TRUE(is_final(JobState::Cancelled));
}

TEST_F(JobStoreTest, ListPagesInInsertionOrder) {
    JobStore store(db_path());
    std::vector<std::string> inserted;
    std::int64_t last_seq = 0;
    for (int i = 0; i < 25; ++i) {
        const JobStore::InsertResult r = store.insert(new_job(i));
        EXPECT_GT(r.job.seq, last_seq);
        last_seq = r.job.seq;
        inserted.push_back(r.job.id);
    }
    std::vector<std::string> paged;
    std::vector<std::size_t> page_sizes;
    std::int64_t cursor = 0;
    while (true) {
        const std::vector<JobRecord> page = store.list(std::nullopt, cursor, 10);
        page_sizes.push_back(page.size());
        if (page.empty()) break;
        for (const JobRecord& j : page) paged.push_back(j.id);
        cursor = page.back().seq;
    }
    EXPECT_EQ(paged, inserted);
    EXPECT_EQ(page_sizes, (std::vector<std::size_t>{10, 10, 5, 0}));

    EXPECT_TRUE(store.list(std::nullopt, 0, 0).empty());
    EXPECT_TRUE(store.list(std::nullopt, 0, -1).empty());
    EXPECT_TRUE(store.list(std::nullopt, last_seq, 10).empty());
    const std::vector<JobRecord> tail = store.list(std::nullopt, last_seq - 1, 10);
    ASSERT_EQ(tail.size(), 1u);
    EXPECT_EQ(tail[0].id, inserted.back());
}

TEST_F(JobStoreTest, ListFiltersByState) {
    JobStore store(db_path());
    std::vector<std::string> ids;
    for (int i = 0; i < 12; ++i) ids.push_back(store.insert(new_job(i)).job.id);
    // Jobs 0-3 become running, 0 and 1 then succeed and fail; 11 is cancelled while queued.
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(store.claim_next(10));
    ASSERT_TRUE(store.finish(ids[0], JobState::Succeeded, 20, "", "{}"));
    ASSERT_TRUE(store.finish(ids[1], JobState::Failed, 20, R"({"error":"x"})", ""));
    ASSERT_EQ(store.cancel(ids[11], 30), JobStore::CancelResult::Cancelled);

    EXPECT_EQ(ids_of(store.list(JobState::Running, 0, 100)),
              (std::vector<std::string>{ids[2], ids[3]}));
    EXPECT_EQ(ids_of(store.list(JobState::Succeeded, 0, 100)), (std::vector<std::string>{ids[0]}));
    EXPECT_EQ(ids_of(store.list(JobState::Failed, 0, 100)), (std::vector<std::string>{ids[1]}));
    EXPECT_EQ(ids_of(store.list(JobState::Cancelled, 0, 100)), (std::vector<std::string>{ids[11]}));

    // Paging within a state: queued are 4..10.
    const std::vector<JobRecord> first = store.list(JobState::Queued, 0, 3);
    EXPECT_EQ(ids_of(first), (std::vector<std::string>{ids[4], ids[5], ids[6]}));
    const std::vector<JobRecord> second = store.list(JobState::Queued, first.back().seq, 10);
    EXPECT_EQ(ids_of(second), (std::vector<std::string>{ids[7], ids[8], ids[9], ids[10]}));
    for (const JobRecord& j : second) EXPECT_EQ(j.state, JobState::Queued);
}

TEST_F(JobStoreTest, ClaimNextTakesTheOldestQueuedJob) {
    JobStore store(db_path());
    EXPECT_FALSE(store.claim_next(1));
    std::vector<std::string> ids;
    for (int i = 0; i < 4; ++i) ids.push_back(store.insert(new_job(i)).job.id);
    ASSERT_EQ(store.cancel(ids[1], 5), JobStore::CancelResult::Cancelled);  // skipped

    const std::optional<JobRecord> a = store.claim_next(100);
    ASSERT_TRUE(a);
    EXPECT_EQ(a->id, ids[0]);
    EXPECT_EQ(a->state, JobState::Running);
    EXPECT_EQ(a->started_ms, 100);
    EXPECT_EQ(a->attempts, 1);
    EXPECT_EQ(a->stage, "");
    EXPECT_EQ(store.get(ids[0]), a);

    const std::optional<JobRecord> b = store.claim_next(200);
    ASSERT_TRUE(b);
    EXPECT_EQ(b->id, ids[2]);
    const std::optional<JobRecord> c = store.claim_next(300);
    ASSERT_TRUE(c);
    EXPECT_EQ(c->id, ids[3]);
    EXPECT_FALSE(store.claim_next(400));
    EXPECT_EQ(store.get(ids[1])->state, JobState::Cancelled);
}

// 200 queued jobs, 4 threads claiming until none is left: every job claimed exactly once.
// Once through one shared store, once with a store (a connection) per thread, where only the
// database's own locking (BEGIN IMMEDIATE) keeps two claims of one job apart.
TEST_F(JobStoreTest, ConcurrentClaimsTakeEachJobOnce) {
    for (const bool shared : {true, false}) {
        SCOPED_TRACE(shared ? "one shared store" : "a store per thread");
        const std::string path = (dir_ / (shared ? "shared.sqlite" : "own.sqlite")).string();
        JobStore store(path);
        std::set<std::string> queued;
        for (int i = 0; i < 200; ++i) queued.insert(store.insert(new_job(i)).job.id);

        std::mutex mutex;
        std::vector<std::string> claimed;
        const std::vector<std::string> errors = run_threads(4, [&](int t) {
            std::unique_ptr<JobStore> own;
            if (!shared) own = std::make_unique<JobStore>(path);
            JobStore& s = shared ? store : *own;
            while (std::optional<JobRecord> j = s.claim_next(1000 + t)) {
                std::lock_guard lock(mutex);
                claimed.push_back(j->id);
            }
        });
        EXPECT_EQ(errors, std::vector<std::string>{});

        EXPECT_EQ(claimed.size(), 200u);  // more would mean a job claimed twice
        EXPECT_EQ(std::set<std::string>(claimed.begin(), claimed.end()), queued);
        for (const JobRecord& j : store.list(std::nullopt, 0, 1000)) {
            EXPECT_EQ(j.state, JobState::Running);
            EXPECT_EQ(j.attempts, 1) << j.id;
        }
    }
}

TEST_F(JobStoreTest, AnIdempotencyKeyGivesOneJob) {
    JobStore store(db_path());
    const JobRecord first = new_job(1, "client-key");
    const JobStore::InsertResult a = store.insert(first);
    EXPECT_TRUE(a.inserted);

    JobRecord retry = new_job(2, "client-key");  // another id and hash, same key
    const JobStore::InsertResult b = store.insert(retry);
    EXPECT_FALSE(b.inserted);
    EXPECT_EQ(b.job, a.job);  // the first job, its request_hash for the caller to compare
    EXPECT_EQ(b.job.request_hash, "hash-1");
    EXPECT_FALSE(store.get(retry.id));

    // The key is found whatever state its job has reached.
    ASSERT_TRUE(store.claim_next(5));
    ASSERT_TRUE(store.finish(first.id, JobState::Succeeded, 6, "", "{}"));
    EXPECT_EQ(store.insert(new_job(3, "client-key")).job.id, first.id);

    // No key: every insert is a job of its own.
    EXPECT_TRUE(store.insert(new_job(4)).inserted);
    EXPECT_TRUE(store.insert(new_job(5)).inserted);
    EXPECT_TRUE(store.insert(new_job(6, "other-key")).inserted);
    EXPECT_EQ(store.list(std::nullopt, 0, 100).size(), 4u);
}

TEST_F(JobStoreTest, ConcurrentInsertsOfOneKeyMakeOneJob) {
    for (const bool shared : {true, false}) {
        SCOPED_TRACE(shared ? "one shared store" : "a store per thread");
        const std::string path = (dir_ / (shared ? "shared.sqlite" : "own.sqlite")).string();
        JobStore store(path);
        std::vector<JobStore::InsertResult> results(8);
        const std::vector<std::string> errors = run_threads(8, [&](int t) {
            std::unique_ptr<JobStore> own;
            if (!shared) own = std::make_unique<JobStore>(path);
            JobStore& s = shared ? store : *own;
            results[t] = s.insert(new_job(t, "same-key"));
        });
        EXPECT_EQ(errors, std::vector<std::string>{});

        int inserted = 0;
        for (const JobStore::InsertResult& r : results) {
            inserted += r.inserted;
            EXPECT_EQ(r.job.id, results[0].job.id);
        }
        EXPECT_EQ(inserted, 1);
        EXPECT_EQ(store.list(std::nullopt, 0, 100).size(), 1u);
    }
}

TEST_F(JobStoreTest, InsertIfRoomRefusesAtTheLimit) {
    JobStore store(db_path());
    EXPECT_FALSE(store.insert_if_room(new_job(0), 0));
    std::vector<std::string> ids;
    for (int i = 0; i < 3; ++i) {
        const std::optional<JobStore::InsertResult> r =
            store.insert_if_room(new_job(i, "key-" + std::to_string(i)), 3);
        ASSERT_TRUE(r);
        EXPECT_TRUE(r->inserted);
        ids.push_back(r->job.id);
    }
    EXPECT_FALSE(store.insert_if_room(new_job(3), 3));
    EXPECT_EQ(store.count_by_state()[JobState::Queued], 3);

    // A retry of a job already in is answered even when the queue is full.
    const std::optional<JobStore::InsertResult> retry =
        store.insert_if_room(new_job(9, "key-1"), 3);
    ASSERT_TRUE(retry);
    EXPECT_FALSE(retry->inserted);
    EXPECT_EQ(retry->job.id, ids[1]);

    // Only queued jobs count: once one runs there is room again.
    ASSERT_TRUE(store.claim_next(10));
    const std::optional<JobStore::InsertResult> r = store.insert_if_room(new_job(4), 3);
    ASSERT_TRUE(r);
    EXPECT_TRUE(r->inserted);
    EXPECT_FALSE(store.insert_if_room(new_job(5), 3));
    EXPECT_EQ(store.list(std::nullopt, 0, 100).size(), 4u);
}

TEST_F(JobStoreTest, CancelDependsOnTheState) {
    JobStore store(db_path());
    const std::string queued = store.insert(new_job(1)).job.id;
    const std::string running = store.insert(new_job(2)).job.id;
    const std::string finished = store.insert(new_job(3)).job.id;
    ASSERT_EQ(store.cancel(queued, 50), JobStore::CancelResult::Cancelled);
    ASSERT_EQ(store.claim_next(100)->id, running);
    ASSERT_EQ(store.claim_next(100)->id, finished);
    ASSERT_TRUE(store.finish(finished, JobState::Succeeded, 200, "", "{}"));

    const JobRecord q = *store.get(queued);
    EXPECT_EQ(q.state, JobState::Cancelled);
    EXPECT_EQ(q.finished_ms, 50);
    EXPECT_EQ(q.error_json, R"({"error":"cancelled","detail":"cancelled before it started"})");
    EXPECT_EQ(store.cancel(queued, 60), JobStore::CancelResult::AlreadyFinished);

    EXPECT_EQ(store.cancel(running, 300), JobStore::CancelResult::Requested);
    JobRecord r = *store.get(running);
    EXPECT_EQ(r.state, JobState::Running);  // the worker stops it
    EXPECT_TRUE(r.cancel_requested);
    EXPECT_EQ(r.finished_ms, 0);
    EXPECT_EQ(store.cancel(running, 310), JobStore::CancelResult::Requested);
    ASSERT_TRUE(store.finish(running, JobState::Cancelled, 400, R"({"error":"cancelled"})", ""));
    EXPECT_EQ(store.cancel(running, 500), JobStore::CancelResult::AlreadyFinished);

    EXPECT_EQ(store.cancel(finished, 500), JobStore::CancelResult::AlreadyFinished);
    EXPECT_EQ(store.get(finished)->state, JobState::Succeeded);
    EXPECT_EQ(store.cancel(random_uuid(), 500), JobStore::CancelResult::NotFound);
}

TEST_F(JobStoreTest, FinishOnlyFromRunning) {
    JobStore store(db_path());
    const JobRecord job = store.insert(new_job(1)).job;
    EXPECT_FALSE(store.finish(job.id, JobState::Succeeded, 10, "", "{}"));  // still queued
    EXPECT_EQ(store.get(job.id), job);

    ASSERT_TRUE(store.claim_next(20));
    EXPECT_TRUE(store.finish(job.id, JobState::Failed, 30, R"({"error":"boom"})", ""));
    const JobRecord failed = *store.get(job.id);
    EXPECT_EQ(failed.state, JobState::Failed);
    EXPECT_EQ(failed.finished_ms, 30);
    EXPECT_EQ(failed.error_json, R"({"error":"boom"})");

    // A second finish (a late worker, say) changes nothing.
    EXPECT_FALSE(store.finish(job.id, JobState::Succeeded, 40, "", "{}"));
    EXPECT_EQ(store.get(job.id), failed);
    EXPECT_FALSE(store.finish(random_uuid(), JobState::Succeeded, 40, "", "{}"));

    // Finishing into a state that is not final is a caller's bug.
    const std::string other = store.insert(new_job(2)).job.id;
    ASSERT_TRUE(store.claim_next(50));
    EXPECT_EQ(error_from([&] { store.finish(other, JobState::Queued, 60, "", ""); }).kind(),
              ErrorKind::InvalidArgument);
    EXPECT_EQ(store.get(other)->state, JobState::Running);
}

TEST_F(JobStoreTest, SetProgressOnlyMovesRunningJobs) {
    JobStore store(db_path());
    const std::string id = store.insert(new_job(1)).job.id;
    store.set_progress(id, "lines", 0.5);  // queued: ignored
    EXPECT_EQ(store.get(id)->stage, "");

    ASSERT_TRUE(store.claim_next(10));
    store.set_progress(id, "lines", 0.5);
    EXPECT_EQ(store.get(id)->stage, "lines");
    EXPECT_EQ(store.get(id)->progress, 0.5);
    store.set_progress(id, "frames", 1.5);
    EXPECT_EQ(store.get(id)->stage, "frames");
    EXPECT_EQ(store.get(id)->progress, 1.0);
    store.set_progress(id, "frames", -0.5);
    EXPECT_EQ(store.get(id)->progress, 0.0);

    ASSERT_TRUE(store.finish(id, JobState::Succeeded, 20, "", "{}"));
    store.set_progress(id, "late", 0.1);  // finished: ignored
    EXPECT_EQ(store.get(id)->stage, "frames");
    store.set_progress(random_uuid(), "x", 0.1);  // unknown: ignored
}

TEST_F(JobStoreTest, RecoverAfterRestartRequeuesRunningJobs) {
    JobStore store(db_path());
    std::vector<std::string> ids;
    for (int i = 0; i < 5; ++i) ids.push_back(store.insert(new_job(i)).job.id);
    // 0 succeeded, 1 and 2 running, 3 running with a cancel requested, 4 queued.
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(store.claim_next(100));
    ASSERT_TRUE(store.finish(ids[0], JobState::Succeeded, 150, "", "{}"));
    store.set_progress(ids[1], "coherence", 0.75);
    ASSERT_EQ(store.cancel(ids[3], 160), JobStore::CancelResult::Requested);
    const JobRecord succeeded = *store.get(ids[0]);
    const JobRecord queued = *store.get(ids[4]);

    EXPECT_EQ(store.recover_after_restart(1000), (std::vector<std::string>{ids[1], ids[2]}));

    const JobRecord requeued = *store.get(ids[1]);
    EXPECT_EQ(requeued.state, JobState::Queued);
    EXPECT_EQ(requeued.stage, "");
    EXPECT_EQ(requeued.progress, 0);
    EXPECT_EQ(requeued.started_ms, 0);
    EXPECT_EQ(requeued.attempts, 1);  // it did run once
    const JobRecord cancelled = *store.get(ids[3]);
    EXPECT_EQ(cancelled.state, JobState::Cancelled);
    EXPECT_EQ(cancelled.finished_ms, 1000);
    EXPECT_EQ(cancelled.error_json, kCancelledByRestartJson);
    EXPECT_EQ(store.get(ids[0]), succeeded);
    EXPECT_EQ(store.get(ids[4]), queued);

    // Requeued jobs keep their place in the queue and count the second run.
    const std::optional<JobRecord> again = store.claim_next(2000);
    ASSERT_TRUE(again);
    EXPECT_EQ(again->id, ids[1]);
    EXPECT_EQ(again->attempts, 2);
    EXPECT_EQ(store.claim_next(2000)->id, ids[2]);
    EXPECT_EQ(store.claim_next(2000)->id, ids[4]);

    EXPECT_EQ(store.recover_after_restart(3000).size(), 3u);
    EXPECT_TRUE(store.recover_after_restart(3000).empty());
}

TEST_F(JobStoreTest, CountByStateNamesAllFiveStates) {
    JobStore store(db_path());
    const std::map<JobState, std::int64_t> zero = {{JobState::Queued, 0},
                                                   {JobState::Running, 0},
                                                   {JobState::Succeeded, 0},
                                                   {JobState::Failed, 0},
                                                   {JobState::Cancelled, 0}};
    EXPECT_EQ(store.count_by_state(), zero);

    std::vector<std::string> ids;
    for (int i = 0; i < 7; ++i) ids.push_back(store.insert(new_job(i)).job.id);
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(store.claim_next(1));
    ASSERT_TRUE(store.finish(ids[0], JobState::Failed, 2, "{}", ""));
    ASSERT_EQ(store.cancel(ids[6], 3), JobStore::CancelResult::Cancelled);
    const std::map<JobState, std::int64_t> expected = {{JobState::Queued, 3},
                                                       {JobState::Running, 2},
                                                       {JobState::Succeeded, 0},
                                                       {JobState::Failed, 1},
                                                       {JobState::Cancelled, 1}};
    EXPECT_EQ(store.count_by_state(), expected);
}

TEST_F(JobStoreTest, EverythingSurvivesCloseAndReopen) {
    std::vector<JobRecord> before;
    std::string running;
    {
        JobStore store(db_path());
        for (int i = 0; i < 6; ++i)
            store.insert(new_job(i, i % 2 ? "key-" + std::to_string(i) : ""));
        running = store.claim_next(10)->id;
        store.set_progress(running, "lines", 0.5);
        const std::string done = store.claim_next(20)->id;
        ASSERT_TRUE(store.finish(done, JobState::Succeeded, 30, "", R"({"ok": true})"));
        ASSERT_EQ(store.cancel(store.list(JobState::Queued, 0, 1)[0].id, 40),
                  JobStore::CancelResult::Cancelled);
        before = store.list(std::nullopt, 0, 100);
    }
    JobStore store(db_path());
    EXPECT_EQ(store.list(std::nullopt, 0, 100), before);
    // The keys are still known and seq keeps growing after the old ones.
    EXPECT_FALSE(store.insert(new_job(99, "key-3")).inserted);
    EXPECT_GT(store.insert(new_job(100)).job.seq, before.back().seq);
    EXPECT_EQ(store.get(running)->progress, 0.5);
}

TEST_F(JobStoreTest, TheDatabaseIsInWalMode) {
    { JobStore store(db_path()); }
    EXPECT_EQ(sqlite_query(db_path(), "PRAGMA journal_mode"), "wal");
    EXPECT_EQ(sqlite_query(db_path(), "PRAGMA user_version"),
              std::to_string(JobStore::kSchemaVersion));
}

// The crash test: a child process inserts a job and is killed with SIGKILL the moment insert()
// returns, leaving the commit only in the write-ahead log (no close, no checkpoint). The parent
// opens the store afterwards and must find the job.
TEST_F(JobStoreTest, AJobSurvivesSigkillRightAfterInsert) {
    { JobStore store(db_path()); }  // created here, so the child only adds to it
    JobRecord job = new_job(1, "crash-key");
    job.field_file = "field.raw";
    job.upload_bytes = 1234;

    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        // The child must never return into GoogleTest: it dies by signal or _exit.
        try {
            JobStore store(db_path());
            if (store.insert(job).inserted) raise(SIGKILL);
        } catch (...) {
        }
        _exit(2);
    }
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "the child did not insert (exit status " << WEXITSTATUS(status) << ")";
    // The commit sits in the log, not yet in the main file: reopening has to replay it.
    ASSERT_TRUE(fs::exists(db_path() + "-wal"));
    EXPECT_GT(fs::file_size(db_path() + "-wal"), 0u);

    JobStore store(db_path());
    const std::optional<JobRecord> got = store.get(job.id);
    ASSERT_TRUE(got);
    EXPECT_EQ(got->state, JobState::Queued);
    EXPECT_EQ(got->spec_json, job.spec_json);
    EXPECT_EQ(got->field_file, "field.raw");
    EXPECT_EQ(got->upload_bytes, 1234u);
    EXPECT_FALSE(store.insert(new_job(2, "crash-key")).inserted);
}

// A child that runs like a server (claims the first job, then keeps inserting, telling the
// parent through a pipe after each insert returns) is killed at an arbitrary moment, possibly
// in the middle of writing the log. Every job it reported is there, and the claimed job is
// requeued by the recovery.
TEST_F(JobStoreTest, NoReportedJobIsLostWhenKilledAtAnyMoment) {
    { JobStore store(db_path()); }
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        close(fds[0]);
        try {
            JobStore store(db_path());
            for (int i = 0;; ++i) {
                const std::string line = store.insert(new_job(i)).job.id + "\n";
                if (i == 0 && !store.claim_next(1)) _exit(3);
                if (::write(fds[1], line.data(), line.size()) != ssize_t(line.size())) _exit(4);
            }
        } catch (...) {
        }
        _exit(2);
    }
    close(fds[1]);
    std::string received;
    std::vector<std::string> reported;
    char buffer[512];
    while (reported.size() < 30) {
        const ssize_t n = read(fds[0], buffer, sizeof buffer);
        if (n <= 0) break;
        received.append(buffer, static_cast<std::size_t>(n));
        std::size_t eol;
        while ((eol = received.find('\n')) != std::string::npos) {
            reported.push_back(received.substr(0, eol));
            received.erase(0, eol + 1);
        }
    }
    kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    close(fds[0]);
    ASSERT_TRUE(WIFSIGNALED(status))
        << "the child failed (exit status " << WEXITSTATUS(status) << ")";
    ASSERT_GE(reported.size(), 30u);

    JobStore store(db_path());
    for (const std::string& id : reported) EXPECT_TRUE(store.get(id)) << id;
    const std::vector<JobRecord> all = store.list(std::nullopt, 0, 1'000'000);
    EXPECT_GE(all.size(), reported.size());
    EXPECT_EQ(all[0].id, reported[0]);
    EXPECT_EQ(all[0].state, JobState::Running);
    EXPECT_EQ(store.recover_after_restart(5), (std::vector<std::string>{reported[0]}));
    EXPECT_EQ(store.count_by_state()[JobState::Queued], static_cast<std::int64_t>(all.size()));
}

TEST_F(JobStoreTest, ANewerSchemaVersionIsRefusedUntouched) {
    {
        JobStore store(db_path());
        store.insert(new_job(1));
    }
    sqlite_query(db_path(), "PRAGMA user_version = 4");
    const Error e = error_from([&] { JobStore store(db_path()); });
    EXPECT_EQ(e.kind(), ErrorKind::Unsupported);
    EXPECT_EQ(e.context(), db_path());
    EXPECT_NE(e.message().find("schema version 4 is newer"), std::string::npos) << e.what();

    // A newer database is not switched to WAL either: nothing in it is changed.
    const std::string other = (dir_ / "rollback.sqlite").string();
    sqlite_query(other, "CREATE TABLE t (x); PRAGMA user_version = 7");
    EXPECT_EQ(error_from([&] { JobStore store(other); }).kind(), ErrorKind::Unsupported);
    EXPECT_EQ(sqlite_query(other, "PRAGMA journal_mode"), "delete");
}

TEST_F(JobStoreTest, OwnersAreStoredListedAndKeepTheirOwnIdempotencyKeys) {
    std::string a_id, b_id;
    {
        JobStore store(db_path());
        JobRecord a = new_job(1, "same-key");
        a.owner = "alice";
        JobRecord b = new_job(2, "same-key");
        b.owner = "bob";
        a_id = a.id;
        b_id = b.id;
        ASSERT_TRUE(store.insert(a).inserted);
        // Bob's equal key is his own: a second job, and Alice's is not handed to him.
        const JobStore::InsertResult rb = store.insert(b);
        ASSERT_TRUE(rb.inserted);
        EXPECT_EQ(rb.job.owner, "bob");
        JobRecord again = new_job(3, "same-key");
        again.owner = "alice";
        EXPECT_EQ(store.insert(again).job.id, a_id);
        store.insert(new_job(4));  // owner ''
    }
    JobStore store(db_path());  // the owner survives a restart
    EXPECT_EQ(store.get(a_id)->owner, "alice");
    EXPECT_EQ(ids_of(store.list(std::nullopt, 0, 10, std::string("alice"))),
              (std::vector<std::string>{a_id}));
    EXPECT_EQ(ids_of(store.list(JobState::Queued, 0, 10, std::string("bob"))),
              (std::vector<std::string>{b_id}));
    EXPECT_TRUE(store.list(JobState::Running, 0, 10, std::string("bob")).empty());
    EXPECT_TRUE(store.list(std::nullopt, 0, 10, std::string("carol")).empty());
    EXPECT_EQ(store.list(std::nullopt, 0, 10, std::string("")).size(), 1u);
    EXPECT_EQ(store.list(std::nullopt, 0, 10).size(), 3u);
}

// A data folder from before named tokens (schema 1) opens with its jobs, owned by ''.
TEST_F(JobStoreTest, AVersionOneDatabaseIsUpgradedKeepingItsJobs) {
    const std::string id = random_uuid();
    sqlite_query(db_path(), R"sql(
CREATE TABLE jobs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, state TEXT NOT NULL,
    stage TEXT NOT NULL DEFAULT '', progress REAL NOT NULL DEFAULT 0,
    created_ms INTEGER NOT NULL DEFAULT 0, started_ms INTEGER NOT NULL DEFAULT 0,
    finished_ms INTEGER NOT NULL DEFAULT 0, attempts INTEGER NOT NULL DEFAULT 0,
    spec_json TEXT NOT NULL DEFAULT '', field_file TEXT NOT NULL DEFAULT '',
    upload_bytes INTEGER NOT NULL DEFAULT 0, idempotency_key TEXT NOT NULL DEFAULT '',
    request_hash TEXT NOT NULL DEFAULT '', cancel_requested INTEGER NOT NULL DEFAULT 0,
    error_json TEXT NOT NULL DEFAULT '', report_json TEXT NOT NULL DEFAULT '');
CREATE INDEX jobs_state_seq ON jobs (state, seq);
CREATE UNIQUE INDEX jobs_idempotency_key ON jobs (idempotency_key) WHERE idempotency_key <> '';
INSERT INTO jobs (id, state, spec_json, idempotency_key) VALUES (')sql" +
                                id +
                                R"sql(', 'queued', '{}', 'old-key');
PRAGMA user_version = 1;)sql");
    JobStore store(db_path());
    EXPECT_EQ(sqlite_query(db_path(), "PRAGMA user_version"), "3");
    ASSERT_TRUE(store.get(id));
    EXPECT_EQ(store.get(id)->owner, "");
    EXPECT_EQ(store.get(id)->slurm_json, "");
    EXPECT_EQ(store.get(id)->spec_json, "{}");
    EXPECT_FALSE(store.insert(new_job(1, "old-key")).inserted);  // its key is still known
    JobRecord other = new_job(2, "old-key");
    other.owner = "alice";
    EXPECT_TRUE(store.insert(other).inserted);
}

// serve --executor slurm: the chain is kept with the job, across a restart and in any state.
TEST_F(JobStoreTest, TheSlurmChainIsStoredAndSurvivesARestart) {
    std::string id;
    {
        JobStore store(db_path());
        const JobRecord j = new_job(1);
        id = j.id;
        store.insert(j);
        EXPECT_EQ(store.get(id)->slurm_json, "");
        store.set_slurm(id, R"({"chain":"tv-1"})");
        ASSERT_TRUE(store.claim_next(10));
        store.set_slurm(id, R"({"chain":"tv-1","jobs":{"prepare":"7"}})");
    }
    JobStore store(db_path());
    EXPECT_EQ(store.get(id)->slurm_json, R"({"chain":"tv-1","jobs":{"prepare":"7"}})");
    store.recover_after_restart(20);  // requeued, the chain kept: the restart follows it
    EXPECT_EQ(store.get(id)->state, JobState::Queued);
    EXPECT_EQ(store.get(id)->slurm_json, R"({"chain":"tv-1","jobs":{"prepare":"7"}})");
}

TEST_F(JobStoreTest, AFileThatIsNotADatabaseIsAnIoErrorNamingIt) {
    std::string text;
    for (int i = 0; i < 200; ++i) text += "this is a job log, not a database\n";
    const std::string path = write("jobs.sqlite", text);
    const Error e = error_from([&] { JobStore store(path); });
    EXPECT_EQ(e.kind(), ErrorKind::Io);
    EXPECT_EQ(e.context(), path);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(e.message().find("not a database"), std::string::npos) << e.what();
}

TEST_F(JobStoreTest, AnUnopenablePathIsAnIoErrorNamingIt) {
    const std::string path = (dir_ / "no_such_dir" / "jobs.sqlite").string();
    const Error e = error_from([&] { JobStore store(path); });
    EXPECT_EQ(e.kind(), ErrorKind::Io);
    EXPECT_EQ(e.context(), path);
}

}  // namespace
}  // namespace tracevol
