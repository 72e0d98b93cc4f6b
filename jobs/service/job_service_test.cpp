// The job service in-process, without HTTP: what submit() refuses before a job exists, a job
// that took the server down on every run is given up, and no upload makes the server read
// another file nor any message show a server path. tests/server/ covers the rest through the
// real binary.
#include "jobs/service/job_service.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/testing/scratch_dir.h"
#include "jobs/store/job_store.h"
#include "jobs/store/uuid.h"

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
    // Fails the test if `text` (a message or document a client reads) names the data dir, a
    // file in it, or the cache a test gives ("cache_is_a_file").
    void expect_no_server_path(const std::string& text) const {
        EXPECT_EQ(text.find((dir_ / "data").string()), std::string::npos) << text;
        EXPECT_EQ(text.find("cache_is_a_file"), std::string::npos) << text;
        EXPECT_EQ(text.find("uploads/"), std::string::npos) << text;
        EXPECT_EQ(text.find("field.nrrd"), std::string::npos) << text;  // the job folder's name
    }
};

// A 2 x 2 x 2 field of (1, 0, 0) vectors: the NRRD header's lines, without the blank line.
const std::string kNrrdHeader =
    "NRRD0004\n"
    "type: float\n"
    "dimension: 4\n"
    "sizes: 3 2 2 2\n"
    "endian: little\n"
    "encoding: raw\n";

std::string uniform_samples() {
    std::string out;
    for (int i = 0; i < 8; ++i) {
        for (const float v : {1.0f, 0.0f, 0.0f}) {
            char b[4];
            std::memcpy(b, &v, 4);  // the test hosts are little-endian
            out.append(b, 4);
        }
    }
    return out;
}

// A spec whose job is short: one seed, lines.vtk only, no frames.
const std::string kUploadSpec = R"({"version": 1, "field": "flow.nrrd",
    "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
    "output": {"png": false, "lines_vtk": true}})";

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
    SubmitRequest r;
    r.spec_text = kUploadSpec;
    r.field_path = s.new_upload_path();
    r.field_filename = "flow.nrrd";
    std::ofstream(r.field_path, std::ios::binary) << kNrrdHeader + "\n" + uniform_samples();
    const std::string id = s.submit(r).id;
    ASSERT_EQ(s.wait(id, 60), "succeeded") << s.job_json(id);
    const json j = json::parse(s.job_json(id));
    EXPECT_EQ(j["report"]["spec"]["field"]["source"], "flow.nrrd") << j["report"]["spec"].dump();
    expect_no_server_path(j.dump());
    const OutputFile report = s.artifact(id, "report.json");
    std::ifstream in(report.path);
    const std::string text{std::istreambuf_iterator<char>(in), {}};
    EXPECT_EQ(json::parse(text), j["report"]);
}

}  // namespace
}  // namespace tracevol
