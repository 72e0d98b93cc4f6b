#include "core/io/vtk_polydata_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/io/file_bytes.h"
#include "core/util/error.h"
#include "core/testing/scratch_dir.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir() {
    const fs::path d = fs::temp_directory_path() /
                       ("tracevol_vtk_writer_" + std::to_string(::getpid()) + "_" +
                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(d);
    test_support::remove_if_the_test_passes(d);
    return d;
}

// Two lines of 3 and 2 points, and one seed that gave no points (it is not written as a cell).
std::vector<Streamline> sample_lines() {
    std::vector<Streamline> lines(3);
    for (int i = 0; i < 3; ++i) {
        StreamlinePoint p;
        p.position = {0.5 + i, 1, 2};
        p.velocity = {2, 0, 0};
        p.up = {0, 0, 1};
        p.arc_length = i;
        p.l = i / 2.0;
        lines[0].points.push_back(p);
    }
    lines[0].begin_reason = Termination::CriticalPoint;
    lines[0].end_reason = Termination::OutOfDomain;
    lines[2].points = {lines[0].points[0], lines[0].points[1]};
    lines[2].points[1].position = {-1, -2, -3.25};
    lines[2].begin_reason = Termination::Loop;
    lines[2].end_reason = Termination::MaxLength;
    lines[1].begin_reason = lines[1].end_reason = Termination::OutOfDomain;
    return lines;
}

std::vector<std::string> tokens_of(const fs::path& p) {
    std::ifstream in(p);
    std::vector<std::string> t;
    std::string line;
    std::getline(in, line);  // "# vtk DataFile Version 4.2"
    std::getline(in, line);  // title
    for (std::string w; in >> w;) t.push_back(w);
    return t;
}

TEST(VtkPolydataWriter, AsciiLayoutCountsAndArrays) {
    const fs::path out = temp_dir() / "lines.vtk";
    PolydataWriteOptions o;
    o.binary = false;
    write_streamlines_vtk(out.string(), sample_lines(), o);
    std::ifstream in(out);
    std::string first;
    std::getline(in, first);
    EXPECT_EQ(first, "# vtk DataFile Version 4.2");
    const auto t = tokens_of(out);
    // ASCII DATASET POLYDATA POINTS 5 float x0 y0 z0 ...
    ASSERT_GE(t.size(), 6u);
    EXPECT_EQ(t[0], "ASCII");
    EXPECT_EQ(t[2], "POLYDATA");
    EXPECT_EQ(t[4], "5");
    EXPECT_EQ(t[6], "0.5");
    EXPECT_EQ(t[6 + 14], "-3.25");  // last point's z
    std::size_t i = 6 + 15;
    ASSERT_EQ(t[i], "LINES");
    EXPECT_EQ(t[i + 1], "2");
    EXPECT_EQ(t[i + 2], "7");
    const std::vector<std::string> conn = {"3", "0", "1", "2", "2", "3", "4"};
    for (std::size_t k = 0; k < conn.size(); ++k) EXPECT_EQ(t[i + 3 + k], conn[k]);
    i += 3 + conn.size();
    ASSERT_EQ(t[i], "CELL_DATA");
    EXPECT_EQ(t[i + 1], "2");
    // seed_id keeps the seed's index: the empty line 1 is skipped, line 2 keeps id 2.
    EXPECT_EQ(t[i + 2] + t[i + 3], "SCALARSseed_id");
    EXPECT_EQ(t[i + 8], "0");
    EXPECT_EQ(t[i + 9], "2");
    // The other cell arrays are FIELD data: name, components, tuples, type, values.
    EXPECT_EQ(t[i + 10] + " " + t[i + 11] + " " + t[i + 12], "FIELD FieldData 2");
    EXPECT_EQ(t[i + 13] + t[i + 14] + t[i + 15] + t[i + 16], "termination_begin12int");
    EXPECT_EQ(t[i + 17], "2");  // critical_point
    EXPECT_EQ(t[i + 18], "3");  // loop
    EXPECT_EQ(t[i + 19], "termination_end");
    EXPECT_EQ(t[i + 23], "1");  // out_of_domain
    EXPECT_EQ(t[i + 24], "5");  // max_length
    i += 25;
    ASSERT_EQ(t[i], "POINT_DATA");
    EXPECT_EQ(t[i + 1], "5");
    EXPECT_EQ(t[i + 2] + t[i + 3], "VECTORSvelocity");
    std::vector<std::string> names;
    for (std::size_t k = i; k + 3 < t.size(); ++k)
        if (t[k + 2] == "5" && (t[k + 3] == "float") && (t[k + 1] == "1" || t[k + 1] == "3"))
            names.push_back(t[k]);
    EXPECT_EQ(names, (std::vector<std::string>{"tangent", "up", "arc_length", "l"}));
    // The tangent is the unit velocity.
    const auto tangent = std::find(t.begin(), t.end(), "tangent") - t.begin();
    EXPECT_EQ(t[tangent + 4], "1");
    EXPECT_EQ(t[tangent + 5], "0");
}

TEST(VtkPolydataWriter, BinaryIsBigEndianWithTheSameLayout) {
    const fs::path out = temp_dir() / "lines.vtk";
    write_streamlines_vtk(out.string(), sample_lines());
    const auto bytes = read_file_bytes(out.string(), 1 << 20);
    const std::string text(bytes.begin(), bytes.end());
    const std::string points = "POINTS 5 float\n";
    const auto at = text.find(points);
    ASSERT_NE(at, std::string::npos);
    EXPECT_NE(text.find("BINARY\n"), std::string::npos);
    const std::uint8_t* data = bytes.data() + at + points.size();
    EXPECT_EQ(load_scalar<float>(data, /*big_endian=*/true), 0.5f);
    EXPECT_EQ(load_scalar<float>(data + 4 * 14, true), -3.25f);
    // 5 points x 3 floats, then a newline, then the LINES header.
    EXPECT_EQ(text.compare(at + points.size() + 60, 15, "\nLINES 2 7\n\0\0\0\3", 15), 0);
    // Every array is there, binary sized: 5 x 12 bytes per vector array, 5 x 4 per scalar.
    const auto pd = text.find("POINT_DATA 5\nVECTORS velocity float\n");
    ASSERT_NE(pd, std::string::npos);
    EXPECT_NE(text.find("FIELD FieldData 4\ntangent 3 5 float\n"), std::string::npos);
    EXPECT_NE(text.find("\nl 1 5 float\n"), std::string::npos);
}

TEST(VtkPolydataWriter, UpArrayCanBeLeftOut) {
    const fs::path out = temp_dir() / "lines.vtk";
    PolydataWriteOptions o;
    o.binary = false;
    o.up = false;
    write_streamlines_vtk(out.string(), sample_lines(), o);
    const auto t = tokens_of(out);
    EXPECT_EQ(std::find(t.begin(), t.end(), "up"), t.end());
    EXPECT_NE(std::find(t.begin(), t.end(), "arc_length"), t.end());
}

TEST(VtkPolydataWriter, FailureLeavesTheOldFileAndNoTemporary) {
    const fs::path dir = temp_dir();
    const fs::path out = dir / "lines.vtk";
    { std::ofstream(out) << "previous"; }
    // A directory where the output should go: the rename fails, nothing is half-written.
    const fs::path blocked = dir / "is_a_dir.vtk";
    fs::create_directories(blocked / "child");
    EXPECT_THROW(write_streamlines_vtk(blocked.string(), sample_lines()), Error);
    std::ifstream in(out);
    std::string s;
    in >> s;
    EXPECT_EQ(s, "previous");
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
    EXPECT_EQ(files, 1u);  // only lines.vtk: no temporary left behind
}

}  // namespace
}  // namespace tracevol
