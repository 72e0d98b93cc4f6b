// Test support: a GoogleTest fixture giving each test its own empty folder under the system
// temp directory (removed afterwards) and a helper that writes a file there. Header-only, for
// the `*_test.cpp` files; the core library does not include it.
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace tracevol::test_support {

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
