// Tests of write_vti: the XML header follows the VTK XML ImageData layout, every appended
// block is a UInt64 byte count followed by the little-endian values at the offset the header
// names, and read_vti reads a vector array back.
#include "core/io/vti_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>

#include "core/field/readers/field_reader.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir() {
    const fs::path d = fs::temp_directory_path() /
                       ("tracevol_vti_writer_" + std::to_string(::getpid()) + "_" +
                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(d);
    return d;
}

std::string read_all(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::uint64_t load_u64_le(const char* p) {
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[i]);
    return v;
}

struct Image {
    Dims dims{3, 2, 2};
    std::vector<float> scalar, vector;
    std::vector<std::int32_t> ints;
    std::vector<std::uint8_t> bytes;
    Image() {
        for (std::size_t i = 0; i < dims.count(); ++i) {
            scalar.push_back(0.5f * float(i) - 1);
            for (int a = 0; a < 3; ++a) vector.push_back(float(i) + 0.25f * float(a));
            ints.push_back(std::int32_t(i) * -1000003);
            bytes.push_back(std::uint8_t(250 + i));
        }
    }
    VtiImage vti() const {
        return {dims,
                {-1, 0.5, 2},
                {0.1, 0.2, 0.3},
                {VtiArray::of("scalar", scalar), VtiArray::of("velocity", vector, 3),
                 VtiArray::of("ids", ints), VtiArray::of("mask", bytes)},
                "scalar",
                "velocity"};
    }
};

TEST(VtiWriter, HeaderAndAppendedBlocks) {
    const Image img;
    const fs::path path = temp_dir() / "image.vti";
    write_vti(path.string(), img.vti());
    const std::string file = read_all(path);

    EXPECT_EQ(file.rfind("<?xml version=\"1.0\"?>\n", 0), 0u);
    EXPECT_NE(file.find("<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                        "header_type=\"UInt64\">"),
              std::string::npos);
    EXPECT_NE(file.find("<ImageData WholeExtent=\"0 2 0 1 0 1\" Origin=\"-1 0.5 2\" "
                        "Spacing=\"0.10000000000000001 0.20000000000000001 "
                        "0.29999999999999999\" Direction=\"1 0 0 0 1 0 0 0 1\">"),
              std::string::npos);
    EXPECT_NE(file.find("<Piece Extent=\"0 2 0 1 0 1\">"), std::string::npos);
    EXPECT_NE(file.find("<PointData Scalars=\"scalar\" Vectors=\"velocity\">"), std::string::npos);
    EXPECT_NE(file.find("<AppendedData encoding=\"raw\">"), std::string::npos);
    EXPECT_EQ(file.substr(file.size() - 30), "\n  </AppendedData>\n</VTKFile>\n");

    // Each DataArray's type, components and offset, then its block in the appended data.
    const std::size_t underscore = file.find('_', file.find("<AppendedData"));
    ASSERT_NE(underscore, std::string::npos);
    const std::regex array_re(
        "<DataArray type=\"(\\w+)\" Name=\"(\\w+)\"(?: NumberOfComponents=\"(\\d+)\")? "
        "format=\"appended\" offset=\"(\\d+)\"/>");
    std::map<std::string, std::string> blocks;
    const std::string header = file.substr(0, underscore);
    for (auto it = std::sregex_iterator(header.begin(), header.end(), array_re);
         it != std::sregex_iterator(); ++it) {
        const std::smatch& m = *it;
        const std::size_t at = underscore + 1 + std::stoull(m[4].str());
        const std::uint64_t size = load_u64_le(file.data() + at);
        blocks[m[2].str()] =
            m[1].str() + "/" + (m[3].matched ? m[3].str() : "1") + "/" + file.substr(at + 8, size);
    }
    ASSERT_EQ(blocks.size(), 4u);
    auto expect_block = [&](const std::string& name, const std::string& type, int comps,
                            const void* data, std::size_t bytes) {
        const std::string want = type + "/" + std::to_string(comps) + "/" +
                                 std::string(static_cast<const char*>(data), bytes);
        EXPECT_EQ(blocks[name], want) << name;
    };
    // The host is little-endian on every platform this builds for; the writer swaps otherwise.
    ASSERT_TRUE(host_is_little_endian());
    expect_block("scalar", "Float32", 1, img.scalar.data(), 4 * img.scalar.size());
    expect_block("velocity", "Float32", 3, img.vector.data(), 4 * img.vector.size());
    expect_block("ids", "Int32", 1, img.ints.data(), 4 * img.ints.size());
    expect_block("mask", "UInt8", 1, img.bytes.data(), img.bytes.size());
}

TEST(VtiWriter, ReadsBackWithVtiReader) {
    const Image img;
    const fs::path path = temp_dir() / "image.vti";
    write_vti(path.string(), img.vti());
    ReadOptions o;
    o.array_name = "velocity";
    const VectorField f = read_vti(path.string(), o);
    EXPECT_EQ(f.dims(), img.dims);
    EXPECT_EQ(f.origin(), Vec3(-1, 0.5, 2));
    EXPECT_EQ(f.spacing(), Vec3(0.1, 0.2, 0.3));
    EXPECT_EQ(f.data(), img.vector);
}

TEST(VtiWriter, RejectsBadArraysAndEscapesNames) {
    const Image img;
    const fs::path path = temp_dir() / "bad.vti";
    VtiImage bad = img.vti();
    bad.arrays.push_back(VtiArray::of("short", std::span<const float>(img.scalar).first(3)));
    try {
        write_vti(path.string(), bad);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        EXPECT_EQ(e.context(), "short");
    }
    EXPECT_FALSE(fs::exists(path));
    VtiImage odd = img.vti();
    odd.arrays.resize(1);
    odd.arrays[0].name = "a&b \"c\"";
    odd.active_scalars = odd.arrays[0].name;
    write_vti(path.string(), odd);
    const std::string file = read_all(path);
    EXPECT_NE(file.find("Name=\"a&amp;b &quot;c&quot;\""), std::string::npos);
    EXPECT_NE(file.find("Scalars=\"a&amp;b &quot;c&quot;\""), std::string::npos);
}

TEST(VtiWriter, AGeneratedArrayWritesTheSameBytesAsABorrowedOne) {
    // 409600 points x 3 components: more values than one 4 MiB chunk holds, so generate is
    // called for several ranges, each a whole number of points.
    const Dims dims{128, 64, 50};
    std::vector<float> values(3 * dims.count());
    for (std::size_t i = 0; i < values.size(); ++i) values[i] = 0.001f * float(i % 7919) - 3;
    std::vector<std::pair<std::size_t, std::size_t>> calls;
    auto make = [&](bool generated) {
        VtiImage image{dims, {0, 0, 0}, {1, 1, 1}, {}, "", ""};
        if (!generated) {
            image.arrays.push_back(VtiArray::of("v", values, 3));
            return image;
        }
        image.arrays.push_back(VtiArray::generated(
            "v", VtiType::Float32, 3, values.size(),
            [&](std::size_t begin, std::size_t end, std::byte* out) {
                calls.push_back({begin, end});
                std::memcpy(out, values.data() + begin, (end - begin) * sizeof(float));
            }));
        return image;
    };
    const fs::path dir = temp_dir();
    write_vti((dir / "borrowed.vti").string(), make(false));
    write_vti((dir / "generated.vti").string(), make(true));
    EXPECT_EQ(read_all(dir / "borrowed.vti"), read_all(dir / "generated.vti"));
    ASSERT_GE(calls.size(), 2u);
    std::size_t next = 0;
    for (const auto& [begin, end] : calls) {
        EXPECT_EQ(begin, next);
        EXPECT_EQ(begin % 3, 0u);
        next = end;
    }
    EXPECT_EQ(next, values.size());

    // A generated array of the wrong size is refused before anything is written.
    VtiImage bad = make(true);
    bad.arrays[0].generated_values -= 3;
    EXPECT_THROW(write_vti((dir / "bad.vti").string(), bad), Error);
    EXPECT_FALSE(fs::exists(dir / "bad.vti"));
}

}  // namespace
}  // namespace tracevol
