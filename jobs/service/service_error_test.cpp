// ServiceError's JSON body, and client input the spec parser refuses reaching the service as
// a bad request (400) rather than an internal error (500): text that is not UTF-8, numbers
// beyond a double, a byte count of "nan".
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/testing/scratch_dir.h"
#include "jobs/service/job_service.h"

namespace tracevol {
namespace {

using json = nlohmann::json;

TEST(ServiceErrorBody, IsJsonWhateverTheDetailHolds) {
    ServiceError e(ServiceErrorKind::BadRequest, "bad_spec", "quotes a raw byte: \xff\xfe",
                   "/a\xc0");
    e.errors_json = "[not json";
    json body;
    ASSERT_NO_THROW(body = json::parse(e.body_json()));
    EXPECT_EQ(body["error"], "bad_spec");
    EXPECT_EQ(body["detail"], "quotes a raw byte: \xef\xbf\xbd\xef\xbf\xbd");  // U+FFFD twice
    EXPECT_EQ(body["pointer"], "/a\xef\xbf\xbd");
    EXPECT_FALSE(body.contains("errors"));  // unparsable: left out, not a throw

    e.errors_json = R"([{"pointer": "/x", "message": "m"}])";
    body = json::parse(e.body_json());
    EXPECT_EQ(body["errors"][0]["pointer"], "/x");
}

class ServiceBadInput : public test_support::ScratchDirTest {};

TEST_F(ServiceBadInput, SpecsThatAreNotJsonAreBadRequestsNamingThePlace) {
    ServiceOptions o;
    o.data_dir = (dir_ / "data").string();
    o.backend = "osmesa";
    JobService s(o);
    struct Case {
        std::string spec, expect;
    };
    const std::vector<Case> cases = {
        {"{\"version\": 1, \"views\": [{\"name\": \"a\xff\"}]}", "byte 36"},
        {"{\"version\": 1, \"animation\": {\"l_offset_per_frame\": 1e400}}", "byte 51"},
        {R"({"version": 1, "field": {"max_memory": "nan"}})", "/field/max_memory"},
        {R"({"version": 1, "field": {"max_memory": "-nan"}})", "/field/max_memory"},
    };
    for (const Case& c : cases) {
        SubmitRequest r;
        r.spec_text = c.spec;
        try {
            s.submit(r);
            ADD_FAILURE() << "accepted: " << c.spec;
        } catch (const ServiceError& e) {
            EXPECT_EQ(e.kind(), ServiceErrorKind::BadRequest) << e.what();
            EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << e.what();
            json body;
            ASSERT_NO_THROW(body = json::parse(e.body_json())) << c.spec;
            EXPECT_EQ(body["error"], "bad_spec");
        } catch (const std::exception& e) {
            ADD_FAILURE() << "not a ServiceError (a 500): " << e.what();
        }
    }
}

}  // namespace
}  // namespace tracevol
