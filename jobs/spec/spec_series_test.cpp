// The spec's series and time keys: field.series (glob, list, .pvd), field.times, a builtin at
// several t, animation.time ("steps" or a range), frames_per_step, lines.temporal; their errors
// at their JSON pointers, and the frames' times resolve_field_series computes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/util/error.h"
#include "jobs/spec/spec_json.h"
#include "jobs/spec/spec_test_support.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

using spec_test::check;
using spec_test::joined;

// The spec's one error, "pointer: message".
std::string only_error(const std::string& text) {
    const auto errors = check(text);
    EXPECT_EQ(errors.size(), 1u) << joined(errors);
    return errors.empty() ? "" : errors[0].to_string();
}

TEST(SpecSeries, TheFormsOfASeries) {
    RenderSpec s;
    ASSERT_TRUE(check(R"({"version": 1, "field": {"series": "data/flow_*.vti"}})", &s).empty());
    EXPECT_EQ(s.field.series.kind, SeriesKind::Glob);
    EXPECT_EQ(s.field.series.pattern, "data/flow_*.vti");
    EXPECT_TRUE(s.field.source.empty());  // the first step's file, once found
    ASSERT_TRUE(check(R"({"version": 1, "field": {"series": "run.PVD"}})", &s).empty());
    EXPECT_EQ(s.field.series.kind, SeriesKind::Pvd);
    ASSERT_TRUE(check(R"({"version": 1, "field": {"series": ["a.vti", "b.nrrd"],
        "times": [0, 0.5]}})",
                      &s)
                    .empty());
    EXPECT_EQ(s.field.series.kind, SeriesKind::List);
    EXPECT_EQ(s.field.series.files, (std::vector<std::string>{"a.vti", "b.nrrd"}));
    EXPECT_EQ(s.field.series.times, (std::vector<double>{0, 0.5}));
    ASSERT_TRUE(check(R"({"version": 1, "field": {"source": "builtin:tornado:32",
        "times": [0, 5, 10]}})",
                      &s)
                    .empty());
    EXPECT_EQ(s.field.series.kind, SeriesKind::Builtin);
    EXPECT_EQ(s.field.source, "builtin:tornado:32");
    // resolve_field_series: the builtin's steps at each t, the frames' times.
    ASSERT_TRUE(check(R"({"version": 1, "field": {"source": "builtin:tornado:32",
        "times": [0, 5, 10]}, "animation": {"time": "steps", "frames_per_step": 4}})",
                      &s)
                    .empty());
    ASSERT_TRUE(resolve_field_series(&s).empty());
    ASSERT_EQ(s.field.steps.size(), 3u);
    EXPECT_EQ(s.field.steps[2].source, "builtin:tornado:32:t=10");
    EXPECT_EQ(s.animation.frames, 9);
    EXPECT_EQ(s.animation.frame_times[1], 1.25);
    EXPECT_EQ(s.animation.frame_times[8], 10);
}

TEST(SpecSeries, BadSeriesKeysNameTheirPointer) {
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"series": "flow.vti"}})"),
              "/field/series: \"flow.vti\" is neither a glob (with * or ?) nor a .pvd "
              "collection; one field is field.source, several files a list");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"series": "f_*.vti", "source": "a.vti"}})"),
              "/field/source: give source (one field) or series (a time series), not both");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"series": ["a.vti", "b.png"]}})")
                  .rfind("/field/series/1: \"b.png\" is neither builtin:NAME nor a file", 0),
              0u);
    EXPECT_EQ(
        only_error(R"({"version": 1, "field": {"series": "f_*.txt"}})").rfind("/field/series:", 0),
        0u);
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"series": ["a.vti", "b.vti"],
        "times": [0, 1, 2]}})"),
              "/field/times: 3 times for 2 files: give one time per step");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"series": "f_*.vti", "times": [0, 2, 1]}})"),
              "/field/times/2: 1 is not after 2: the steps' times must increase");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"series": "f_*.vti", "times": [1, 1]}})"),
              "/field/times/1: 1 is not after 1: the steps' times must increase");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"series": "r.pvd", "times": [0, 1]}})"),
              "/field/times: a .pvd gives its steps' times (timestep); times is for files that "
              "carry none");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"source": "a.vti", "times": [0, 1]}})"),
              "/field/times: has no effect on one field: times is for a series (field.series, "
              "or a builtin source with a time parameter)");
    EXPECT_EQ(
        only_error(R"({"version": 1, "field": {"source": "builtin:abc:16", "times": [0, 1]}})")
            .rfind("/field/times: builtin:abc has no time parameter t; a builtin series "
                   "varies t of: rotating_uniform, tornado, translating_vortex",
                   0),
        0u);
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"source": "builtin:tornado:16:t=2",
        "times": [0, 1]}})"),
              "/field/source: sets t, which field.times gives each step");
}

TEST(SpecSeries, BadTimeAnimationKeysNameTheirPointer) {
    const std::string series = R"("field": {"source": "builtin:tornado:16", "times": [0, 10]})";
    EXPECT_EQ(only_error(R"({"version": 1, "animation": {"time": "steps"}})"),
              "/animation/time: the field is not a series: give field.series (a glob, a list of "
              "files or a .pvd) or a builtin source with field.times");
    EXPECT_EQ(only_error("{\"version\": 1, " + series +
                         ", \"animation\": {\"time\": \"steps\", \"frames\": 10}}"),
              "/animation/frames: follows from the series' steps and frames_per_step under time "
              "\"steps\" (for frames evenly spaced in time, give time {\"from\", \"to\"} and "
              "frames)");
    EXPECT_EQ(only_error("{\"version\": 1, " + series +
                         ", \"animation\": {\"time\": {\"from\": 0, \"to\": 5}, \"frames\": 10, "
                         "\"frames_per_step\": 2}}"),
              "/animation/frames_per_step: give frames (evenly spaced from from to to) or "
              "frames_per_step (per step interval), not both");
    EXPECT_EQ(only_error("{\"version\": 1, " + series +
                         ", \"animation\": {\"time\": {\"from\": 5, \"to\": 5}}}"),
              "/animation/time/to: 5 is not after from (5)");
    EXPECT_EQ(
        only_error("{\"version\": 1, " + series + ", \"animation\": {\"time\": {\"from\": 1}}}"),
        "/animation/time/to: missing: the time of the last frame");
    EXPECT_EQ(only_error("{\"version\": 1, " + series + ", \"animation\": {\"time\": \"all\"}}"),
              "/animation/time: expected \"steps\" or {\"from\": T0, \"to\": T1}, got \"all\"");
    EXPECT_EQ(only_error(R"({"version": 1, "animation": {"frames_per_step": 2}})"),
              "/animation/frames_per_step: has no effect without animation.time");
    EXPECT_EQ(
        only_error("{\"version\": 1, " + series + ", \"lines\": {\"temporal\": \"independent\"}}"),
        "/lines/temporal: has no effect without animation.time");
    EXPECT_EQ(only_error("{\"version\": 1, " + series +
                         ", \"lines\": {\"source\": \"seeds\", \"seeds\": [[0.5, 0.5, 0.5]], "
                         "\"temporal\": \"coherent\"}, \"animation\": {\"time\": \"steps\"}}"),
              "/lines/temporal: has no effect with source \"seeds\" (only with \"automatic\")");
    EXPECT_EQ(only_error("{\"version\": 1, " + series +
                         ", \"lines\": {\"source\": \"file\", \"file\": \"l.vtk\"}, "
                         "\"animation\": {\"time\": \"steps\"}}"),
              "/lines/source: a lines file holds the lines of one time; a time animation traces "
              "them at each frame's time (source \"automatic\" or \"seeds\")");

    // Times outside the series' are found once its times are known.
    RenderSpec s;
    ASSERT_TRUE(check("{\"version\": 1, " + series +
                          ", \"animation\": {\"time\": {\"from\": 2, \"to\": 12}}}",
                      &s)
                    .empty());
    const auto errors = resolve_field_series(&s);
    ASSERT_EQ(errors.size(), 1u);
    EXPECT_EQ(errors[0].to_string(), "/animation/time/to: 12 is outside the series' times [0, 10]");
}

TEST(SpecSeries, PathlinesRunOnASeriesReleasedInsideItsTimes) {
    // A builtin series and a glob, seeds given or not: no error.
    EXPECT_EQ(joined(check(R"({"version": 1, "field": {"source": "builtin:translating_vortex:16",
        "times": [0, 5, 10]}, "lines": {"source": "pathlines", "release_time": 6}})")),
              "");
    EXPECT_EQ(joined(check(R"({"version": 1, "field": {"series": "f_*.vti"},
        "lines": {"source": "pathlines", "seeds": [[0.5, 0.5, 0.5]], "release_time": 2}})")),
              "");
    // The release time is checked against the steps' times (not the builtin formula's range,
    // [0, 4] here), once they are known.
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1, "field": {"source": "builtin:translating_vortex:16",
        "times": [0, 5, 10]}, "lines": {"source": "pathlines", "release_time": 12}})",
                      &spec)
                    .empty());
    const auto errors = resolve_field_series(&spec);
    ASSERT_EQ(errors.size(), 1u);
    EXPECT_EQ(errors[0].to_string(),
              "/lines/release_time: 12 is outside the series' times [0, 10]");
    ASSERT_TRUE(check(R"({"version": 1, "field": {"source": "builtin:translating_vortex:16",
        "times": [0, 5, 10]}, "lines": {"source": "pathlines", "release_time": 10}})",
                      &spec)
                    .empty());
    EXPECT_TRUE(resolve_field_series(&spec).empty());
    // A time animation draws them growing (particle paths): accepted, on a series.
    EXPECT_EQ(joined(check(R"({"version": 1, "field": {"series": "f_*.vti"},
        "lines": {"source": "pathlines", "seeds": [[0.5, 0.5, 0.5]]},
        "animation": {"time": "steps"}})")),
              "");
}

TEST(SpecSeries, PathlinesReleasedAfterEveryFrameAreWarnedAbout) {
    auto warnings = [](const std::string& text) {
        RenderSpec spec;
        EXPECT_TRUE(check(text, &spec).empty()) << text;
        EXPECT_TRUE(resolve_field_series(&spec).empty());
        return spec_warnings(spec);
    };
    const std::string before = R"({"version": 1, "field": {"source": "builtin:tornado:8",
        "times": [0, 5, 10]}, "lines": {"source": "pathlines", "seeds": [[0.5, 0.5, 0.5]],
        "release_time": 8)";
    const std::string frames = R"(}, "animation": {"time": {"from": 0, "to": 5}}})";
    const std::vector<SpecError> w = warnings(before + frames);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].to_string(),
              "/lines/release_time: 8 is after every frame's time, and the pathlines run forward "
              "from it: every frame is drawn without them");
    // Backward lines draw there; so do forward ones once a frame reaches the release.
    EXPECT_TRUE(
        warnings(before + R"(, "integration": {"direction": "backward"})" + frames).empty());
    EXPECT_TRUE(warnings(before + R"(}, "animation": {"time": {"from": 0, "to": 8}}})").empty());
}

TEST(SpecSeries, FrameTimesOfARange) {
    AnimationSpec a;
    a.time = TimeMode::Range;
    a.time_from = 1;
    a.time_to = 7;
    SpecError e;
    // Cut at the steps inside (2, 4), frames_per_step 2 per piece.
    a.frames_per_step = 2;
    EXPECT_EQ(animation_frame_times(a, {0, 2, 4, 8}, &e),
              (std::vector<double>{1, 1.5, 2, 3, 4, 5.5, 7}));
    // Evenly spaced when frames is given.
    a.frames_given = true;
    a.frames = 4;
    EXPECT_EQ(animation_frame_times(a, {0, 2, 4, 8}, &e), (std::vector<double>{1, 3, 5, 7}));
    EXPECT_TRUE(e.message.empty());
    a.time = TimeMode::Steps;
    a.frames_per_step = 1;
    EXPECT_EQ(animation_frame_times(a, {0, 2, 4, 8}, &e), (std::vector<double>{0, 2, 4, 8}));
}

TEST(SpecSeries, AGlobIsFoundBesideTheSpecInNumericOrder) {
    const fs::path dir =
        fs::temp_directory_path() / ("tracevol_spec_series_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir / "data");
    for (int n : {2, 3, 10})
        std::ofstream(dir / "data" / ("flow_" + std::to_string(n) + ".vti")) << "x";
    std::ofstream(dir / "spec.json") << R"({"version": 1, "field": {"series": "data/flow_*.vti",
        "times": [0, 0.5, 4]}, "animation": {"time": "steps"}})";
    const RenderSpec s = read_render_spec((dir / "spec.json").string());
    ASSERT_EQ(s.field.steps.size(), 3u);
    EXPECT_EQ(fs::path(s.field.steps[2].source).filename(), "flow_10.vti");
    EXPECT_EQ(s.field.steps[2].time, 4);
    EXPECT_EQ(s.field.source, s.field.steps[0].source);
    EXPECT_EQ(s.animation.frames, 3);
    // A glob that matches nothing, and a list naming a missing step.
    std::ofstream(dir / "none.json") << R"({"version": 1, "field": {"series": "data/x_*.vti"}})";
    try {
        read_render_spec((dir / "none.json").string());
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/field/series:"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("matches no file"), std::string::npos) << e.what();
    }
    std::ofstream(dir / "gap.json")
        << R"({"version": 1, "field": {"series": ["data/flow_2.vti", "data/flow_4.vti"]}})";
    try {
        read_render_spec((dir / "gap.json").string());
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("series step 1: no such file"), std::string::npos)
            << e.what();
    }
    fs::remove_all(dir);
}

}  // namespace
}  // namespace tracevol
