// Upload safety against the real `tracevol serve` on loopback (port 0): an uploaded field whose
// header names another file on the server (/etc/passwd, a file beside the data dir) is refused
// before any job exists, and nothing a client reads (errors, job status, report.json) names a
// path inside the server's data dir. docs/security.md says what a job may read.
#include <cstring>

#include "tests/server/server_support.h"

namespace {

using namespace tracevol_server_test;

class UploadSafety : public ServerTest {
protected:
    // Fails the test if `text`, which a client read, names the data dir or a file in it.
    void expect_no_server_path(const std::string& text) const {
        EXPECT_EQ(text.find((dir_ / "data").string()), std::string::npos) << text;
        EXPECT_EQ(text.find("uploads/"), std::string::npos) << text;
    }
};

// A 2 x 2 x 2 field of (1, 0, 0): the NRRD header's six lines, and its samples.
const std::string kNrrdHeader =
    "NRRD0004\ntype: float\ndimension: 4\nsizes: 3 2 2 2\nendian: little\nencoding: raw\n";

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

const std::string kSpec = R"({"version": 1, "field": "flow.nrrd",
  "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
  "output": {"png": false, "lines_vtk": true}})";

httplib::Result upload(httplib::Client& c, const std::string& name, const std::string& bytes) {
    const httplib::MultipartFormDataItems items = {
        {"spec", kSpec, "", "application/json"},
        {"field", bytes, name, "application/octet-stream"}};
    return c.Post("/v1/jobs", items);
}

TEST_F(UploadSafety, AnUploadedHeaderNamingAServerFileIsRefused) {
    // A file the server can read, beside its data dir: before the fix its bytes came back as
    // the field's velocities in lines.vtk.
    const fs::path secret = dir_ / "secret.raw";
    std::ofstream(secret, std::ios::binary) << uniform_samples();
    Server s(dir_ / "data");
    auto c = s.client();
    for (const std::string& target :
         {secret.string(), std::string("../../secret.raw"), std::string("/etc/passwd")}) {
        SCOPED_TRACE(target);
        const auto r = upload(c, "evil.nrrd",
                              kNrrdHeader + "data file: " + target + "\n\n" + uniform_samples());
        ASSERT_TRUE(r);
        EXPECT_EQ(r->status, 400) << r->body;
        const json e = json::parse(r->body, nullptr, false);
        EXPECT_EQ(e["error"], "bad_field") << r->body;
        const std::string detail = e.value("detail", "");
        EXPECT_EQ(detail.rfind("evil.nrrd:line 7: ", 0), 0u) << detail;
        EXPECT_NE(detail.find("names another file"), std::string::npos) << detail;
        expect_no_server_path(r->body);
    }
    const auto list = c.Get("/v1/jobs");
    ASSERT_TRUE(list);
    EXPECT_TRUE(json::parse(list->body)["jobs"].empty()) << list->body;
}

TEST_F(UploadSafety, AJobOfAnUploadShowsNoServerPath) {
    Server s(dir_ / "data");
    auto c = s.client();
    const auto r = upload(c, "flow.nrrd", kNrrdHeader + "\n" + uniform_samples());
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 202) << r->body;
    const std::string url = json::parse(r->body)["url"];
    json job;
    const auto t0 = Clock::now();
    do {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        const auto g = c.Get(url);
        ASSERT_TRUE(g);
        job = json::parse(g->body);
    } while (job["state"] != "succeeded" && job["state"] != "failed" &&
             Clock::now() - t0 < std::chrono::seconds(60));
    ASSERT_EQ(job["state"], "succeeded") << job.dump();
    EXPECT_EQ(job["report"]["spec"]["field"]["source"], "flow.nrrd");
    expect_no_server_path(job.dump());
    const auto report = c.Get(url + "/artifacts/report.json");
    ASSERT_TRUE(report);
    EXPECT_EQ(report->status, 200);
    expect_no_server_path(report->body);
}

}  // namespace
