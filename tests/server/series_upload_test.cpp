// A series uploaded to the real `tracevol serve` on loopback: its files as 'series' parts, named
// by the spec's glob (numeric order) or a .pvd, rendered as a time animation; and kept inside
// the job's folder: a glob with a folder, a list or a .pvd naming '..' or an absolute path, a
// part whose name is a path, a step on another grid are refused before any job exists, and no
// answer names a server path.
#include <cstring>

#include "tests/data/upload_fixture.h"
#include "tests/server/server_support.h"

namespace {

using namespace tracevol_server_test;
using tracevol_test::kNrrdHeader;

// A 2 x 2 x 2 NRRD of (v, 0, 0) vectors (n samples per axis with `sizes`).
std::string nrrd_of(float v, int n = 2) {
    std::string out = "NRRD0004\ntype: float\ndimension: 4\nsizes: 3 " + std::to_string(n) + " " +
                      std::to_string(n) + " " + std::to_string(n) +
                      "\nendian: little\nencoding: raw\n\n";
    for (int i = 0; i < n * n * n; ++i) {
        for (const float c : {v, 0.0f, 0.0f}) {
            char b[4];
            std::memcpy(b, &c, 4);
            out.append(b, 4);
        }
    }
    return out;
}

const std::string kSeriesSpec = R"({"version": 1,
    "field": {"series": "flow_*.nrrd", "times": [0, 1, 2]},
    "lines": {"source": "seeds", "seeds": [[0.2, 0.5, 0.5]]},
    "animation": {"time": "steps"},
    "output": {"png": false, "lines_vtk": true}})";

class SeriesUpload : public ServerTest {
protected:
    void expect_no_server_path(const std::string& text) const {
        EXPECT_EQ(text.find((dir_ / "data").string()), std::string::npos) << text;
        EXPECT_EQ(text.find("uploads/"), std::string::npos) << text;
    }
    // The spec and three steps, flow_1, flow_2 and flow_10 (numeric order), plus `more`.
    static httplib::MultipartFormDataItems items(const std::string& spec,
                                                 httplib::MultipartFormDataItems more = {}) {
        httplib::MultipartFormDataItems it = {
            {"spec", spec, "", "application/json"},
            {"series", nrrd_of(10), "flow_10.nrrd", "application/octet-stream"},
            {"series", nrrd_of(1), "flow_1.nrrd", "application/octet-stream"},
            {"series", nrrd_of(2), "flow_2.nrrd", "application/octet-stream"}};
        it.insert(it.end(), more.begin(), more.end());
        return it;
    }
    // A refused submission: 400, its error code, its detail (checked for server paths).
    std::string refused(httplib::Client& c, const httplib::MultipartFormDataItems& it,
                        const std::string& error) const {
        const auto r = c.Post("/v1/jobs", it);
        EXPECT_TRUE(r);
        if (!r) return "";
        EXPECT_EQ(r->status, 400) << r->body;
        const json e = json::parse(r->body, nullptr, false);
        EXPECT_EQ(e["error"], error) << r->body;
        expect_no_server_path(r->body);
        return r->body;
    }
};

TEST_F(SeriesUpload, AGlobOfUploadedStepsRendersInNumericOrder) {
    Server s(dir_ / "data");
    auto c = s.client();
    const auto r = c.Post("/v1/jobs", items(kSeriesSpec));
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 202) << r->body;
    const std::string id = json::parse(r->body)["id"];
    const json job = wait_state(c, id, {"succeeded", "failed"});
    ASSERT_EQ(job["state"], "succeeded") << job.dump();
    const json& t = job["report"]["time"];
    ASSERT_EQ(t["steps"].size(), 3u) << job.dump();
    EXPECT_EQ(t["steps"][0]["source"], "flow_1.nrrd");
    EXPECT_EQ(t["steps"][1]["source"], "flow_2.nrrd");
    EXPECT_EQ(t["steps"][2]["source"], "flow_10.nrrd");
    EXPECT_EQ(t["frames"].size(), 3u);
    EXPECT_EQ(job["report"]["spec"]["field"]["series"], "flow_*.nrrd");
    expect_no_server_path(job.dump());
    const auto lines = c.Get("/v1/jobs/" + id + "/artifacts/lines/lines_0002.vtk");
    ASSERT_TRUE(lines);
    EXPECT_EQ(lines->status, 200);

    // The same steps through a .pvd, its times its own.
    const std::string pvd = R"(<VTKFile type="Collection"><Collection>
<DataSet timestep="0" file="flow_1.nrrd"/><DataSet timestep="0.5" file="flow_2.nrrd"/>
</Collection></VTKFile>)";
    const auto p = c.Post("/v1/jobs", items(R"({"version": 1, "field": {"series": "run.pvd"},
            "lines": {"source": "seeds", "seeds": [[0.2, 0.5, 0.5]]},
            "animation": {"time": "steps", "frames_per_step": 2},
            "output": {"png": false, "lines_vtk": true}})",
                                            {{"series", pvd, "run.pvd", "application/xml"}}));
    ASSERT_TRUE(p);
    ASSERT_EQ(p->status, 202) << p->body;
    const json pj = wait_state(c, json::parse(p->body)["id"], {"succeeded", "failed"});
    ASSERT_EQ(pj["state"], "succeeded") << pj.dump();
    EXPECT_EQ(pj["report"]["time"]["frames"].size(), 3u);
    EXPECT_EQ(pj["report"]["time"]["frames"][1]["time"], 0.25);
}

TEST_F(SeriesUpload, NamesThatLeaveTheJobsFolderAreRefused) {
    // Files beside the data folder that a job must never read.
    std::ofstream(dir_ / "secret.nrrd", std::ios::binary) << nrrd_of(7);
    Server s(dir_ / "data");
    auto c = s.client();
    auto spec_with = [](const std::string& series) {
        return R"({"version": 1, "field": {"series": )" + series + R"(},
            "lines": {"source": "seeds", "seeds": [[0.2, 0.5, 0.5]]},
            "output": {"png": false, "lines_vtk": true}})";
    };
    const std::string glob = refused(c, items(spec_with(R"("../*.nrrd")")), "bad_spec");
    EXPECT_NE(glob.find("without folders"), std::string::npos) << glob;
    const std::string up =
        refused(c, items(spec_with(R"(["flow_1.nrrd", "../../../secret.nrrd"])")), "bad_spec");
    EXPECT_NE(up.find("/field/series"), std::string::npos) << up;
    EXPECT_NE(up.find("leaves the folder"), std::string::npos) << up;
    const std::string abs =
        refused(c, items(spec_with("[\"" + (dir_ / "secret.nrrd").string() + "\"]")), "bad_spec");
    EXPECT_NE(abs.find("is an absolute path"), std::string::npos) << abs;
    // A .pvd whose datasets lie outside the job's folder.
    for (const std::string& target :
         {std::string("../secret.nrrd"), (dir_ / "secret.nrrd").string()}) {
        SCOPED_TRACE(target);
        const std::string pvd =
            "<VTKFile type=\"Collection\"><Collection><DataSet timestep=\"0\" "
            "file=\"" +
            target + "\"/></Collection></VTKFile>";
        const std::string b = refused(
            c, items(spec_with(R"("run.pvd")"), {{"series", pvd, "run.pvd", "application/xml"}}),
            "bad_spec");
        EXPECT_TRUE(b.find("leaves the folder") != std::string::npos ||
                    b.find("is an absolute path") != std::string::npos)
            << b;
    }
    // A part whose name is a path, or not a field's format.
    const std::string path =
        refused(c, items(spec_with(R"("flow_*.nrrd")"), {{"series", nrrd_of(1), "../x.nrrd", ""}}),
                "bad_field");
    EXPECT_NE(path.find("is not a plain file name"), std::string::npos) << path;
    const std::string sh =
        refused(c, items(spec_with(R"("flow_*.nrrd")"), {{"series", "#!/bin/sh", "run.sh", ""}}),
                "bad_field");
    EXPECT_NE(sh.find("run.sh' is not a .vtk"), std::string::npos) << sh;
    // A name that is not UTF-8 (the spec names the files, and report.json holds the names).
    const std::string bytes = refused(
        c, items(spec_with(R"("flow_*.nrrd")"), {{"series", nrrd_of(1), "flow_\xff.nrrd", ""}}),
        "bad_field");
    EXPECT_NE(bytes.find("is not UTF-8"), std::string::npos) << bytes;
    EXPECT_NE(bytes.find("flow_?.nrrd"), std::string::npos) << bytes;  // shown printably
    // A series named but not uploaded; uploaded as 'field'; a step on another grid.
    const std::string none =
        refused(c, {{"spec", kSeriesSpec, "", "application/json"}}, "bad_spec");
    EXPECT_NE(none.find("upload each as a 'series' part"), std::string::npos) << none;
    const std::string field = refused(
        c,
        {{"spec", kSeriesSpec, "", "application/json"}, {"field", nrrd_of(1), "flow_1.nrrd", ""}},
        "bad_spec");
    EXPECT_NE(field.find("not as 'field'"), std::string::npos) << field;
    httplib::MultipartFormDataItems grid = items(kSeriesSpec);
    grid[1].content = nrrd_of(10, 3);  // flow_10, the third step
    const std::string g = refused(c, grid, "bad_field");
    EXPECT_NE(g.find("series/flow_10.nrrd"), std::string::npos) << g;
    EXPECT_NE(g.find("has 3 x 3 x 3 points where the first step"), std::string::npos) << g;

    // Nothing became a job, and no upload was left behind.
    const auto list = c.Get("/v1/jobs");
    ASSERT_TRUE(list);
    EXPECT_TRUE(json::parse(list->body)["jobs"].empty()) << list->body;
    std::size_t left = 0;
    for (const auto& e : fs::directory_iterator(dir_ / "data" / "uploads")) {
        ++left;
        ADD_FAILURE() << "left in uploads: " << e.path().filename();
    }
    EXPECT_EQ(left, 0u);
}

}  // namespace
