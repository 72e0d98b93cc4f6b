// End-to-end: what the frames stage spends before its first pixel. report.json names each part
// (the GL context, made on a thread during the CPU stages; each shader variant the views draw
// with, and only those; the uploads; the first frame), and Mesa's shader cache lives in a
// folder under the cache dir: cold the first time, warm for the second render of the spec.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/e2e/e2e_support.h"

namespace {

namespace fs = std::filesystem;
using tracevol::e2e::Result;
using tracevol::e2e::slurp;
using tracevol::e2e::work_dir;

// Lit trace views with hard edges (the default: with the surface search) and with a fade wider
// than a ray step of the 128^3 trace volume (0.5 / 127), a coherence slice: three variants.
std::string views_spec(const fs::path& dir) {
    const fs::path p = dir / "views.json";
    std::ofstream(p) << R"({"version": 1, "field": "builtin:tornado:16",
        "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
        "views": [{"name": "lit", "mode": "trace", "lighting": true},
                  {"name": "soft", "mode": "trace", "lighting": true, "thickness": 0.012,
                   "fade": 0.006},
                  {"name": "slice", "mode": "coherence_slice"}],
        "output": {"width": 24, "height": 16, "png": true}})";
    return p.string();
}

// The frames stage's "parts" from a render of `spec` into `out` with the cache in `cache`.
nlohmann::json render_parts(const std::string& spec, const fs::path& out, const fs::path& cache) {
    const Result r = tracevol::e2e::tracevol("render " + spec + " --quiet --out " + out.string() +
                                             " --cache-dir " + cache.string());
    EXPECT_EQ(r.status, 0) << r.out << r.err;
    const auto j = nlohmann::json::parse(slurp(out / "report.json"));
    for (const auto& s : j["stages"])
        if (s["name"] == "frames") return s["parts"];
    ADD_FAILURE() << "no frames stage: " << j.dump(2);
    return {};
}

class FirstFrame : public ::testing::Test {
protected:
    void SetUp() override {
        for (const char* v : {"MESA_SHADER_CACHE_DIR", "MESA_GLSL_CACHE_DIR",
                              "MESA_SHADER_CACHE_DISABLE", "TRACEVOL_CACHE_DIR"}) {
            if (const char* x = std::getenv(v)) saved_.emplace_back(v, x);
            ::unsetenv(v);
        }
    }
    void TearDown() override {
        for (const char* v : {"MESA_SHADER_CACHE_DIR", "MESA_GLSL_CACHE_DIR", "TRACEVOL_CACHE_DIR"})
            ::unsetenv(v);
        for (const auto& [k, x] : saved_) ::setenv(k.c_str(), x.c_str(), 1);
    }
    std::vector<std::pair<std::string, std::string>> saved_;
};

TEST_F(FirstFrame, TheReportNamesEachPartAndOnlyTheViewsVariants) {
    const fs::path dir = work_dir();
    const nlohmann::json p = render_parts(views_spec(dir), dir / "out", dir / "cache");
    ASSERT_TRUE(p.is_object()) << p.dump();
    EXPECT_TRUE(p["context_on_thread"].get<bool>());
    EXPECT_GT(p["context_seconds"].get<double>(), 0.0);
    EXPECT_GE(p["waited_seconds"].get<double>(), 0.0);
    // Each compiled ahead (none again in the frames stage, which would add an entry).
    ASSERT_EQ(p["compile"].size(), 3u) << p.dump(2);
    EXPECT_EQ(p["compile"][0]["variant"], "trace lit sharp");
    EXPECT_EQ(p["compile"][1]["variant"], "trace lit");
    EXPECT_EQ(p["compile"][2]["variant"], "coherence_slice");
    for (const auto& c : p["compile"]) EXPECT_GT(c["seconds"].get<double>(), 0.0);
    EXPECT_GT(p["upload_seconds"].get<double>(), 0.0);
    EXPECT_GT(p["first_frame_seconds"].get<double>(), 0.0);
    EXPECT_GE(p["staging_seconds"].get<double>(), 0.0);
    EXPECT_GE(p["appearance_seconds"].get<double>(), 0.0);
}

TEST_F(FirstFrame, ASecondRenderFindsTheShaderCacheWarmAndTheSameFrames) {
    const fs::path dir = work_dir();
    const std::string spec = views_spec(dir);
    const fs::path cache = dir / "cache";
    const nlohmann::json cold = render_parts(spec, dir / "a", cache);
    EXPECT_EQ(cold["shader_cache"]["folder"], "tracevol") << cold.dump(2);
    EXPECT_EQ(cold["shader_cache"]["files_before"], 0);
    EXPECT_FALSE(cold["shader_cache"]["warm"].get<bool>());
    // Mesa wrote what it compiled into the folder under the cache dir.
    std::size_t files = 0;
    for (const auto& e : fs::recursive_directory_iterator(cache / "mesa-shaders"))
        files += e.is_regular_file();
    EXPECT_GT(files, 0u);
    const nlohmann::json warm = render_parts(spec, dir / "b", cache);
    EXPECT_TRUE(warm["shader_cache"]["warm"].get<bool>()) << warm.dump(2);
    EXPECT_GT(warm["shader_cache"]["files_before"].get<int>(), 0);
    // Neither the cache nor the context's thread changes a byte.
    for (const char* f :
         {"frames/frame_0000_lit.png", "frames/frame_0000_soft.png", "frames/frame_0000_slice.png"})
        EXPECT_EQ(slurp(dir / "a" / f), slurp(dir / "b" / f)) << f;
}

// --no-cache on a machine whose artifact cache was never made: Mesa makes only the last level
// of its folder, so without tracevol making the parents it rendered with no cache (and said so
// on stderr) at every run.
TEST_F(FirstFrame, ANoCacheRenderOnAFreshMachineStillKeepsMesasShaders) {
    const fs::path dir = work_dir();
    const fs::path home = dir / "fresh" / "tracevol";
    ::setenv("TRACEVOL_CACHE_DIR", home.c_str(), 1);
    const Result r = tracevol::e2e::tracevol("render " + views_spec(dir) +
                                             " --quiet --no-cache --out " + (dir / "out").string());
    ASSERT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_EQ(r.err.find("shader cache"), std::string::npos) << r.err;
    std::size_t files = 0;
    for (const auto& e : fs::recursive_directory_iterator(home / "mesa-shaders"))
        files += e.is_regular_file();
    EXPECT_GT(files, 0u);
    // The stages' artifacts are not cached: only Mesa's folder is there.
    std::size_t entries = 0;
    for (const auto& e : fs::directory_iterator(home))
        entries += e.path().filename() != "mesa-shaders";
    EXPECT_EQ(entries, 0u);
}

TEST_F(FirstFrame, AFolderTheUserNamesIsKept) {
    const fs::path dir = work_dir();
    ::setenv("MESA_SHADER_CACHE_DIR", (dir / "mine").c_str(), 1);
    const nlohmann::json p = render_parts(views_spec(dir), dir / "out", dir / "cache");
    EXPECT_EQ(p["shader_cache"]["folder"], "user") << p.dump(2);
    EXPECT_FALSE(fs::exists(dir / "cache" / "mesa-shaders"));
    EXPECT_TRUE(fs::exists(dir / "mine"));
}

}  // namespace
