#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <utility>

#include "core/field/readers/field_reader.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

// v(i,j,k) = (i + 10j + 100k, -i, 0.5k): exact in float32.
Vec3 expected_value(int i, int j, int k) { return {i + 10.0 * j + 100.0 * k, -1.0 * i, 0.5 * k}; }

template <typename T>
void put(std::string& out, T value, bool big_endian) {
    char b[sizeof(T)];
    std::memcpy(b, &value, sizeof(T));
    if (big_endian == host_is_little_endian()) std::reverse(b, b + sizeof(T));
    out.append(b, sizeof(T));
}

std::string vec_file(Dims d, bool big_endian) {
    std::string out;
    for (int a = 0; a < 3; ++a) put<std::int32_t>(out, d[a], big_endian);
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const Vec3 v = expected_value(i, j, k);
                for (int c = 0; c < 3; ++c) put<float>(out, float(v[c]), big_endian);
            }
    return out;
}

class OsuVecReader : public test_support::ScratchDirTest {};

void expect_field(const VectorField& f, Dims d) {
    ASSERT_EQ(f.dims(), d);
    EXPECT_EQ(f.origin(), Vec3(0, 0, 0));
    EXPECT_EQ(f.spacing(), Vec3(1, 1, 1));
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) ASSERT_EQ(f.at(i, j, k), expected_value(i, j, k));
}

TEST_F(OsuVecReader, LittleEndian) {
    expect_field(read_osu_vec(write("f.vec", vec_file({5, 4, 3}, false))), {5, 4, 3});
}

TEST_F(OsuVecReader, ByteSwappedFileIsDetected) {
    expect_field(read_osu_vec(write("swapped.vec", vec_file({5, 4, 3}, true))), {5, 4, 3});
    // Dims sane both ways round would be ambiguous; 256 x 2 x 2 swapped reads as 65536 x
    // 33554432 x 33554432, which the size rules out.
    expect_field(read_osu_vec(write("swapped256.vec", vec_file({256, 2, 2}, true))), {256, 2, 2});
}

TEST_F(OsuVecReader, WrongFileSizeSaysExpectedAndActual) {
    std::string bytes = vec_file({5, 4, 3}, false);
    bytes += "xyz";  // 3 trailing bytes
    const std::string path = write("long.vec", bytes);
    try {
        read_osu_vec(path);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Format);
        const std::string what = e.what();
        EXPECT_NE(what.find("long.vec"), std::string::npos) << what;
        EXPECT_NE(what.find(std::to_string(bytes.size())), std::string::npos) << what;
        EXPECT_NE(what.find(std::to_string(12 + 12 * 60)), std::string::npos) << what;
    }
    bytes.resize(12 + 12 * 60 - 12);  // one sample short
    try {
        read_osu_vec(write("short.vec", bytes));
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Format);
        EXPECT_NE(std::string(e.what()).find("short.vec"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("732"), std::string::npos) << e.what();
    }
}

TEST_F(OsuVecReader, BadHeaders) {
    for (const auto& [name, bytes] : std::initializer_list<std::pair<const char*, std::string>>{
             {"empty.vec", ""},
             {"tiny.vec", "abcdefgh"},
             {"negative.vec", vec_file({-5, 4, 3}, false)},
             {"zero.vec", vec_file({0, 4, 3}, false)},
         }) {
        SCOPED_TRACE(name);
        try {
            read_osu_vec(write(name, bytes));
            ADD_FAILURE() << "no error";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Format);
            EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
        }
    }
}

TEST_F(OsuVecReader, MemoryLimitIsEnforced) {
    ReadOptions small;
    small.memory_limit = 100;  // the field needs 720 bytes
    try {
        read_osu_vec(write("f.vec", vec_file({5, 4, 3}, false)), small);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded) << e.what();
    }
}

}  // namespace
}  // namespace tracevol
