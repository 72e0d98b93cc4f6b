// The job service in-process, without HTTP: what submit() refuses before a job exists, and a
// job that took the server down on every run is given up. tests/server/ covers the rest
// through the real binary.
#include "jobs/service/job_service.h"

#include <gtest/gtest.h>

#include <filesystem>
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
    // The error submit() throws for `spec`.
    static ServiceError refusal(JobService& s, const std::string& spec) {
        SubmitRequest r;
        r.spec_text = spec;
        try {
            s.submit(r);
        } catch (const ServiceError& e) {
            return e;
        }
        ADD_FAILURE() << "accepted: " << spec;
        return ServiceError(ServiceErrorKind::Internal, "", "");
    }
};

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

}  // namespace
}  // namespace tracevol
