#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "core/field/readers/field_reader.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

// v(i,j,k) = (i + 10j + 100k, -i, 0.5k): exact in float32 and float64.
Vec3 expected_value(int i, int j, int k) { return {i + 10.0 * j + 100.0 * k, -1.0 * i, 0.5 * k}; }

template <typename T>
std::string samples(Dims d, bool big_endian) {
    std::string out;
    for (int k = 0; k < d.z; ++k)
        for (int j = 0; j < d.y; ++j)
            for (int i = 0; i < d.x; ++i) {
                const Vec3 v = expected_value(i, j, k);
                for (int c = 0; c < 3; ++c) {
                    const T x = static_cast<T>(v[c]);
                    char b[sizeof(T)];
                    std::memcpy(b, &x, sizeof(T));
                    if (big_endian == host_is_little_endian()) std::reverse(b, b + sizeof(T));
                    out.append(b, sizeof(T));
                }
            }
    return out;
}

class RawReader : public test_support::ScratchDirTest {};

void expect_field(const VectorField& f, const RawLayout& layout) {
    ASSERT_EQ(f.dims(), layout.dims);
    EXPECT_EQ(f.origin(), layout.origin);
    EXPECT_EQ(f.spacing(), layout.spacing);
    for (int k = 0; k < layout.dims.z; ++k)
        for (int j = 0; j < layout.dims.y; ++j)
            for (int i = 0; i < layout.dims.x; ++i)
                ASSERT_EQ(f.at(i, j, k), expected_value(i, j, k)) << i << "," << j << "," << k;
}

TEST_F(RawReader, EveryTypeAndByteOrder) {
    RawLayout layout;
    layout.dims = {5, 4, 3};
    layout.origin = {-1, 2, 0.5};
    layout.spacing = {0.5, 0.25, 2};
    for (const ScalarType type : {ScalarType::Float32, ScalarType::Float64}) {
        for (const bool big : {false, true}) {
            SCOPED_TRACE(std::string(type == ScalarType::Float32 ? "float32" : "float64") +
                         (big ? " big" : " little"));
            layout.type = type;
            layout.big_endian = big;
            const std::string data = type == ScalarType::Float32
                                         ? samples<float>(layout.dims, big)
                                         : samples<double>(layout.dims, big);
            expect_field(read_raw(write("f.raw", data), layout), layout);
        }
    }
}

TEST_F(RawReader, LargeConvertedFieldCrossesStagingChunks) {
    // 80 x 80 x 50 float64 = 7.7 MB, more than the reader's 4 MiB staging buffer, whose
    // chunk boundary falls inside a sample (4 MiB / 8 bytes is not a multiple of 3).
    RawLayout layout;
    layout.dims = {80, 80, 50};
    layout.type = ScalarType::Float64;
    layout.big_endian = true;
    expect_field(read_raw(write("big.raw", samples<double>(layout.dims, true)), layout), layout);
}

TEST_F(RawReader, HeaderBytesAreSkipped) {
    RawLayout layout;
    layout.dims = {5, 4, 3};
    layout.header_bytes = 7;
    expect_field(read_raw(write("h.raw", "HEADER!" + samples<float>(layout.dims, false)), layout),
                 layout);
}

TEST_F(RawReader, SizeMismatchNamesExpectedAndActual) {
    RawLayout layout;
    layout.dims = {5, 4, 3};
    layout.type = ScalarType::Float64;
    const std::string data = samples<float>(layout.dims, false);  // float32: half the size
    const std::string path = write("mismatch.raw", data);
    try {
        read_raw(path, layout);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Format);
        const std::string what = e.what();
        EXPECT_NE(what.find("mismatch.raw"), std::string::npos) << what;
        EXPECT_NE(what.find("720"), std::string::npos) << what;   // actual
        EXPECT_NE(what.find("1440"), std::string::npos) << what;  // expected
    }
    // Trailing bytes are an error too: nothing else in the file can confirm the layout.
    layout.type = ScalarType::Float32;
    EXPECT_THROW(read_raw(write("long.raw", data + "x"), layout), Error);
}

TEST_F(RawReader, BadLayoutsAreInvalidArguments) {
    const std::string path = write("f.raw", samples<float>({5, 4, 3}, false));
    RawLayout layout;
    layout.dims = {5, 0, 3};
    try {
        read_raw(path, layout);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        EXPECT_NE(std::string(e.what()).find("f.raw"), std::string::npos) << e.what();
    }
    layout.dims = {5, 4, 3};
    layout.spacing = {1, -1, 1};
    try {
        read_raw(path, layout);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
    }
}

TEST_F(RawReader, MissingFileIsAnIoError) {
    RawLayout layout;
    layout.dims = {1, 1, 1};
    try {
        read_raw((dir_ / "absent.raw").string(), layout);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Io);
        EXPECT_NE(std::string(e.what()).find("absent.raw"), std::string::npos) << e.what();
    }
}

TEST_F(RawReader, MemoryLimitIsEnforced) {
    RawLayout layout;
    layout.dims = {5, 4, 3};
    layout.type = ScalarType::Float64;  // exercises the converting path too
    const std::string path = write("f.raw", samples<double>(layout.dims, true));
    ReadOptions small;
    small.memory_limit = 500;  // the field needs 720 bytes
    try {
        read_raw(path, layout, small);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded) << e.what();
    }
}

}  // namespace
}  // namespace tracevol
