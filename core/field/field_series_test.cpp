// Series of fields: discovery (glob in numeric order, .pvd, list, builtin at several t), the
// one-grid rule, the two-step window and linearity in time, and the server's confinement.
#include "core/field/field_series.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "core/field/builtin/analytic_field.h"
#include "core/io/vti_writer.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;
using test_support::ScratchDirTest;

// A uniform field (value, 0, 0) on dims points at unit spacing.
void write_uniform_vti(const std::string& path, float value, Dims dims = {4, 4, 4},
                       Vec3 origin = {0, 0, 0}) {
    std::vector<float> v(3 * dims.count(), 0.0f);
    for (std::size_t i = 0; i < dims.count(); ++i) v[3 * i] = value;
    VtiImage img;
    img.dims = dims;
    img.origin = origin;
    img.arrays.push_back(VtiArray::of("velocity", v, 3));
    img.active_vectors = "velocity";
    write_vti(path, img);
}

std::string message_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

TEST(SeriesNames, NaturalOrderComparesNumbersAsNumbers) {
    EXPECT_TRUE(natural_less("flow_2.vti", "flow_10.vti"));
    EXPECT_FALSE(natural_less("flow_10.vti", "flow_2.vti"));
    EXPECT_TRUE(natural_less("a9b", "a10a"));
    EXPECT_TRUE(natural_less("run1_t2", "run1_t10"));
    EXPECT_TRUE(natural_less("flow_7", "flow_007"));  // equal numbers: fewer zeros first
    EXPECT_FALSE(natural_less("flow_1", "flow_1"));
    EXPECT_TRUE(natural_less("flow", "flow_1"));
}

class SeriesFiles : public ScratchDirTest {};

TEST_F(SeriesFiles, GlobOfTenStepsIsReadInNumericOrder) {
    // flow_2 ... flow_11: lexically flow_10 and flow_11 would come before flow_2.
    for (int n = 2; n <= 11; ++n)
        write_uniform_vti((dir_ / ("flow_" + std::to_string(n) + ".vti")).string(), float(n));
    write_uniform_vti((dir_ / "other_1.vti").string(), 99);
    const std::string pattern = (dir_ / "flow_*.vti").string();
    SeriesSource src{SeriesKind::Glob, pattern, {}, {}};
    const std::vector<SeriesStep> steps = find_series_steps(src);
    ASSERT_EQ(steps.size(), 10u);
    for (int i = 0; i < 10; ++i) {
        EXPECT_EQ(fs::path(steps[i].source).filename(), "flow_" + std::to_string(i + 2) + ".vti");
        EXPECT_EQ(steps[i].time, double(i));  // no times in the files: 0, 1, 2, ...
    }
    FieldSeries series(steps, {});
    for (int i = 0; i < 10; ++i) EXPECT_EQ(series.info(i).stats.max_speed, i + 2.0) << i;
    EXPECT_EQ(series.max_speed(), 11.0);
    EXPECT_EQ(series.field_at(4).at(1, 1, 1).x, 6.0f);

    src.times = {0, 1, 2, 3, 4, 5, 6, 7, 8, 20};
    EXPECT_EQ(find_series_steps(src).back().time, 20.0);
}

TEST_F(SeriesFiles, GlobErrors) {
    EXPECT_NE(message_of([&] {
                  expand_series_glob((dir_ / "nothing_*.vti").string());
              }).find("matches no file"),
              std::string::npos);
    EXPECT_NE(message_of([&] {
                  expand_series_glob((dir_ / "*" / "a.vti").string());
              }).find("only in the file name"),
              std::string::npos);
}

TEST_F(SeriesFiles, PvdTimestepsAreTheTimesSortedAsParaViewSortsThem) {
    write_uniform_vti((dir_ / "a.vti").string(), 1);
    write_uniform_vti((dir_ / "b.vti").string(), 2);
    fs::create_directories(dir_ / "sub");
    write_uniform_vti((dir_ / "sub" / "c.vti").string(), 3);
    const std::string pvd = write("run.pvd", R"(<?xml version="1.0"?>
<VTKFile type="Collection" version="0.1">
  <Collection>
    <DataSet timestep="2.5" group="" part="0" file="b.vti"/>
    <DataSet timestep="0" group="" part="0" file="a.vti"/>
    <DataSet timestep="7" group="" part="0" file="sub/c.vti"/>
  </Collection>
</VTKFile>
)");
    const std::vector<SeriesStep> steps = find_series_steps({SeriesKind::Pvd, pvd, {}, {}});
    ASSERT_EQ(steps.size(), 3u);
    EXPECT_EQ(steps[0].time, 0);
    EXPECT_EQ(steps[1].time, 2.5);
    EXPECT_EQ(steps[2].time, 7);
    EXPECT_EQ(fs::path(steps[0].source).filename(), "a.vti");
    EXPECT_EQ(fs::path(steps[2].source).filename(), "c.vti");
    FieldSeries series(steps, {});
    // Linear in time: at 1.25, halfway between a (1) and b (2).
    EXPECT_FLOAT_EQ(series.field_at(1.25).at(2, 2, 2).x, 1.5f);
    // The .pvd gives the times; times alongside it is a mistake.
    EXPECT_NE(message_of([&] {
                  find_series_steps({SeriesKind::Pvd, pvd, {}, {0, 1, 2}});
              }).find("a .pvd gives its steps' times"),
              std::string::npos);
}

TEST_F(SeriesFiles, PvdErrorsNameTheByte) {
    write_uniform_vti((dir_ / "a.vti").string(), 1);
    const std::string same = write("same.pvd", R"(<VTKFile type="Collection"><Collection>
<DataSet timestep="1" file="a.vti"/><DataSet timestep="1" file="a.vti"/></Collection></VTKFile>)");
    const std::string m1 = message_of([&] { read_pvd(same); });
    EXPECT_NE(m1.find("same.pvd:byte"), std::string::npos) << m1;
    EXPECT_NE(m1.find("both at timestep 1"), std::string::npos) << m1;
    const std::string missing = write("missing.pvd", R"(<VTKFile type="Collection"><Collection>
<DataSet timestep="0" file="a.vti"/><DataSet timestep="1" file="gone.vti"/></Collection></VTKFile>)");
    const std::string m2 = message_of([&] { read_pvd(missing); });
    EXPECT_NE(m2.find("dataset 'gone.vti' does not exist beside missing.pvd"), std::string::npos)
        << m2;
    const std::string up = write("up.pvd", R"(<VTKFile type="Collection"><Collection>
<DataSet timestep="0" file="../a.vti"/></Collection></VTKFile>)");
    const std::string m3 = message_of([&] { read_pvd(up); });
    EXPECT_NE(m3.find("dataset '../a.vti' leaves the folder"), std::string::npos) << m3;
    const std::string abs = write("abs.pvd",
                                  "<VTKFile type=\"Collection\"><Collection>"
                                  "<DataSet timestep=\"0\" file=\"/etc/passwd\"/>"
                                  "</Collection></VTKFile>");
    EXPECT_NE(message_of([&] { read_pvd(abs); }).find("is an absolute path"), std::string::npos);
    const std::string notime = write("notime.pvd", R"(<VTKFile type="Collection"><Collection>
<DataSet file="a.vti"/></Collection></VTKFile>)");
    EXPECT_NE(message_of([&] { read_pvd(notime); }).find("no timestep attribute"),
              std::string::npos);
    const std::string other = write("other.pvd", R"(<VTKFile type="ImageData"></VTKFile>)");
    EXPECT_NE(message_of([&] { read_pvd(other); }).find("a .pvd holds a Collection"),
              std::string::npos);
}

TEST_F(SeriesFiles, AStepOnAnotherGridIsRefusedNamingIt) {
    write_uniform_vti((dir_ / "s_0.vti").string(), 1);
    write_uniform_vti((dir_ / "s_1.vti").string(), 1);
    write_uniform_vti((dir_ / "s_2.vti").string(), 1, {4, 4, 5});
    const auto steps = find_series_steps({SeriesKind::Glob, (dir_ / "s_*.vti").string(), {}, {}});
    try {
        FieldSeries series(steps, {});
        FAIL() << "a step on another grid was read";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Format);
        EXPECT_EQ(fs::path(e.context()).filename(), "s_2.vti");
        EXPECT_NE(std::string(e.what()).find("step 2 (time 2) has 4 x 4 x 5 points where the "
                                             "first step"),
                  std::string::npos)
            << e.what();
    }
    write_uniform_vti((dir_ / "s_2.vti").string(), 1, {4, 4, 4}, {0.5, 0, 0});
    const std::string m = message_of([&] { FieldSeries series(steps, {}); });
    EXPECT_NE(m.find("has origin (0.5, 0, 0) where the first step"), std::string::npos) << m;
}

TEST_F(SeriesFiles, ListTimesMustMatchAndIncrease) {
    write_uniform_vti((dir_ / "a.vti").string(), 1);
    write_uniform_vti((dir_ / "b.vti").string(), 2);
    const std::string a = (dir_ / "a.vti").string(), b = (dir_ / "b.vti").string();
    EXPECT_EQ(find_series_steps({SeriesKind::List, "", {a, b}, {3, 4}})[1].time, 4);
    EXPECT_NE(message_of([&] {
                  find_series_steps({SeriesKind::List, "", {a, b}, {4, 3}});
              }).find("times[1] = 3 is not after times[0] = 4"),
              std::string::npos);
    EXPECT_NE(message_of([&] {
                  find_series_steps({SeriesKind::List, "", {a, b}, {1, 1}});
              }).find("is not after"),
              std::string::npos);
    EXPECT_NE(message_of([&] {
                  find_series_steps({SeriesKind::List, "", {a, b}, {1}});
              }).find("1 times for 2 steps"),
              std::string::npos);
    const std::string m = message_of([&] {
        find_series_steps({SeriesKind::List, "", {a, (dir_ / "c.vti").string()}, {}});
    });
    EXPECT_NE(m.find("series step 1"), std::string::npos) << m;
    EXPECT_NE(m.find("no such file"), std::string::npos) << m;
}

TEST_F(SeriesFiles, ConfinedToAFolderNamesOnlyFilesInIt) {
    fs::create_directories(dir_ / "job");
    write_uniform_vti((dir_ / "job" / "flow_1.vti").string(), 1);
    write_uniform_vti((dir_ / "job" / "flow_2.vti").string(), 2);
    write_uniform_vti((dir_ / "secret.vti").string(), 3);
    const std::string job = (dir_ / "job").string();
    EXPECT_EQ(find_series_steps({SeriesKind::Glob, "flow_*.vti", {}, {}}, job).size(), 2u);
    EXPECT_NE(message_of([&] {
                  find_series_steps({SeriesKind::Glob, "../*.vti", {}, {}}, job);
              }).find("without folders"),
              std::string::npos);
    EXPECT_NE(
        message_of([&] {
            find_series_steps({SeriesKind::List, "", {"flow_1.vti", "../secret.vti"}, {}}, job);
        }).find("leaves the folder"),
        std::string::npos);
    EXPECT_NE(
        message_of([&] {
            find_series_steps({SeriesKind::List, "", {(dir_ / "secret.vti").string()}, {}}, job);
        }).find("is an absolute path"),
        std::string::npos);
    // A link inside the folder that leads out of it, found by the glob or named.
    fs::create_symlink(dir_ / "secret.vti", dir_ / "job" / "flow_3.vti");
    EXPECT_NE(message_of([&] {
                  find_series_steps({SeriesKind::Glob, "flow_*.vti", {}, {}}, job);
              }).find("leads outside the folder through a link"),
              std::string::npos);
    // A .pvd in the folder whose dataset lies outside it.
    std::ofstream(dir_ / "job" / "run.pvd")
        << R"(<VTKFile type="Collection"><Collection><DataSet timestep="0" file="../secret.vti"/>
</Collection></VTKFile>)";
    EXPECT_NE(message_of([&] {
                  find_series_steps({SeriesKind::Pvd, "run.pvd", {}, {}}, job);
              }).find("leaves the folder"),
              std::string::npos);
    EXPECT_NE(message_of([&] {
                  find_series_steps({SeriesKind::Pvd, "../run.pvd", {}, {}}, job);
              }).find("leaves the folder"),
              std::string::npos);
}

// A uniform field as write_uniform_vti writes it, carrying its time as ParaView does: a
// FieldData array TimeValue in the ImageData element.
void write_timed_vti(const std::string& path, float value, double time) {
    write_uniform_vti(path, value);
    std::ifstream in(path, std::ios::binary);
    std::string s((std::istreambuf_iterator<char>(in)), {});
    in.close();
    const std::size_t end = s.find('>', s.find("<ImageData")) + 1;
    char field[160];
    std::snprintf(field, sizeof field,
                  "\n<FieldData><DataArray type=\"Float64\" Name=\"TimeValue\" "
                  "NumberOfTuples=\"1\" format=\"ascii\">%.17g</DataArray></FieldData>",
                  time);
    s.insert(end, field);
    std::ofstream(path, std::ios::binary) << s;
}

TEST_F(SeriesFiles, EachFilesTimeValueGivesItsTimeWhereEveryStepHasOne) {
    // Named against their times: the steps follow the times, as ParaView orders them.
    const std::string a = (dir_ / "flow_1.vti").string(), b = (dir_ / "flow_2.vti").string(),
                      c = (dir_ / "flow_3.vti").string();
    write_timed_vti(a, 1, 0.5);
    write_timed_vti(b, 2, 0.25);
    write_timed_vti(c, 3, 1.75);
    const std::string glob = (dir_ / "flow_*.vti").string();
    SeriesTimes from = SeriesTimes::Given;
    std::vector<SeriesStep> steps = find_series_steps({SeriesKind::Glob, glob, {}, {}}, "", &from);
    EXPECT_EQ(from, SeriesTimes::TimeValue);
    EXPECT_EQ(steps, (std::vector<SeriesStep>{{b, 0.25}, {a, 0.5}, {c, 1.75}}));
    steps = find_series_steps({SeriesKind::List, "", {a, c}, {}}, "", &from);
    EXPECT_EQ(from, SeriesTimes::TimeValue);
    EXPECT_EQ(steps, (std::vector<SeriesStep>{{a, 0.5}, {c, 1.75}}));
    // The series' own times win, in the files' order.
    steps = find_series_steps({SeriesKind::Glob, glob, {}, {0, 1, 2}}, "", &from);
    EXPECT_EQ(from, SeriesTimes::Given);
    EXPECT_EQ(steps, (std::vector<SeriesStep>{{a, 0}, {b, 1}, {c, 2}}));
    // The steps read as a series, FieldData and all.
    FieldSeries series(find_series_steps({SeriesKind::Glob, glob, {}, {}}), {}, 1);
    EXPECT_EQ(series.step(0).at(1, 1, 1).x, 2.0f);
    EXPECT_EQ(series.time_range().end, 1.75);
    // In the server's confinement, the same.
    fs::create_directories(dir_ / "job");
    write_timed_vti((dir_ / "job" / "s_1.vti").string(), 1, 4);
    write_timed_vti((dir_ / "job" / "s_2.vti").string(), 1, 3);
    steps = find_series_steps({SeriesKind::Glob, "s_*.vti", {}, {}}, (dir_ / "job").string());
    ASSERT_EQ(steps.size(), 2u);
    EXPECT_EQ(fs::path(steps[0].source).filename(), "s_2.vti");
}

TEST_F(SeriesFiles, TimeValuesOnSomeStepsOnlyOrTwiceAtOneTimeAreErrorsNamingTheFile) {
    const std::string a = (dir_ / "flow_1.vti").string(), b = (dir_ / "flow_2.vti").string(),
                      c = (dir_ / "flow_3.vti").string();
    write_timed_vti(a, 1, 0.5);
    write_uniform_vti(b, 2);  // none
    write_timed_vti(c, 3, 0.5);
    try {
        find_series_steps({SeriesKind::List, "", {a, b}, {}});
        ADD_FAILURE() << "a step without TimeValue beside one with it";
    } catch (const Error& e) {
        EXPECT_EQ(e.context(), b);
        EXPECT_NE(std::string(e.what()).find("has no TimeValue, while '" + a +
                                             "' gives its time as one (0.5)"),
                  std::string::npos)
            << e.what();
    }
    try {
        find_series_steps({SeriesKind::List, "", {a, c}, {}});
        ADD_FAILURE() << "two steps at one time";
    } catch (const Error& e) {
        EXPECT_EQ(e.context(), c);
        EXPECT_NE(std::string(e.what()).find("has TimeValue 0.5, as '" + a + "' has"),
                  std::string::npos)
            << e.what();
    }
    // Times given settle both; none at all is 0, 1, 2, ...
    EXPECT_EQ(find_series_steps({SeriesKind::List, "", {a, b, c}, {0, 1, 2}}).size(), 3u);
    write_uniform_vti(a, 1);
    write_uniform_vti(c, 3);
    SeriesTimes from = SeriesTimes::Given;
    const std::vector<SeriesStep> steps =
        find_series_steps({SeriesKind::List, "", {a, b, c}, {}}, "", &from);
    EXPECT_EQ(from, SeriesTimes::Index);
    EXPECT_EQ(steps[2].time, 2.0);
}

TEST(BuiltinSeries, TornadoAtSeveralTimesIsLinearBetweenSteps) {
    const SeriesSource src{SeriesKind::Builtin, "builtin:tornado:16", {}, {0, 5, 10}};
    const std::vector<SeriesStep> steps = find_series_steps(src);
    ASSERT_EQ(steps.size(), 3u);
    EXPECT_EQ(steps[1].source, "builtin:tornado:16:t=5");
    FieldSeries series(steps, {}, 1);
    const VectorField at0 = make_builtin_grid("builtin:tornado:16:t=0", 1);
    const VectorField at5 = make_builtin_grid("builtin:tornado:16:t=5", 1);
    EXPECT_EQ(series.field_at(5).data(), at5.data());  // a step's time: the step itself
    const VectorField mid = series.field_at(1.25);     // a quarter of the way from 0 to 5
    ASSERT_EQ(mid.data().size(), at0.data().size());
    double worst = 0;
    for (std::size_t k = 0; k < mid.data().size(); ++k)
        worst = std::max(worst, std::fabs(double(mid.data()[k]) -
                                          (0.75 * at0.data()[k] + 0.25 * at5.data()[k])));
    EXPECT_LT(worst, 1e-7);  // float rounding of values below 1
    EXPECT_NE(mid.data(), at0.data());
    // The same bytes for any thread count.
    FieldSeries four(steps, {}, 4);
    EXPECT_EQ(four.field_at(1.25).data(), mid.data());

    EXPECT_NE(message_of([] {
                  find_series_steps({SeriesKind::Builtin, "builtin:abc:8", {}, {0, 1}});
              }).find("has no time parameter t"),
              std::string::npos);
    EXPECT_NE(message_of([] {
                  find_series_steps({SeriesKind::Builtin, "builtin:tornado:8:t=1", {}, {0, 1}});
              }).find("sets t"),
              std::string::npos);
    EXPECT_NE(message_of([] {
                  find_series_steps({SeriesKind::Builtin, "builtin:tornado:8", {}, {}});
              }).find("needs times"),
              std::string::npos);
}

TEST(BuiltinSeries, AtMostTwoStepsAreReadAndOnlyWhenNeeded) {
    const auto steps =
        find_series_steps({SeriesKind::Builtin, "builtin:tornado:8", {}, {0, 1, 2, 3}});
    FieldSeries series(steps, {}, 1);
    EXPECT_EQ(series.reads(), 4u);  // the scan: each step once
    series.field_at(2.5);           // steps 2 and 3: the scan left them held
    series.field_at(2.0);
    EXPECT_EQ(series.reads(), 4u);
    series.field_at(0.5);  // steps 0 and 1: both read again, 2 and 3 dropped
    EXPECT_EQ(series.reads(), 6u);
    series.field_at(1.5);  // steps 1 and 2: only 2 is read
    EXPECT_EQ(series.reads(), 7u);
    series.field_at(1.0);  // at step 1: the interval [1, 2], held
    EXPECT_EQ(series.reads(), 7u);
    EXPECT_EQ(series.interval_at(3).lo, 2u);
    EXPECT_EQ(series.interval_at(3).weight, 1.0);
    EXPECT_NE(message_of([&] { series.interval_at(3.5); }).find("outside the series' times [0, 3]"),
              std::string::npos);
}

TEST(BuiltinSeries, TimeSamplerAnswersInTheLoadedInterval) {
    const auto steps = find_series_steps({SeriesKind::Builtin, "builtin:tornado:8", {}, {0, 4, 8}});
    FieldSeries series(steps, {}, 1);
    TimeSampler& ts = series;
    EXPECT_EQ(ts.time_range().begin, 0);
    EXPECT_EQ(ts.time_range().end, 8);
    EXPECT_EQ(ts.time_knots(), (std::vector<double>{0, 4, 8}));
    const Vec3 p{0.4, 0.45, 0.5};
    Vec3 v;
    EXPECT_EQ(ts.sample(p, 1, &v), TimeSampleStatus::NotLoaded);
    EXPECT_EQ(ts.sample(p, 9, &v), TimeSampleStatus::OutOfTime);
    const TimeRange r = ts.load(1);
    EXPECT_EQ(r.begin, 0);
    EXPECT_EQ(r.end, 4);
    EXPECT_EQ(ts.sample(p, 5, &v), TimeSampleStatus::NotLoaded);
    EXPECT_EQ(ts.sample({2, 0, 0}, 1, &v), TimeSampleStatus::OutOfDomain);
    ASSERT_EQ(ts.sample(p, 1, &v), TimeSampleStatus::Ok);
    Vec3 a, b;
    series.step(0, 1).sample(p, &a);
    series.step(1, 0).sample(p, &b);
    EXPECT_NEAR(v.x, 0.75 * a.x + 0.25 * b.x, 1e-12);
    EXPECT_NEAR(v.y, 0.75 * a.y + 0.25 * b.y, 1e-12);
    // The last interval, at the end time.
    EXPECT_EQ(ts.load(8).begin, 4);
    EXPECT_EQ(ts.sample(p, 8, &v), TimeSampleStatus::Ok);
    EXPECT_EQ(ts.sample(p, 3, &v), TimeSampleStatus::NotLoaded);
    EXPECT_GT(ts.max_speed(), 0);
    EXPECT_EQ(ts.bounds().hi.x, 1);
}

}  // namespace
}  // namespace tracevol
