// Support for the end-to-end tests: run the real `tracevol` binary through the shell with its
// stdout and stderr captured, read a file whole, and give each test an empty folder.
// Header-only; TRACEVOL_BINARY is defined by tests/CMakeLists.txt.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "core/testing/scratch_dir.h"

namespace tracevol::e2e {

struct Result {
    int status = -1;  // exit code; -1 if the process did not exit normally
    std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// An empty folder named after the running test and this process, under the system temp
// directory (two checkouts may run the suite on one machine at once); removed when the test
// ends, unless it failed.
inline std::filesystem::path work_dir() {
    namespace fs = std::filesystem;
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const fs::path d =
        fs::temp_directory_path() / (std::string("tracevol_e2e_") + info->test_suite_name() + "_" +
                                     info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    test_support::remove_if_the_test_passes(d);
    return d;
}

// Runs `tracevol ARGS`, capturing stdout and stderr.
inline Result tracevol(const std::string& args) {
    namespace fs = std::filesystem;
    const fs::path err =
        fs::temp_directory_path() / ("tracevol_e2e_stderr_" + std::to_string(::getpid()));
    const std::string cmd = std::string(TRACEVOL_BINARY) + " " + args + " 2>" + err.string();
    Result r;
    FILE* p = ::popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
    const int st = ::pclose(p);
    r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    r.err = slurp(err);
    fs::remove(err);
    return r;
}

}  // namespace tracevol::e2e
