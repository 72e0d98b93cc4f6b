// Solver output uploaded to the real `tracevol serve` on loopback: rectilinear, curvilinear and
// unstructured grids (tests/data/solver/, make_solver_fixtures.py) run as jobs, resampled as
// on the command line, and files that name their pieces elsewhere (.vtm, .pvt*) are refused
// with what to upload instead (docs/security.md: an upload is one self-contained file).
#include "tests/server/server_support.h"

namespace {

using namespace tracevol_server_test;

const std::string kSolver = std::string(TRACEVOL_TEST_DATA_DIR) + "/solver/";

// One seed inside every fixture's box ([-1, 1] x [-1, 1] x [0, 1]) and inside the O-grid's
// ring (r = 0.64); a fixed resample grid so that the report's dims are known.
const std::string kSpec = R"({"version": 1, "field": {"source": "flow.vtu",
    "resample": {"dims": [21, 21, 6]}},
    "lines": {"source": "seeds", "seeds": [[0.45, 0.45, 0.5]]},
    "output": {"png": false, "lines_vtk": true}})";

httplib::Result upload(httplib::Client& c, const std::string& name, const std::string& bytes) {
    const httplib::MultipartFormDataItems items = {
        {"spec", kSpec, "", "application/json"},
        {"field", bytes, name, "application/octet-stream"}};
    return c.Post("/v1/jobs", items);
}

json wait_for(httplib::Client& c, const std::string& url) {
    json job;
    const auto t0 = Clock::now();
    do {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        const auto g = c.Get(url);
        if (!g) return json();
        job = json::parse(g->body);
    } while (job["state"] != "succeeded" && job["state"] != "failed" &&
             Clock::now() - t0 < std::chrono::seconds(60));
    return job;
}

class UploadFormats : public ServerTest {};

TEST_F(UploadFormats, RectilinearCurvilinearAndUnstructuredUploadsRunAsJobs) {
    Server s(dir_ / "data");
    auto c = s.client();
    struct Case {
        const char* file;
        const char* note;  // the start of the reader's resampling note
    };
    for (const Case& k : {Case{"burgers_rect.vtr", "rectilinear grid of 17 x 15 x 5 points"},
                          Case{"burgers_rect.vtk", "rectilinear grid of 17 x 15 x 5 points"},
                          Case{"burgers_ogrid.vts", "structured grid of 1125 points"},
                          Case{"burgers_ogrid.vtk", "structured grid of 1125 points"},
                          Case{"burgers_tets.vtu", "unstructured grid of 845 points"},
                          Case{"burgers_tets.vtk", "unstructured grid of 845 points"},
                          Case{"burgers_cells.vtu", "unstructured grid of 845 points"}}) {
        SCOPED_TRACE(k.file);
        const auto r = upload(c, k.file, slurp(kSolver + k.file));
        ASSERT_TRUE(r);
        ASSERT_EQ(r->status, 202) << r->body;
        const json job = wait_for(c, json::parse(r->body)["url"]);
        ASSERT_EQ(job["state"], "succeeded") << job.dump();
        const json& field = job["report"]["field"];
        bool found = false;
        for (const auto& n : field["notes"]) {
            found |= n.get<std::string>().rfind(k.note, 0) == 0;
        }
        EXPECT_TRUE(found) << field.dump();
        EXPECT_EQ(field["dims"], json::array({21, 21, 6})) << field.dump();
    }
}

TEST_F(UploadFormats, FilesThatNameTheirPiecesAreRefusedWithWhatToUploadInstead) {
    Server s(dir_ / "data");
    auto c = s.client();
    const std::string vtm =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"vtkMultiBlockDataSet\" version=\"1.0\">\n"
        "<vtkMultiBlockDataSet><DataSet index=\"0\" file=\"block0.vtu\"/>"
        "</vtkMultiBlockDataSet></VTKFile>\n";
    for (const char* name : {"case.vtm", "case.pvtu", "case.pvti", "case.pvts", "case.pvtr"}) {
        SCOPED_TRACE(name);
        const auto r = upload(c, name, vtm);
        ASSERT_TRUE(r);
        EXPECT_EQ(r->status, 400) << r->body;
        const json e = json::parse(r->body, nullptr, false);
        EXPECT_EQ(e["error"], "bad_field") << r->body;
        const std::string detail = e.value("detail", "");
        EXPECT_NE(detail.find(name), std::string::npos) << detail;
        EXPECT_NE(detail.find("self-contained"), std::string::npos) << detail;
        EXPECT_NE(detail.find("Merge Blocks"), std::string::npos) << detail;
    }
    const auto list = c.Get("/v1/jobs");
    ASSERT_TRUE(list);
    EXPECT_TRUE(json::parse(list->body)["jobs"].empty()) << list->body;
}

}  // namespace
