#include "jobs/pipeline/pipeline.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "core/util/error.h"
#include "jobs/spec/spec_json.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

RenderSpec small_spec() {
    return parse_render_spec(R"({"version": 1, "field": "builtin:tornado:24",
        "lines": {"source": "automatic", "k_initial": 200, "k_min": 200, "k_max": 600},
        "volumes": {"trace": 32},
        "views": [{"mode": "trace", "thickness": 0.03}],
        "output": {"width": 32, "height": 24}})",
                             "test");
}

fs::path out_dir(const char* name) {
    const fs::path d = fs::temp_directory_path() / (std::string("tracevol_pipeline_") + name + "_" +
                                                    std::to_string(::getpid()));
    fs::remove_all(d);
    return d;
}

TEST(Pipeline, RunsOnlyTheStagesTheSpecNeeds) {
    PipelineOptions o;
    o.out_dir = out_dir("stages").string();
    o.backend = "osmesa";
    const PipelineResult r = run_pipeline(small_spec(), o);
    std::map<std::string, StageReport> by_name;
    for (const StageReport& s : r.stages) by_name[s.name] = s;
    EXPECT_TRUE(by_name["lines"].run);
    EXPECT_TRUE(by_name["coherence"].run);  // automatic seeding builds it
    EXPECT_TRUE(by_name["trace_volume"].run);
    EXPECT_FALSE(by_name["normals"].run);  // no view is lit
    EXPECT_EQ(by_name["normals"].why, "no view is lit");
    EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / "frames" / "frame_0000.png"));
    EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / "report.json"));
}

TEST(Pipeline, ALinesOnlyJobMakesNoVolumesAndNoGlContext) {
    PipelineOptions o;
    o.out_dir = out_dir("lines_only").string();
    const PipelineResult r =
        run_pipeline(parse_render_spec(R"({"version": 1, "field": "builtin:tornado:24",
            "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.2], [0.3, 0.6, 0.5]]},
            "output": {"png": false, "lines_vtk": true}})",
                                       "lines-only"),
                     o);
    for (const StageReport& s : r.stages) {
        const bool expected = s.name == "field" || s.name == "lines" || s.name == "outputs";
        EXPECT_EQ(s.run, expected) << s.name << ": " << s.why;
    }
    EXPECT_TRUE(fs::exists(fs::path(o.out_dir) / "lines.vtk"));
    EXPECT_FALSE(fs::exists(fs::path(o.out_dir) / "frames"));
    EXPECT_NE(r.report_json.find("\"backend\": \"\""), std::string::npos);  // no GL context
}

TEST(Pipeline, CancellingStopsTheSeedingLoopAndWritesNoReport) {
    std::atomic<bool> cancel{false};
    PipelineOptions o;
    o.out_dir = out_dir("cancel").string();
    o.cancel = &cancel;
    o.progress = [&](const PipelineProgress& p) {
        if (p.stage == "lines") cancel = true;  // as a server would from another thread
    };
    try {
        run_pipeline(small_spec(), o);
        FAIL() << "not cancelled";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
    }
    EXPECT_FALSE(fs::exists(fs::path(o.out_dir) / "report.json"));
}

TEST(Pipeline, RefusesSpecsAboveTheMemoryLimit) {
    PipelineOptions o;
    o.out_dir = out_dir("memory").string();
    o.memory_limit = 1 << 20;
    try {
        run_pipeline(small_spec(), o);
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded);
        EXPECT_NE(std::string(e.what()).find("MiB"), std::string::npos);
    }
}

}  // namespace
}  // namespace tracevol
