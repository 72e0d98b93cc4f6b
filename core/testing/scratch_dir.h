// Test support: a GoogleTest fixture giving each test its own empty folder under the system
// temp directory (removed afterwards) and a helper that writes a file there; and
// remove_if_the_test_passes for folders a test makes itself. Header-only, for the `*_test.cpp`
// files; the core library does not include it.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <system_error>
#include <vector>

namespace tracevol::test_support {

// Removes `dir` when the running test ends, unless it failed (what it left is then kept for a
// look). A suite leaves nothing behind: the e2e tests' folders held up to 0.8 GB each (caches of
// trace volumes), and runs of the whole suite had filled a 96 GB disk.
inline void remove_if_the_test_passes(const std::filesystem::path& dir) {
    struct Remover : ::testing::EmptyTestEventListener {
        std::vector<std::filesystem::path> dirs;
        void OnTestEnd(const ::testing::TestInfo& info) override {
            for (const auto& d : dirs) {
                std::error_code ec;
                if (!info.result()->Failed()) std::filesystem::remove_all(d, ec);
            }
            dirs.clear();
        }
    };
    // Owned by GoogleTest's listener list from its first use to the end of the process.
    static Remover* remover = [] {
        auto* r = new Remover;
        ::testing::UnitTest::GetInstance()->listeners().Append(r);
        return r;
    }();
    remover->dirs.push_back(dir);
}

class ScratchDirTest : public ::testing::Test {
protected:
    void SetUp() override {
        static std::atomic<int> counter{0};
        dir_ = std::filesystem::temp_directory_path() /
               ("tracevol_test_" + std::to_string(std::random_device{}()) + "_" +
                std::to_string(counter++));
        std::filesystem::create_directories(dir_);
    }
    void TearDown() override {
        std::error_code ec;
        std::filesystem::remove_all(dir_, ec);
    }
    // Writes `bytes` to `name` in the scratch folder and returns its path.
    std::string write(const std::string& name, const std::string& bytes) const {
        const std::string path = (dir_ / name).string();
        std::ofstream(path, std::ios::binary) << bytes;
        return path;
    }
    std::filesystem::path dir_;
};

}  // namespace tracevol::test_support
