// A child process for the submit tests: `tracevol ARGS...` with its stdout and stderr in files,
// extra environment variables, a bounded wait and signals; killed if a test ends early.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "tests/server/server_support.h"

namespace tracevol_server_test {

class Child {
public:
    Child(const std::vector<std::string>& args, const fs::path& log_stem,
          const std::vector<std::string>& env = {})
        : out_(log_stem.string() + ".out"), err_(log_stem.string() + ".err") {
        std::vector<std::string> all = {TRACEVOL_BINARY};
        all.insert(all.end(), args.begin(), args.end());
        std::vector<char*> argv;
        for (auto& a : all) argv.push_back(a.data());
        argv.push_back(nullptr);
        std::vector<std::string> envs;
        for (char** e = environ; *e; ++e)
            if (std::string(*e).rfind("TRACEVOL_TOKEN=", 0) != 0) envs.push_back(*e);
        envs.insert(envs.end(), env.begin(), env.end());
        std::vector<char*> envp;
        for (auto& e : envs) envp.push_back(e.data());
        envp.push_back(nullptr);
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        posix_spawn_file_actions_addopen(&fa, 1, out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        posix_spawn_file_actions_addopen(&fa, 2, err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        EXPECT_EQ(posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), envp.data()), 0);
        posix_spawn_file_actions_destroy(&fa);
    }
    ~Child() {
        if (pid_ > 0) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
    }
    Child(const Child&) = delete;
    Child& operator=(const Child&) = delete;

    void signal(int sig) const { ::kill(pid_, sig); }
    // The exit status, 128 + the signal if one ended it, or -1 (and a failure) after timeout_s.
    int wait(double timeout_s = 120) {
        const auto t0 = Clock::now();
        for (;;) {
            int st = 0;
            const pid_t r = ::waitpid(pid_, &st, WNOHANG);
            if (r == pid_) {
                pid_ = -1;
                return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
            }
            if (Clock::now() - t0 > std::chrono::duration<double>(timeout_s)) {
                ADD_FAILURE() << "still running after " << timeout_s << " s; stderr:\n" << err();
                return -1;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
    }
    std::string out() const { return slurp(out_); }
    std::string err() const { return slurp(err_); }

private:
    fs::path out_, err_;
    pid_t pid_ = -1;
};

// Runs `tracevol ARGS...` to its end; returns the exit status.
inline int run_tracevol(const std::vector<std::string>& args, const fs::path& log_stem,
                        std::string* out = nullptr, std::string* err = nullptr,
                        const std::vector<std::string>& env = {}) {
    Child c(args, log_stem, env);
    const int rc = c.wait();
    if (out) *out = c.out();
    if (err) *err = c.err();
    return rc;
}

}  // namespace tracevol_server_test
