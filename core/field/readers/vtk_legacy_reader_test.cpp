// Tests of read_vtk_legacy: the committed fixtures written by VTK 9 (and two hand-written old
// layouts), hand-built files for layouts and errors the fixtures lack, and a truncate/flip
// loop over every fixture that must end in a field or a tracevol::Error, never anything else.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

const std::string kDataDir = std::string(TRACEVOL_TEST_DATA_DIR) + "/vtk/";

// The fixtures' image (tests/data/vtk/make_fixtures.py): 5 x 4 x 3 points, x fastest. Every
// value is a small integer or a half, exact in float, so all checks are exact.
constexpr Dims kDims{5, 4, 3};
const Vec3 kOrigin{0.5, -1, 2};
const Vec3 kSpacing{0.25, 0.5, 1.5};
Vec3 velocity(int i, int j, int k) { return {i + 10.0 * j + 100.0 * k, -1.0 * i, 0.5 * k}; }
Vec3 swirl(int i, int j, int k) { return {1.0 * k, 1.0 * j, 1.0 * i}; }

using VectorOf = std::function<Vec3(int, int, int)>;

void expect_field(const VectorField& f, const VectorOf& expected) {
    ASSERT_EQ(f.dims(), kDims);
    EXPECT_EQ(f.origin(), kOrigin);
    EXPECT_EQ(f.spacing(), kSpacing);
    for (int k = 0; k < kDims.z; ++k)
        for (int j = 0; j < kDims.y; ++j)
            for (int i = 0; i < kDims.x; ++i) {
                ASSERT_EQ(f.at(i, j, k), expected(i, j, k))
                    << "at (" << i << "," << j << "," << k << ")";
            }
}

// The 60 points' values of `fn` as ASCII, one tuple per line.
std::string ascii_values(const VectorOf& fn) {
    std::string out;
    for (int k = 0; k < kDims.z; ++k)
        for (int j = 0; j < kDims.y; ++j)
            for (int i = 0; i < kDims.x; ++i) {
                const Vec3 v = fn(i, j, k);
                char line[96];
                std::snprintf(line, sizeof line, "%g %g %g\n", v.x, v.y, v.z);
                out += line;
            }
    return out;
}

// Big-endian encodings, as BINARY legacy files store every value.
template <typename T>
std::string be(T value) {
    char b[sizeof(T)];
    std::memcpy(b, &value, sizeof(T));
    std::string out(sizeof(T), '\0');
    for (std::size_t i = 0; i < sizeof(T); ++i) out[i] = b[sizeof(T) - 1 - i];
    return out;
}

template <typename T>
std::string binary_values(const VectorOf& fn) {
    std::string out;
    for (int k = 0; k < kDims.z; ++k)
        for (int j = 0; j < kDims.y; ++j)
            for (int i = 0; i < kDims.x; ++i) {
                const Vec3 v = fn(i, j, k);
                for (int c = 0; c < 3; ++c) out += be(static_cast<T>(v[c]));
            }
    return out;
}

// Header lines 1-8 of a file holding the fixtures' image; POINT_DATA is line 8.
std::string header(const std::string& mode, const std::string& version = "4.2") {
    return "# vtk DataFile Version " + version + "\nhand-built\n" + mode +
           "\nDATASET STRUCTURED_POINTS\nDIMENSIONS 5 4 3\nSPACING 0.25 0.5 1.5\n"
           "ORIGIN 0.5 -1 2\nPOINT_DATA 60\n";
}

std::string slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
    const std::size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return s;
}

// 1-based line number of byte `offset` in `s`.
std::size_t line_of(const std::string& s, std::size_t offset) {
    return 1 + std::count(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(offset), '\n');
}

const char* const kFixtures[] = {"legacy_ascii_v42.vtk",       "legacy_ascii_v51.vtk",
                                 "legacy_binary_v42.vtk",      "legacy_binary_v51.vtk",
                                 "legacy_double_binary.vtk",   "legacy_field_ascii.vtk",
                                 "legacy_field_binary.vtk",    "legacy_scalars3_binary.vtk",
                                 "legacy_v20_handwritten.vtk", "legacy_v30_handwritten.vtk"};

class VtkLegacy : public test_support::ScratchDirTest {
protected:
    // Reads `path` expecting an Error of `kind` whose text names the file, contains `needle`
    // and whose context contains `where` (":line 5", ":byte 1168").
    Error expect_error(const std::string& path, ErrorKind kind, const std::string& needle,
                       const std::string& where, const ReadOptions& options = {}) {
        try {
            read_vtk_legacy(path, options);
        } catch (const Error& e) {
            const std::string what = e.what();
            EXPECT_EQ(e.kind(), kind) << what;
            EXPECT_NE(what.find(path), std::string::npos) << "does not name the file: " << what;
            EXPECT_NE(what.find(needle), std::string::npos)
                << "expected '" << needle << "' in: " << what;
            EXPECT_NE(e.context().find(where), std::string::npos)
                << "expected '" << where << "' in the context of: " << what;
            return e;
        }
        ADD_FAILURE() << "no error reading " << path;
        return Error(ErrorKind::Internal, "", "");
    }
};

// --- The fixtures, written by VTK 9.1's vtkStructuredPointsWriter (and two by hand) ---

TEST_F(VtkLegacy, EveryFixtureLoadsTheVelocityExactly) {
    for (const char* name : kFixtures) {
        SCOPED_TRACE(name);
        expect_field(read_vtk_legacy(kDataDir + name), velocity);
        ReadOptions by_name;
        by_name.array_name = "velocity";
        expect_field(read_vtk_legacy(kDataDir + name, by_name), velocity);
    }
}

TEST_F(VtkLegacy, ArrayNameSelectsSwirl) {
    ReadOptions options;
    options.array_name = "swirl";
    // A FIELD array (5.1 ascii and binary) and a 3-component SCALARS array (3.0 binary).
    for (const char* name :
         {"legacy_ascii_v51.vtk", "legacy_binary_v51.vtk", "legacy_v30_handwritten.vtk"}) {
        SCOPED_TRACE(name);
        expect_field(read_vtk_legacy(kDataDir + name, options), swirl);
    }
}

TEST_F(VtkLegacy, DispatchByExtension) {
    expect_field(read_field_file(kDataDir + "legacy_binary_v42.vtk"), velocity);
}

TEST_F(VtkLegacy, ArrayNameOfAScalarArrayIsRefused) {
    ReadOptions options;
    options.array_name = "pressure";
    expect_error(kDataDir + "legacy_ascii_v42.vtk", ErrorKind::Format,
                 "array 'pressure' has 1 component; a vector field needs 3", ":line 9", options);
    // In a binary file the header's place is a byte offset once binary data has been passed.
    expect_error(kDataDir + "legacy_field_binary.vtk", ErrorKind::Format, "has 1 component",
                 ":byte ", options);
}

TEST_F(VtkLegacy, UnknownArrayNameListsThePointAndCellArrays) {
    ReadOptions options;
    options.array_name = "nope";
    const Error e =
        expect_error(kDataDir + "legacy_v30_handwritten.vtk", ErrorKind::InvalidArgument,
                     "no point or cell array named 'nope'", ":byte ", options);
    const std::string what = e.what();
    EXPECT_NE(what.find("'swirl' (SCALARS, 3 components, float)"), std::string::npos) << what;
    EXPECT_NE(what.find("'velocity' (VECTORS"), std::string::npos) << what;
    // Cell arrays are candidates too (averaged onto the points), so they are listed apart.
    EXPECT_NE(what.find("cell arrays: 'cell_normals' (NORMALS"), std::string::npos) << what;
}

// --- Layouts the fixtures do not cover ---

TEST_F(VtkLegacy, CrlfAsciiFile) {
    std::string crlf;
    for (char c : slurp(kDataDir + "legacy_ascii_v42.vtk")) {
        if (c == '\n') crlf += '\r';
        crlf += c;
    }
    expect_field(read_vtk_legacy(write("crlf.vtk", crlf)), velocity);
}

TEST_F(VtkLegacy, AsciiCellDataBeforePointDataIsSkipped) {
    // A cell VECTORS array of the same name comes first; only point arrays are candidates.
    std::string cells, names;
    for (int c = 0; c < 24; ++c) {
        cells += "9 9 9\n";
        names += "cell%20" + std::to_string(c) + "\n";
    }
    const std::string path = write(
        "cells_first.vtk", replaced(header("ASCII"), "POINT_DATA 60\n", "") +
                               "CELL_DATA 24\nVECTORS velocity float\n" + cells +
                               "FIELD FieldData 1\nnames 1 24 string\n" + names +
                               "POINT_DATA 60\nVECTORS velocity float\n" + ascii_values(velocity));
    expect_field(read_vtk_legacy(path), velocity);
    ReadOptions options;
    options.array_name = "velocity";
    expect_field(read_vtk_legacy(path, options), velocity);
}

TEST_F(VtkLegacy, BinaryCellDataBeforeAndAfterPointDataIsSkipped) {
    std::string cells;
    for (int c = 0; c < 24 * 3; ++c) cells += be(9.0f);
    std::string ids;
    for (int c = 0; c < 24; ++c) ids += be(std::int32_t{c});
    const std::string path = write(
        "binary_cells.vtk",
        replaced(header("BINARY"), "POINT_DATA 60\n", "") + "CELL_DATA 24\n" +
            "VECTORS velocity float\n" + cells + "\nSCALARS cell_id int 1\n" +
            "LOOKUP_TABLE default\n" + ids + "\nPOINT_DATA 60\nVECTORS velocity float\n" +
            binary_values<float>(velocity) + "\nCELL_DATA 24\nNORMALS n float\n" + cells + "\n");
    expect_field(read_vtk_legacy(path), velocity);
}

TEST_F(VtkLegacy, Vtk9MetadataWithInformationAndUnnamedComponents) {
    // What VTK 9 writes after an array with component names (here only the first named, so
    // the others are empty lines) and information keys; then 64-bit integer FIELD arrays.
    const std::string metadata_1 =
        "METADATA\nINFORMATION 2\nNAME L2_NORM_RANGE LOCATION vtkDataArray\nDATA 2 0 24 \n"
        "NAME COMPONENT_RANGE LOCATION vtkDataArray\nDATA 2 0 24 \n\n";
    const std::string metadata_3 =
        "METADATA\nCOMPONENT_NAMES\nsx\n\n\nINFORMATION 1\n"
        "NAME L2_NORM_RANGE LOCATION vtkDataArray\nDATA 2 0 4.5 \n\n";
    std::string pressure, ids;
    for (int n = 0; n < 60; ++n) pressure += "0 ";
    for (int n = 0; n < 60; ++n) ids += std::to_string(n) + " ";
    const std::string ascii =
        header("ASCII", "5.1") + "SCALARS pressure float 1\nLOOKUP_TABLE default\n" + pressure +
        "\n" + metadata_1 + "FIELD FieldData 3\nswirl 3 60 float\n" + ascii_values(swirl) +
        metadata_3 + "ids 1 60 vtktypeint64\n" + ids + "\n" + metadata_1 +
        "velocity 3 60 double\n" + ascii_values(velocity) + metadata_3;
    const std::string ascii_path = write("metadata_ascii.vtk", ascii);

    std::string bpressure, bids;
    for (int n = 0; n < 60; ++n) bpressure += be(0.0f);
    for (int n = 0; n < 60; ++n) bids += be(std::int64_t{n});
    const std::string binary =
        header("BINARY", "5.1") + "SCALARS pressure float 1\nLOOKUP_TABLE default\n" + bpressure +
        "\n" + metadata_1 + "FIELD FieldData 3\nswirl 3 60 float\n" + binary_values<float>(swirl) +
        "\n" + metadata_3 + "ids 1 60 vtktypeint64\n" + bids + "\n" + metadata_1 +
        "velocity 3 60 double\n" + binary_values<double>(velocity) + "\n" + metadata_3;
    const std::string binary_path = write("metadata_binary.vtk", binary);

    for (const std::string& path : {ascii_path, binary_path}) {
        SCOPED_TRACE(path);
        // No VECTORS: the first 3-component float array, in file order.
        expect_field(read_vtk_legacy(path), swirl);
        ReadOptions options;
        options.array_name = "velocity";
        expect_field(read_vtk_legacy(path, options), velocity);
    }
}

TEST_F(VtkLegacy, EscapedArrayNamesAreDecoded) {
    const std::string path = write(
        "escaped.vtk", header("ASCII") + "VECTORS my%20field float\n" + ascii_values(velocity));
    ReadOptions options;
    options.array_name = "my field";
    expect_field(read_vtk_legacy(path, options), velocity);
}

TEST_F(VtkLegacy, BinaryStringsWithEveryLengthPrefix) {
    // vtkDataWriter picks the prefix by length (1, 2, 4 or 8 bytes, tagged by the top two
    // bits); a reader must take any of them.
    std::string strings;
    for (int n = 0; n < 15; ++n) {
        strings += std::string(1, char(0xc0 | 2)) + "p1";
        strings += std::string("\x80\x02", 2) + "p2";
        strings += std::string("\x40\x00\x00\x02", 4) + "p4";
        strings += std::string("\x00\x00\x00\x00\x00\x00\x00\x02", 8) + "p8";
    }
    const std::string path =
        write("strings.vtk", header("BINARY", "5.1") + "FIELD FieldData 2\nlabels 1 60 string\n" +
                                 strings + "\nvelocity 3 60 float\n" +
                                 binary_values<float>(velocity) + "\n");
    expect_field(read_vtk_legacy(path), velocity);
}

TEST_F(VtkLegacy, OtherAttributesAreSkipped) {
    // TEXTURE_COORDINATES, TENSORS, COLOR_SCALARS, LOOKUP_TABLE and a bit array before the
    // vectors; the 3-component texture coordinates must not be taken over VECTORS.
    std::string tc, tensors, colors, bits;
    for (int n = 0; n < 60; ++n) {
        tc += be(1.0f) + be(2.0f) + be(3.0f);
        for (int c = 0; c < 9; ++c) tensors += be(double(c));
        colors += std::string("\x01\x02\x03", 3);
    }
    bits = std::string(8, '\x55');  // 60 bits
    const std::string path =
        write("attributes.vtk",
              header("BINARY", "3.0") + "TEXTURE_COORDINATES tc 3 float\n" + tc +
                  "\nTENSORS t double\n" + tensors + "\nCOLOR_SCALARS rgb 3\n" + colors +
                  "\nLOOKUP_TABLE lut 2\n" + std::string(8, '\xff') + "\nFIELD f 1\nb 1 60 bit\n" +
                  bits + "\nVECTORS velocity float\n" + binary_values<float>(velocity) + "\n");
    expect_field(read_vtk_legacy(path), velocity);
}

// --- Wrong types: integer vectors are converted by value, bits and unknown names refused ---

TEST_F(VtkLegacy, IntegerVectorsAreConvertedByValue) {
    const auto integral = [](int i, int j, int k) {
        return Vec3{i + 10.0 * j + 100.0 * k, -1.0 * i, 2.0 * k};
    };
    expect_field(read_vtk_legacy(write("int_ascii.vtk", header("ASCII") + "VECTORS v int\n" +
                                                            ascii_values(integral))),
                 integral);
    expect_field(
        read_vtk_legacy(write("int_binary.vtk", header("BINARY") + "VECTORS v int\n" +
                                                    binary_values<std::int32_t>(integral) + "\n")),
        integral);
    expect_field(read_vtk_legacy(
                     write("short_binary.vtk", header("BINARY") + "VECTORS v short\n" +
                                                   binary_values<std::int16_t>(integral) + "\n")),
                 integral);
}

TEST_F(VtkLegacy, BitVectorsAndUnknownTypesAreRefused) {
    expect_error(write("bit.vtk", header("BINARY") + "VECTORS v bit\n" + std::string(23, '\0')),
                 ErrorKind::Unsupported, "array 'v' has type bit; vectors must be numbers",
                 ":line 9");
    expect_error(write("half.vtk", header("ASCII") + "VECTORS v float16\n1 2 3\n"),
                 ErrorKind::Unsupported, "unknown data type 'float16'", ":line 9");
}

// --- Malformed files: each error names the file, the line or byte, and what is wrong ---

TEST_F(VtkLegacy, EmptyFile) {
    expect_error(write("empty.vtk", ""), ErrorKind::Format, "empty file", ":line 1");
}

TEST_F(VtkLegacy, WrongMagicLine) {
    expect_error(write("magic.vtk", "NRRD0004\ntype: float\n"), ErrorKind::Format,
                 "not a VTK legacy file", ":line 1");
    expect_error(write("xml.vtk", "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\">\n"),
                 ErrorKind::Format, "not a VTK legacy file", ":line 1");
}

TEST_F(VtkLegacy, VersionsOutsideTwoToFiveOneAreRefused) {
    for (const char* version : {"1.0", "5.2", "6.0", "99999999999.0"}) {
        SCOPED_TRACE(version);
        expect_error(write("version.vtk", header("ASCII", version)), ErrorKind::Unsupported,
                     "supported are 2.0 to 5.1", ":line 1");
    }
    expect_error(write("garbled.vtk", header("ASCII", "x.y")), ErrorKind::Format, "garbled version",
                 ":line 1");
}

TEST_F(VtkLegacy, OtherDatasetTypesAreRefusedByName) {
    // RECTILINEAR_GRID is read (solver_arrays_test.cpp), STRUCTURED_GRID and UNSTRUCTURED_GRID
    // too (mesh_resample_test.cpp); the rest say what to do instead.
    for (const char* type : {"POLYDATA", "FIELD_DATA_ONLY"}) {
        SCOPED_TRACE(type);
        const std::string path =
            write("dataset.vtk",
                  replaced(header("ASCII"), "STRUCTURED_POINTS", type) + "POINTS 0 float\n");
        expect_error(path, ErrorKind::Unsupported,
                     std::string("dataset type is ") + type +
                         "; only STRUCTURED_POINTS, RECTILINEAR_GRID, STRUCTURED_GRID and "
                         "UNSTRUCTURED_GRID are read; resample",
                     ":line 4");
    }
    expect_error(write("mode.vtk", replaced(header("ASCII"), "ASCII", "TEXT")), ErrorKind::Format,
                 "expected ASCII or BINARY", ":line 3");
}

TEST_F(VtkLegacy, NonPositiveDimensions) {
    for (const char* dims : {"-5 4 3", "5 0 3", "5 4 -1"}) {
        SCOPED_TRACE(dims);
        expect_error(write("dims.vtk", replaced(header("ASCII"), "5 4 3", dims)), ErrorKind::Format,
                     "DIMENSIONS must be positive", ":line 5");
    }
    expect_error(write("dims_text.vtk", replaced(header("ASCII"), "5 4 3", "5 4 three")),
                 ErrorKind::Format, "expected dimension (an integer), got 'three'", ":line 5");
}

TEST_F(VtkLegacy, AbsurdDimensionsAreRefusedBeforeAllocating) {
    const std::string huge = replaced(header("BINARY"), "5 4 3", "100000 100000 100000");
    expect_error(write("huge.vtk", huge + "VECTORS v float\n"), ErrorKind::LimitExceeded,
                 "memory limit", ":line 5");
    // A product beyond 64 bits is refused whatever the limit.
    const std::string overflow =
        replaced(header("BINARY"), "5 4 3", "2147483647 2147483647 2147483647");
    expect_error(write("overflow.vtk", overflow), ErrorKind::LimitExceeded, "overflows 64 bits",
                 ":line 5");
}

TEST_F(VtkLegacy, SmallMemoryLimitRefusesAValidFile) {
    ReadOptions tiny;
    tiny.memory_limit = 512;  // the field alone needs 60 * 3 * 4 = 720 bytes
    for (const char* name : {"legacy_ascii_v42.vtk", "legacy_binary_v42.vtk"}) {
        SCOPED_TRACE(name);
        expect_error(kDataDir + name, ErrorKind::LimitExceeded, "memory limit", ":line 5", tiny);
    }
    // Enough for the field but not for the field plus the decoding buffer of a binary read:
    // refused at the array, named by its header's byte offset.
    ReadOptions tight;
    tight.memory_limit = 1000;
    const std::string path = kDataDir + "legacy_binary_v42.vtk";
    const std::string bytes = slurp(path);
    expect_error(path, ErrorKind::LimitExceeded, "memory limit",
                 ":byte " + std::to_string(bytes.find("VECTORS")), tight);
}

TEST_F(VtkLegacy, TruncatedBinaryData) {
    const std::string bytes = slurp(kDataDir + "legacy_binary_v42.vtk");
    // In the velocity data (the last array) and in the pressure data that is skipped.
    for (std::size_t cut : {bytes.size() - 20, bytes.find("VECTORS") - 100}) {
        SCOPED_TRACE(cut);
        const std::string path = write("truncated.vtk", bytes.substr(0, cut));
        expect_error(path, ErrorKind::Format, "file ends early", ":byte " + std::to_string(cut));
    }
}

TEST_F(VtkLegacy, TruncatedAsciiData) {
    const std::string bytes = slurp(kDataDir + "legacy_ascii_v42.vtk");
    const std::size_t cut = bytes.find("200 0 1");
    const std::string path = write("truncated.vtk", bytes.substr(0, cut));
    expect_error(path, ErrorKind::Format, "file ends early: array 'velocity' has 120 of its 180",
                 ":line " + std::to_string(line_of(bytes, cut)));
    // Cut in the skipped pressure array: its values run into the VECTORS keyword.
    const std::string in_pressure =
        bytes.substr(0, bytes.find("16 0 6 12")) + bytes.substr(bytes.find("VECTORS"));
    expect_error(write("short_pressure.vtk", in_pressure), ErrorKind::Format,
                 "expected a number in array 'pressure', got 'VECTORS'",
                 ":line " + std::to_string(line_of(in_pressure, in_pressure.find("VECTORS"))));
}

TEST_F(VtkLegacy, NonNumberInAsciiData) {
    const std::string bytes = slurp(kDataDir + "legacy_ascii_v42.vtk");
    const std::size_t at = bytes.find("101 -1 0.5");
    const std::string path = write("garbage.vtk", replaced(bytes, "101 -1 0.5", "101 -1 x0.5"));
    expect_error(path, ErrorKind::Format, "expected a number in array 'velocity', got 'x0.5'",
                 ":line " + std::to_string(line_of(bytes, at)));
}

TEST_F(VtkLegacy, PointDataCountMustMatchDimensions) {
    expect_error(write("count.vtk", replaced(header("ASCII"), "POINT_DATA 60", "POINT_DATA 59") +
                                        "VECTORS v float\n" + ascii_values(velocity)),
                 ErrorKind::Format, "POINT_DATA 59 does not match DIMENSIONS 5 x 4 x 3 = 60",
                 ":line 8");
}

TEST_F(VtkLegacy, NoThreeComponentArray) {
    std::string pressure;
    for (int n = 0; n < 60; ++n) pressure += "1\n";
    const std::string path =
        write("scalars_only.vtk", header("ASCII") +
                                      "SCALARS pressure float\nLOOKUP_TABLE default\n" + pressure +
                                      "FIELD f 1\nlabels 3 60 string\n" + std::string(180, '\n'));
    const Error e = expect_error(path, ErrorKind::Format,
                                 "no VECTORS and no other 3- or 2-component", ":line ");
    EXPECT_NE(std::string(e.what()).find("'pressure' (SCALARS, 1 component, float)"),
              std::string::npos)
        << e.what();
    // A file without any point data.
    expect_error(write("no_points.vtk", replaced(header("ASCII"), "POINT_DATA 60\n", "")),
                 ErrorKind::Format, "file ends before POINT_DATA", ":line ");
}

TEST_F(VtkLegacy, HeaderProblemsNameTheLine) {
    struct Case {
        const char* from;
        const char* to;
        const char* needle;
        ErrorKind kind;
        int line;
    };
    const Case cases[] = {
        {"SPACING 0.25 0.5 1.5", "SPACING 0.25 0 1.5", "SPACING must be finite and non-zero",
         ErrorKind::Format, 6},
        {"SPACING 0.25 0.5 1.5", "SPACING 0.25 -0.5 1.5", "negative SPACING",
         ErrorKind::Unsupported, 6},
        {"ORIGIN 0.5 -1 2", "ORIGIN 0.5 -1 z", "expected origin (a number), got 'z'",
         ErrorKind::Format, 7},
        {"ORIGIN 0.5 -1 2", "EXTENT 0 4 0 3 0 2", "unexpected keyword 'EXTENT'", ErrorKind::Format,
         7},
        {"DIMENSIONS 5 4 3\n", "", "POINT_DATA before DIMENSIONS", ErrorKind::Format, 7},
        // Finite numbers whose grid is not: the last sample beyond the range of double, and a
        // spacing below the precision of the origin (an empty box). Named at POINT_DATA.
        {"SPACING 0.25 0.5 1.5", "SPACING 0.25 1e308 1.5",
         "axis y: the last of 4 samples from origin -1 at spacing 1e+308 lies beyond the range "
         "of double",
         ErrorKind::Format, 8},
        {"ORIGIN 0.5 -1 2", "ORIGIN 1e17 -1 2",
         "axis x: spacing 0.25 is below the precision of coordinates near 1e+17", ErrorKind::Format,
         8},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.to);
        const std::string path =
            write("header.vtk", replaced(header("ASCII"), c.from, c.to) + "VECTORS v float\n" +
                                    ascii_values(velocity));
        expect_error(path, c.kind, c.needle, ":line " + std::to_string(c.line));
    }
}

// --- Truncated and corrupted fixtures: a field or a tracevol::Error, nothing else ---

TEST_F(VtkLegacy, TruncatedAndFlippedFixturesNeverEscapeAsOtherErrors) {
    const std::string path = write("mutant.vtk", "");
    int loaded = 0, refused = 0;
    const auto attempt = [&](const std::string& bytes, const std::string& what) {
        // Overwrite in place and set the length: truncating to zero and rewriting would make
        // ext4 flush on every close (auto_da_alloc), which made this loop I/O bound.
        {
            std::fstream out(path, std::ios::binary | std::ios::in | std::ios::out);
            out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        }
        fs::resize_file(path, bytes.size());
        try {
            read_vtk_legacy(path);
            ++loaded;
        } catch (const Error&) {
            ++refused;
        } catch (const std::exception& e) {
            ADD_FAILURE() << what << ": escaped as " << e.what();
        } catch (...) {
            ADD_FAILURE() << what << ": escaped as a non-std exception";
        }
    };
    for (const char* name : kFixtures) {
        const std::string bytes = slurp(kDataDir + name);
        ASSERT_FALSE(bytes.empty()) << name;
        for (std::size_t n = 0; n < bytes.size(); n += 7) {
            attempt(bytes.substr(0, n), std::string(name) + " cut at " + std::to_string(n));
        }
        // Flip every 11th byte, walking the offsets so that together the files cover each
        // part of the layout (header, keywords, counts, binary data, string prefixes).
        for (std::size_t at = 0; at < bytes.size(); at += 11) {
            for (unsigned char mask : {0x01, 0x20, 0xff}) {
                std::string flipped = bytes;
                flipped[at] = static_cast<char>(flipped[at] ^ mask);
                attempt(flipped, std::string(name) + " byte " + std::to_string(at) + " ^ " +
                                     std::to_string(mask));
            }
        }
    }
    // Both outcomes happen: cuts past the vector data and flips in other values still load.
    EXPECT_GT(loaded, 0);
    EXPECT_GT(refused, 0);
}

}  // namespace
}  // namespace tracevol
