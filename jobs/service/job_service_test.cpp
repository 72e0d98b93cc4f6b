// The job service in-process, without HTTP: what submit() refuses before a job exists, a job
// The job service in-process, without HTTP: what submit() refuses before a job exists, a job
// that took the server down on every run is given up, no upload makes the server read another
// file nor any message show a server path, how soon a running job stops when it is cancelled,
// runs out of time or the service goes, and where Mesa's shader cache goes. tests/server/
// covers the rest through the real binary.
#include "jobs/service/job_service.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/testing/scratch_dir.h"
#include "core/util/error.h"
#include "jobs/store/job_store.h"
#include "jobs/store/uuid.h"
#include "tests/data/upload_fixture.h"

namespace tracevol {
namespace {

using json = nlohmann::json;

class JobServiceTest : public test_support::ScratchDirTest {
protected:
    ServiceOptions options() const {
        ServiceOptions o;
        o.data_dir = (dir_ / "data").string();
        o.backend = "osmesa";
        return o;
    }
    // The error submit() throws for `spec` (with `field_bytes` uploaded as `field_name`, when
    // given, the way the HTTP layer stores an upload).
    static ServiceError refusal(JobService& s, const std::string& spec,
                                const std::string& field_name = "",
                                const std::string& field_bytes = "") {
        SubmitRequest r;
        r.spec_text = spec;
        if (!field_name.empty()) {
            r.field_path = s.new_upload_path();
            r.field_filename = field_name;
            std::ofstream(r.field_path, std::ios::binary) << field_bytes;
            r.upload_bytes = field_bytes.size();
        }
        try {
            s.submit(r);
        } catch (const ServiceError& e) {
            return e;
        }
        ADD_FAILURE() << "accepted: " << spec << " with " << field_name;
        return ServiceError(ServiceErrorKind::Internal, "", "");
    }
    // Submits kUploadSpec with the small NRRD field uploaded as `name`; returns the job id.
    static std::string submit_upload(JobService& s, const std::string& name = "flow.nrrd") {
        SubmitRequest r;
        r.spec_text = tracevol_test::kUploadSpec;
        r.field_path = s.new_upload_path();
        r.field_filename = name;
        std::ofstream(r.field_path, std::ios::binary)
            << tracevol_test::kNrrdHeader + "\n" + tracevol_test::uniform_samples();
        return s.submit(r).id;
    }
    // Fails the test if `text` (a message or document a client reads) names the data dir, a
    // file in it, or the cache a test gives ("cache_is_a_file").
    void expect_no_server_path(const std::string& text) const {
        EXPECT_EQ(text.find((dir_ / "data").string()), std::string::npos) << text;
        EXPECT_EQ(text.find("cache_is_a_file"), std::string::npos) << text;
        EXPECT_EQ(text.find("uploads/"), std::string::npos) << text;
        EXPECT_EQ(text.find("field.nrrd"), std::string::npos) << text;  // the job folder's name
    }
};

using tracevol_test::kNrrdHeader;
using tracevol_test::kUploadSpec;
using tracevol_test::uniform_samples;

TEST_F(JobServiceTest, TheServerReadsNoFileASpecNames) {
    JobService s(options());
    ServiceError e = refusal(s, R"({"version": 1, "field": "/etc/flow.vti"})");
    EXPECT_EQ(e.kind(), ServiceErrorKind::BadRequest);
    EXPECT_EQ(e.pointer(), "/field/source");
    e = refusal(s, R"({"version": 1, "field": "builtin:tornado:32",
        "lines": {"source": "file", "file": "/etc/lines.vtk"}})");
    EXPECT_EQ(e.pointer(), "/lines/file");
    e = refusal(s, R"({"version": 1, "field": "builtin:tornado:32",
        "views": [{"appearance": {"file": "/etc/t.rgba", "dims": 8}}]})");
    EXPECT_EQ(e.pointer(), "/views/0/appearance");
    EXPECT_TRUE(json::parse(s.list_json("", "", 10))["jobs"].empty());
}

TEST_F(JobServiceTest, SeedsOutsideTheBuiltinBoxAreRefusedWithTheirPointer) {
    JobService s(options());
    const ServiceError e = refusal(s, R"({"version": 1, "field": "builtin:tornado:32",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5], [5, 5, 5]]}})");
    EXPECT_EQ(e.kind(), ServiceErrorKind::BadRequest);
    EXPECT_EQ(e.pointer(), "/lines/seeds/1") << e.what();
}

TEST_F(JobServiceTest, AJobThatKeepsCrashingTheServerIsGivenUp) {
    const ServiceOptions o = options();
    std::filesystem::create_directories(o.data_dir);
    JobRecord job;
    job.id = random_uuid();
    job.created_ms = 1;
    job.spec_json = R"({"version": 1, "field": "builtin:tornado:32", "output": {"png": false,
        "lines_vtk": true}, "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]}})";
    {
        JobStore store(o.data_dir + "/jobs.sqlite");
        store.insert(job);
        for (int run = 0; run < 5; ++run) {  // five runs, each cut short by a "crash"
            ASSERT_TRUE(store.claim_next(2));
            store.recover_after_restart(3);
        }
    }
    JobService s(o);
    EXPECT_EQ(s.wait(job.id, 30), "failed");
    const json j = json::parse(s.job_json(job.id));
    EXPECT_EQ(j["attempts"], 6);
    EXPECT_NE(j["error"]["detail"].get<std::string>().find("not trying again"), std::string::npos);
}

// An uploaded .nrrd whose header names another file (the data dir's neighbour, /etc/passwd,
// by absolute or relative path, singly, as a list or a pattern) is refused as a bad field,
// naming the client's file and line, not the file named nor any server path; no job is made.
TEST_F(JobServiceTest, AnUploadThatNamesAnotherFileIsRefused) {
    JobService s(options());
    std::filesystem::create_directories(dir_ / "outside");
    const std::string secret = (dir_ / "outside" / "secret.raw").string();
    std::ofstream(secret, std::ios::binary) << uniform_samples();
    for (const std::string& target :
         {secret, std::string("../../outside/secret.raw"), std::string("/etc/passwd"),
          std::string("../../../../../../../../../etc/passwd"), std::string("LIST\nsecret.raw"),
          std::string("secret%d.raw 1 3 1")}) {
        SCOPED_TRACE(target);
        const ServiceError e =
            refusal(s, kUploadSpec, "flow.nrrd",
                    kNrrdHeader + "data file: " + target + "\n\n" + uniform_samples());
        EXPECT_EQ(e.kind(), ServiceErrorKind::BadRequest);
        EXPECT_EQ(e.code(), "bad_field");
        const std::string detail = e.what();
        EXPECT_EQ(detail.rfind("flow.nrrd:line 7: ", 0), 0u) << detail;
        EXPECT_NE(detail.find("names another file"), std::string::npos) << detail;
        expect_no_server_path(detail);
        expect_no_server_path(e.body_json());
    }
    EXPECT_TRUE(json::parse(s.list_json("", "", 10))["jobs"].empty());
    // The same field with its data attached is accepted.
    SubmitRequest ok;
    ok.spec_text = kUploadSpec;
    ok.field_path = s.new_upload_path();
    ok.field_filename = "flow.nrrd";
    std::ofstream(ok.field_path, std::ios::binary) << kNrrdHeader + "\n" + uniform_samples();
    EXPECT_TRUE(s.submit(ok).created);
}

// A client that names its upload with a path reads only the last part of it back.
TEST_F(JobServiceTest, ABadUploadIsNamedByTheClientsFileName) {
    JobService s(options());
    const ServiceError e =
        refusal(s, kUploadSpec, "C:\\Users\\me\\flow.nrrd", kNrrdHeader + "sizes: 3\n\n");
    EXPECT_EQ(e.code(), "bad_field");
    EXPECT_EQ(std::string(e.what()).rfind("flow.nrrd:line 7: ", 0), 0u) << e.what();
    expect_no_server_path(e.what());
}

// A job that reaches the worker with a field naming another file (submitted before uploads
// were checked, say) fails there too, and its stored error names the client's file.
TEST_F(JobServiceTest, AQueuedUploadThatNamesAnotherFileFailsWithoutReadingIt) {
    const ServiceOptions o = options();
    std::filesystem::create_directories(o.data_dir);
    JobRecord job;
    job.id = random_uuid();
    job.created_ms = 1;
    job.spec_json = kUploadSpec;
    job.field_file = "field.nrrd";
    const std::filesystem::path folder = std::filesystem::path(o.data_dir) / "jobs" / job.id;
    std::filesystem::create_directories(folder);
    std::ofstream(folder / "spec.json") << kUploadSpec;
    std::ofstream(folder / "upload_name") << "flow.nrrd";
    std::ofstream(folder / "field.nrrd", std::ios::binary)
        << kNrrdHeader + "data file: /etc/passwd\n\n" + uniform_samples();
    JobStore(o.data_dir + "/jobs.sqlite").insert(job);
    JobService s(o);
    EXPECT_EQ(s.wait(job.id, 30), "failed");
    const json j = json::parse(s.job_json(job.id));
    EXPECT_EQ(j["error"]["error"], "unsupported") << j.dump();
    EXPECT_FALSE(j["error"].contains("pointer")) << j.dump();
    const std::string detail = j["error"]["detail"];
    EXPECT_EQ(detail.rfind("flow.nrrd:line 7: ", 0), 0u) << detail;
    expect_no_server_path(j.dump());
    expect_no_server_path(s.list_json("", "", 10));
}

// A job that fails on a server folder (here the cache, which is a file) says so without its
// path, in the job's error as the store keeps it and as clients read it.
TEST_F(JobServiceTest, AFailedJobsErrorNamesNoServerPath) {
    ServiceOptions o = options();
    o.cache_dir = (dir_ / "cache_is_a_file").string();
    std::ofstream(o.cache_dir) << "not a folder";
    std::string id;
    {
        JobService s(o);
        SubmitRequest r;
        r.spec_text = R"({"version": 1, "field": "builtin:uniform:8",
            "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
            "output": {"png": false, "lines_vtk": true}})";
        id = s.submit(r).id;
        EXPECT_EQ(s.wait(id, 30), "failed");
        const json j = json::parse(s.job_json(id));
        EXPECT_EQ(j["error"]["error"], "internal") << j.dump();
        EXPECT_NE(j["error"]["detail"].get<std::string>().find("<server path>"), std::string::npos)
            << j.dump();
        expect_no_server_path(j.dump());
    }
    const std::optional<JobRecord> stored = JobStore(o.data_dir + "/jobs.sqlite").get(id);
    ASSERT_TRUE(stored);
    expect_no_server_path(stored->error_json);
}

// A finished upload job's report (its resolved spec names the field) shows the client's file
// name, in the job's status and in report.json.
TEST_F(JobServiceTest, AReportNamesTheUploadByTheClientsName) {
    JobService s(options());
    const std::string id = submit_upload(s);
    ASSERT_EQ(s.wait(id, 60), "succeeded") << s.job_json(id);
    const json j = json::parse(s.job_json(id));
    EXPECT_EQ(j["report"]["spec"]["field"]["source"], "flow.nrrd") << j["report"]["spec"].dump();
    expect_no_server_path(j.dump());
    const OutputFile report = s.artifact(id, "report.json");
    std::ifstream in(report.path);
    const std::string text{std::istreambuf_iterator<char>(in), {}};
    EXPECT_EQ(json::parse(text), j["report"]);
}

TEST_F(JobServiceTest, AnUploadNamedWithBytesThatAreNotUtf8StillRunsAndIsNamedPrintably) {
    // The name goes into report.json, which is JSON: a byte that is not UTF-8 there failed the
    // job at its last stage. Each such byte and each control character shows as '?', and a
    // long name is cut at a character, not inside one.
    JobService s(options());
    const std::string id = submit_upload(s, "fl\xff\xfeow\x01.nrrd");
    ASSERT_EQ(s.wait(id, 60), "succeeded") << s.job_json(id);
    const json j = json::parse(s.job_json(id));
    EXPECT_EQ(j["report"]["spec"]["field"]["source"], "fl??ow?.nrrd");
    // 99 ASCII bytes and a 2-byte character: the cut keeps whole characters only.
    const std::string long_name = std::string(99, 'a') + "\xc3\xa9" + ".nrrd";
    const ServiceError e = refusal(s, kUploadSpec, long_name, kNrrdHeader + "sizes: 3\n\n");
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(std::string(99, 'a') + "...:", 0), 0u) << what;
}

TEST_F(JobServiceTest, AJobEstimatedAboveTheMemoryLimitIsRefusedCountingItsLines) {
    ServiceOptions o = options();
    o.job_memory = std::uint64_t(1) << 30;
    JobService s(o);
    // 100 000 seeds: the lines alone are estimated at about 9 GiB.
    std::string seeds = "[";
    for (int i = 0; i < 100000; ++i)
        seeds += (i ? ", [0.5, 0.5, " : "[0.5, 0.5, ") + std::to_string(0.01 + i * 9e-6) + "]";
    const ServiceError e = refusal(s, R"({"version": 1, "field": "builtin:tornado:64",
        "lines": {"source": "seeds", "seeds": )" +
                                          seeds + "]}}");
    EXPECT_EQ(e.kind(), ServiceErrorKind::TooLarge);
    EXPECT_EQ(e.code(), "job_too_large");
    EXPECT_NE(std::string(e.what()).find("lines 9"), std::string::npos) << e.what();
}

// A job whose estimate fits but whose lines come to hold more (closed streamlines at a tight
// tolerance take smaller steps than the estimate assumes) fails as too_large at run time, the
// detail naming the stage and the amounts.
TEST_F(JobServiceTest, AStageThatPassesTheMemoryLimitFailsTheJob) {
    ServiceOptions o = options();
    o.job_memory = std::uint64_t(6) << 20;
    JobService s(o);
    std::string seeds = "[";
    for (int i = 0; i < 200; ++i)
        seeds += (i ? ", [" : "[") + std::to_string(-0.5 + i / 200.0) + ", 0.1, " +
                 std::to_string(0.3 - i / 400.0) + "]";
    const std::string integration =
        R"("integration": {"tolerance": 1e-6, "max_length": 20, "loop_visits": 1000000})";
    SubmitRequest r;
    r.spec_text = R"({"version": 1, "field": "builtin:hill:32", "lines": {"source": "seeds",
        "seeds": )" +
                  seeds + "], " + integration +
                  R"(}, "output": {"png": false, "lines_vtk": true}})";
    const std::string id = s.submit(r).id;  // the estimate is below the limit
    EXPECT_EQ(s.wait(id, 60), "failed");
    const json j = json::parse(s.job_json(id));
    EXPECT_EQ(j["error"]["error"], "too_large") << j.dump();
    const std::string detail = j["error"]["detail"];
    EXPECT_EQ(detail.rfind("lines: needs ", 0), 0u) << detail;
    EXPECT_NE(detail.find("over the job's memory limit of 6.00 MiB"), std::string::npos) << detail;
}

// A job that takes about 25 s uncancelled (one 1920 x 1080 frame of the coherence volume on
// llvmpipe, after a second of set-up).
constexpr const char* kLongJob = R"({"version": 1, "field": "builtin:tornado:32",
    "lines": {"source": "seeds", "seeds": [[0.3, 0.4, 0.5], [0.6, 0.5, 0.4], [0.5, 0.7, 0.2]]},
    "volumes": {"coherence": 128},
    "views": [{"mode": "coherence_volume", "step_voxels": 0.05}],
    "output": {"width": 1920, "height": 1080}})";

// Cancellation, the wall-time limit and shutdown promise "well within a second"
// (docs/api.md); the tests allow twice that on a loaded machine. Functional bounds, not speed
// targets.
constexpr double kStopBound = 2.0;

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

// Submits the spec and waits (up to a minute) until it runs in `stage`.
std::string start_in_stage(JobService& s, const std::string& spec, const std::string& stage) {
    SubmitRequest r;
    r.spec_text = spec;
    const std::string id = s.submit(r).id;
    const auto t0 = Clock::now();
    for (;;) {
        const json j = json::parse(s.job_json(id));
        if (j["state"] == "running" && j["stage"] == stage) return id;
        if (since(t0) > 60 || (j["state"] != "running" && j["state"] != "queued")) {
            ADD_FAILURE() << "never ran in stage " << stage << ": " << j.dump();
            return id;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
}

TEST_F(JobServiceTest, ACancelledRunningJobStopsWithinTheBound) {
    JobService s(options());
    const std::string id = start_in_stage(s, kLongJob, "frames");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // well inside the frame
    const auto t0 = Clock::now();
    s.cancel(id);
    EXPECT_EQ(s.wait(id, 60), "cancelled");
    const double seconds = since(t0);
    std::printf("[ latency  ] DELETE of a running job: cancelled after %.3f s\n", seconds);
    EXPECT_LT(seconds, kStopBound);
    const json j = json::parse(s.job_json(id));
    EXPECT_EQ(j["error"]["detail"], "cancelled while running (stage frames)") << j.dump();
}

TEST_F(JobServiceTest, TheWallTimeLimitStopsAJobWithinTheBound) {
    ServiceOptions o = options();
    // The job needs its set-up and about 24 s in the frames stage; on a loaded machine the
    // set-up alone may pass the limit, so the stage it stops in is whichever was running.
    o.job_timeout_s = 2;
    JobService s(o);
    SubmitRequest r;
    r.spec_text = kLongJob;
    const std::string id = s.submit(r).id;
    EXPECT_EQ(s.wait(id, 60), "failed");
    const json j = json::parse(s.job_json(id));
    EXPECT_EQ(j["error"]["error"], "timeout") << j.dump();
    const std::string stage = j["stage"].is_string() ? j["stage"].get<std::string>() : "";
    EXPECT_FALSE(stage.empty()) << j.dump();
    EXPECT_NE(j["error"]["detail"].get<std::string>().find("(in stage " + stage + ")"),
              std::string::npos)
        << j.dump();
    // From the start of the run (the store's "started", in ms) to its end ("finished").
    auto ms = [](const std::string& iso) {
        std::tm tm{};
        int millis = 0;
        std::sscanf(iso.c_str(), "%d-%d-%dT%d:%d:%d.%dZ", &tm.tm_year, &tm.tm_mon, &tm.tm_mday,
                    &tm.tm_hour, &tm.tm_min, &tm.tm_sec, &millis);
        tm.tm_year -= 1900;
        tm.tm_mon -= 1;
        return double(timegm(&tm)) * 1000 + millis;
    };
    const double ran = (ms(j["finished"]) - ms(j["started"])) / 1000;
    std::printf("[ latency  ] wall-time limit of %.0f s: the job ended after %.3f s\n",
                o.job_timeout_s, ran);
    EXPECT_GE(ran, o.job_timeout_s - 0.01);
    EXPECT_LT(ran, o.job_timeout_s + kStopBound);
}

TEST_F(JobServiceTest, TheServiceGoesQuicklyWithARunningJobAndQueuesItAgain) {
    auto s = std::make_unique<JobService>(options());
    const std::string id = start_in_stage(*s, kLongJob, "frames");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    const auto t0 = Clock::now();
    s.reset();  // what SIGTERM does to the server
    const double seconds = since(t0);
    std::printf("[ latency  ] ~JobService with a running job: %.3f s\n", seconds);
    EXPECT_LT(seconds, kStopBound);
    // The interrupted run stays "running" in the store: the next start queues it again.
    JobStore store(options().data_dir + "/jobs.sqlite");
    EXPECT_EQ(store.get(id)->state, JobState::Running);
}

// Read when the test binary starts, before any service has set it.
const bool kShaderCacheEnvGiven = std::getenv("MESA_SHADER_CACHE_DIR") != nullptr ||
                                  std::getenv("MESA_GLSL_CACHE_DIR") != nullptr;

TEST_F(JobServiceTest, MesasShaderCacheGoesUnderTheDataFolder) {
    if (kShaderCacheEnvGiven)
        GTEST_SKIP() << "the environment sets Mesa's shader cache folder; the service keeps it";
    JobService s(options());
    const char* dir = std::getenv("MESA_SHADER_CACHE_DIR");
    ASSERT_NE(dir, nullptr);
    EXPECT_EQ(std::filesystem::path(dir),
              std::filesystem::absolute(options().data_dir) / "mesa-shader-cache");
}

}  // namespace
}  // namespace tracevol

namespace tracevol {
namespace {

// Owners: a Caller sees its own jobs only, another's are not_found word for word as an unknown
// id; an admin (and the default Caller, the server itself) sees all.
TEST_F(JobServiceTest, ACallerSeesOnlyItsOwnJobsAndAnAdminSeesAll) {
    ServiceOptions o = options();
    o.max_queue = 10;
    JobService s(o);
    const std::string spec = R"({"version": 1, "field": "builtin:tornado:16",
      "lines": {"source": "seeds", "seeds": [[0.3, 0.5, 0.3]]},
      "output": {"png": false, "lines_vtk": true}})";
    SubmitRequest ra;
    ra.spec_text = spec;
    ra.owner = "alice";
    ra.idempotency_key = "k";
    SubmitRequest rb = ra;
    rb.owner = "bob";
    const std::string a = s.submit(ra).id, b = s.submit(rb).id;
    EXPECT_NE(a, b);  // a key is its owner's own
    EXPECT_EQ(s.submit(ra).id, a);
    const Caller alice{"alice", false}, bob{"bob", false}, admin{"root", true};
    EXPECT_EQ(s.wait(a, 60), "succeeded");
    EXPECT_EQ(s.wait(b, 60), "succeeded");
    const auto ids = [&](const Caller& who) {
        std::vector<std::string> v;
        const json list = json::parse(s.list_json("", "", 50, who));
        for (const json& j : list["jobs"]) v.push_back(j["id"]);
        return v;
    };
    EXPECT_EQ(ids(alice), std::vector<std::string>{a});
    EXPECT_EQ(ids(bob), std::vector<std::string>{b});
    EXPECT_EQ(ids(admin), (std::vector<std::string>{a, b}));
    EXPECT_EQ(json::parse(s.job_json(a, alice))["owner"], "alice");
    const auto not_found = [&](const std::function<void()>& f) {
        try {
            f();
        } catch (const ServiceError& e) {
            EXPECT_EQ(e.kind(), ServiceErrorKind::NotFound);
            return std::string(e.what());
        }
        ADD_FAILURE() << "no error";
        return std::string();
    };
    const std::string unknown = random_uuid();
    std::string expected = not_found([&] { s.job_json(unknown, bob); });
    expected.replace(expected.find(unknown), unknown.size(), a);
    EXPECT_EQ(not_found([&] { s.job_json(a, bob); }), expected);
    EXPECT_EQ(not_found([&] { s.cancel(a, bob); }), expected);
    not_found([&] { s.artifact(a, "report.json", bob); });
    not_found([&] { s.outputs(a, bob); });
    not_found([&] { s.frames_json(a, bob); });
    EXPECT_NO_THROW(s.artifact(a, "report.json", admin));
    EXPECT_NO_THROW(s.artifact(a, "report.json", alice));
}

// ---- serve --executor slurm without Slurm: sbatch and squeue faked by scripts on PATH -------

class SlurmExecutorTest : public JobServiceTest {
protected:
    void SetUp() override {
        JobServiceTest::SetUp();
        bin_ = dir_ / "fake-slurm";
        std::filesystem::create_directories(bin_);
        old_path_ = std::getenv("PATH") ? std::getenv("PATH") : "";
        // Only the fakes: a real sbatch in /usr/bin must not answer (the scripts name the
        // commands they need by their full path).
        ::setenv("PATH", bin_.string().c_str(), 1);
    }
    void TearDown() override {
        ::setenv("PATH", old_path_.c_str(), 1);
        JobServiceTest::TearDown();
    }
    // A command on the fake PATH: a bash script.
    void fake(const std::string& name, const std::string& body) const {
        const auto p = bin_ / name;
        std::ofstream(p) << "#!/bin/bash\n" << body << "\n";
        std::filesystem::permissions(p, std::filesystem::perms::owner_all);
    }
    ServiceOptions slurm_options() const {
        ServiceOptions o = options();
        o.executor = Executor::Slurm;
        o.slurm.poll_s = 0.05;
        o.slurm.tasks = 2;
        o.slurm.binary = "/opt/tracevol/bin/tracevol";
        return o;
    }
    static std::string submit_builtin(JobService& s, const std::string& owner = "alice") {
        SubmitRequest r;
        r.spec_text = R"({"version": 1, "field": "builtin:tornado:16",
            "animation": {"frames": 4}, "output": {"width": 32, "height": 24}})";
        r.owner = owner;
        return s.submit(r).id;
    }
    std::filesystem::path bin_;
    std::string old_path_;
};

TEST_F(SlurmExecutorTest, WithoutSbatchOnPathTheServiceRefusesToStartSayingSo) {
    try {
        JobService s(slurm_options());
        ADD_FAILURE() << "started without sbatch";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("sbatch is not on PATH"), std::string::npos)
            << e.what();
    }
}

// The chain's ids are stored, every sbatch call carries the job's id and user, and a chain
// that leaves the queue without a report fails the job, its detail naming no server path.
TEST_F(SlurmExecutorTest, TheChainIsSubmittedOnceItsIdsStoredAndItsEndFollowed) {
    const std::string log = (dir_ / "sbatch.log").string();
    fake("sbatch",
         "[[ $1 == --version ]] && { echo 'slurm 0'; exit 0; }\n"
         "printf '%s\\n' \"$@\" >>'" +
             log + "'; echo ---- >>'" + log +
             "'\n"
             "n=$(/usr/bin/grep -c -- ---- '" +
             log + "'); echo $((100 + n))");
    fake("squeue", "exit 0");  // every job has left the queue
    fake("scontrol", "exit 0");
    JobService s(slurm_options());
    const std::string id = submit_builtin(s);
    EXPECT_EQ(s.wait(id, 20), "failed");
    const json j = json::parse(s.job_json(id));
    EXPECT_EQ(j["error"]["error"], "chain_failed") << j.dump();
    expect_no_server_path(j.dump());

    JobStore store((dir_ / "data" / "jobs.sqlite").string());
    const json rec = json::parse(store.get(id)->slurm_json);
    EXPECT_EQ(rec["chain"], slurm_chain_id(id));
    EXPECT_EQ(rec["jobs"], json({{"prepare", "101"}, {"frames", "102"}, {"finalize", "103"}}));
    std::ifstream in(log);
    const std::string calls((std::istreambuf_iterator<char>(in)), {});
    const std::string comment =
        "--comment=tracevol:" + slurm_chain_id(id) + " job=" + id + " user=alice";
    int comments = 0;
    for (std::size_t at = 0; (at = calls.find(comment, at)) != std::string::npos; ++at) ++comments;
    EXPECT_EQ(comments, 3) << calls;
    EXPECT_NE(calls.find("--array=0-1"), std::string::npos) << calls;  // 4 frames, 2 tasks
    EXPECT_NE(calls.find("--dependency=afterok:101"), std::string::npos) << calls;
    // The batch scripts run the configured binary on the job's folder in the data dir.
    std::ifstream script(dir_ / "data" / "jobs" / id / "out" / ".tracevol" / "s1-frames.sh");
    const std::string text((std::istreambuf_iterator<char>(script)), {});
    EXPECT_NE(text.find("'/opt/tracevol/bin/tracevol' slurm-task frames"), std::string::npos)
        << text;
}

// sbatch refusing (a bad partition): the job fails with sbatch's word, the server's paths
// (sbatch names the script) hidden.
TEST_F(SlurmExecutorTest, AnSbatchRefusalFailsTheJobWithoutServerPaths) {
    fake("sbatch",
         "[[ $1 == --version ]] && exit 0\n"
         "echo \"sbatch: error: invalid partition for ${@: -1}\" >&2; exit 1");
    fake("squeue", "exit 0");
    JobService s(slurm_options());
    const std::string id = submit_builtin(s);
    EXPECT_EQ(s.wait(id, 20), "failed");
    const json j = json::parse(s.job_json(id));
    EXPECT_EQ(j["error"]["error"], "slurm_refused") << j.dump();
    EXPECT_NE(j["error"]["detail"].get<std::string>().find("invalid partition"), std::string::npos);
    expect_no_server_path(j.dump());
    JobStore store((dir_ / "data" / "jobs.sqlite").string());
    EXPECT_EQ(store.get(id)->slurm_json, "");  // nothing in Slurm: nothing to follow
}

// A big server follows many chains with one squeue per --slurm-poll interval, listing every
// chain's jobs, never one squeue per chain (a fake squeue logs its calls).
TEST_F(SlurmExecutorTest, EveryChainTheServerFollowsSharesOneSqueuePerPoll) {
    const std::string log = (dir_ / "squeue.log").string();
    // $$: the fake's own pid, a different number for each of the concurrent submissions.
    fake("sbatch", "[[ $1 == --version ]] && exit 0\necho $$");
    fake("squeue", "echo \"$*\" >>'" + log +
                       "'\n"
                       "while [[ $# -gt 0 ]]; do [[ $1 == -j ]] && ids=$2; shift; done\n"
                       "IFS=, read -ra all <<<\"$ids\"\n"
                       "for i in \"${all[@]}\"; do echo \"$i|RUNNING|n1|tracevol-x\"; done");
    fake("scancel", "exit 0");
    const int chains = 6;
    ServiceOptions o = slurm_options();
    o.workers = chains;
    JobService s(o);
    for (int i = 0; i < chains; ++i) submit_builtin(s);
    auto read_calls = [&] {
        std::ifstream in(log);
        std::vector<std::string> v;
        for (std::string line; std::getline(in, line);) v.push_back(line);
        return v;
    };
    auto listed = [](const std::string& call) {  // the ids of its -j list
        const std::size_t at = call.find(" -j ");
        if (at == std::string::npos) return 0;
        const std::string list = call.substr(at + 4, call.find(' ', at + 4) - at - 4);
        return int(std::count(list.begin(), list.end(), ',')) + 1;
    };
    // Until one call lists all the chains' jobs (three each).
    std::size_t from = 0;
    for (int i = 0; i < 400 && from == 0; ++i) {
        const auto calls = read_calls();
        if (!calls.empty() && listed(calls.back()) == 3 * chains) from = calls.size();
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ASSERT_GT(from, 0u) << "no squeue call listed every chain's jobs";
    const auto t0 = std::chrono::steady_clock::now();
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    const auto calls = read_calls();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::size_t made = calls.size() - from;
    // One per 0.05 s poll at most (a few more for the read's own lag); one per chain per poll
    // would be 6 times as many.
    EXPECT_LE(double(made), seconds / 0.05 + 3) << made << " calls in " << seconds << " s";
    EXPECT_GE(made, 1u);
    for (std::size_t i = from; i < calls.size(); ++i)
        EXPECT_EQ(listed(calls[i]), 3 * chains) << calls[i];
}

// A task that fails with a library error (here a bad field's byte, as the prepare task writes
// it into the chain's report.json) gives the client the error a local run gives: its code by
// kind, the message with the client's name for the upload, no server path.
TEST_F(SlurmExecutorTest, AFailedTaskGivesTheClientTheLocalExecutorsError) {
    // The fake sbatch plays the prepare task failing: the chain's report, as slurm-task writes
    // it, with chain.json's id and field (the upload's path on the server).
    fake("sbatch", R"([[ $1 == --version ]] && exit 0
script=${@: -1}; meta=${script%/*}; out=${meta%/*}
c=$(<"$meta/chain.json")
[[ $c =~ \"id\":\ \"(tv-[0-9a-f]+)\" ]] && id=${BASH_REMATCH[1]}
[[ $c =~ \"field\":\ \"([^\"]+)\" ]] && field=${BASH_REMATCH[1]}
if [[ $script == *prepare.sh ]]; then
  printf '{"status": "failed", "error": "%s:byte 40: 24 bytes of samples, expected 96",
    "failed": {"part": "prepare", "error": "x", "error_kind": "format error",
    "error_context": "%s:byte 40"}, "cluster": {"scheduler": "slurm", "id": "%s"}}\n' \
    "$field" "$field" "$id" >"$out/report.json"
fi
echo $$)");
    fake("squeue", "exit 0");  // the chain has left the queue
    fake("scontrol", "exit 0");
    JobService s(slurm_options());
    const std::string id = submit_upload(s);
    EXPECT_EQ(s.wait(id, 20), "failed");
    const json j = json::parse(s.job_json(id));
    EXPECT_EQ(j["error"], json({{"error", "bad_field"},
                                {"detail", "flow.nrrd:byte 40: 24 bytes of samples, expected 96"}}))
        << j.dump();
    expect_no_server_path(j.dump());
}

}  // namespace
}  // namespace tracevol
