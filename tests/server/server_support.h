// What the server tests share: the real `tracevol serve` binary started on loopback (port 0)
// with its data in a scratch folder, a cpp-httplib client for it, small specs, and polling.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

extern char** environ;

namespace tracevol_server_test {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

inline std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// A small job: 32^3 tornado, two seed lines, `frames` frames of 64 x 48.
inline std::string spec(int frames, int width = 64) {
    return R"({"version": 1, "field": "builtin:tornado:32",
      "lines": {"source": "seeds", "seeds": [[0.3, 0.5, 0.3], [0.7, 0.5, 0.6]]},
      "volumes": {"trace": 32},
      "views": [{"mode": "trace", "appearance": "strips", "thickness": 0.04}],
      "animation": {"frames": )" +
           std::to_string(frames) + R"(, "orbit_deg_per_frame": 1},
      "output": {"width": )" +
           std::to_string(width) + R"(, "height": 48}})";
}

// No frames, no GL: the lines alone.
const std::string kLinesOnly = R"({"version": 1, "field": "builtin:tornado:32",
  "lines": {"source": "seeds", "seeds": [[0.3, 0.5, 0.3]]},
  "output": {"png": false, "lines_vtk": true}})";

class Server {
public:
    Server(fs::path data, std::vector<std::string> extra = {})
        : data_(std::move(data)), extra_(std::move(extra)) {
        start();
    }
    ~Server() {
        if (pid_ > 0) stop(SIGTERM);
    }

    void start() {
        const fs::path port_file = data_.string() + ".port";
        fs::remove(port_file);
        std::vector<std::string> args = {
            TRACEVOL_BINARY,    "serve",      "--port",      "0", "--port-file",
            port_file.string(), "--data-dir", data_.string()};
        if (std::find(extra_.begin(), extra_.end(), "--workers") == extra_.end())
            args.insert(args.end(), {"--workers", "1"});
        args.insert(args.end(), extra_.begin(), extra_.end());
        std::vector<char*> argv;
        for (auto& a : args) argv.push_back(a.data());
        argv.push_back(nullptr);
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        const std::string log = data_.string() + ".log";
        posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
        ASSERT_EQ(posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ), 0);
        posix_spawn_file_actions_destroy(&fa);
        const auto t0 = Clock::now();
        while (!fs::exists(port_file)) {
            ASSERT_LT(Clock::now() - t0, std::chrono::seconds(30)) << slurp(log);
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        port_ = std::stoi(slurp(port_file));
    }
    // Stops the process with `sig` and waits for it; returns its exit status.
    int stop(int sig) {
        ::kill(pid_, sig);
        int st = 0;
        ::waitpid(pid_, &st, 0);
        pid_ = -1;
        return st;
    }

    httplib::Client client(const std::string& token = "") const {
        httplib::Client c("127.0.0.1", port_);
        c.set_read_timeout(60);
        if (!token.empty()) c.set_bearer_token_auth(token);
        return c;
    }
    const fs::path& data() const { return data_; }
    int port() const { return port_; }
    pid_t pid() const { return pid_; }
    std::string log() const { return slurp(data_.string() + ".log"); }

private:
    fs::path data_;
    std::vector<std::string> extra_;
    pid_t pid_ = -1;
    int port_ = 0;
};

class ServerTest : public ::testing::Test {
protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() /
               (std::string("tracevol_server_") + info->name() + "_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override {
        if (!HasFailure()) fs::remove_all(dir_);
    }
    fs::path dir_;
};

inline json body(const httplib::Result& r) {
    EXPECT_TRUE(r) << "no response";
    if (!r) return json();
    EXPECT_EQ(r->get_header_value("Content-Type").rfind("application/json", 0), 0u) << r->body;
    return json::parse(r->body, nullptr, false);
}

inline std::string submit(httplib::Client& c, const std::string& s, int expect = 202) {
    auto r = c.Post("/v1/jobs", s, "application/json");
    EXPECT_TRUE(r);
    if (!r) return "";
    EXPECT_EQ(r->status, expect) << r->body;
    return json::parse(r->body)["id"].get<std::string>();
}

inline json get_job(httplib::Client& c, const std::string& id) {
    return body(c.Get("/v1/jobs/" + id));
}

// Polls until the job's state is one of `states`.
inline json wait_state(httplib::Client& c, const std::string& id, std::set<std::string> states,
                       double timeout_s = 120) {
    const auto t0 = Clock::now();
    for (;;) {
        json j = get_job(c, id);
        if (j.is_object() && states.count(j["state"].get<std::string>())) return j;
        if (Clock::now() - t0 > std::chrono::duration<double>(timeout_s)) {
            ADD_FAILURE() << "job " << id << " still " << j.dump();
            return j;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
}

}  // namespace tracevol_server_test
