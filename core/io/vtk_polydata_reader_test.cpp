// Tests of read_streamlines_vtk: round trips of write_streamlines_vtk (binary and ASCII), the
// committed fixtures written by VTK 9.1 (tests/data/vtk/make_polydata_fixtures.py, versions
// 5.1 and 4.2), hand-written files for layouts and errors the fixtures lack, and a truncate /
// flip loop that must end in lines or a tracevol::Error, never anything else.
#include "core/io/vtk_polydata_reader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/io/vtk_polydata_writer.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

const std::string kDataDir = std::string(TRACEVOL_TEST_DATA_DIR) + "/vtk/";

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
std::string be_all(std::initializer_list<T> values) {
    std::string out;
    for (T v : values) out += be(v);
    return out;
}

std::string header(const std::string& mode, const std::string& version = "4.2") {
    return "# vtk DataFile Version " + version + "\nhand-written\n" + mode + "\nDATASET POLYDATA\n";
}

// Compares in float: what the writer stores, and what 9 significant digits give back exactly.
void expect_float_eq(const Vec3& got, const Vec3& want, const char* what) {
    for (int c = 0; c < 3; ++c) {
        EXPECT_EQ(static_cast<float>(got[c]), static_cast<float>(want[c]))
            << what << " component " << c;
    }
}

// Five seeds: a curve, a seed that gave no points, a single point, a helix and a segment; the
// values are not exact in float, so the comparison really is at float precision.
std::vector<Streamline> sample_lines() {
    std::vector<Streamline> lines(5);
    const auto add = [](Streamline& s, const Vec3& p, const Vec3& v, const Vec3& up) {
        StreamlinePoint q;
        q.position = p;
        q.velocity = v;
        q.up = up;
        q.arc_length = s.points.empty()
                           ? 0.0
                           : s.points.back().arc_length + distance(p, s.points.back().position);
        s.points.push_back(q);
    };
    for (int i = 0; i < 4; ++i) {
        const double t = 0.1 * i;
        add(lines[0], {t, t * t, 1.0 / 3}, {1, 2 * t, 0.01}, {0, 0.6, 0.8});
    }
    lines[0].begin_reason = Termination::CriticalPoint;
    lines[0].end_reason = Termination::OutOfDomain;
    lines[1].begin_reason = lines[1].end_reason = Termination::OutOfDomain;  // no points
    add(lines[2], {7.7, -8.8, 9.9}, {0.3, 0.2, 0.1}, {1, 0, 0});
    lines[2].begin_reason = Termination::MaxSteps;
    lines[2].end_reason = Termination::InvalidValue;
    for (int i = 0; i < 6; ++i) {
        const double a = 0.7 * i;
        add(lines[3], {std::cos(a), std::sin(a), 0.2 * a}, {-std::sin(a), std::cos(a), 0.2},
            {std::cos(a), std::sin(a), 0});
    }
    lines[3].begin_reason = Termination::StepUnderflow;
    lines[3].end_reason = Termination::Loop;
    add(lines[4], {-1e3, 2e-3, 5}, {0, 0, -4}, {0, 1, 0});
    add(lines[4], {-1e3, 2e-3, 5.5}, {0, 0, -4}, {0, 1, 0});
    lines[4].end_reason = Termination::MaxLength;
    for (Streamline& s : lines)
        for (StreamlinePoint& p : s.points) p.l = s.length() > 0 ? p.arc_length / s.length() : 0;
    return lines;
}

class VtkPolydataReader : public test_support::ScratchDirTest {
protected:
    // Reads `path` expecting an Error of `kind` whose text names the file, contains `needle`
    // and whose context contains `where` (":line 5", ":byte 1168").
    Error expect_error(const std::string& path, ErrorKind kind, const std::string& needle,
                       const std::string& where, std::uint64_t limit = kDefaultMemoryLimit) {
        try {
            read_streamlines_vtk(path, limit);
        } catch (const Error& e) {
            const std::string what = e.what();
            EXPECT_EQ(e.kind(), kind) << what;
            EXPECT_NE(what.find(path), std::string::npos) << "does not name the file: " << what;
            EXPECT_NE(what.find(needle), std::string::npos)
                << "expected '" << needle << "' in: " << what;
            EXPECT_NE(e.context().find(where), std::string::npos)
                << "expected '" << where << "' in the context: " << e.context();
            return e;
        }
        ADD_FAILURE() << path << " was read without an error";
        return Error(ErrorKind::Internal, "", "");
    }

    void round_trip(bool binary, bool up) {
        SCOPED_TRACE(std::string(binary ? "binary" : "ascii") + (up ? "" : ", no up vectors"));
        const std::vector<Streamline> in = sample_lines();
        const std::string path = (dir_ / "lines.vtk").string();
        PolydataWriteOptions o;
        o.binary = binary;
        o.up = up;
        write_streamlines_vtk(path, in, o);
        const std::vector<Streamline> out = read_streamlines_vtk(path);
        // The seed without points was not written: four lines come back, in order.
        const std::vector<std::size_t> written = {0, 2, 3, 4};
        ASSERT_EQ(out.size(), written.size());
        for (std::size_t k = 0; k < written.size(); ++k) {
            SCOPED_TRACE("line " + std::to_string(k));
            const Streamline& a = in[written[k]];
            const Streamline& b = out[k];
            ASSERT_EQ(b.points.size(), a.points.size());
            EXPECT_EQ(b.begin_reason, a.begin_reason);
            EXPECT_EQ(b.end_reason, a.end_reason);
            EXPECT_EQ(b.seed, b.points[0].position);
            EXPECT_EQ(b.seed_index, 0u);
            for (std::size_t i = 0; i < a.points.size(); ++i) {
                SCOPED_TRACE("point " + std::to_string(i));
                const StreamlinePoint& p = a.points[i];
                const StreamlinePoint& q = b.points[i];
                expect_float_eq(q.position, p.position, "position");
                expect_float_eq(q.velocity, p.velocity, "velocity");
                if (up) {
                    expect_float_eq(q.up, p.up, "up");
                } else {
                    EXPECT_EQ(q.up, Vec3{});
                }
                EXPECT_EQ(static_cast<float>(q.arc_length), static_cast<float>(p.arc_length));
                // l is recomputed from float arc lengths: two float roundings, < 2.4e-7.
                EXPECT_NEAR(q.l, p.l, 1e-6);
            }
            EXPECT_EQ(b.points.back().l, b.points.size() > 1 ? 1.0 : 0.0);
        }
    }
};

// --- Round trips of what tracevol writes ---

TEST_F(VtkPolydataReader, RoundTripBinary) { round_trip(true, true); }
TEST_F(VtkPolydataReader, RoundTripAscii) { round_trip(false, true); }
TEST_F(VtkPolydataReader, RoundTripWithoutUpVectorsGivesZeroUp) {
    round_trip(true, false);
    round_trip(false, false);
}

TEST_F(VtkPolydataReader, NoLinesAtAll) {
    const std::string path = (dir_ / "empty.vtk").string();
    write_streamlines_vtk(path, std::vector<Streamline>(3));
    EXPECT_TRUE(read_streamlines_vtk(path).empty());
}

// --- Files written by VTK 9.1 ---

TEST_F(VtkPolydataReader, VtkFixturesWithArrays) {
    for (const char* name : {"polydata_v51_ascii.vtk", "polydata_v51_binary.vtk",
                             "polydata_v42_ascii.vtk", "polydata_v42_binary.vtk"}) {
        SCOPED_TRACE(name);
        const auto lines = read_streamlines_vtk(kDataDir + name);
        // See make_polydata_fixtures.py. Positions, velocities and up vectors are exact in
        // float; arc lengths are not, and VTK writes ASCII floats with 6 digits ("%g").
        const bool ascii = std::string(name).find("ascii") != std::string::npos;
        const std::vector<std::vector<int>> ids = {{5, 6, 7, 8}, {2, 1, 0}, {3}};
        const Termination begin[] = {Termination::OutOfDomain, Termination::CriticalPoint,
                                     Termination::Loop};
        const Termination end[] = {Termination::MaxSteps, Termination::MaxLength,
                                   Termination::StepUnderflow};
        ASSERT_EQ(lines.size(), ids.size());
        for (std::size_t k = 0; k < ids.size(); ++k) {
            const Streamline& s = lines[k];
            ASSERT_EQ(s.points.size(), ids[k].size());
            EXPECT_EQ(s.begin_reason, begin[k]);
            EXPECT_EQ(s.end_reason, end[k]);
            EXPECT_EQ(s.seed, s.points[0].position);
            const double total = s.points.back().arc_length;
            double chord = 0;
            for (std::size_t i = 0; i < ids[k].size(); ++i) {
                SCOPED_TRACE("line " + std::to_string(k) + " point " + std::to_string(i));
                const int id = ids[k][i];
                const double x = id / 4.0, y = 0.5 * (id % 3);
                const StreamlinePoint& p = s.points[i];
                if (i > 0) chord += distance(p.position, s.points[i - 1].position);
                EXPECT_EQ(p.position, Vec3(x, y, 1));
                EXPECT_EQ(p.velocity, Vec3(y, -x, 0.25));
                EXPECT_EQ(p.up, Vec3(0, 0, 1));
                if (ascii) {
                    EXPECT_NEAR(p.arc_length, chord, 5e-6 * chord);
                } else {
                    EXPECT_EQ(p.arc_length, static_cast<float>(chord));
                }
                EXPECT_EQ(p.l, ids[k].size() > 1 ? p.arc_length / total : 0.0);
            }
            if (ids[k].size() > 1) {
                EXPECT_EQ(s.points.back().l, 1.0);
            }
        }
    }
}

TEST_F(VtkPolydataReader, VtkFixtureWithoutArraysGetsTangentsAndChordLengths) {
    const auto lines = read_streamlines_vtk(kDataDir + "polydata_lines_only.vtk");
    ASSERT_EQ(lines.size(), 2u);
    // (0,0,0) -> (3,4,0) -> (3,4,12): chords 5 and 12.
    const auto& a = lines[0].points;
    ASSERT_EQ(a.size(), 3u);
    EXPECT_EQ(a[1].position, Vec3(3, 4, 0));
    EXPECT_DOUBLE_EQ(a[1].arc_length, 5);
    EXPECT_DOUBLE_EQ(a[2].arc_length, 17);
    EXPECT_DOUBLE_EQ(a[1].l, 5.0 / 17);
    EXPECT_EQ(a[2].l, 1);
    // One-sided at the ends, central inside: (3,4,12) / 13.
    EXPECT_NEAR(a[0].velocity.x, 0.6, 1e-15);
    EXPECT_NEAR(a[0].velocity.y, 0.8, 1e-15);
    EXPECT_NEAR(a[1].velocity.z, 12.0 / 13, 1e-15);
    EXPECT_NEAR(a[2].velocity.z, 1, 1e-15);
    for (const auto& p : a) EXPECT_EQ(p.up, Vec3{});
    EXPECT_EQ(lines[0].begin_reason, Termination::Seed);
    EXPECT_EQ(lines[0].end_reason, Termination::Seed);
    const auto& b = lines[1].points;
    ASSERT_EQ(b.size(), 2u);
    EXPECT_DOUBLE_EQ(b[1].arc_length, 2);
    EXPECT_EQ(b[0].velocity, Vec3(0, 0, 1));
    EXPECT_EQ(b[1].velocity, Vec3(0, 0, 1));
}

// --- Hand-written layouts ---

// VTK 5.1 cells in ASCII: double points keep their double precision; an empty cell (a repeated
// offset) gives no line but still has its cell data.
TEST_F(VtkPolydataReader, Version51OffsetsAndDoublePoints) {
    const std::string text = header("ASCII", "5.1") +
                             "POINTS 4 double\n0.1 0.2 0.3\n1.0000000001 0 0\n2 0 0\n3 0 1e-300\n"
                             "LINES 4 5\nOFFSETS vtktypeint64\n0 2 2 5\n"
                             "CONNECTIVITY vtktypeint64\n0 1\n3 2 1\n"
                             "CELL_DATA 3\nFIELD FieldData 1\ntermination_end 1 3 int\n2 0 6\n";
    const auto lines = read_streamlines_vtk(write("v51.vtk", text));
    ASSERT_EQ(lines.size(), 2u);
    EXPECT_EQ(lines[0].points[0].position, Vec3(0.1, 0.2, 0.3));
    EXPECT_EQ(lines[0].points[1].position, Vec3(1.0000000001, 0, 0));
    EXPECT_EQ(lines[0].end_reason, Termination::CriticalPoint);
    ASSERT_EQ(lines[1].points.size(), 3u);
    EXPECT_EQ(lines[1].points[0].position, Vec3(3, 0, 1e-300));
    EXPECT_EQ(lines[1].points[2].position, Vec3(1.0000000001, 0, 0));
    EXPECT_EQ(lines[1].end_reason, Termination::InvalidValue);
}

// The same in BINARY, with 32-bit offsets, a METADATA block and vertices before the lines.
TEST_F(VtkPolydataReader, Version51BinaryInt32Offsets) {
    const std::string text =
        header("BINARY", "5.1") + "POINTS 3 double\n" +
        be_all<double>({0.1, 0, 0, 0.2, 0, 0, 0.3, 0, 0}) + "\nMETADATA\nINFORMATION 0\n\n" +
        "VERTICES 2 1\nOFFSETS vtktypeint32\n" + be_all<std::int32_t>({0, 1}) +
        "\nCONNECTIVITY vtktypeint32\n" + be_all<std::int32_t>({2}) + "\nLINES 2 3\n" +
        "OFFSETS vtktypeint32\n" + be_all<std::int32_t>({0, 3}) + "\nCONNECTIVITY vtktypeint32\n" +
        be_all<std::int32_t>({0, 1, 2}) +
        "\nCELL_DATA 2\nSCALARS termination_begin unsigned_char 1\nLOOKUP_TABLE default\n" +
        be_all<std::uint8_t>({0, 5}) + "\n";
    const auto lines = read_streamlines_vtk(write("v51.vtk", text));
    ASSERT_EQ(lines.size(), 1u);
    ASSERT_EQ(lines[0].points.size(), 3u);
    EXPECT_EQ(lines[0].points[2].position, Vec3(0.3, 0, 0));
    EXPECT_NEAR(lines[0].points[1].l, 0.5, 1e-15);
    EXPECT_EQ(lines[0].begin_reason, Termination::MaxLength);  // cell 1: after the vertex
}

TEST_F(VtkPolydataReader, Version42PointsAndLinesOnly) {
    const std::string ascii =
        header("ASCII") + "POINTS 3 float\n0 0 0  3 4 0\n3 4 12\nLINES 1 4\n3 0 1 2\n";
    const std::string binary = header("BINARY") + "POINTS 3 float\n" +
                               be_all<float>({0, 0, 0, 3, 4, 0, 3, 4, 12}) + "\nLINES 1 4\n" +
                               be_all<std::int32_t>({3, 0, 1, 2}) + "\n";
    for (const std::string& text : {ascii, binary}) {
        const auto lines = read_streamlines_vtk(write("v42.vtk", text));
        ASSERT_EQ(lines.size(), 1u);
        const auto& p = lines[0].points;
        ASSERT_EQ(p.size(), 3u);
        EXPECT_DOUBLE_EQ(p[1].arc_length, 5);
        EXPECT_DOUBLE_EQ(p[2].arc_length, 17);
        EXPECT_EQ(p[0].l, 0);
        EXPECT_DOUBLE_EQ(p[1].l, 5.0 / 17);
        EXPECT_EQ(p[2].l, 1);
        EXPECT_EQ(lines[0].seed, Vec3(0, 0, 0));
    }
}

// VTK accepts LINES before POINTS; the indices are checked once POINTS has been read.
TEST_F(VtkPolydataReader, LinesBeforePoints) {
    const std::string good = header("ASCII") + "LINES 1 3\n2 1 0\nPOINTS 2 float\n0 0 0 1 0 0\n";
    const auto lines = read_streamlines_vtk(write("order.vtk", good));
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0].points[0].position, Vec3(1, 0, 0));
    expect_error(write("order_bad.vtk", replaced(good, "2 1 0", "2 1 2")), ErrorKind::Format,
                 "cell 0 of LINES references point 2, but POINTS has 2 (0 to 1)", ":line 5");
    expect_error(write("no_points.vtk", header("ASCII") + "LINES 1 2\n1 0\n"), ErrorKind::Format,
                 "LINES without POINTS", ":line 5");
}

// --- Malformed input: an Error naming the file and the line or byte ---

TEST_F(VtkPolydataReader, WrongDatasetType) {
    expect_error(kDataDir + "legacy_ascii_v42.vtk", ErrorKind::Unsupported,
                 "dataset type is STRUCTURED_POINTS; streamlines are read only from POLYDATA",
                 ":line 4");
    expect_error(write("not_vtk.vtk", "hello\n"), ErrorKind::Format, "not a VTK legacy file",
                 ":line 1");
    expect_error(write("empty.vtk", ""), ErrorKind::Format, "empty file", ":line 1");
}

TEST_F(VtkPolydataReader, TruncatedBinary) {
    const std::string path = (dir_ / "lines.vtk").string();
    write_streamlines_vtk(path, sample_lines());
    const std::string bytes = slurp(path);
    // In the points, in the connectivity, and in the last array.
    for (std::size_t cut :
         {bytes.find("LINES") - 30, bytes.find("CELL_DATA") - 9, bytes.size() - 5}) {
        SCOPED_TRACE(cut);
        expect_error(write("cut.vtk", bytes.substr(0, cut)), ErrorKind::Format, "file ends early",
                     ":byte " + std::to_string(cut));
    }
}

TEST_F(VtkPolydataReader, TruncatedAscii) {
    const std::string bytes = slurp(kDataDir + "polydata_v42_ascii.vtk");
    const std::size_t cut = bytes.find("1 3 \n");
    const std::string cut_file = bytes.substr(0, cut);
    expect_error(write("cut.vtk", cut_file), ErrorKind::Format,
                 "file ends early: 'LINES' has 9 of its 11 values",
                 ":line " + std::to_string(line_of(bytes, cut)));
    // Cut in the middle of the termination codes.
    const std::string short_codes = replaced(bytes, "0 4 5 7 0", "0 4 5");
    expect_error(write("short.vtk", short_codes.substr(0, short_codes.find("POINT_DATA"))),
                 ErrorKind::Format, "file ends early: 'termination_end'", ":line ");
}

TEST_F(VtkPolydataReader, PointIndexOutOfRange) {
    const std::string ascii =
        header("ASCII") + "POINTS 3 float\n0 0 0 1 0 0 2 0 0\n" + "LINES 2 6\n2 0 1\n2 1 3\n";
    expect_error(write("oor.vtk", ascii), ErrorKind::Format,
                 "cell 1 of LINES references point 3, but POINTS has 3 (0 to 2)", ":line 9");
    expect_error(write("neg.vtk", replaced(ascii, "2 1 3", "2 1 -1")), ErrorKind::Format,
                 "references point -1", ":line 9");
    const std::string prefix = header("BINARY") + "POINTS 3 float\n" +
                               be_all<float>({0, 0, 0, 1, 0, 0, 2, 0, 0}) + "\nLINES 1 3\n";
    expect_error(write("oor_bin.vtk", prefix + be_all<std::int32_t>({2, 0, 9}) + "\n"),
                 ErrorKind::Format, "references point 9",
                 ":byte " + std::to_string(prefix.size() + 8));
    const std::string v51 = header("ASCII", "5.1") + "POINTS 2 double\n0 0 0 1 1 1\n" +
                            "LINES 2 2\nOFFSETS vtktypeint64\n0 2\n" +
                            "CONNECTIVITY vtktypeint64\n0\n2\n";
    expect_error(write("oor51.vtk", v51), ErrorKind::Format,
                 "cell 0 of LINES references point 2, but POINTS has 2", ":line 12");
}

TEST_F(VtkPolydataReader, NegativeCounts) {
    const std::string points = "POINTS 2 float\n0 0 0 1 0 0\n";
    expect_error(write("a.vtk", header("ASCII") + "POINTS -2 float\n"), ErrorKind::Format,
                 "point count -2 is out of range", ":line 5");
    expect_error(write("b.vtk", header("ASCII") + points + "LINES -1 3\n2 0 1\n"),
                 ErrorKind::Format, "cell count -1 is out of range", ":line 7");
    expect_error(write("c.vtk", header("ASCII") + points + "LINES 1 -3\n2 0 1\n"),
                 ErrorKind::Format, "connectivity size -3 is out of range", ":line 7");
    expect_error(write("d.vtk", header("ASCII") + points + "LINES 2 4\n-2 0\n1 1\n"),
                 ErrorKind::Format, "cell 0 of LINES has a negative point count -2", ":line 8");
    const std::string prefix =
        header("BINARY") + "POINTS 2 float\n" + be_all<float>({0, 0, 0, 1, 0, 0}) + "\nLINES 1 3\n";
    expect_error(write("e.vtk", prefix + be_all<std::int32_t>({-5, 0, 1}) + "\n"),
                 ErrorKind::Format, "negative point count -5",
                 ":byte " + std::to_string(prefix.size()));
    expect_error(
        write("f.vtk", header("ASCII", "5.1") + points + "LINES 2 2\nOFFSETS vtktypeint64\n0 -2\n"),
        ErrorKind::Format, "the OFFSETS of LINES decrease: -2 after 0", ":line 9");
}

TEST_F(VtkPolydataReader, HugeCountsAreRefusedBeforeAllocating) {
    const std::string points = header("ASCII") + "POINTS 100000000 float\n0 0 0\n";
    expect_error(write("a.vtk", points), ErrorKind::LimitExceeded, "memory limit", ":line 5",
                 1 << 20);
    // With the default limit of 8 GiB: 2.4 GB of points fit it, the 3 bytes of data do not.
    expect_error(write("a.vtk", points), ErrorKind::Format, "file ends early", ":line 5");
    expect_error(write("b.vtk", header("ASCII") + "POINTS 9223372036854775807 double\n"),
                 ErrorKind::LimitExceeded, "", ":line 5");
    const std::string lines = header("ASCII") + "POINTS 1 float\n0 0 0\nLINES 1 50000000\n1 0\n";
    expect_error(write("c.vtk", lines), ErrorKind::LimitExceeded, "memory limit", ":line 7",
                 1 << 20);
    const std::string v51 = header("BINARY", "5.1") + "POINTS 1 float\n" +
                            be_all<float>({0, 0, 0}) + "\nLINES 4000000000 4000000000\n";
    expect_error(write("d.vtk", v51), ErrorKind::LimitExceeded, "memory limit", ":byte ");
    const std::string arrays = header("ASCII") +
                               "POINTS 1 float\n0 0 0\nPOINT_DATA 1\n"
                               "FIELD f 1\nvelocity 3 1 float\n1 2 3\n";
    expect_error(write("e.vtk", arrays), ErrorKind::LimitExceeded, "memory limit", ":line 9",
                 sizeof(Vec3) + 1);
}

TEST_F(VtkPolydataReader, CountsThatDoNotMatch) {
    const std::string base = header("ASCII") + "POINTS 2 float\n0 0 0 1 0 0\nLINES 1 3\n2 0 1\n";
    expect_error(write("a.vtk", base + "POINT_DATA 3\n"), ErrorKind::Format,
                 "POINT_DATA 3 does not match POINTS 2", ":line 9");
    expect_error(write("b.vtk", base + "CELL_DATA 2\n"), ErrorKind::Format,
                 "CELL_DATA 2 does not match the 1 cells", ":line 9");
    expect_error(write("c.vtk", replaced(base, "LINES 1 3\n2 0 1", "LINES 2 3\n2 0 1")),
                 ErrorKind::Format, "LINES declares 2 cells, its 3 values hold 1", ":line 7");
    expect_error(write("d.vtk", replaced(base, "LINES 1 3\n2 0 1", "LINES 1 4\n2 0 1 1")),
                 ErrorKind::Format, "declares 1 cells, but its data holds more", ":line 8");
    expect_error(write("e.vtk", replaced(base, "LINES 1 3\n2 0 1", "LINES 1 3\n3 0 1")),
                 ErrorKind::Format, "declares 3 points, but only 2 of the 3 values", ":line 8");
    expect_error(write("f.vtk", base + "POINT_DATA 2\nVECTORS up float\n0 0 1 0 0 1\n" +
                                    "FIELD f 1\nvelocity 2 2 float\n1 2 3 4\n"),
                 ErrorKind::Format, "array 'velocity' has 2 components; expected 3", ":line 13");
    expect_error(write("g.vtk", base + "POINT_DATA 2\nFIELD f 1\narc_length 1 3 float\n1 2 3\n"),
                 ErrorKind::Format, "array 'arc_length' has 3 tuples, POINT_DATA has 2",
                 ":line 11");
    expect_error(write("h.vtk", header("ASCII", "5.1") +
                                    "POINTS 2 float\n0 0 0 1 0 0\nLINES 2 2\n"
                                    "OFFSETS vtktypeint64\n0 1\nCONNECTIVITY vtktypeint64\n0 1\n"),
                 ErrorKind::Format, "the last offset of LINES is 1, but it declares 2", ":line 8");
}

TEST_F(VtkPolydataReader, BadValues) {
    const std::string base = header("ASCII") + "POINTS 2 float\n0 0 0 1 0 0\nLINES 1 3\n2 0 1\n";
    expect_error(write("a.vtk", replaced(base, "0 0 0 1", "0 x 0 1")), ErrorKind::Format,
                 "expected a number in 'POINTS', got 'x'", ":line 6");
    expect_error(write("b.vtk", replaced(base, "0 0 0 1", "0 nan 0 1")), ErrorKind::Format,
                 "non-finite value nan in 'POINTS'", ":line 6");
    expect_error(write("c.vtk", replaced(base, "2 0 1", "2 0 1.5")), ErrorKind::Format,
                 "expected an integer in 'LINES', got 1.5", ":line 8");
    for (const char* code : {"10", "-1", "2.5"}) {
        SCOPED_TRACE(code);
        expect_error(write("d.vtk", base + "CELL_DATA 1\nFIELD f 1\ntermination_begin 1 1 float\n" +
                                        code + "\n"),
                     ErrorKind::Format,
                     "array 'termination_begin': termination code " + std::string(code) +
                         " is not an integer from 0 to 9",
                     ":line 12");
    }
    expect_error(write("e.vtk", base + "POINT_DATA 2\nFIELD f 1\nup 3 2 string\na\nb\nc\n"),
                 ErrorKind::Unsupported, "array 'up' has type string", ":line 11");
}

// Finite values whose arc length or l is not: points 1e160 apart (the chord squares past the
// largest double; found by tests/fuzz/fuzz_vtk_polydata, corpus/vtk_polydata/regress_*), and
// an arc_length array whose last value is tiny. A line of finite, in-range points passes.
TEST_F(VtkPolydataReader, ArcLengthsAndLThatOverflowAreErrors) {
    const std::string far =
        header("ASCII") + "POINTS 3 double\n0 0 0 0 1 0 0 1e160 0\nLINES 1 4\n3 0 1 2\n";
    expect_error(write("far.vtk", far), ErrorKind::Format,
                 "cell 0 of LINES, point 2: the chord length from its first point is not finite",
                 ":line 7");
    const std::string arc = header("ASCII") + "POINTS 2 double\n0 0 0 1 0 0\nLINES 1 3\n2 0 1\n" +
                            "POINT_DATA 2\nFIELD f 1\narc_length 1 2 double\n1e300 1e-300\n";
    expect_error(write("arc.vtk", arc), ErrorKind::Format,
                 "cell 0 of LINES, point 0: l = arc_length / the cell's last arc_length (1e+300 / "
                 "1e-300) is not finite",
                 ":line 7");
    const auto lines = read_streamlines_vtk(write("near.vtk", replaced(far, "1e160", "1e150")));
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_DOUBLE_EQ(lines[0].points[2].arc_length, 1e150);
    EXPECT_EQ(lines[0].points[2].l, 1);
}

// --- Truncated and corrupted files: lines or a tracevol::Error, nothing else ---

TEST_F(VtkPolydataReader, TruncatedAndFlippedFilesNeverEscapeAsOtherErrors) {
    std::vector<std::string> files;
    for (const char* name :
         {"polydata_v51_ascii.vtk", "polydata_v51_binary.vtk", "polydata_v42_ascii.vtk",
          "polydata_v42_binary.vtk", "polydata_lines_only.vtk"}) {
        files.push_back(slurp(kDataDir + name));
        ASSERT_FALSE(files.back().empty()) << name;
    }
    for (bool binary : {true, false}) {
        const std::string path = (dir_ / "tracevol.vtk").string();
        PolydataWriteOptions o;
        o.binary = binary;
        write_streamlines_vtk(path, sample_lines(), o);
        files.push_back(slurp(path));
    }
    const std::string path = write("mutant.vtk", "");
    int loaded = 0, refused = 0;
    const auto attempt = [&](const std::string& bytes, const std::string& what) {
        // Overwrite in place and set the length: truncating to zero and rewriting makes ext4
        // flush on every close (auto_da_alloc).
        {
            std::fstream out(path, std::ios::binary | std::ios::in | std::ios::out);
            out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        }
        fs::resize_file(path, bytes.size());
        try {
            read_streamlines_vtk(path, 1 << 24);
            ++loaded;
        } catch (const Error&) {
            ++refused;
        } catch (const std::exception& e) {
            ADD_FAILURE() << what << ": escaped as " << e.what();
        } catch (...) {
            ADD_FAILURE() << what << ": escaped as a non-std exception";
        }
    };
    for (std::size_t f = 0; f < files.size(); ++f) {
        const std::string& bytes = files[f];
        const std::string name = "file " + std::to_string(f);
        for (std::size_t n = 0; n < bytes.size(); n += 7) {
            attempt(bytes.substr(0, n), name + " cut at " + std::to_string(n));
        }
        for (std::size_t at = 0; at < bytes.size(); at += 11) {
            for (unsigned char mask : {0x01, 0x20, 0xff}) {
                std::string flipped = bytes;
                flipped[at] = static_cast<char>(flipped[at] ^ mask);
                attempt(flipped,
                        name + " byte " + std::to_string(at) + " ^ " + std::to_string(mask));
            }
        }
    }
    // Both outcomes happen: cuts in trailing arrays and flips in values still load.
    EXPECT_GT(loaded, 0);
    EXPECT_GT(refused, 0);
}

}  // namespace
}  // namespace tracevol
