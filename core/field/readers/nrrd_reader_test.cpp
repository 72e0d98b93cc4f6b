#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>

#include "core/field/readers/field_reader.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

const std::string kDataDir = std::string(TRACEVOL_TEST_DATA_DIR) + "/nrrd/";

// The fixtures' field (see tests/data/nrrd/make_fixtures.sh): 5 x 4 x 3 samples,
// v(i,j,k) = (i + 10j + 100k, -i, 0.5k). Every value is exact in float, so checks are exact.
Vec3 expected_value(int i, int j, int k) { return {i + 10.0 * j + 100.0 * k, -1.0 * i, 0.5 * k}; }
const Vec3 kOrigin{-1, 2, 0.5};
const Vec3 kSpacing{0.5, 0.25, 2};

void expect_fixture_field(const VectorField& f, const Vec3& origin, const Vec3& spacing) {
    ASSERT_EQ(f.dims(), (Dims{5, 4, 3}));
    EXPECT_EQ(f.origin(), origin);
    EXPECT_EQ(f.spacing(), spacing);
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) {
                ASSERT_EQ(f.at(i, j, k), expected_value(i, j, k))
                    << "at (" << i << "," << j << "," << k << ")";
            }
}

// The field's samples as little-endian float32 (the test host is little-endian, like every
// machine this project builds on; checked below).
std::string field_f32() {
    std::string out;
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) {
                const Vec3 v = expected_value(i, j, k);
                for (int c = 0; c < 3; ++c) {
                    const float x = static_cast<float>(v[c]);
                    char b[4];
                    std::memcpy(b, &x, 4);
                    out.append(b, 4);
                }
            }
    return out;
}

const std::string kHeader =
    "NRRD0004\n"
    "type: float\n"
    "dimension: 4\n"
    "sizes: 3 5 4 3\n"
    "space: RAS\n"
    "space directions: none (0.5,0,0) (0,0.25,0) (0,0,2)\n"
    "space origin: (-1,2,0.5)\n"
    "endian: little\n"
    "encoding: raw\n";

std::string replaced(std::string s, const std::string& from, const std::string& to) {
    const std::size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return s;
}

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
}

class NrrdReader : public test_support::ScratchDirTest {
protected:
    void SetUp() override {
        ScratchDirTest::SetUp();
        ASSERT_TRUE(host_is_little_endian());
    }
    // Reads `path` expecting an Error of `kind` whose text names the file and contains `needle`.
    Error expect_error(const std::string& path, ErrorKind kind, const std::string& needle,
                       const ReadOptions& options = {}) {
        try {
            read_nrrd(path, options);
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), kind) << e.what();
            EXPECT_NE(std::string(e.what()).find(fs::path(path).filename().string()),
                      std::string::npos)
                << "message does not name the file: " << e.what();
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
                << "expected '" << needle << "' in: " << e.what();
            return e;
        }
        ADD_FAILURE() << "no error reading " << path;
        return Error(ErrorKind::Internal, "", "");
    }
};

// --- Fixtures written by teem (unu make / unu save) ---

TEST_F(NrrdReader, AttachedRawLittleEndian) {
    expect_fixture_field(read_nrrd(kDataDir + "raw_le.nrrd"), kOrigin, kSpacing);
}

TEST_F(NrrdReader, AttachedRawBigEndian) {
    expect_fixture_field(read_nrrd(kDataDir + "raw_be.nrrd"), kOrigin, kSpacing);
}

TEST_F(NrrdReader, AttachedGzip) {
    expect_fixture_field(read_nrrd(kDataDir + "gzip.nrrd"), kOrigin, kSpacing);
}

TEST_F(NrrdReader, DetachedRaw) {
    expect_fixture_field(read_nrrd(kDataDir + "detached.nhdr"), kOrigin, kSpacing);
}

TEST_F(NrrdReader, DetachedGzip) {
    expect_fixture_field(read_nrrd(kDataDir + "detached_gz.nhdr"), kOrigin, kSpacing);
}

TEST_F(NrrdReader, DoubleBigEndian) {
    expect_fixture_field(read_nrrd(kDataDir + "double_be.nrrd"), kOrigin, kSpacing);
}

TEST_F(NrrdReader, AsciiEncoding) {
    expect_fixture_field(read_nrrd(kDataDir + "ascii.nrrd"), kOrigin, kSpacing);
}

TEST_F(NrrdReader, SpacingsWithoutOriginStartAtZero) {
    expect_fixture_field(read_nrrd(kDataDir + "spacings.nrrd"), {0, 0, 0}, kSpacing);
}

TEST_F(NrrdReader, HandWrittenHeaderWithLineAndByteSkip) {
    expect_fixture_field(read_nrrd(kDataDir + "handwritten.nrrd"), kOrigin, kSpacing);
}

TEST_F(NrrdReader, ByteSkipMinusOneReadsTheFileTail) {
    // spacings + axis mins, data after a 37-byte binary header of unknown length.
    expect_fixture_field(read_nrrd(kDataDir + "byteskip_tail.nhdr"), kOrigin, kSpacing);
}

// --- Variants built here ---

TEST_F(NrrdReader, CrlfHeaderAndLenientTypeSpelling) {
    std::string header = replaced(kHeader, "type: float", "type: float32");
    std::string crlf;
    for (char c : header) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    const std::string path = write("crlf.nrrd", crlf + "\r\n" + field_f32());
    expect_fixture_field(read_nrrd(path), kOrigin, kSpacing);
}

TEST_F(NrrdReader, IntegerTypesAreConvertedToFloat) {
    // int16 big-endian: every fixture value is an integer except 0.5k, so use v = (i, -j, k).
    std::string data;
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i)
                for (int v : {i, -j, k}) {
                    const auto u = static_cast<std::uint16_t>(static_cast<std::int16_t>(v));
                    data += static_cast<char>(u >> 8);
                    data += static_cast<char>(u & 0xff);
                }
    std::string header = replaced(kHeader, "type: float", "type: short");
    header = replaced(header, "endian: little", "endian: big");
    const VectorField f = read_nrrd(write("short.nrrd", header + "\n" + data));
    ASSERT_EQ(f.dims(), (Dims{5, 4, 3}));
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) ASSERT_EQ(f.at(i, j, k), Vec3(i, -j, k));
}

TEST_F(NrrdReader, CellCenteredAxisMinsPlaceTheFirstSampleHalfACellIn) {
    std::string header = replaced(
        kHeader,
        "space: RAS\nspace directions: none (0.5,0,0) (0,0.25,0) (0,0,2)\n"
        "space origin: (-1,2,0.5)\n",
        "spacings: nan 0.5 0.25 2\naxis mins: nan -1 2 0.5\ncenters: none cell node cell\n");
    const VectorField f = read_nrrd(write("cell.nrrd", header + "\n" + field_f32()));
    expect_fixture_field(f, {-0.75, 2, 1.5}, kSpacing);
}

TEST_F(NrrdReader, KeyValuePairsAndCommentsAreSkipped) {
    const std::string header =
        replaced(kHeader, "dimension: 4\n",
                 "dimension: 4\n# a comment: with a colon\nmodality:=DWMRI\nkinds: 3-vector "
                 "domain domain domain\ncontent: a:=b\n");
    expect_fixture_field(read_nrrd(write("kv.nrrd", header + "\n" + field_f32())), kOrigin,
                         kSpacing);
}

// --- Malformed input: each names the file and says what is wrong ---

TEST_F(NrrdReader, TruncatedRawData) {
    std::string bytes = slurp(kDataDir + "raw_le.nrrd");
    bytes.resize(bytes.size() - 10);
    expect_error(write("truncated.nrrd", bytes), ErrorKind::Format, "data ends early");
}

TEST_F(NrrdReader, TruncatedGzipData) {
    std::string bytes = slurp(kDataDir + "gzip.nrrd");
    bytes.resize(bytes.size() - 40);
    expect_error(write("truncated_gz.nrrd", bytes), ErrorKind::Format, "gzip");
}

TEST_F(NrrdReader, CorruptGzipData) {
    std::string bytes = slurp(kDataDir + "gzip.nrrd");
    const std::size_t data = bytes.find("\n\n") + 2;
    for (std::size_t i = data + 20; i < data + 60; ++i) bytes[i] = static_cast<char>(0x5a ^ i);
    expect_error(write("corrupt_gz.nrrd", bytes), ErrorKind::Format, "gzip");
}

TEST_F(NrrdReader, AbsurdSizesAreRefusedBeforeAllocating) {
    const std::string path =
        write("huge.nrrd", replaced(kHeader, "sizes: 3 5 4 3", "sizes: 3 100000 100000 100000") +
                               "\n" + field_f32());
    ReadOptions small;
    small.memory_limit = 1 << 20;
    const Error e = expect_error(path, ErrorKind::LimitExceeded, "memory limit", small);
    EXPECT_NE(e.context().find(":line 4"), std::string::npos) << e.context();
    // Sizes whose product overflows 64 bits are refused too, whatever the limit.
    expect_error(
        write("overflow.nrrd", replaced(kHeader, "sizes: 3 5 4 3",
                                        "sizes: 3 4611686018427387904 4611686018427387904 3") +
                                   "\n"),
        ErrorKind::LimitExceeded, "overflow");
}

TEST_F(NrrdReader, NegativeSizes) {
    const Error e = expect_error(
        write("negative.nrrd", replaced(kHeader, "sizes: 3 5 4 3", "sizes: 3 5 -4 3") + "\n"),
        ErrorKind::Format, "positive");
    EXPECT_NE(e.context().find(":line 4"), std::string::npos) << e.context();
}

TEST_F(NrrdReader, DimensionThreeHasNoVectorAxis) {
    std::string header = replaced(kHeader, "dimension: 4", "dimension: 3");
    header = replaced(header, "sizes: 3 5 4 3", "sizes: 5 4 3");
    expect_error(write("scalar.nrrd", header + "\n"), ErrorKind::Unsupported, "dimension 3");
}

TEST_F(NrrdReader, VectorAxisOfSizeFourIsRefusedWithAHint) {
    const Error e = expect_error(
        write("vec4.nrrd", replaced(kHeader, "sizes: 3 5 4 3", "sizes: 4 5 4 3") + "\n"),
        ErrorKind::Unsupported, "size 3 (or 2, read as (u, v, 0)), found 4");
    EXPECT_NE(std::string(e.what()).find("keep the first three"), std::string::npos) << e.what();
}

// The fixture's samples with the components on the last axis: every x-component, then y, z.
std::string component_major(int components) {
    const std::string f = field_f32();
    std::string out;
    for (int c = 0; c < components; ++c)
        for (std::size_t p = 0; p < 60; ++p) out.append(f, 12 * p + 4 * c, 4);
    return out;
}

TEST_F(NrrdReader, VectorAxisLastFromKindsOrSpaceDirections) {
    std::string header = replaced(kHeader, "sizes: 3 5 4 3", "sizes: 5 4 3 3");
    header = replaced(header, "space directions: none (0.5,0,0) (0,0.25,0) (0,0,2)",
                      "space directions: (0.5,0,0) (0,0.25,0) (0,0,2) none");
    // "none" in space directions alone says which axis holds the components...
    const VectorField a = read_nrrd(write("last.nrrd", header + "\n" + component_major(3)));
    expect_fixture_field(a, kOrigin, kSpacing);
    ASSERT_EQ(a.notes().size(), 1u);
    EXPECT_NE(a.notes()[0].find("axis 3"), std::string::npos) << a.notes()[0];
    // ...and so does "kinds" (with the older spacings, which have no "none").
    std::string kinds = replaced(header, "space directions: (0.5,0,0) (0,0.25,0) (0,0,2) none\n",
                                 "kinds: domain domain domain 3-vector\n");
    kinds = replaced(kinds, "space: RAS\n", "spacings: 0.5 0.25 2 nan\n");
    kinds = replaced(kinds, "space origin: (-1,2,0.5)\n", "axis mins: -1 2 0.5 nan\n");
    expect_fixture_field(read_nrrd(write("kinds.nrrd", kinds + "\n" + component_major(3))), kOrigin,
                         kSpacing);
    // The vector axis in the middle, with kinds.
    std::string mid = replaced(kHeader, "sizes: 3 5 4 3", "sizes: 5 3 4 3");
    mid = replaced(mid, "space directions: none (0.5,0,0) (0,0.25,0) (0,0,2)",
                   "space directions: (0.5,0,0) none (0,0.25,0) (0,0,2)\nkinds: space vector "
                   "space space");
    std::string data;
    const std::string f = field_f32();
    for (std::size_t row = 0; row < 12; ++row)  // (j, k) rows of 5 x-samples
        for (int c = 0; c < 3; ++c)
            for (std::size_t i = 0; i < 5; ++i) data.append(f, 12 * (row * 5 + i) + 4 * c, 4);
    expect_fixture_field(read_nrrd(write("mid.nrrd", mid + "\n" + data)), kOrigin, kSpacing);
}

TEST_F(NrrdReader, TwoComponentsAreUV0) {
    std::string header = replaced(kHeader, "sizes: 3 5 4 3", "sizes: 5 4 3 2");
    header = replaced(header, "space directions: none (0.5,0,0) (0,0.25,0) (0,0,2)",
                      "space directions: (0.5,0,0) (0,0.25,0) (0,0,2) none\nkinds: space space "
                      "space 2-vector");
    const VectorField f = read_nrrd(write("uv.nrrd", header + "\n" + component_major(2)));
    ASSERT_EQ(f.dims(), (Dims{5, 4, 3}));
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) {
                const Vec3 e = expected_value(i, j, k);
                ASSERT_EQ(f.at(i, j, k), (Vec3{e.x, e.y, 0}));
            }
}

TEST_F(NrrdReader, TwoAxesOfComponentsAreRefused) {
    const std::string header =
        replaced(kHeader, "endian: little", "kinds: vector vector space space\nendian: little");
    expect_error(write("twokinds.nrrd", header + "\n"), ErrorKind::Unsupported,
                 "both hold components");
}

TEST_F(NrrdReader, MissingDetachedDataFile) {
    std::string header = slurp(kDataDir + "detached.nhdr");
    const Error e = expect_error(write("lonely.nhdr", header), ErrorKind::Io, "detached.raw");
    EXPECT_NE(e.context().find("lonely.nhdr:line"), std::string::npos) << e.context();
    // The name as written and where it was looked for: beside the header.
    EXPECT_NE(
        std::string(e.what()).find("'detached.raw' (" + (dir_ / "detached.raw").string() + ")"),
        std::string::npos)
        << e.what();
}

TEST_F(NrrdReader, DetachedDataFileIsFoundBesideTheHeader) {
    write("beside.raw", field_f32());
    const std::string path =
        write("beside.nhdr",
              replaced(kHeader, "encoding: raw\n", "encoding: raw\ndata file: beside.raw\n"));
    expect_fixture_field(read_nrrd(path), kOrigin, kSpacing);
}

TEST_F(NrrdReader, MultiFileDataFormsAreRefused) {
    write("slice1.raw", field_f32());
    expect_error(write("list.nhdr", kHeader + "data file: LIST\nslice1.raw\nslice2.raw\n"),
                 ErrorKind::Unsupported, "LIST");
    expect_error(write("numbered.nhdr", kHeader + "data file: slice%d.raw 1 3 1 3\n"),
                 ErrorKind::Unsupported, "numbered");
}

// --- allow_external_files = false (how the server reads uploads) ---

// With external files off, a header naming any other file is refused at its 'data file' line,
// whatever the form and whether or not the file exists; with them on, the same detached
// header reads (so each case really names a readable file).
TEST_F(NrrdReader, WithoutExternalFilesNoDataFileIsFollowed) {
    fs::create_directories(dir_ / "outside");
    fs::create_directories(dir_ / "uploads");
    const std::string outside = write("outside/secret.raw", field_f32());
    write("uploads/beside.raw", field_f32());
    write("uploads/slice1.raw", field_f32());
    ReadOptions closed;
    closed.allow_external_files = false;
    struct Case {
        std::string data_file_line;
        bool readable_when_open;  // a single existing file: reads with external files on
    };
    const Case cases[] = {
        {"data file: " + outside, true},  // absolute
        {"data file: ../outside/secret.raw", true},
        {"data file: beside.raw", true},  // even beside the header
        {"datafile: beside.raw", true},   // teem's other spelling
        {"DATA FILE: /etc/passwd", false},
        {"data file: /etc/passwd", false},
        {"data file: ../../../../../../../../etc/passwd", false},
        {"data file: LIST\nslice1.raw\nslice2.raw", false},
        {"data file: slice%d.raw 1 3 1 3", false},
        {"data file: ", false},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.data_file_line);
        const std::string header = kHeader + c.data_file_line + "\n";
        const std::string path = write("uploads/up.nhdr", header);
        if (c.readable_when_open) expect_fixture_field(read_nrrd(path), kOrigin, kSpacing);
        const Error e = expect_error(path, ErrorKind::Unsupported, "names another file", closed);
        EXPECT_EQ(e.context(), path + ":line 10");  // kHeader has nine lines
        // Read through the dispatcher too, and as an attached .nrrd (what the server accepts).
        const std::string attached = write("uploads/up.nrrd", header + "\n" + field_f32());
        try {
            read_field_file(attached, closed);
            ADD_FAILURE() << "read " << attached;
        } catch (const Error& e2) {
            EXPECT_EQ(e2.kind(), ErrorKind::Unsupported) << e2.what();
            EXPECT_EQ(e2.context(), attached + ":line 10");
        }
    }
}

// The refusal says nothing about the file named: the same message for one that exists and one
// that does not, so an upload cannot probe the server's files.
TEST_F(NrrdReader, WithoutExternalFilesTheErrorDoesNotDependOnTheNamedFile) {
    ReadOptions closed;
    closed.allow_external_files = false;
    const std::string exists = write("aaaaaaaa.raw", field_f32());
    const auto message = [&](const std::string& target) {
        const std::string path = write("probe.nhdr", kHeader + "data file: " + target + "\n");
        try {
            read_nrrd(path, closed);
        } catch (const Error& e) {
            std::string m = e.what();
            return replaced(m, target, "TARGET");
        }
        ADD_FAILURE() << "read " << target;
        return std::string();
    };
    const std::string missing = (dir_ / "bbbbbbbb.raw").string();
    EXPECT_EQ(message(exists), message(missing));
    EXPECT_EQ(message(exists), message("/etc/passwd"));
}

TEST_F(NrrdReader, Encodings) {
    expect_error(write("zstd.nrrd", replaced(kHeader, "encoding: raw", "encoding: zstd") + "\n"),
                 ErrorKind::Format, "unknown encoding 'zstd'");
    expect_error(write("bz.nrrd", replaced(kHeader, "encoding: raw", "encoding: bzip2") + "\n"),
                 ErrorKind::Unsupported, "bzip2");
    expect_error(write("hex.nrrd", replaced(kHeader, "encoding: raw", "encoding: hex") + "\n"),
                 ErrorKind::Unsupported, "hex");
    expect_error(write("tail_gz.nrrd",
                       replaced(kHeader, "encoding: raw", "encoding: gzip\nbyte skip: -1") + "\n"),
                 ErrorKind::Unsupported, "byte skip: -1");
}

TEST_F(NrrdReader, EmptyFileAndWrongMagic) {
    expect_error(write("empty.nrrd", ""), ErrorKind::Format, "empty");
    expect_error(write("magic.nrrd", replaced(kHeader, "NRRD0004", "NRRD004") + "\n"),
                 ErrorKind::Format, "magic");
    expect_error(write("vtk.nrrd", "# vtk DataFile Version 3.0\n"), ErrorKind::Format, "magic");
    expect_error(write("future.nrrd", replaced(kHeader, "NRRD0004", "NRRD0009") + "\n"),
                 ErrorKind::Unsupported, "version 9");
}

TEST_F(NrrdReader, RotatedSpaceDirectionsAreResampledOntoAnAxisAlignedGrid) {
    // x and y turned 90 degrees: (0.5,0,0) becomes (0,0.5,0) and (0,0.25,0) becomes
    // (-0.25,0,0); the grid is then axis-aligned in world space but not in its own order.
    const std::string header = replaced(kHeader, "none (0.5,0,0) (0,0.25,0) (0,0,2)",
                                        "none (0,0.5,0) (-0.25,0,0) (0,0,2)");
    const VectorField f = read_nrrd(write("turned.nrrd", header + "\n" + field_f32()));
    ASSERT_FALSE(f.notes().empty());
    EXPECT_NE(f.notes().back().find("rotated image of 5 x 4 x 3 points"), std::string::npos)
        << f.notes().back();
    // World x runs along the file's j (3 steps of 0.25 back from the origin), y along its i.
    EXPECT_NEAR(f.bounds().lo.x, -1 - 0.75, 1e-9);
    EXPECT_NEAR(f.bounds().hi.y, 2 + 2.0, 1e-9);
    Vec3 v;
    ASSERT_EQ(f.sample({-1, 2, 0.5}, &v), SampleStatus::Ok);  // the file's (0, 0, 0)
    EXPECT_NEAR(v.x, expected_value(0, 0, 0).x, 1e-4);
    ASSERT_EQ(f.sample({-1 - 0.75, 2 + 2.0, 0.5 + 4}, &v), SampleStatus::Ok);  // its (4, 3, 2)
    EXPECT_NEAR(v.x, expected_value(4, 3, 2).x, 1e-3);
}

TEST_F(NrrdReader, HeaderProblemsNameTheLine) {
    struct Case {
        std::string from, to, needle;
        ErrorKind kind;
        int line;
    };
    const Case cases[] = {
        {"endian: little\n", "", "endian", ErrorKind::Format, 0},
        {"type: float", "type: complex", "type 'complex'", ErrorKind::Format, 2},
        {"type: float", "type: block", "type 'block'", ErrorKind::Unsupported, 2},
        {"space: RAS", "space: RAS\nvoxel size: 1", "unknown field", ErrorKind::Format, 6},
        {"space: RAS", "space: RAS\njust words", "field: value", ErrorKind::Format, 6},
        {"space: RAS", "space: RAS\ntype: double", "given twice", ErrorKind::Format, 6},
        {"(0,0,2)", "(0,0,-2)", "flipped", ErrorKind::Unsupported, 6},
        {"none (0.5", "(1,0,0) (0.5", "'none'", ErrorKind::Unsupported, 6},
        {"(0,0,2)", "(0,0,2) (1,1,1)", "4 entries", ErrorKind::Format, 6},
        {"(-1,2,0.5)", "(-1,2)", "3-vector", ErrorKind::Format, 7},
        {"space: RAS", "space: RAST", "only 3D", ErrorKind::Unsupported, 0},
        {"space: RAS", "space: martian", "unknown space", ErrorKind::Format, 5},
        {"encoding: raw", "encoding: raw\nline skip: -2", "line skip", ErrorKind::Format, 10},
        {"sizes: 3 5 4 3", "sizes: 3 5 4", "4 values", ErrorKind::Format, 4},
        {"sizes: 3 5 4 3", "sizes: 3 5 four 3", "not an integer", ErrorKind::Format, 4},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.to);
        const std::string path =
            write("case.nrrd", replaced(kHeader, c.from, c.to) + "\n" + field_f32());
        const Error e = expect_error(path, c.kind, c.needle);
        if (c.line > 0) {
            EXPECT_NE(e.context().find(":line " + std::to_string(c.line)), std::string::npos)
                << e.context();
        }
    }
}

TEST_F(NrrdReader, AsciiWithTooFewValuesOrGarbage) {
    const std::string header = replaced(kHeader, "encoding: raw", "encoding: ascii");
    expect_error(write("few.nrrd", header + "\n1 2 3\n4 5 6\n"), ErrorKind::Format,
                 "ends after 6 of 180");
    const Error e =
        expect_error(write("garbage.nrrd", header + "\n1 2 x3\n"), ErrorKind::Format, "'x3'");
    EXPECT_NE(e.context().find(":byte " + std::to_string(header.size() + 5)), std::string::npos)
        << e.context();
}

TEST_F(NrrdReader, HeaderWithoutDataIsAnError) {
    expect_error(write("nodata.nrrd", kHeader), ErrorKind::Format, "data file");
}

}  // namespace
}  // namespace tracevol
