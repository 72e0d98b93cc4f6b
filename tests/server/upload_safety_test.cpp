// Upload safety against the real `tracevol serve` on loopback (port 0): an uploaded field whose
// header names another file on the server (/etc/passwd, a file beside the data dir) is refused
// before any job exists, and nothing a client reads (errors, job status, report.json) names a
// path inside the server's data dir. docs/security.md says what a job may read.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// `tracevol serve --workers 1` on a fresh data dir, stopped with SIGTERM at the end.
class Server {
public:
    explicit Server(fs::path data) : data_(std::move(data)) {
        const fs::path port_file = data_.string() + ".port";
        std::vector<std::string> args = {
            TRACEVOL_BINARY,    "serve",      "--port",       "0",         "--port-file",
            port_file.string(), "--data-dir", data_.string(), "--workers", "1"};
        std::vector<char*> argv;
        for (auto& a : args) argv.push_back(a.data());
        argv.push_back(nullptr);
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        const std::string log = data_.string() + ".log";
        posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
        const int spawned = posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
        posix_spawn_file_actions_destroy(&fa);
        if (spawned != 0) {
            ADD_FAILURE() << "cannot start " << TRACEVOL_BINARY;
            pid_ = -1;
            return;
        }
        const auto t0 = Clock::now();
        while (!fs::exists(port_file) && Clock::now() - t0 < std::chrono::seconds(30))
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        if (!fs::exists(port_file)) {
            ADD_FAILURE() << "the server did not start: " << slurp(log);
            return;
        }
        port_ = std::stoi(slurp(port_file));
    }
    ~Server() {
        if (pid_ <= 0) return;
        ::kill(pid_, SIGTERM);
        int st = 0;
        ::waitpid(pid_, &st, 0);
    }

    httplib::Client client() const {
        httplib::Client c("127.0.0.1", port_);
        c.set_read_timeout(60);
        return c;
    }

private:
    fs::path data_;
    pid_t pid_ = -1;
    int port_ = 0;
};

class UploadSafety : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               (std::string("tracevol_upload_") + info->name() + "_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override {
        if (!HasFailure()) fs::remove_all(dir_);
    }
    // Fails the test if `text`, which a client read, names the data dir or a file in it.
    void expect_no_server_path(const std::string& text) const {
        EXPECT_EQ(text.find((dir_ / "data").string()), std::string::npos) << text;
        EXPECT_EQ(text.find("uploads/"), std::string::npos) << text;
    }
    fs::path dir_;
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
