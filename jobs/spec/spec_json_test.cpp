#include "jobs/spec/spec_json.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "core/field/load_field.h"
#include "core/testing/scratch_dir.h"
#include "core/util/error.h"
#include "jobs/spec/spec_test_support.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

const std::string kDocs = TRACEVOL_DOCS_DIR;

using spec_test::check;
using spec_test::joined;

std::set<std::string> pointers(const std::vector<SpecError>& errors) {
    std::set<std::string> p;
    for (const auto& e : errors) p.insert(e.pointer);
    return p;
}

// The one error of a spec, as "pointer: message".
std::string only_error(const std::string& text) {
    const auto errors = check(text);
    EXPECT_EQ(errors.size(), 1u) << joined(errors);
    return errors.empty() ? "" : errors[0].to_string();
}

std::string read_text(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

std::vector<std::string> example_paths() {
    std::vector<std::string> paths;
    for (const auto& e : fs::directory_iterator(kDocs + "/examples"))
        if (e.path().extension() == ".json") paths.push_back(e.path().string());
    std::sort(paths.begin(), paths.end());
    return paths;
}

TEST(SpecJson, DefaultsResolve) {
    RenderSpec spec;
    const auto errors = check(R"({"version": 1})", &spec);
    ASSERT_TRUE(errors.empty()) << joined(errors);
    const RenderSpec d;
    EXPECT_EQ(spec.field.source, d.field.source);
    EXPECT_EQ(spec.field.max_memory, kDefaultMemoryLimit);
    EXPECT_EQ(spec.lines.source, LinesSource::Automatic);
    EXPECT_EQ(spec.lines.seeding.theta_deg, SeedingOptions{}.theta_deg);
    EXPECT_EQ(spec.lines.seeding.k_min, SeedingOptions{}.k_min);
    EXPECT_EQ(spec.lines.seeding.integration.abs_tolerance, IntegrationOptions{}.abs_tolerance);
    EXPECT_EQ(spec.volumes.trace, d.volumes.trace);
    ASSERT_EQ(spec.views.size(), 1u);
    EXPECT_EQ(spec.views[0].name, "view0");
    EXPECT_FALSE(spec.views[0].camera_given);
    EXPECT_EQ(spec.views[0].view.thickness, RaycastView{}.thickness);
    EXPECT_EQ(spec.views[0].view.fade, RaycastView{}.fade);
    EXPECT_EQ(spec.animation.frames, 1);
    EXPECT_EQ(spec.output.width, 640);

    const Json r = resolved_spec_json(spec);
    EXPECT_EQ(r["version"], 1);
    EXPECT_EQ(r["lines"]["theta_deg"], 40);
    EXPECT_EQ(r["lines"]["integration"]["integrator"], "dp54");
    EXPECT_EQ(r["volumes"]["coherence"], 0);                      // the field's own grid
    EXPECT_EQ(r["views"][0]["camera"], Json({{"fov_deg", 40}}));  // eye/target from the box
    EXPECT_EQ(r["views"][0]["lighting"], Json({{"enabled", false}}));
    EXPECT_EQ(r["output"]["png"], true);
}

TEST(SpecJson, ShorthandsAndAliases) {
    RenderSpec spec;
    const auto errors = check(R"({"version": 1, "field": {"source": "builtin:abc:32",
        "max_memory": "512M"}, "lines": {"initial": "center"},
        "views": [{"lighting": {"ambient": 0.2}, "appearance": "bands"}]})",
                              &spec);
    ASSERT_TRUE(errors.empty()) << joined(errors);
    EXPECT_EQ(spec.field.max_memory, std::uint64_t(512) << 20);
    EXPECT_EQ(spec.lines.seeding.initial, InitialLines::Centre);
    EXPECT_TRUE(spec.views[0].view.lighting);  // an object means on
    EXPECT_EQ(spec.views[0].view.ambient, 0.2);
    EXPECT_EQ(spec.views[0].appearance.builtin, Appearance::Bands);
}

TEST(SpecJson, SeedsImplyInitialSeeds) {
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1, "lines": {"seeds": [[0.5, 0.5, 0.5]]}})", &spec).empty());
    EXPECT_EQ(spec.lines.seeding.initial, InitialLines::Seeds);
    ASSERT_EQ(spec.lines.seeding.seeds.size(), 1u);
    EXPECT_TRUE(spec.lines.seeds.empty());
}

TEST(SpecJson, EveryCandidateTurnsOffLeavingCrossedCandidatesOut) {
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1})", &spec).empty());
    EXPECT_TRUE(spec.lines.seeding.skip_crossed);
    ASSERT_TRUE(check(R"({"version": 1, "lines": {"every_candidate": true}})", &spec).empty());
    EXPECT_FALSE(spec.lines.seeding.skip_crossed);
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"every_candidate": "yes"}})"),
              "/lines/every_candidate: expected true or false, got \"yes\"");
    // Seeds of their own give the pathlines no seeding to change.
    EXPECT_NE(only_error(R"({"version": 1, "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]],
                                                   "every_candidate": true}})")
                  .find("/lines/every_candidate"),
              std::string::npos);
}

TEST(SpecJson, FadeDefaultsToAHardEdgeAntiAliasedAtThePixelScale) {
    // Issue 16 item 10: T/2 looked out of focus in close-ups; 0 is sharp at every zoom.
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1, "views": [{"thickness": 0.004}]})", &spec).empty());
    EXPECT_EQ(spec.views[0].view.fade, 0);
    ASSERT_TRUE(
        check(R"({"version": 1, "views": [{"thickness": 0.004, "fade": 0.002}]})", &spec).empty());
    EXPECT_EQ(spec.views[0].view.fade, 0.002);
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"thickness": 0.01, "fade": 0.02}]})"),
              "/views/0/fade: 0.02 is not in [0, 0.01] (at most thickness)");
}

TEST(SpecJson, FadeZeroIsValidAndASteppedRayIsWarnedAbout) {
    // Fade 0 (a hard edge, anti-aliased by the renderer) is valid; so is a step of 2 voxels,
    // which draws rope-like bands: a warning at its pointer, none at 1 or for a slice.
    const RenderSpec a = parse_render_spec(
        R"({"version": 1, "views": [{"thickness": 0.01, "fade": 0, "step_voxels": 1},
            {"step_voxels": 2}, {"mode": "coherence_slice"}]})");
    EXPECT_EQ(a.views[0].view.fade, 0);
    const std::vector<SpecError> w = spec_warnings(a);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].pointer, "/views/1/step_voxels");
    EXPECT_NE(w[0].message.find("rope-like"), std::string::npos) << w[0].message;
}

TEST(SpecJson, TubesThinnerThanATraceVoxelAreWarnedAboutWithTheResolutionThatDrawsThem) {
    // Issue 16's cases: 0.004 at 128^3 (dots and dashes) and 0.012 at 64^3 (a mottled fog) on
    // the unit box; 0.01 at 128^3 is 1.27 voxels and draws.
    const Box box{{0, 0, 0}, {1, 1, 1}};
    struct Case {
        const char* json;
        std::size_t warnings;
        const char* text;
    };
    const Case cases[] = {
        {R"({"version": 1, "volumes": {"trace": 128}, "views": [{"thickness": 0.004}]})", 1,
         "0.004 is 0.51 trace voxels (trace volume 128 x 128 x 128, voxel 0.007874)"},
        {R"({"version": 1, "volumes": {"trace": 64}, "views": [{"thickness": 0.012}]})", 1,
         "{\"trace\": 106}"},
        {R"({"version": 1, "volumes": {"trace": 128}, "views": [{"thickness": 0.01}]})", 0, ""},
        {R"({"version": 1, "views": [{"thickness": "0.5 voxels"}]})", 1, "0.50 trace voxels"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.json);
        RenderSpec spec = parse_render_spec(c.json);
        EXPECT_TRUE(spec_warnings(spec).empty());  // without the box nothing is known yet
        ASSERT_TRUE(resolve_field_box(&spec, box, {32, 32, 32}).empty());
        const std::vector<SpecError> w = spec_warnings(spec, &box);
        ASSERT_EQ(w.size(), c.warnings);
        if (c.warnings == 0) continue;
        EXPECT_EQ(w[0].pointer, "/views/0/thickness");
        EXPECT_NE(w[0].message.find(c.text), std::string::npos) << w[0].message;
    }
}

TEST(SpecJson, UnknownKey) {
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"thicknes": 0.02}]})"),
              "/views/0/thicknes: unknown key; did you mean \"thickness\"?");
    const std::string far = only_error(R"({"version": 1, "output": {"zzzzzzzz": 1}})");
    EXPECT_NE(far.find("/output/zzzzzzzz: unknown key (known here:"), std::string::npos) << far;
    EXPECT_NE(far.find("width"), std::string::npos) << far;
}

TEST(SpecJson, WrongType) {
    EXPECT_EQ(only_error(R"({"version": 1, "animation": {"frames": "ten"}})"),
              "/animation/frames: expected an integer, got \"ten\"");
    EXPECT_EQ(only_error(R"({"version": 1, "animation": {"frames": 2.5}})"),
              "/animation/frames: expected an integer, got 2.5");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"png": 1}})"),
              "/output/png: expected true or false, got 1");
    EXPECT_EQ(only_error(R"({"version": 1, "views": {}})"),
              "/views: expected a list of views, got an object");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"integration": {"direction": "up"}}})"),
              "/lines/integration/direction: expected one of \"both\", \"forward\", "
              "\"backward\", got \"up\"");
    EXPECT_EQ(only_error(R"([1, 2])"),
              "expected an object (a render spec), got an array of 2 numbers");
    // Arrays of the wrong size say what they hold.
    EXPECT_EQ(only_error(R"({"version": 1, "animation": {"orbit_axis": [0, 1]}})"),
              "/animation/orbit_axis: expected [x, y, z], got an array of 2 numbers");
    EXPECT_EQ(only_error(R"({"version": 1, "animation": {"orbit_axis": []}})"),
              "/animation/orbit_axis: expected [x, y, z], got an empty array");
    EXPECT_EQ(only_error(R"({"version": 1, "animation": {"orbit_axis": [[0], 1]}})"),
              "/animation/orbit_axis: expected [x, y, z], got an array of 2 elements");
}

TEST(SpecJson, FieldResampleIsAFixedGridOrACapAndOnlyForFiles) {
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1, "field": {"source": "flow.vtu",
        "resample": {"dims": [64, 32, 1]}}})",
                      &spec)
                    .empty());
    EXPECT_EQ(spec.field.resample.dims, (Dims{64, 32, 1}));
    EXPECT_EQ(resolved_spec_json(spec)["field"]["resample"]["dims"][1], 32);
    ASSERT_TRUE(check(R"({"version": 1, "field": {"source": "flow.vts",
        "resample": {"max_points": 1000}}})",
                      &spec)
                    .empty());
    EXPECT_EQ(spec.field.resample.max_points, 1000u);
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"source": "f.vtu",
        "resample": {"dims": 64, "max_points": 1000}}})"),
              "/field/resample/max_points: give dims (a fixed grid) or max_points, not both");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"source": "f.vtu",
        "resample": {"dims": [64, 0, 3]}}})")
                  .rfind("/field/resample/dims/1: ", 0),
              0u);
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"source": "f.vtu",
        "resample": {"dim": 64}}})")
                  .rfind("/field/resample/dim: unknown key", 0),
              0u);
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"source": "builtin:abc:16",
        "resample": {"dims": 8}}})")
                  .rfind("/field/resample: builtin fields", 0),
              0u);
}

TEST(SpecJson, OutOfRange) {
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"thickness": 0}]})"),
              "/views/0/thickness: 0 is not in (0, inf)");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"theta_deg": 90}})"),
              "/lines/theta_deg: 90 is not in (0, 90)");
    EXPECT_EQ(only_error(R"({"version": 1, "animation": {"frames": 0}})"),
              "/animation/frames: 0 is not in [1, 100000]");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"height": 10000000000000000000}})"),
              "/output/height: 10000000000000000000 is not in [1, 8192]");  // uint64
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"height": 100000000000000000000}})"),
              "/output/height: 1e+20 is not in [1, 8192]");  // beyond uint64: a double
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"height": -3}})"),
              "/output/height: -3 is not in [1, 8192]");
    EXPECT_EQ(only_error(R"({"version": 1, "volumes": {"trace": [64, 1, 64]}})"),
              "/volumes/trace/1: 1 is not in [2, 2048]");
    EXPECT_EQ(only_error(R"({"version": 1, "volumes": {"coherence": 1}})"),
              "/volumes/coherence: 1 is not 0 or in [2, 2048]");
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"background": [0, 0, 2]}]})"),
              "/views/0/background/2: 2 is not in [0, 1]");
    EXPECT_EQ(
        only_error(R"({"version": 1, "views": [{"clip_planes": [{}, {}, {}, {}, {}, {}, {}, {},
            {}]}]})"),
        "/views/0/clip_planes: 9 planes; at most 8");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"k_min": 4000}})"),
              "/lines/k_min: 4000 exceeds k_max (3000)");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"integration": {"step": 5}}})"),
              "/lines/integration/step: 5 is not in [min_step, max_step] = [0.0001, 2]");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"max_memory": 10}})"),
              "/field/max_memory: 10 is not in [1M, 1T] (1048576 to 1099511627776 bytes)");
}

TEST(SpecJson, KeysWithoutEffectAreErrors) {
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"source": "seeds", "seeds": [[0, 0, 0]],
        "theta_deg": 30}})"),
              "/lines/theta_deg: has no effect with source \"seeds\" (only with \"automatic\", "
              "\"pathlines\")");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"integration": {"integrator": "rk4",
        "tolerance": 1e-4}}})"),
              "/lines/integration/tolerance: has no effect with integrator \"rk4\" (only with "
              "\"dp54\")");
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"mode": "coherence_slice",
        "thickness": 0.02}]})"),
              "/views/0/thickness: has no effect with mode \"coherence_slice\" (only with "
              "\"trace\", \"blend\")");
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"lighting": {"enabled": false,
        "ambient": 0.2}}]})"),
              "/views/0/lighting/ambient: has no effect with enabled false (only with true)");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"initial": "none", "seeds": [[0, 0, 0]]}})"),
              "/lines/seeds: has no effect with initial \"none\" (only with initial \"seeds\")");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"source": "file", "file": "a.vtk",
        "integration": {}}, "volumes": {"trace": 64}})"),
              "/lines/integration: has no effect with source \"file\" (only with \"automatic\", "
              "\"seeds\", \"pathlines\")");
    EXPECT_EQ(only_error(R"({"version": 1, "field": "builtin:abc", "lines": {"source": "seeds",
        "seeds": [[1, 1, 1]]}, "volumes": {"coherence": 32}})"),
              "/volumes/coherence: has no effect: no stage uses the coherence volume (it is "
              "built for lines source \"automatic\" and \"pathlines\" without seeds, coherence "
              "and blend views, and output coherence_vti)");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"source": "builtin:abc", "array": "v"}})"),
              "/field/array: builtin fields have one vector array; array is for files");
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"camera": {"up": [0, 1, 0]}}]})"),
              "/views/0/camera/up: has no effect without eye and target (the default view has "
              "+z up)");
}

TEST(SpecJson, MissingAndInconsistent) {
    EXPECT_EQ(only_error(R"({})"), "/version: missing: a render spec starts with \"version\": 1");
    EXPECT_EQ(only_error(R"({"version": 2})"), "/version: 2 is not a version this build reads (1)");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"source": "seeds"}})"),
              "/lines/seeds: missing: source \"seeds\" needs a list of [x, y, z] points");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"source": "file"}})"),
              "/lines/file: missing: source \"file\" needs the path of a VTK POLYDATA file");
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"camera": {"eye": [0, 0, 3]}}]})"),
              "/views/0/camera/target: missing: eye and target go together (leave both out for "
              "the default view of the field's box)");
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"camera": {"eye": [0, 0, 3],
        "target": [0, 0, 0], "up": [0, 0, 1]}}]})"),
              "/views/0/camera/up: [0, 0, 1] is parallel to the view direction");
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"name": "a"}, {"name": "a"}]})"),
              "/views/1/name: \"a\" is already the name of /views/0");
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{"name": "a b"}]})"),
              "/views/0/name: \"a b\" is not 1 to 64 letters, digits, '_' or '-' (it names "
              "files)");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"png": false}})"),
              "/output: png, exr, video, lines_vtk, coherence_vti and trace_vti are all off: "
              "nothing would be written");
    // Lines or volumes alone are a valid job (no GL context is made for it).
    EXPECT_TRUE(check(R"({"version": 1, "output": {"png": false, "lines_vtk": true}})").empty());
    EXPECT_EQ(only_error(R"({"version": 1, "field": "flow.raw"})").substr(0, 48),
              "/field: headerless .raw files need a layout that");
    EXPECT_EQ(only_error(R"({"version": 1, "field": "builtin:tornado:64:q=1"})").substr(0, 15),
              "/field: builtin");
}

TEST(SpecJson, PathlinesTakeSeedsOrAutomaticSeedsAndATimeSpan) {
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1, "field": "builtin:rotating_uniform:32",
        "lines": {"source": "pathlines", "seeds": [[0, 0, 0]], "release_time": 2.5}})",
                      &spec)
                    .empty());
    EXPECT_EQ(spec.lines.source, LinesSource::Pathlines);
    EXPECT_EQ(spec.lines.release_time, 2.5);
    EXPECT_FALSE(spec.lines.duration.has_value());  // to the end of the time range
    EXPECT_EQ(spec.lines.integration.direction, Direction::Forward);
    EXPECT_FALSE(lines_seed_automatically(spec.lines));
    EXPECT_FALSE(spec_uses_coherence_volume(spec));
    const Json lines = resolved_spec_json(spec)["lines"];
    EXPECT_FALSE(lines.contains("duration"));
    EXPECT_FALSE(lines["integration"].contains("time"));
    EXPECT_FALSE(lines["integration"].contains("cell_steps"));

    // Without seeds: the automatic seeding's keys apply (not initial: the seeds are its lines').
    ASSERT_TRUE(check(R"({"version": 1, "lines": {"source": "pathlines", "theta_deg": 30,
        "max_lines": 20, "duration": 5, "integration": {"direction": "both"}}})",
                      &spec)
                    .empty());
    EXPECT_TRUE(lines_seed_automatically(spec.lines));
    EXPECT_TRUE(spec_uses_coherence_volume(spec));
    EXPECT_EQ(spec.lines.seeding.theta_deg, 30);
    EXPECT_EQ(spec.lines.seeding.max_lines, 20);
    EXPECT_EQ(spec.lines.duration, 5);
    EXPECT_EQ(spec.lines.integration.direction, Direction::Both);
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"source": "pathlines", "initial": "none"}})"),
              "/lines/initial: has no effect with source \"pathlines\" (only with "
              "\"automatic\")");

    // Keys that do not apply, and bad values, at their pointers.
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"source": "pathlines",
        "seeds": [[0.5, 0.5, 0.5]], "k_max": 100}})"),
              "/lines/k_max: has no effect: the pathlines start from the given seeds (leave seeds "
              "out to seed them automatically)");
    EXPECT_EQ(only_error(R"({"version": 1, "lines": {"source": "seeds",
        "seeds": [[0.5, 0.5, 0.5]], "release_time": 1}})"),
              "/lines/release_time: has no effect with source \"seeds\" (only with "
              "\"pathlines\")");
    const auto errors = check(R"({"version": 1, "field": "builtin:translating_vortex",
        "lines": {"source": "pathlines", "release_time": 5, "duration": 0,
                  "integration": {"time": false, "cell_steps": true}}})");
    EXPECT_EQ(pointers(errors),
              (std::set<std::string>{"/lines/release_time", "/lines/duration",
                                     "/lines/integration/time", "/lines/integration/cell_steps"}))
        << joined(errors);
    EXPECT_NE(joined(errors).find("/lines/release_time: 5 is outside the field's time range "
                                  "[0, 4]"),
              std::string::npos)
        << joined(errors);
    // Seeds outside the box, once it is known.
    ASSERT_TRUE(
        check(R"({"version": 1, "lines": {"source": "pathlines", "seeds": [[2, 0, 0]]}})", &spec)
            .empty());
    EXPECT_EQ(pointers(resolve_field_box(&spec, {{0, 0, 0}, {1, 1, 1}}, {8, 8, 8})),
              (std::set<std::string>{"/lines/seeds/0"}));
}

TEST(SpecJson, VideoKeysDefaultsAndErrors) {
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1, "output": {"video": {}}})", &spec).empty());
    ASSERT_TRUE(spec.output.video.has_value());
    EXPECT_EQ(spec.output.video->format, VideoFormat::Mp4);
    EXPECT_EQ(spec.output.video->fps, 24);
    EXPECT_EQ(spec.output.video->quality, 65);
    EXPECT_TRUE(spec.output.frames);
    EXPECT_EQ(resolved_spec_json(spec)["output"]["video"],
              Json({{"format", "mp4"}, {"fps", 24}, {"quality", 65}}));
    // null is no video; without one, frames and video are not echoed.
    ASSERT_TRUE(check(R"({"version": 1, "output": {"video": null}})", &spec).empty());
    EXPECT_FALSE(spec.output.video.has_value());
    EXPECT_FALSE(resolved_spec_json(spec)["output"].contains("video"));
    EXPECT_FALSE(resolved_spec_json(spec)["output"].contains("frames"));

    // Only the video: png and exr are not echoed (they have no effect).
    ASSERT_TRUE(check(R"({"version": 1, "output": {"video": {"format": "webm", "fps": 29.97,
        "quality": 90}, "frames": false}})",
                      &spec)
                    .empty());
    EXPECT_EQ(spec.output.video->format, VideoFormat::Webm);
    EXPECT_EQ(spec.output.video->fps, 29.97);
    EXPECT_FALSE(spec.output.frames);
    const Json out = resolved_spec_json(spec)["output"];
    EXPECT_FALSE(out.contains("png"));
    EXPECT_EQ(out["frames"], false);
    // A video is a frame output: the views draw, the volumes they need are built.
    EXPECT_TRUE(spec_uses_trace_volume(spec));
    ASSERT_TRUE(check(R"({"version": 1, "volumes": {"trace": 64},
        "output": {"png": false, "video": {}}})")
                    .empty());

    EXPECT_EQ(only_error(R"({"version": 1, "output": {"video": {"format": "avi"}}})"),
              "/output/video/format: expected one of \"mp4\", \"webm\", got \"avi\"");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"video": {"fps": 0}}})"),
              "/output/video/fps: 0 is not in (0, 240]");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"video": {"fps": -24}}})"),
              "/output/video/fps: -24 is not in (0, 240]");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"video": {"quality": 101}}})"),
              "/output/video/quality: 101 is not in [0, 100]");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"video": {"codec": "h264"}}})").substr(0, 34),
              "/output/video/codec: unknown key (");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"video": "mp4"}})"),
              "/output/video: expected an object, got \"mp4\"");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"frames": false}})"),
              "/output/frames: false keeps no frame file, which only makes sense with a video "
              "(output.video)");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"video": {}, "frames": false,
        "exr": true}})"),
              "/output/exr: has no effect with frames false (only the videos are kept)");
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"video": {}, "frames": false,
        "png": true}})"),
              "/output/png: has no effect with frames false (only the videos are kept)");
    // A video with errors of its own is still a video: no "nothing would be written" on top.
    EXPECT_EQ(only_error(R"({"version": 1, "output": {"png": false, "video": {"fps": 0}}})"),
              "/output/video/fps: 0 is not in (0, 240]");
}

TEST(SpecJson, DuplicateKey) {
    EXPECT_EQ(only_error(R"({"version": 1, "views": [{}, {"halo": true, "halo": false}]})"),
              "/views/1/halo: duplicate key (JSON would keep the last one and ignore the "
              "others)");
}

TEST(SpecJson, TenMistakesAllReported) {
    const std::string text = R"({
  "version": 1,
  "field": {"source": "builtin:nosuch:64"},
  "lines": {
    "theta_deg": 95,
    "score": "median",
    "integration": {"integrator": "rk4", "tolerance": 0.001}
  },
  "volumes": {"trace": 1},
  "views": [
    {"mode": "trace", "thickness": 0, "backgroud": [0, 0, 0]},
    {"mode": "coherence_slice", "slice": {"axis": "w"}}
  ],
  "animation": {"frames": "ten"},
  "output": {"width": 10000}
})";
    const auto errors = check(text);
    EXPECT_EQ(errors.size(), 10u) << joined(errors);
    EXPECT_EQ(pointers(errors), (std::set<std::string>{
                                    "/field/source",
                                    "/lines/theta_deg",
                                    "/lines/score",
                                    "/lines/integration/tolerance",
                                    "/volumes/trace",
                                    "/views/0/thickness",
                                    "/views/0/backgroud",
                                    "/views/1/slice/axis",
                                    "/animation/frames",
                                    "/output/width",
                                }))
        << joined(errors);

    // parse_render_spec throws one Error with every error on its own line.
    try {
        parse_render_spec(text, "ten.json");
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        EXPECT_EQ(e.context(), "ten.json");
        const std::string m = e.message();
        EXPECT_EQ(std::count(m.begin(), m.end(), '\n'), 10) << m;
        EXPECT_EQ(m.substr(0, 10), "10 errors:");
        for (const auto& err : errors) EXPECT_NE(m.find(err.to_string()), std::string::npos);
    }
}

TEST(SpecJson, SyntaxErrorNamesLineAndColumn) {
    const std::string text = "{\n  \"version\": 1,\n  \"views\": [{\"halo\": tru}]\n}\n";
    try {
        parse_render_spec(text, "bad.json");
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        // nlohmann reads "tru}" before it fails: the '}' in column 25.
        EXPECT_EQ(e.context(), "bad.json:line 3, column 25, byte 42");
        EXPECT_NE(e.message().find("JSON syntax error"), std::string::npos) << e.message();
        EXPECT_EQ(e.message().find("json.exception"), std::string::npos) << e.message();
    }
    try {
        parse_render_spec("{\"version\": 1,\n", "cut.json");
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.context(), "cut.json:line 2, column 1, byte 15");  // end of input
    }
    // The same place nlohmann's own message gives.
    try {
        const Json ignored = Json::parse(text);
    } catch (const Json::parse_error& e) {
        EXPECT_NE(std::string(e.what()).find("line 3, column 25"), std::string::npos) << e.what();
    }
}

// The Error that parsing `text` throws ("context | message"), or "" when it parses.
std::string parse_failure(const std::string& text) {
    try {
        std::vector<SpecError> errors;
        parse_spec_text(text, "t.json", &errors);
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument) << e.what();
        return e.context() + " | " + e.message();
    } catch (const std::exception& e) {
        ADD_FAILURE() << "not a tracevol::Error: " << e.what();
        return "?";
    }
    return "";
}

bool all_utf8_printable(const std::string& s) {
    return std::none_of(s.begin(), s.end(), [](char ch) {
        const auto c = static_cast<unsigned char>(ch);
        return c >= 0x80 || (c < 0x20 && c != '\n');
    });
}

TEST(SpecJson, TextThatIsNotUtf8NamesTheByteAndShowsItEscaped) {
    // A byte that is not UTF-8 inside a string: nlohmann's message quotes it raw, which no
    // JSON body can carry; ours names line, column and byte offset and shows it as \xNN.
    const std::string bad =
        "{\"version\": 1, \"views\": [{\"name\": \"a\xff"
        "b\"}]}";
    const std::string f = parse_failure(bad);
    EXPECT_EQ(f,
              "t.json:line 1, column 37, byte 36 | not UTF-8: \\xff (a spec is JSON text, "
              "which must be UTF-8)");
    EXPECT_TRUE(all_utf8_printable(f)) << f;
    // A cut sequence shows its bytes; a key is text too; overlong forms and surrogates are
    // not UTF-8 either.
    EXPECT_NE(parse_failure("{\"version\": 1, \"$schema\": \"\xe2\x82\"}")
                  .find("byte 27 | not UTF-8: \\xe2\\x82 "),
              std::string::npos);
    EXPECT_NE(parse_failure("{\"\xfe\": 1}").find("byte 2 | not UTF-8: \\xfe "), std::string::npos);
    EXPECT_NE(parse_failure("{\"version\": 1, \"$schema\": \"\xc0\xaf\"}").find("\\xc0\\xaf"),
              std::string::npos);
    EXPECT_NE(
        parse_failure("{\"version\": 1, \"$schema\": \"\xed\xa0\x80\"}").find("\\xed\\xa0\\x80"),
        std::string::npos);
    // Outside strings too, and on a later line.
    EXPECT_NE(parse_failure("{\"version\": 1,\n \xff}").find("line 2, column 2, byte 16"),
              std::string::npos);
    // A syntax error before the bad byte is the one reported.
    const std::string first = parse_failure("{\"version\": tru, \"$schema\": \"\xff\"}");
    EXPECT_NE(first.find("JSON syntax error"), std::string::npos) << first;
    EXPECT_TRUE(all_utf8_printable(first)) << first;
    // Well-formed UTF-8 (two, three and four bytes) is fine.
    EXPECT_EQ(
        parse_failure("{\"version\": 1, \"$schema\": \"\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80\"}"),
        "");
    // An unknown key with control characters is reported on one line; the pointer keeps
    // RFC 6901's escapes (~0 for '~', ~1 for '/').
    const auto errors = check("{\"version\": 1, \"a/b~c\": 1, \"x\\ny\": 2}");
    ASSERT_EQ(errors.size(), 2u) << joined(errors);
    EXPECT_EQ(errors[0].pointer, "/a~1b~0c");
    EXPECT_EQ(errors[1].pointer, "/x\ny");
    EXPECT_EQ(errors[1].to_string().find('\n'), std::string::npos) << errors[1].to_string();
    EXPECT_EQ(errors[1].to_string().rfind("/x\\ny: unknown key", 0), 0u) << errors[1].to_string();
}

TEST(SpecJson, NumbersBeyondADoubleAreParseErrorsWithAPlace) {
    // nlohmann throws out_of_range (406) without a place: that was a 500 and "internal error".
    EXPECT_EQ(parse_failure("{\"version\": 1,\n \"animation\": {\"l_offset_per_frame\": 1e400}}"),
              "t.json:line 2, column 38, byte 52 | the number 1e400 is too large (numbers must "
              "be finite: at most about 1.8e308)");
    // The first such number, not a tiny one (read as 0) nor one inside a string.
    EXPECT_NE(parse_failure(R"({"version": 1, "a": 1e-400, "b": "1e400", "c": -1e400})")
                  .find("line 1, column 48, byte 47 | the number -1e400 is too large"),
              std::string::npos);
    EXPECT_NE(parse_failure("{\"version\": 1, \"a\": 1" + std::string(400, '0') + "}")
                  .find("byte 20 | the number 1000"),
              std::string::npos);
    EXPECT_NE(parse_failure(R"({"version": 1, "a": 0.000001e+315})").find("byte 20"),
              std::string::npos);
    // 1e-400 is 0, as JSON readers take it; it is then an ordinary value.
    EXPECT_EQ(parse_failure(R"({"version": 1, "a": 1e-400})"), "");
    try {
        parse_render_spec("{\"version\": 1, \"views\": [{\"thickness\": 1e999}]}", "big.json");
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        EXPECT_EQ(e.context(), "big.json:line 1, column 40, byte 39");
    }
}

TEST(SpecJson, ByteCountsRefuseNanInfinityAndOverflow) {
    // "nan" passed a range check written as two comparisons and was cast to uint64.
    for (const char* text : {"nan", "-nan", "NaN", "inf", "-inf", "infinity", "1e400", "nanM",
                             "-5M", "", "M", "12Q", "0x10"}) {
        const std::string spec =
            std::string(R"({"version": 1, "field": {"max_memory": ")") + text + "\"}}";
        const std::string e = only_error(spec);
        EXPECT_EQ(e.rfind("/field/max_memory: expected a byte count", 0), 0u) << text << ": " << e;
    }
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"max_memory": "2T"}})"),
              "/field/max_memory: \"2T\" is not in [1M, 1T] (1048576 to 1099511627776 bytes)");
    EXPECT_EQ(only_error(R"({"version": 1, "field": {"max_memory": 1e300}})"),
              "/field/max_memory: 1e+300 is not in [1M, 1T] (1048576 to 1099511627776 bytes)");
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1, "field": {"max_memory": 8388608.0}})", &spec).empty());
    EXPECT_EQ(spec.field.max_memory, 8388608u);
    ASSERT_TRUE(check(R"({"version": 1, "field": {"max_memory": "1T"}})", &spec).empty());
    EXPECT_EQ(spec.field.max_memory, std::uint64_t(1) << 40);
    ASSERT_TRUE(check(R"({"version": 1, "field": {"max_memory": "1.5g"}})", &spec).empty());
    EXPECT_EQ(spec.field.max_memory, std::uint64_t(3) << 29);
}

using SpecFile = test_support::ScratchDirTest;

TEST_F(SpecFile, AMissingSpecFileOrAFolderIsABadArgument) {
    for (const std::string& path : {(dir_ / "nope.json").string(), dir_.string()}) {
        try {
            read_render_spec(path);
            FAIL() << path;
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument) << e.what();
            EXPECT_EQ(e.context(), path);
        }
    }
}

// Specs that between them select every variant (lines source, initial set, integrator, view
// mode, lighting, appearance kind, camera given or not).
std::vector<std::string> variant_specs() {
    return {
        R"({"version": 1})",
        R"({"version": 1, "lines": {"initial": "seeds", "seeds": [[0.5, 0.5, 0.5]]}})",
        R"({"version": 1, "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]],
            "integration": {"integrator": "rk4"}}})",
        R"({"version": 1, "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]],
            "integration": {"integrator": "rk4-angle"}}})",
        R"({"version": 1, "lines": {"source": "file", "file": "lines.vtk"}})",
        R"({"version": 1, "views": [{"mode": "coherence_slice"}]})",
        R"({"version": 1, "views": [{"mode": "coherence_slice", "slice": {"position": 0.2}}]})",
        R"({"version": 1, "views": [{"mode": "coherence_volume"}]})",
        R"({"version": 1, "views": [{"mode": "blend", "lighting": true}]})",
        R"({"version": 1, "views": [{"camera": {"eye": [0, -2, 1], "target": [0.5, 0.5, 0.5]},
            "clip_planes": [{"normal": [1, 0, 0], "offset": -0.5}],
            "appearance": {"file": "t.raw", "dims": [32, 32, 64]}}]})",
        R"({"version": 1, "views": [{"appearance": {"file": "t.nrrd"}}]})",
        R"({"version": 1, "field": "data/flow.vti", "output": {"coherence_vti": true,
            "trace_vti": true, "exr": true}})",
        R"({"version": 1, "field": {"source": "data/flow.vtu", "resample": {"dims": [32, 32, 8]}}})",
        R"({"version": 1, "field": {"source": "builtin:tornado:32", "times": [0, 5, 10]},
            "animation": {"time": "steps", "frames_per_step": 2}})",
        R"({"version": 1, "field": {"series": "data/flow_*.vti", "times": [0, 1]},
            "lines": {"temporal": "independent"},
            "animation": {"time": {"from": 0, "to": 1}, "frames": 4}})",
        R"({"version": 1, "field": {"series": ["a.vti", "b.vti"]},
            "animation": {"time": {"from": 0, "to": 1}}})",
        R"({"version": 1, "field": {"series": "run.pvd"}})",
        R"({"version": 1, "field": "builtin:translating_vortex:16", "lines": {"source": "pathlines",
            "seeds": [[0, 0, 0]], "release_time": 1, "duration": 2,
            "integration": {"direction": "forward"}}})",
        R"({"version": 1, "lines": {"source": "pathlines",
            "integration": {"direction": "forward"}}})",
        R"({"version": 1, "output": {"video": {}}})",
        R"({"version": 1, "output": {"video": {"format": "webm"}, "frames": false}})",
    };
}

TEST(SpecJson, NrrdAppearanceTakesItsDimsFromTheHeader) {
    RenderSpec spec;
    ASSERT_TRUE(
        check(R"({"version": 1, "views": [{"appearance": {"file": "t.nrrd"}}]})", &spec).empty());
    EXPECT_EQ(spec.views[0].appearance.file, "t.nrrd");
    EXPECT_EQ(spec.views[0].appearance.file_dims, (Dims{0, 0, 0}));
    EXPECT_EQ(resolved_spec_json(spec)["views"][0]["appearance"], Json({{"file", "t.nrrd"}}));
    // dims may still be given (check_spec_files compares them with the header).
    ASSERT_TRUE(check(R"({"version": 1, "views": [{"appearance": {"file": "a/T.NHDR",
        "dims": [4, 4, 8]}}]})",
                      &spec)
                    .empty());
    EXPECT_EQ(spec.views[0].appearance.file_dims, (Dims{4, 4, 8}));
    EXPECT_EQ(resolved_spec_json(spec)["views"][0]["appearance"]["dims"], Json({4, 4, 8}));
    // Given dims are range-checked as for raw files; raw files still need them.
    const std::string e = only_error(
        R"({"version": 1, "views": [{"appearance": {"file": "t.nrrd", "dims": [0, 4, 8]}}]})");
    EXPECT_EQ(e.rfind("/views/0/appearance/dims", 0), 0u) << e;
    const std::string raw =
        only_error(R"({"version": 1, "views": [{"appearance": {"file": "t.raw"}}]})");
    EXPECT_EQ(raw.rfind("/views/0/appearance/dims: missing", 0), 0u) << raw;
    EXPECT_NE(raw.find(".nrrd"), std::string::npos) << raw;
}

class SpecFiles : public test_support::ScratchDirTest {
protected:
    // A spec whose one view uses `appearance` (a JSON object), with paths in the scratch folder.
    RenderSpec spec_with(const std::string& appearance) {
        RenderSpec spec;
        const auto errors =
            check(R"({"version": 1, "views": [{"appearance": )" + appearance + "}]}", &spec);
        EXPECT_TRUE(errors.empty()) << joined(errors);
        resolve_spec_paths(&spec, dir_.string());
        return spec;
    }
};

TEST_F(SpecFiles, NrrdAppearanceHeadersAreCheckedAgainstDims) {
    std::string texels(4 * 4 * 4 * 8, '\x80');
    write("t.nrrd",
          "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 4 4 4 8\nencoding: raw\n\n" + texels);
    EXPECT_TRUE(check_spec_files(spec_with(R"({"file": "t.nrrd"})")).empty());
    EXPECT_TRUE(check_spec_files(spec_with(R"({"file": "t.nrrd", "dims": [4, 4, 8]})")).empty());

    auto errors = check_spec_files(spec_with(R"({"file": "t.nrrd", "dims": [4, 8, 4]})"));
    ASSERT_EQ(errors.size(), 1u) << joined(errors);
    EXPECT_EQ(errors[0].pointer, "/views/0/appearance/dims");
    EXPECT_NE(errors[0].message.find("[4, 8, 4] disagrees"), std::string::npos)
        << errors[0].message;
    EXPECT_NE(errors[0].message.find("says [4, 4, 8]"), std::string::npos) << errors[0].message;

    // A header the texture reader refuses: the error is at the file, naming its line.
    write("two.nhdr", "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 2 4 4 8\nencoding: raw\n");
    errors = check_spec_files(spec_with(R"({"file": "two.nhdr"})"));
    ASSERT_EQ(errors.size(), 1u) << joined(errors);
    EXPECT_EQ(errors[0].pointer, "/views/0/appearance/file");
    EXPECT_NE(errors[0].message.find("two.nhdr:line 4"), std::string::npos) << errors[0].message;

    // Raw textures are still checked by size.
    write("t.raw", texels);
    EXPECT_TRUE(check_spec_files(spec_with(R"({"file": "t.raw", "dims": [4, 4, 8]})")).empty());
    EXPECT_EQ(pointers(check_spec_files(spec_with(R"({"file": "t.raw", "dims": [4, 4, 4]})"))),
              std::set<std::string>{"/views/0/appearance/file"});
}

TEST(SpecJson, RoundTrip) {
    std::vector<std::string> texts = variant_specs();
    for (const auto& p : example_paths()) texts.push_back(read_text(p));
    for (const auto& text : texts) {
        RenderSpec spec;
        const auto errors = check(text, &spec);
        ASSERT_TRUE(errors.empty()) << text << "\n" << joined(errors);
        const Json once = resolved_spec_json(spec);
        RenderSpec again;
        const std::string text2 = format_spec_json(once);
        EXPECT_EQ(Json::parse(text2), once);
        const auto errors2 = check(text2, &again);
        ASSERT_TRUE(errors2.empty()) << text2 << "\n" << joined(errors2);
        EXPECT_EQ(resolved_spec_json(again), once) << text;
    }
}

TEST(SpecJson, EveryExampleParses) {
    const auto paths = example_paths();
    EXPECT_GE(paths.size(), 10u);
    for (const auto& path : paths) {
        SCOPED_TRACE(path);
        RenderSpec spec;
        ASSERT_NO_THROW(spec = read_render_spec(path));
        EXPECT_TRUE(check_spec_files(spec).empty()) << joined(check_spec_files(spec));
        // Every example uses a builtin field, so its box is known here.
        ASSERT_TRUE(is_builtin_name(spec.field.source));
        const Box box = load_analytic_field(spec.field.source)->bounds();
        const auto errors = resolve_field_box(&spec, box, {48, 48, 48});
        EXPECT_TRUE(errors.empty()) << joined(errors);
        // What the docs show draws without a warning (tubes thinner than a trace voxel...).
        EXPECT_TRUE(spec_warnings(spec, &box).empty()) << joined(spec_warnings(spec, &box));
        for (const ViewSpec& v : spec.views) EXPECT_TRUE(v.camera_given);
    }
}

TEST(SpecJson, RelativePathsFollowTheSpecFile) {
    const RenderSpec spec = read_render_spec(kDocs + "/examples/lines_from_file.json");
    EXPECT_EQ(spec.lines.file,
              (fs::path(kDocs) / "examples" / "tornado_lines.vtk").lexically_normal().string());
    RenderSpec s;
    s.field.source = "flow.vti";
    s.views[0].appearance.file = "/abs/t.raw";
    resolve_spec_paths(&s, "specs");
    EXPECT_EQ(s.field.source, "specs/flow.vti");
    EXPECT_EQ(s.views[0].appearance.file, "/abs/t.raw");
}

TEST(SpecJson, FieldBoxFillsDefaultsAndChecks) {
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1, "lines": {"source": "seeds",
        "seeds": [[0.5, 0.5, 0.5], [2, 0, 0]]},
        "views": [{"camera": {"fov_deg": 30}, "thickness": 5},
                  {"mode": "coherence_slice", "slice": {"axis": "x"}}]})",
                      &spec)
                    .empty());
    const Box box{{0, 0, 0}, {1, 2, 3}};
    const auto errors = resolve_field_box(&spec, box, {2, 3, 4});
    EXPECT_EQ(pointers(errors), (std::set<std::string>{"/lines/seeds/1", "/views/0/thickness"}))
        << joined(errors);
    const Camera expected = default_camera(box, view_framing(spec, spec.views[0]));
    EXPECT_TRUE(spec.views[0].camera_given);
    EXPECT_EQ(spec.views[0].view.camera.eye, expected.eye);
    EXPECT_EQ(spec.views[0].view.camera.fov_deg, 30);  // the spec's fov kept
    EXPECT_TRUE(spec.views[1].slice_position_given);
    EXPECT_EQ(spec.views[1].view.slice_position, 0.5);  // the box's centre along x
}

TEST(SpecJson, SlicePositionsInPercentOfTheBoxResolveToWorldCoordinates) {
    RenderSpec spec;
    ASSERT_TRUE(check(R"({"version": 1, "views": [
        {"mode": "coherence_slice", "slice": {"axis": "y", "position": "25%"}},
        {"mode": "coherence_slice", "slice": {"axis": "x", "position": "100 %"}},
        {"mode": "coherence_slice", "slice": {"axis": "y", "position": 5200003.5}}]})",
                      &spec)
                    .empty());
    const auto before = resolved_spec_json(spec);
    EXPECT_EQ(before["views"][0]["slice"]["position"], "25%");
    RenderSpec again;
    ASSERT_TRUE(check(before.dump(), &again).empty());
    EXPECT_EQ(resolved_spec_json(again), before);

    const Box box{{4.5e6, 5.2e6, 0}, {4.5e6 + 7, 5.2e6 + 8, 255}};
    ASSERT_TRUE(resolve_field_box(&spec, box, {8, 9, 256}).empty());
    EXPECT_EQ(spec.views[0].view.slice_position, 5.2e6 + 2);
    EXPECT_EQ(spec.views[1].view.slice_position, 4.5e6 + 7);  // exactly the high face
    const auto after = resolved_spec_json(spec);
    EXPECT_EQ(after["views"][0]["slice"]["position"], 5.2e6 + 2);  // the world value used
    EXPECT_EQ(spec.views[2].view.slice_position, 5200003.5);
    // A world z of 300 is outside [0, 255].
    RenderSpec outside;
    ASSERT_TRUE(check(R"({"version": 1, "views": [
        {"mode": "coherence_slice", "slice": {"position": 300}}]})",
                      &outside)
                    .empty());
    EXPECT_EQ(pointers(resolve_field_box(&outside, box, {8, 9, 256})),
              (std::set<std::string>{"/views/0/slice/position"}));

    for (const char* bad : {R"("120%")", R"("-1%")", R"("5 cells")", R"("half")", R"("nan%")"}) {
        SCOPED_TRACE(bad);
        RenderSpec s;
        const auto errors = check(std::string(R"({"version": 1, "views": [{"mode":
            "coherence_slice", "slice": {"position": )") +
                                      bad + "}}]}",
                                  &s);
        EXPECT_EQ(pointers(errors), (std::set<std::string>{"/views/0/slice/position"}))
            << joined(errors);
    }
}

TEST(SpecJson, LengthsRelativeToTheBoxResolveToWorldUnits) {
    // A box of 7 x 7 x 255 (8 x 8 x 256 samples, spacing 1): the trace volume's 128 is its z.
    RenderSpec spec;
    ASSERT_TRUE(
        check(R"({"version": 1, "lines": {"source": "seeds", "seeds": [[4500001, 5200001, 1]],
        "integration": {"max_length": "40 cells"}},
        "views": [{"thickness": "1%", "clip_planes": [{"normal": [0, 0, 2], "offset": "10 voxels"}]},
                  {"mode": "coherence_slice", "distance_scale": "2 voxels"}]})",
              &spec)
            .empty());
    // Before the box is known the resolved spec says what was given.
    const auto before = resolved_spec_json(spec);
    EXPECT_EQ(before["views"][0]["thickness"], "1%");
    EXPECT_EQ(before["views"][0]["fade"], "0%");
    EXPECT_EQ(before["views"][0]["clip_planes"][0]["offset"], "10 voxels");
    EXPECT_EQ(before["volumes"]["trace"], 128);
    RenderSpec again;
    ASSERT_TRUE(check(before.dump(), &again).empty());
    EXPECT_EQ(resolved_spec_json(again), before);

    const Box box{{4.5e6, 5.2e6, 0}, {4.5e6 + 7, 5.2e6 + 7, 255}};
    ASSERT_TRUE(resolve_field_box(&spec, box, {8, 8, 256}).empty());
    EXPECT_EQ(spec.volumes.trace, (Dims{4, 4, 128}));  // round(127 * 7 / 255) + 1
    const double diagonal = length(box.size());
    EXPECT_DOUBLE_EQ(spec.views[0].view.thickness, diagonal / 100);
    EXPECT_DOUBLE_EQ(spec.views[0].view.fade, 0);
    // 10 voxels of 255 / 127 above the centre (z = 127.5): keeps z >= 127.5 - 20.08.
    const ClipPlane& plane = spec.views[0].view.clip_planes[0];
    EXPECT_NEAR(plane.offset, 10 * 255.0 / 127 - 127.5, 1e-9);
    EXPECT_DOUBLE_EQ(spec.views[1].view.distance_scale, 2.0);  // the field's grid: cells of 1
    EXPECT_DOUBLE_EQ(spec.lines.integration.max_length, 40.0);
    // Echoed in world units, and resolving again changes nothing.
    const auto after = resolved_spec_json(spec);
    EXPECT_DOUBLE_EQ(after["views"][0]["thickness"].get<double>(), diagonal / 100);
    EXPECT_EQ(after["volumes"]["trace"], nlohmann::ordered_json::array({4, 4, 128}));
    ASSERT_TRUE(resolve_field_box(&spec, box, {8, 8, 256}).empty());
    EXPECT_EQ(resolved_spec_json(spec), after);

    // The defaults: 1.25 trace voxels, fade 0 (a hard edge), distance scale 5% of the diagonal.
    RenderSpec d;
    ASSERT_TRUE(check(R"({"version": 1, "views": [{}, {"mode": "blend"}]})", &d).empty());
    const Box unit{{0, 0, 0}, {1e-5, 1e-5, 1e-5}};
    ASSERT_TRUE(resolve_field_box(&d, unit, {32, 32, 32}).empty());
    EXPECT_EQ(d.volumes.trace, (Dims{128, 128, 128}));
    EXPECT_DOUBLE_EQ(d.views[0].view.thickness, 1.25e-5 / 127);
    EXPECT_DOUBLE_EQ(d.views[0].view.fade, 0);
    EXPECT_DOUBLE_EQ(d.views[1].view.distance_scale, 0.05 * length(unit.size()));

    // Bad lengths name their pointer and the units the key takes.
    const auto errors = check(R"({"version": 1, "views": [{"thickness": "2 cells",
        "fade": "3 voxels"}, {"thickness": "-1%"}, {"thickness": "1.5voxels", "fade": "2 voxels"}],
        "lines": {"integration": {"max_length": "3 voxels"}}})");
    EXPECT_EQ(pointers(errors),
              (std::set<std::string>{"/views/0/thickness", "/views/1/thickness", "/views/2/fade",
                                     "/lines/integration/max_length"}))
        << joined(errors);
    EXPECT_NE(joined(errors).find("\"N%\" or \"N voxels\""), std::string::npos) << joined(errors);
}

TEST(SpecJson, JsonOverloadAndNull) {
    const nlohmann::json j = nlohmann::json::parse(R"({"version": 1, "animation": {"frames": 3}})");
    RenderSpec spec;
    EXPECT_TRUE(check_render_spec(j, &spec).empty());
    EXPECT_EQ(spec.animation.frames, 3);
    EXPECT_TRUE(check_render_spec(j, nullptr).empty());
}

TEST(SpecJson, SpecPageShowsEveryExampleAndKey) {
    const std::string page = read_text(kDocs + "/spec.md");
    for (const auto& path : example_paths()) {
        std::string body = read_text(path);
        while (!body.empty() && body.back() == '\n') body.pop_back();
        EXPECT_NE(page.find("```json\n" + body + "\n```"), std::string::npos)
            << path << " is not shown verbatim in docs/spec.md";
    }
    // Every key of the schema has a row (or a mention) in backticks.
    const Json root = Json::parse(read_text(kDocs + "/render-spec.schema.json"));
    std::function<void(const Json&)> keys = [&](const Json& n) {
        if (n.is_object()) {
            if (n.contains("properties")) {
                for (auto it = n["properties"].begin(); it != n["properties"].end(); ++it)
                    EXPECT_NE(page.find("`" + it.key() + "`"), std::string::npos)
                        << it.key() << " is not documented in docs/spec.md";
            }
            for (auto it = n.begin(); it != n.end(); ++it) keys(it.value());
        } else if (n.is_array()) {
            for (const Json& e : n) keys(e);
        }
    };
    keys(root);
}

// ---- The schema ------------------------------------------------------------------------------

class Schema {
public:
    explicit Schema(Json root) : root_(std::move(root)) {}

    // The subschemas a node stands for: itself (after $ref) and its oneOf/anyOf/allOf branches.
    std::vector<const Json*> branches(const Json& node) const {
        std::vector<const Json*> out;
        const Json* n = &node;
        if (n->contains("$ref"))
            n = &root_.at(Json::json_pointer(n->at("$ref").get<std::string>().substr(1)));
        out.push_back(n);
        for (const char* k : {"oneOf", "anyOf", "allOf"}) {
            if (!n->contains(k)) continue;
            for (const Json& b : n->at(k)) {
                const auto sub = branches(b);
                out.insert(out.end(), sub.begin(), sub.end());
            }
        }
        return out;
    }
    std::vector<const Json*> property(const Json& node, const std::string& key) const {
        std::vector<const Json*> out;
        for (const Json* b : branches(node))
            if (b->contains("properties") && b->at("properties").contains(key))
                out.push_back(&b->at("properties").at(key));
        return out;
    }
    std::vector<const Json*> items(const Json& node) const {
        std::vector<const Json*> out;
        for (const Json* b : branches(node))
            if (b->contains("items") && b->at("items").is_object()) out.push_back(&b->at("items"));
        return out;
    }

    // Walks a resolved spec: every key must be a property; collects the key paths ("/views/*/
    // thickness") and, where `defaults` (the paths the input did not set, nor any of their
    // parents), checks the schema's "default" against the value.
    void walk(const Json& value, const Json& node, const std::string& path,
              const std::set<std::string>* defaults, std::set<std::string>* seen,
              std::vector<std::string>* problems) const {
        if (value.is_object()) {
            for (auto it = value.begin(); it != value.end(); ++it) {
                const std::string p = path + "/" + it.key();
                const auto props = property(node, it.key());
                if (props.empty()) {
                    problems->push_back(p + ": not in the schema");
                    continue;
                }
                seen->insert(p);
                for (const Json* s : props) {
                    if (defaults && is_default(p, *defaults) && s->contains("default") &&
                        s->at("default") != it.value()) {
                        problems->push_back(p + ": schema default " + s->at("default").dump() +
                                            ", parser " + it.value().dump());
                    }
                    walk(it.value(), *s, p, defaults, seen, problems);
                }
            }
        } else if (value.is_array()) {
            for (const Json* s : items(node))
                for (const Json& e : value) walk(e, *s, path + "/*", defaults, seen, problems);
        }
    }

    // Every property path the schema declares.
    void declared(const Json& node, const std::string& path, std::set<std::string>* out) const {
        for (const Json* b : branches(node)) {
            if (b->contains("properties")) {
                for (auto it = b->at("properties").begin(); it != b->at("properties").end(); ++it) {
                    out->insert(path + "/" + it.key());
                    declared(it.value(), path + "/" + it.key(), out);
                }
            }
            if (b->contains("items") && b->at("items").is_object())
                declared(b->at("items"), path + "/*", out);
        }
    }

    // Paths the input gave ("/views/*/mode"), so that their values are not defaults.
    static void given(const Json& v, const std::string& path, std::set<std::string>* out) {
        if (v.is_object()) {
            for (auto it = v.begin(); it != v.end(); ++it) {
                out->insert(path + "/" + it.key());
                given(it.value(), path + "/" + it.key(), out);
            }
        } else if (v.is_array()) {
            for (const Json& e : v) given(e, path + "/*", out);
        }
    }
    static bool is_default(const std::string& path, const std::set<std::string>& given) {
        for (std::size_t end = path.size(); end != std::string::npos && end > 0;
             end = path.rfind('/', end - 1)) {
            if (given.count(path.substr(0, end))) return false;
        }
        return true;
    }

private:
    Json root_;
};

TEST(SpecJson, SchemaCoversEveryKey) {
    const Json root = Json::parse(read_text(kDocs + "/render-spec.schema.json"));
    ASSERT_EQ(root["$schema"], "https://json-schema.org/draft/2020-12/schema");
    const Schema schema(root);
    std::set<std::string> seen;
    std::vector<std::string> problems;
    for (const auto& text : variant_specs()) {
        RenderSpec spec;
        ASSERT_TRUE(check(text, &spec).empty()) << text;
        // The variant specs set little beyond what selects a variant: the rest are defaults.
        std::set<std::string> given;
        Schema::given(Json::parse(text), "", &given);
        schema.walk(resolved_spec_json(spec), root, "", &given, &seen, &problems);
    }
    for (const auto& p : example_paths()) {
        RenderSpec spec;
        ASSERT_TRUE(check(read_text(p), &spec).empty()) << p;
        schema.walk(resolved_spec_json(spec), root, "", nullptr, &seen, &problems);
    }
    for (const auto& p : problems) ADD_FAILURE() << p;

    // And the other way: the schema declares nothing the parser does not write back ($schema
    // is for editors and is not echoed).
    std::set<std::string> declared;
    schema.declared(root, "", &declared);
    declared.erase("/$schema");
    for (const auto& d : declared) EXPECT_TRUE(seen.count(d)) << d << ": in the schema only";
}

TEST(SpecJson, SchemaForbidsUnknownKeys) {
    // "additionalProperties": false on every object, so an editor flags typos as we do.
    const Json root = Json::parse(read_text(kDocs + "/render-spec.schema.json"));
    std::vector<std::string> loose;
    std::function<void(const Json&, const std::string&)> visit = [&](const Json& n,
                                                                     const std::string& p) {
        if (n.is_object()) {
            if (n.contains("properties") && n.value("additionalProperties", true) != false)
                loose.push_back(p);
            for (auto it = n.begin(); it != n.end(); ++it) {
                // An "if" matches a partial object on purpose.
                if (it.key() != "if") visit(it.value(), p + "/" + it.key());
            }
        } else if (n.is_array()) {
            for (std::size_t i = 0; i < n.size(); ++i) visit(n[i], p + "/" + std::to_string(i));
        }
    };
    visit(root, "");
    EXPECT_TRUE(loose.empty()) << loose.front();
}

}  // namespace
}  // namespace tracevol
