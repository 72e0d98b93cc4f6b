// Several `tracevol render` processes at once on one artifact cache (as a cluster's tasks on
// a shared filesystem): one builds each artifact, the others wait and read it whole, and every
// process's frames are the same bytes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "tests/e2e/e2e_support.h"

namespace tracevol::e2e {
namespace {

namespace fs = std::filesystem;

TEST(CacheConcurrency, FourRendersAtOnceBuildEachArtifactOnceAndAgree) {
    const fs::path dir = work_dir();
    const fs::path spec = dir / "spec.json";
    std::ofstream(spec) << R"({"version": 1, "field": "builtin:tornado:24",
        "lines": {"source": "automatic", "max_lines": 12},
        "volumes": {"coherence": 20, "trace": 32},
        "views": [{"mode": "trace", "thickness": 0.03, "lighting": true}],
        "animation": {"frames": 2},
        "output": {"width": 48, "height": 36}})";
    constexpr int kProcesses = 4;
    std::vector<Result> results(kProcesses);
    std::vector<std::thread> threads;
    for (int i = 0; i < kProcesses; ++i)
        threads.emplace_back([&, i] {
            results[std::size_t(i)] =
                tracevol("render " + spec.string() + " --quiet --threads 1 --cache-dir " +
                         (dir / "cache").string() + " --out " +
                         (dir / ("out" + std::to_string(i))).string());
        });
    for (std::thread& t : threads) t.join();
    std::map<std::string, int> built;  // stage -> processes that computed it
    for (int i = 0; i < kProcesses; ++i) {
        ASSERT_EQ(results[std::size_t(i)].status, 0) << results[std::size_t(i)].err;
        const fs::path out = dir / ("out" + std::to_string(i));
        const auto report = nlohmann::json::parse(slurp(out / "report.json"));
        for (const auto& s : report["stages"])
            if (s["run"] && !s["cached"]) ++built[s["name"]];
        for (const char* f : {"frame_0000.png", "frame_0001.png"})
            EXPECT_EQ(slurp(out / "frames" / f), slurp(dir / "out0" / "frames" / f)) << f;
    }
    EXPECT_EQ(built["lines"], 1);
    EXPECT_EQ(built["trace_volume"], 1);
    EXPECT_EQ(built["normals"], 1);
    for (const auto& e : fs::directory_iterator(dir / "cache"))
        EXPECT_NE(e.path().filename().string()[0], '.') << "left behind: " << e.path();
}

}  // namespace
}  // namespace tracevol::e2e
