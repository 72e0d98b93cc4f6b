#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/testing/scratch_dir.h"
#include "core/util/base64.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

const std::string kDataDir = std::string(TRACEVOL_TEST_DATA_DIR) + "/vtk/";

// The fixtures' image (see tests/data/vtk/make_fixtures.py): 5 x 4 x 3 points, origin
// (0.5, -1, 2), spacing (0.25, 0.5, 1.5), velocity(i,j,k) = (i + 10j + 100k, -i, 0.5k) and
// swirl(i,j,k) = (k, j, i). Every value is exact in float, so the checks are exact.
Vec3 velocity(int i, int j, int k) { return {i + 10.0 * j + 100.0 * k, -1.0 * i, 0.5 * k}; }
Vec3 swirl(int i, int j, int k) { return {1.0 * k, 1.0 * j, 1.0 * i}; }

void expect_fixture_field(const VectorField& f, Vec3 (*expected)(int, int, int) = velocity) {
    ASSERT_EQ(f.dims(), (Dims{5, 4, 3}));
    EXPECT_EQ(f.origin(), (Vec3{0.5, -1, 2}));
    EXPECT_EQ(f.spacing(), (Vec3{0.25, 0.5, 1.5}));
    ASSERT_EQ(f.data().size(), 180u);
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) {
                ASSERT_EQ(f.at(i, j, k), expected(i, j, k))
                    << "at (" << i << "," << j << "," << k << ")";
            }
}

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    EXPECT_TRUE(in) << path;
    return {std::istreambuf_iterator<char>(in), {}};
}

std::string fixture(const std::string& name) { return slurp(kDataDir + name); }

std::string replaced(std::string s, const std::string& from, const std::string& to) {
    const std::size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return s;
}

// [begin, end) of the inline text of the DataArray named `name`.
std::pair<std::size_t, std::size_t> content_of(const std::string& s, const std::string& name) {
    const std::size_t tag = s.find("Name=\"" + name + "\"");
    EXPECT_NE(tag, std::string::npos) << name;
    std::size_t begin = s.find('>', tag) + 1;
    while (s[begin] == ' ' || s[begin] == '\n') ++begin;
    std::size_t end = s.find('<', begin);
    while (s[end - 1] == ' ' || s[end - 1] == '\n') --end;
    return {begin, end};
}

// VTK's compression header: the given words in UInt32 little-endian, base64-encoded alone.
std::string header_u32(std::initializer_list<std::uint32_t> words) {
    std::vector<std::uint8_t> bytes;
    for (std::uint32_t w : words) {
        for (int b = 0; b < 4; ++b) bytes.push_back(static_cast<std::uint8_t>(w >> (8 * b)));
    }
    return base64_encode(bytes.data(), bytes.size());
}

class VtiReader : public test_support::ScratchDirTest {
protected:
    // Reads `path` expecting an Error of `kind` whose text names the file and contains every
    // one of `needles`.
    Error expect_error(const std::string& path, ErrorKind kind,
                       std::initializer_list<std::string> needles,
                       const ReadOptions& options = {}) {
        try {
            read_vti(path, options);
        } catch (const Error& e) {
            const std::string what = e.what();
            EXPECT_EQ(e.kind(), kind) << what;
            EXPECT_NE(what.find(path), std::string::npos)
                << "message does not name the file: " << what;
            for (const std::string& needle : needles) {
                EXPECT_NE(what.find(needle), std::string::npos)
                    << "expected '" << needle << "' in: " << what;
            }
            return e;
        }
        ADD_FAILURE() << "no error reading " << path;
        return Error(ErrorKind::Internal, "", "");
    }
};

// --- Every fixture written by VTK loads with exact values ---

class VtiFixture : public ::testing::TestWithParam<const char*> {};

TEST_P(VtiFixture, LoadsExactVelocity) { expect_fixture_field(read_vti(kDataDir + GetParam())); }

INSTANTIATE_TEST_SUITE_P(Vti, VtiFixture,
                         ::testing::Values("vti_ascii.vti",                   // ascii
                                           "vti_binary_u32.vti",              // inline base64
                                           "vti_binary_u64.vti",              //
                                           "vti_binary_zlib_u32.vti",         // + zlib
                                           "vti_binary_zlib_u64.vti",         //
                                           "vti_appended_raw_u32.vti",        // appended raw
                                           "vti_appended_raw_zlib_u64.vti",   //
                                           "vti_appended_b64_u64.vti",        // appended base64
                                           "vti_appended_b64_zlib_u32.vti",   //
                                           "vti_bigendian_binary_u32.vti",    // big-endian
                                           "vti_bigendian_raw_zlib_u64.vti",  //
                                           "vti_double_appended_raw.vti",     // Float64, zlib
                                           "vti_pieces_appended_raw.vti"),    // 3 pieces
                         [](const ::testing::TestParamInfo<const char*>& info) {
                             std::string name = info.param;
                             name = name.substr(4, name.size() - 8);  // vti_*.vti
                             return name;
                         });

TEST_F(VtiReader, ReadFieldFileDispatchesOnExtension) {
    expect_fixture_field(read_field_file(kDataDir + "vti_binary_zlib_u32.vti"));
}

// --- Array selection ---

TEST_F(VtiReader, ActiveVectorsWinOverAnEarlierVectorArray) {
    // vti_ascii.vti lists pressure, swirl, velocity with Vectors="velocity".
    const std::string s = fixture("vti_ascii.vti");
    ASSERT_LT(s.find("Name=\"swirl\""), s.find("Name=\"velocity\""));
    expect_fixture_field(read_vti(kDataDir + "vti_ascii.vti"));
}

TEST_F(VtiReader, WithoutActiveVectorsTheFirstThreeComponentArrayLoads) {
    const std::string path =
        write("no_active.vti", replaced(fixture("vti_ascii.vti"), " Vectors=\"velocity\"", ""));
    expect_fixture_field(read_vti(path), swirl);
}

TEST_F(VtiReader, ArrayNameSelectsAnotherArray) {
    ReadOptions options;
    options.array_name = "swirl";
    expect_fixture_field(read_vti(kDataDir + "vti_ascii.vti", options), swirl);
    expect_fixture_field(read_vti(kDataDir + "vti_appended_raw_zlib_u64.vti", options), swirl);
    options.array_name = "velocity";
    expect_fixture_field(read_vti(kDataDir + "vti_appended_raw_zlib_u64.vti", options));
}

TEST_F(VtiReader, UnknownArrayNameListsTheArrays) {
    ReadOptions options;
    options.array_name = "nope";
    expect_error(kDataDir + "vti_ascii.vti", ErrorKind::InvalidArgument,
                 {"no point or cell array named 'nope'",
                  "3-component point arrays: 'swirl' (3 components, Float32), 'velocity' (3 "
                  "components, Float32)",
                  "'pressure' (1 component, Float32)"},
                 options);
}

TEST_F(VtiReader, ArrayNameOfAScalarArrayIsRefused) {
    ReadOptions options;
    options.array_name = "pressure";
    expect_error(kDataDir + "vti_binary_u32.vti", ErrorKind::Format,
                 {"array 'pressure' has 1 component; a vector field needs 3"}, options);
}

TEST_F(VtiReader, ActiveVectorsNamingNoArrayIsAnError) {
    const std::string path =
        write("dangling.vti",
              replaced(fixture("vti_binary_u32.vti"), "Vectors=\"velocity\"", "Vectors=\"wind\""));
    expect_error(path, ErrorKind::Format, {"Vectors=\"wind\" names no array"});
}

// --- Variants VTK does not write but other writers do ---

TEST_F(VtiReader, LineWrappedInlineBase64Loads) {
    std::string s = fixture("vti_binary_u32.vti");
    const auto [begin, end] = content_of(s, "velocity");
    std::string wrapped;
    for (std::size_t i = begin; i < end; i += 76) {
        wrapped += s.substr(i, std::min<std::size_t>(76, end - i)) + "\n        ";
    }
    s.replace(begin, end - begin, wrapped);
    expect_fixture_field(read_vti(write("wrapped.vti", s)));
}

TEST_F(VtiReader, SeparatelyEncodedUncompressedHeaderLoads) {
    // VTK encodes an uncompressed array's header and data as one base64 stream; some writers
    // encode the header on its own (padded). Both decode to the same bytes.
    std::string s = fixture("vti_binary_u32.vti");
    const auto [begin, end] = content_of(s, "velocity");
    const std::vector<std::uint8_t> bytes = base64_decode(s.substr(begin, end - begin), "", 0);
    ASSERT_EQ(bytes.size(), 724u);
    const std::string split =
        base64_encode(bytes.data(), 4) + base64_encode(bytes.data() + 4, bytes.size() - 4);
    ASSERT_NE(split.find("=="), std::string::npos);
    s.replace(begin, end - begin, split);
    expect_fixture_field(read_vti(write("split.vti", s)));
}

TEST_F(VtiReader, MarkupLargerThanTheFirstReadLoads) {
    // A long comment pushes the appended data's '_' past the reader's first read.
    const std::string comment = "<!-- " + std::string(700000, 'c') + " <AppendedData -->\n";
    for (const char* name : {"vti_appended_raw_u32.vti", "vti_binary_zlib_u32.vti"}) {
        const std::string s = fixture(name);
        const std::size_t at = s.find("  <ImageData");
        ASSERT_NE(at, std::string::npos);
        const std::string path =
            write(std::string("big_") + name, s.substr(0, at) + comment + s.substr(at));
        expect_fixture_field(read_vti(path));
    }
}

TEST_F(VtiReader, EntitiesInNamesAreDecoded) {
    std::string s = replaced(fixture("vti_ascii.vti"), "Name=\"swirl\"", "Name=\"a&amp;b &#x3C;\"");
    ReadOptions options;
    options.array_name = "a&b <";
    expect_fixture_field(read_vti(write("entity.vti", s), options), swirl);
}

// --- No file names another (docs/security.md, "Files a job may read") ---

TEST_F(VtiReader, ExternalEntitiesAreNotExpanded) {
    // An entity declared in the DOCTYPE and used in a name stays as written: the reader neither
    // opens what a SYSTEM entity names nor substitutes internal ones.
    const std::string secret = write("secret.txt", "swirl");
    std::string s = replaced(fixture("vti_ascii.vti"), "<?xml version=\"1.0\"?>\n",
                             "<?xml version=\"1.0\"?>\n<!DOCTYPE VTKFile [\n"
                             "  <!ENTITY secret SYSTEM \"file://" +
                                 secret + "\">\n  <!ENTITY inner \"swirl\">\n]>\n");
    s = replaced(s, "Name=\"swirl\"", "Name=\"&secret;&inner;\"");
    const std::string path = write("entities.vti", s);
    ReadOptions options;
    options.allow_external_files = false;
    options.array_name = "&secret;&inner;";
    expect_fixture_field(read_vti(path, options), swirl);
    options.array_name = "swirlswirl";
    expect_error(path, ErrorKind::InvalidArgument, {"no point or cell array named 'swirlswirl'"},
                 options);
}

TEST_F(VtiReader, PieceSourceIsIgnoredAndParallelFilesAreRefused) {
    // Source= belongs to .pvti pieces; in a .vti it is ignored and the inline data is read.
    write("other.vti", replaced(fixture("vti_ascii.vti"), "Name=\"velocity\"", "Name=\"x\""));
    const std::string s =
        replaced(fixture("vti_ascii.vti"), "<Piece Extent", "<Piece Source=\"other.vti\" Extent");
    expect_fixture_field(read_vti(write("source.vti", s)));
    const std::string pvti = replaced(s, "type=\"ImageData\"", "type=\"PImageData\"");
    expect_error(write("parallel.vti", pvti), ErrorKind::Unsupported,
                 {"VTKFile type is 'PImageData'", ".pvti"});
}

// --- Pieces ---

TEST_F(VtiReader, PiecesThatLeaveAGapAreRefused) {
    const std::string path =
        write("gap.vti", replaced(fixture("vti_pieces_appended_raw.vti"),
                                  "WholeExtent=\"2 6 -1 2 0 2\"", "WholeExtent=\"2 7 -1 2 0 2\""));
    expect_error(path, ErrorKind::Format,
                 {"the pieces do not cover the WholeExtent", "point (7, -1, 0) lies in no piece"});
}

TEST_F(VtiReader, PieceOutsideTheWholeExtentIsRefused) {
    const std::string path = write(
        "outside.vti", replaced(fixture("vti_pieces_appended_raw.vti"),
                                "WholeExtent=\"2 6 -1 2 0 2\"", "WholeExtent=\"2 5 -1 2 0 2\""));
    expect_error(path, ErrorKind::Format, {"Piece Extent \"3 6 -1 0 0 2\" reaches outside"});
}

TEST_F(VtiReader, PieceWithoutTheChosenArrayIsRefused) {
    std::string s = fixture("vti_pieces_appended_raw.vti");
    const std::size_t second = s.find("Name=\"velocity\"", s.find("Name=\"velocity\"") + 1);
    s.replace(second, 15, "Name=\"velocitx\"");
    expect_error(write("missing.vti", s), ErrorKind::Format,
                 {"the piece with Extent \"3 6 -1 0 0 2\" has no point array 'velocity'"});
}

// --- Malformed files: each is an Error naming the file and what is wrong ---

TEST_F(VtiReader, EmptyFile) {
    expect_error(write("empty.vti", ""), ErrorKind::Format, {"empty file"});
}

TEST_F(VtiReader, NotXml) {
    expect_error(write("text.vti", "hello, world\n"), ErrorKind::Format,
                 {":byte 0", "not a VTK XML file", "found 'hello, world"});
    expect_error(write("html.vti", "<?xml version=\"1.0\"?>\n<html></html>\n"), ErrorKind::Format,
                 {"the root element is <html>, expected <VTKFile>"});
}

TEST_F(VtiReader, WrongVtkFileType) {
    const std::string path = write(
        "poly.vti", replaced(fixture("vti_ascii.vti"), "type=\"ImageData\"", "type=\"PolyData\""));
    expect_error(path, ErrorKind::Unsupported,
                 {"VTKFile type is 'PolyData'",
                  "only ImageData (.vti), RectilinearGrid (.vtr), StructuredGrid (.vts) and "
                  "UnstructuredGrid (.vtu) files are supported",
                  "Resample To Image"});
}

TEST_F(VtiReader, MismatchedClosingTag) {
    const std::string path =
        write("tags.vti", replaced(fixture("vti_ascii.vti"), "</PointData>", "</PointDat>"));
    expect_error(path, ErrorKind::Format, {"closing tag </PointDat> does not match <PointData>"});
}

TEST_F(VtiReader, FileEndingInsideTheMarkup) {
    const std::string s = fixture("vti_binary_u32.vti");
    const std::string path = write("cut.vti", s.substr(0, content_of(s, "velocity").first + 100));
    expect_error(path, ErrorKind::Format, {"file ends inside <DataArray>", "truncated?"});
}

TEST_F(VtiReader, TruncatedAppendedRawData) {
    const std::string s = fixture("vti_appended_raw_u32.vti");
    const std::string path = write("short_raw.vti", s.substr(0, s.size() - 200));
    expect_error(path, ErrorKind::Format,
                 {"file ends early", "array 'velocity' needs 720 bytes for its data"});
}

TEST_F(VtiReader, TruncatedAppendedBase64Data) {
    std::string s = fixture("vti_appended_b64_u64.vti");
    const std::size_t end = s.find("\n  </AppendedData>");
    ASSERT_NE(end, std::string::npos);
    s.erase(end - 40, 40);  // whole 4-character groups: the text stays valid base64
    expect_error(write("short_b64.vti", s), ErrorKind::Format,
                 {"array 'velocity': the base64 data decodes to", "too few for its data"});
}

TEST_F(VtiReader, TruncatedInlineBase64Data) {
    std::string s = fixture("vti_binary_u32.vti");
    const auto [begin, end] = content_of(s, "velocity");
    s.erase(end - 8, 8);  // "AACAPw==": the last 4 bytes
    expect_error(write("short_inline.vti", s), ErrorKind::Format,
                 {"the base64 data decodes to 720 bytes, too few for its data"});
}

TEST_F(VtiReader, BadBase64CharacterNamesItsByte) {
    std::string s = fixture("vti_binary_zlib_u32.vti");
    const std::size_t at = content_of(s, "velocity").first + 50;
    s[at] = '!';
    expect_error(write("bad_char.vti", s), ErrorKind::Format,
                 {":byte " + std::to_string(at) + ":", "invalid base64 character '!'"});
}

TEST_F(VtiReader, CorruptZlibBlock) {
    // The velocity array's first block begins with the zlib header 78 5e ("eF5j..."); zeroing
    // it leaves a stream zlib rejects.
    const std::string path =
        write("bad_zlib.vti", replaced(fixture("vti_binary_zlib_u32.vti"), "eF5jYEAG", "AAAAYEAG"));
    expect_error(path, ErrorKind::Format,
                 {"array 'velocity', zlib block 1 of 3", "corrupt compressed data"});
}

TEST_F(VtiReader, CompressionHeaderClaimingHugeBlockCount) {
    std::string s = fixture("vti_binary_zlib_u32.vti");
    const auto [begin, end] = content_of(s, "velocity");
    // The real header is 6 words (3 blocks): 32 characters.
    s.replace(begin, 32, header_u32({0xffffffffu, 256, 208, 96, 103, 82}));
    expect_error(write("blocks.vti", s), ErrorKind::Format,
                 {"compression header declares 4294967295 blocks of 256 bytes",
                  "60 tuples x 3 components of Float32 need 720 bytes"});
}

TEST_F(VtiReader, CompressedBlockSizePastTheData) {
    std::string s = fixture("vti_binary_zlib_u32.vti");
    const auto [begin, end] = content_of(s, "velocity");
    s.replace(begin, 32, header_u32({3, 256, 208, 96, 0x7fffffffu, 82}));
    expect_error(write("block_size.vti", s), ErrorKind::Format,
                 {"too few for its zlib block 2 of 3"});
}

TEST_F(VtiReader, UncompressedHeaderDisagreeingWithTheArray) {
    std::string s = fixture("vti_appended_raw_u32.vti");
    const std::size_t data = s.find('_', s.find("<AppendedData")) + 1 + 244;
    s[data] = 0x10;  // header 720 = 0x2d0 becomes 0x210 = 528
    expect_error(write("header.vti", s), ErrorKind::Format,
                 {":byte " + std::to_string(data) + ":",
                  "header declares 528 bytes of data; 60 tuples x 3 components of Float32 need "
                  "720 bytes"});
}

TEST_F(VtiReader, AbsurdWholeExtentRefusedBeforeAllocating) {
    const std::string s = replaced(fixture("vti_ascii.vti"), "WholeExtent=\"0 4 0 3 0 2\"",
                                   "WholeExtent=\"0 100000 0 100000 0 100000\"");
    const std::string path = write("huge.vti", s);
    ReadOptions small;
    small.memory_limit = 1 << 20;
    expect_error(path, ErrorKind::LimitExceeded,
                 {"100001 x 100001 x 100001 points", "more than the memory limit of 1.00 MiB"},
                 small);
    expect_error(path, ErrorKind::LimitExceeded, {"more than the memory limit of 8.00 GiB"});
}

TEST_F(VtiReader, MemoryLimitSmallerThanTheMarkup) {
    ReadOptions tiny;
    tiny.memory_limit = 1000;
    expect_error(kDataDir + "vti_appended_raw_u32.vti", ErrorKind::LimitExceeded,
                 {"the XML markup alone needs", "memory limit"}, tiny);
}

TEST_F(VtiReader, InvertedOrMalformedExtent) {
    const std::string s = fixture("vti_ascii.vti");
    expect_error(write("inverted.vti",
                       replaced(s, "WholeExtent=\"0 4 0 3 0 2\"", "WholeExtent=\"0 4 0 -1 0 2\"")),
                 ErrorKind::Format,
                 {"axis 1 runs from 0 to -1", "the upper bound must not be below the lower"});
    expect_error(
        write("five.vti", replaced(s, "WholeExtent=\"0 4 0 3 0 2\"", "WholeExtent=\"0 4 0 3 0\"")),
        ErrorKind::Format, {"needs six integers", "found 5 values"});
    expect_error(write("float.vti",
                       replaced(s, "WholeExtent=\"0 4 0 3 0 2\"", "WholeExtent=\"0 4 0 3 0 2.5\"")),
                 ErrorKind::Format, {"'2.5' is not a 32-bit integer"});
    expect_error(write("no_extent.vti", replaced(s, "<Piece Extent=\"0 4 0 3 0 2\">", "<Piece>")),
                 ErrorKind::Format, {"<Piece> has no Extent attribute"});
}

TEST_F(VtiReader, WrongNumberOfComponents) {
    const std::string s = fixture("vti_ascii.vti");
    const std::string from = "Name=\"velocity\" NumberOfComponents=\"3\"";
    // 2 components are (u, v, 0) (tests/field/solver_fixtures_test.cpp); 4 are refused with a
    // hint, before the data is read.
    expect_error(write("four.vti", replaced(s, from, "Name=\"velocity\" NumberOfComponents=\"4\"")),
                 ErrorKind::Format,
                 {"array 'velocity' has 4 components; a vector field needs 3", "Calculator"});
    expect_error(write("abc.vti", replaced(s, from, "Name=\"velocity\" NumberOfComponents=\"x\"")),
                 ErrorKind::Format, {"NumberOfComponents \"x\"", "is not a positive integer"});
}

TEST_F(VtiReader, NumberOfTuplesDisagreeingWithTheExtent) {
    const std::string path =
        write("tuples.vti", replaced(fixture("vti_binary_u32.vti"), "Name=\"velocity\"",
                                     "Name=\"velocity\" NumberOfTuples=\"59\""));
    expect_error(path, ErrorKind::Format, {"NumberOfTuples=\"59\", its piece has 60 points"});
}

TEST_F(VtiReader, AppendedOffsetPastTheEndOfTheFile) {
    for (const char* name : {"vti_appended_raw_u32.vti", "vti_appended_b64_u64.vti"}) {
        std::string s = fixture(name);
        const std::size_t tag = s.find("Name=\"velocity\"");
        const std::size_t at = s.find("offset=\"", tag);
        s.replace(at, s.find('"', at + 8) + 1 - at, "offset=\"999999\"");
        expect_error(
            write(std::string("offset_") + name, s), ErrorKind::Format,
            {":byte " + std::to_string(at) + ":", "offset 999999 is past the end of the file"});
    }
}

TEST_F(VtiReader, AsciiDataWithTooFewOrBadValues) {
    const std::string s = fixture("vti_ascii.vti");
    const auto [begin, end] = content_of(s, "velocity");
    std::string few = s;
    few.replace(begin, end - begin, "1 2 3 4");
    expect_error(write("few.vti", few), ErrorKind::Format, {"needs 180 ascii values"});
    std::string missing = s;
    const std::size_t last = missing.rfind("234 -4 1", end);  // the last tuple
    ASSERT_NE(last, std::string::npos);
    missing.erase(last, end - last);
    expect_error(write("missing.vti", missing), ErrorKind::Format,
                 {"array 'velocity' holds 177 of its 180 values"});
    std::string bad = s;
    bad.replace(begin, 1, "x");
    expect_error(write("bad.vti", bad), ErrorKind::Format,
                 {":byte " + std::to_string(begin) + ":",
                  "expected a number in array 'velocity', found 'x'"});
    std::string extra = s;
    extra.insert(end, " 7");
    expect_error(write("extra.vti", extra), ErrorKind::Format,
                 {"array 'velocity' holds more than its 180 values"});
}

TEST_F(VtiReader, UnsupportedVariantsAreNamed) {
    // A rotated image is read, resampled (solver_arrays_test.cpp); a tilted plane is not.
    const VectorField turned = read_vti(
        write("rotated.vti", replaced(fixture("vti_ascii.vti"), "Direction=\"1 0 0 0 1 0 0 0 1\"",
                                      "Direction=\"0 1 0 -1 0 0 0 0 1\"")));
    ASSERT_FALSE(turned.notes().empty());
    EXPECT_NE(turned.notes()[0].find("rotated image"), std::string::npos);
    expect_error(write("lz4.vti", replaced(fixture("vti_binary_zlib_u32.vti"),
                                           "vtkZLibDataCompressor", "vtkLZ4DataCompressor")),
                 ErrorKind::Unsupported, {"compressor 'vtkLZ4DataCompressor' is not supported"});
    expect_error(write("u16.vti", replaced(fixture("vti_binary_u32.vti"), "header_type=\"UInt32\"",
                                           "header_type=\"UInt16\"")),
                 ErrorKind::Format, {"header_type 'UInt16'; expected UInt32 or UInt64"});
    expect_error(write("string.vti",
                       replaced(fixture("vti_binary_u32.vti"), "type=\"Float32\" Name=\"velocity\"",
                                "type=\"String\" Name=\"velocity\"")),
                 ErrorKind::Unsupported, {"array 'velocity' has type 'String'"});
    expect_error(write("flipped.vti", replaced(fixture("vti_ascii.vti"), "Spacing=\"0.25 0.5 1.5\"",
                                               "Spacing=\"0.25 -0.5 1.5\"")),
                 ErrorKind::Unsupported, {"axis 1 is negative"});
}

// --- The dataset's time (FieldData TimeValue, as ParaView writes a time series) ---

// `fixture` with a FieldData block holding `arrays` after its <ImageData ...> tag.
std::string with_field_data(const std::string& fixture_text, const std::string& arrays) {
    const std::size_t image = fixture_text.find("<ImageData");
    const std::size_t end = fixture_text.find('>', image) + 1;
    return fixture_text.substr(0, end) + "\n  <FieldData>\n    " + arrays + "\n  </FieldData>" +
           fixture_text.substr(end);
}

// VTK's binary form of one value: the UInt32 byte count, then the value, little-endian.
template <typename T>
std::string binary_value(T v) {
    std::uint8_t b[4 + sizeof(T)];
    const std::uint32_t n = sizeof(T);
    std::memcpy(b, &n, 4);
    std::memcpy(b + 4, &v, sizeof(T));
    return std::string(reinterpret_cast<const char*>(b), sizeof b);
}

TEST_F(VtiReader, TimeValueIsReadFromFieldDataInEveryEncoding) {
    const std::string ascii =
        write("ascii.vti",
              with_field_data(fixture("vti_ascii.vti"),
                              "<DataArray type=\"Float64\" Name=\"TimeValue\" "
                              "NumberOfTuples=\"1\" format=\"ascii\">\n 2.5\n </DataArray>"));
    EXPECT_EQ(read_vtk_xml_time_value(ascii), 2.5);
    expect_fixture_field(read_vti(ascii));  // the field reads as without it
    // Inline base64, as the fixture's arrays.
    const std::string v = binary_value(7.25);
    const std::string b64 =
        base64_encode(reinterpret_cast<const std::uint8_t*>(v.data()), v.size());
    const std::string binary =
        write("binary.vti", with_field_data(fixture("vti_binary_u32.vti"),
                                            "<DataArray type=\"Float64\" Name=\"TimeValue\" "
                                            "NumberOfTuples=\"1\" format=\"binary\">" +
                                                b64 + "</DataArray>"));
    EXPECT_EQ(read_vtk_xml_time_value(binary), 7.25);
    // Appended raw, a Float32, after the other arrays' data.
    std::string raw = fixture("vti_appended_raw_u32.vti");
    const std::size_t blob = raw.find('_', raw.find("<AppendedData")) + 1;
    const std::size_t blob_end = raw.find("\n  </AppendedData>");
    raw.insert(blob_end, binary_value(1.5f));
    raw = with_field_data(raw,
                          "<DataArray type=\"Float32\" Name=\"TimeValue\" "
                          "NumberOfTuples=\"1\" format=\"appended\" offset=\"" +
                              std::to_string(blob_end - blob) + "\"/>");
    const std::string appended = write("appended.vti", raw);
    EXPECT_EQ(read_vtk_xml_time_value(appended), 1.5);
    expect_fixture_field(read_vti(appended));
    // None: no FieldData, or FieldData without TimeValue.
    EXPECT_FALSE(read_vtk_xml_time_value(kDataDir + "vti_ascii.vti").has_value());
    EXPECT_FALSE(read_vtk_xml_time_value(
                     write("other.vti", with_field_data(fixture("vti_ascii.vti"),
                                                        "<DataArray type=\"Int32\" Name=\"CYCLE\" "
                                                        "NumberOfTuples=\"1\" format=\"ascii\">4"
                                                        "</DataArray>")))
                     .has_value());
}

TEST_F(VtiReader, TimeValueIsReadWithoutTheSamples) {
    // The markup after the first piece is not read: a file broken there still gives its time.
    std::string s = with_field_data(fixture("vti_ascii.vti"),
                                    "<DataArray type=\"Float64\" Name=\"TimeValue\" "
                                    "NumberOfTuples=\"1\" format=\"ascii\">3</DataArray>");
    s = s.substr(0, s.find("<PointData")) + "<PointData><DataArray Name=\"trunc";
    const std::string broken = write("broken.vti", s);
    EXPECT_EQ(read_vtk_xml_time_value(broken), 3.0);
    expect_error(broken, ErrorKind::Format, {"file ends inside"});
}

TEST_F(VtiReader, ATimeValueOfSeveralValuesOrNotFiniteIsAnError) {
    auto error_of = [&](const std::string& path) {
        try {
            read_vtk_xml_time_value(path);
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string two =
        write("two.vti", with_field_data(fixture("vti_ascii.vti"),
                                         "<DataArray type=\"Float64\" Name=\"TimeValue\" "
                                         "NumberOfTuples=\"2\" format=\"ascii\">1 2</DataArray>"));
    EXPECT_NE(error_of(two).find(two + ":"), std::string::npos) << error_of(two);
    EXPECT_NE(error_of(two).find("FieldData array 'TimeValue' holds 2 tuples of 1 components"),
              std::string::npos)
        << error_of(two);
    const std::string nan =
        write("nan.vti", with_field_data(fixture("vti_ascii.vti"),
                                         "<DataArray type=\"Float64\" Name=\"TimeValue\" "
                                         "NumberOfTuples=\"1\" format=\"ascii\">nan</DataArray>"));
    EXPECT_NE(error_of(nan).find("FieldData array 'TimeValue' is not a finite time"),
              std::string::npos)
        << error_of(nan);
    const std::string word = write(
        "word.vti", with_field_data(fixture("vti_ascii.vti"),
                                    "<DataArray type=\"Float64\" Name=\"TimeValue\" "
                                    "NumberOfTuples=\"1\" format=\"ascii\">soon</DataArray>"));
    EXPECT_NE(error_of(word).find("expected a number in array 'TimeValue', found 'soon'"),
              std::string::npos)
        << error_of(word);
}

}  // namespace
}  // namespace tracevol
