#include "core/field/readers/field_reader.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

const std::string kNrrdDir = std::string(TRACEVOL_TEST_DATA_DIR) + "/nrrd/";

// The NRRD fixtures' field: 5 x 4 x 3, v(i,j,k) = (i + 10j + 100k, -i, 0.5k).
Vec3 expected_value(int i, int j, int k) { return {i + 10.0 * j + 100.0 * k, -1.0 * i, 0.5 * k}; }

void expect_values(const VectorField& f) {
    ASSERT_EQ(f.dims(), (Dims{5, 4, 3}));
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) ASSERT_EQ(f.at(i, j, k), expected_value(i, j, k));
}

// Little-endian float32 samples (the test host is little-endian; checked in SetUp).
std::string samples() {
    std::string out;
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) {
                const Vec3 v = expected_value(i, j, k);
                for (int c = 0; c < 3; ++c) {
                    const float x = float(v[c]);
                    out.append(reinterpret_cast<const char*>(&x), 4);
                }
            }
    return out;
}

std::string le_int32(std::int32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

class FieldReader : public test_support::ScratchDirTest {
protected:
    void SetUp() override {
        ScratchDirTest::SetUp();
        ASSERT_TRUE(host_is_little_endian());
    }
    std::string copy_fixture(const std::string& fixture, const std::string& name) {
        const std::string path = (dir_ / name).string();
        fs::copy_file(kNrrdDir + fixture, path);
        return path;
    }
};

TEST_F(FieldReader, NrrdAndNhdrByExtensionInAnyCase) {
    expect_values(read_field_file(kNrrdDir + "raw_le.nrrd"));
    expect_values(read_field_file(kNrrdDir + "detached.nhdr"));
    expect_values(read_field_file(copy_fixture("gzip.nrrd", "UPPER.NRRD")));
    const VectorField f = read_field_file(copy_fixture("raw_be.nrrd", "Mixed.NrRd"));
    expect_values(f);
    EXPECT_EQ(f.origin(), Vec3(-1, 2, 0.5));
    EXPECT_EQ(f.spacing(), Vec3(0.5, 0.25, 2));
}

TEST_F(FieldReader, VecByExtension) {
    const std::string path = write("f.VEC", le_int32(5) + le_int32(4) + le_int32(3) + samples());
    const VectorField f = read_field_file(path);
    expect_values(f);
    EXPECT_EQ(f.spacing(), Vec3(1, 1, 1));
}

TEST_F(FieldReader, RawNeedsALayout) {
    const std::string path = write("f.raw", samples());
    try {
        read_field_file(path);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        EXPECT_NE(std::string(e.what()).find("f.raw"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("dims"), std::string::npos) << e.what();
    }
    ReadOptions options;
    options.raw = RawLayout{};
    options.raw->dims = {5, 4, 3};
    options.raw->spacing = {2, 2, 2};
    const VectorField f = read_field_file(path, options);
    expect_values(f);
    EXPECT_EQ(f.spacing(), Vec3(2, 2, 2));
}

TEST_F(FieldReader, RawLayoutOverridesTheExtension) {
    // The bytes after an NRRD header are plain samples: read the file as raw, skipping it.
    const std::string path = copy_fixture("raw_le.nrrd", "f.nrrd");
    ReadOptions options;
    options.raw = RawLayout{};
    options.raw->dims = {5, 4, 3};
    options.raw->header_bytes = fs::file_size(path) - 720;
    const VectorField f = read_field_file(path, options);
    expect_values(f);
    EXPECT_EQ(f.origin(), Vec3(0, 0, 0));  // the layout's, not the NRRD header's
    options.raw->header_bytes = 0;
    EXPECT_THROW(read_field_file(path, options), Error);  // sized for raw, not for this file
}

TEST_F(FieldReader, UnknownExtensionListsTheKnownOnes) {
    for (const char* name : {"field.xyz", "noextension", "field.nrrd.bak"}) {
        SCOPED_TRACE(name);
        const std::string path = write(name, samples());
        try {
            read_field_file(path);
            ADD_FAILURE() << "no error";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Unsupported);
            const std::string what = e.what();
            EXPECT_NE(what.find(name), std::string::npos) << what;
            for (const char* ext : {".vtk", ".vti", ".nrrd", ".nhdr", ".vec", ".raw"}) {
                EXPECT_NE(what.find(ext), std::string::npos) << ext << " missing in " << what;
            }
        }
    }
}

TEST_F(FieldReader, VtkExtensionsReachTheVtkReaders) {
    // Garbage content: the VTK readers must refuse it themselves (not as an unknown extension).
    for (const char* name : {"f.vtk", "f.VTI"}) {
        SCOPED_TRACE(name);
        const std::string path = write(name, "not a VTK file\n");
        try {
            read_field_file(path);
            ADD_FAILURE() << "no error";
        } catch (const Error& e) {
            EXPECT_EQ(std::string(e.what()).find("known:"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
        }
    }
}

// A VTK legacy ASCII file of nx x ny x nz samples of (1, 0, 0).
std::string vtk_text(Dims d, const std::string& origin, const std::string& spacing) {
    std::string t = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS " +
                    std::to_string(d.x) + " " + std::to_string(d.y) + " " + std::to_string(d.z) +
                    "\nORIGIN " + origin + "\nSPACING " + spacing + "\nPOINT_DATA " +
                    std::to_string(d.count()) + "\nVECTORS v float\n";
    for (std::size_t i = 0; i < d.count(); ++i) t += "1 0 0\n";
    return t;
}

TEST_F(FieldReader, AFieldWithoutExtentIsRefusedNamingTheFileAndWhy) {
    struct Case {
        const char* name;
        std::string text;
        const char* why;
    };
    const Case cases[] = {
        {"one.vtk", vtk_text({1, 1, 1}, "0 0 0", "1 1 1"), "1 sample along x"},
        {"line.vtk", vtk_text({4, 1, 1}, "0 0 0", "1 1 1"), "1 sample along y"},
        {"zero.vtk", vtk_text({2, 3, 4}, "0 0 0", "1 0 1"), "SPACING must be finite and non-zero"},
        {"negative.vtk", vtk_text({2, 3, 4}, "0 0 0", "-1 1 1"), "negative SPACING"},
        // 1e-12 is below the precision of 4.5e6: the box along x has no size.
        {"tiny.vtk", vtk_text({2, 2, 2}, "4.5e6 0 0", "1e-12 1 1"), "below the precision"},
        {"zero.nrrd",
         "NRRD0004\ntype: float\ndimension: 4\nsizes: 3 2 2 2\nspacings: nan 1 -0.5 1\n"
         "encoding: raw\nendian: little\n\n" + std::string(8 * 12, '\0'),
         "negative spacing"},
        {"thin.vec", le_int32(5) + le_int32(1) + le_int32(1) + std::string(5 * 12, '\0'),
         "1 sample along y"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.name);
        const std::string path = write(c.name, c.text);
        try {
            read_field_file(path);
            ADD_FAILURE() << "no error";
        } catch (const Error& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find(c.name), std::string::npos) << what;
            EXPECT_NE(what.find(c.why), std::string::npos) << what;
        }
    }
    ReadOptions options;
    options.raw = RawLayout{};
    options.raw->dims = {60, 1, 1};
    const std::string raw = write("line.raw", samples());
    try {
        read_field_file(raw, options);
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("line.raw"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("1 sample along y"), std::string::npos) << e.what();
    }
    EXPECT_NO_THROW(read_field_file(write("ok.vtk", vtk_text({2, 2, 2}, "4.5e6 0 0", "1e-5 1 1"))));
    // One axis of 1 sample is a slice, which render draws as a slab.
    EXPECT_EQ(read_field_file(write("slice.vtk", vtk_text({4, 4, 1}, "0 0 0", "1 1 1"))).flat_axis(),
              2);
}

}  // namespace
}  // namespace tracevol
