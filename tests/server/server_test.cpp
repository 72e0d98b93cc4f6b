// Server tests: the real `tracevol serve` binary on loopback (port 0), driven over HTTP with
// cpp-httplib's client — submissions (JSON and multipart uploads), errors with their statuses,
// limits, cancellation, concurrency and a SIGKILL in the middle of a job.
#include <tuple>

#include "tests/server/server_support.h"

namespace {

using namespace tracevol_server_test;

TEST_F(ServerTest, BuiltinJobRunsAndItsFramesDownload) {
    Server s(dir_ / "data");
    auto c = s.client();
    auto r = c.Post("/v1/jobs", spec(2), "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 202) << r->body;
    const json submitted = json::parse(r->body);
    const std::string id = submitted["id"];
    EXPECT_EQ(r->get_header_value("Location"), "/v1/jobs/" + id);
    EXPECT_EQ(submitted["url"], "/v1/jobs/" + id);

    const json done = wait_state(c, id, {"succeeded", "failed"});
    ASSERT_EQ(done["state"], "succeeded") << done.dump();
    EXPECT_EQ(done["attempts"], 1);
    EXPECT_FALSE(done["report"]["gl"]["backend"].get<std::string>().empty());

    const json frames = body(c.Get("/v1/jobs/" + id + "/frames"));
    ASSERT_EQ(frames["frames"].size(), 2u) << frames.dump();
    auto f0 = c.Get(frames["frames"][0]["url"].get<std::string>());
    ASSERT_TRUE(f0);
    EXPECT_EQ(f0->status, 200);
    EXPECT_EQ(f0->get_header_value("Content-Type"), "image/png");
    EXPECT_EQ(f0->body.substr(1, 3), "PNG");
    EXPECT_EQ(f0->body, slurp(s.data() / "jobs" / id / "out" / "frames" / "frame_0000.png"));
    const std::string etag = f0->get_header_value("ETag");
    ASSERT_FALSE(etag.empty());
    auto again = c.Get("/v1/jobs/" + id + "/frames/0", {{"If-None-Match", etag}});
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 304);
    EXPECT_TRUE(again->body.empty());
    EXPECT_EQ(c.Get("/v1/jobs/" + id + "/frames/2")->status, 404);

    auto report = c.Get("/v1/jobs/" + id + "/artifacts/report.json");
    ASSERT_TRUE(report);
    EXPECT_EQ(report->status, 200);
    EXPECT_EQ(json::parse(report->body)["files"].size(), 2u);
    for (const char* bad : {"/artifacts/..%2Fspec.json", "/artifacts/../../jobs.sqlite",
                            "/artifacts/%2Fetc%2Fpasswd", "/artifacts/spec.json"}) {
        auto e = c.Get("/v1/jobs/" + id + bad);
        ASSERT_TRUE(e);
        EXPECT_EQ(e->status, 404) << bad;
    }

    // The archive: a ustar with the frames and report.json under the job id.
    auto tar = c.Get("/v1/jobs/" + id + "/archive");
    ASSERT_TRUE(tar);
    ASSERT_EQ(tar->status, 200);
    EXPECT_EQ(tar->get_header_value("Content-Type"), "application/x-tar");
    ASSERT_EQ(tar->body.size() % 512, 0u);
    EXPECT_EQ(tar->body.substr(257, 5), "ustar");
    EXPECT_STREQ(tar->body.c_str(), (id + "/frames/frame_0000.png").c_str());
    EXPECT_NE(tar->body.find(f0->body), std::string::npos);
    EXPECT_NE(tar->body.find(id + "/report.json"), std::string::npos);

    const json list = body(c.Get("/v1/jobs?state=succeeded"));
    ASSERT_EQ(list["jobs"].size(), 1u);
    EXPECT_EQ(list["jobs"][0]["id"], id);
    EXPECT_FALSE(list["jobs"][0].contains("report"));  // listings stay small
    EXPECT_TRUE(body(c.Get("/v1/jobs?state=queued"))["jobs"].empty());
    EXPECT_EQ(c.Get("/v1/jobs?state=bogus")->status, 400);

    auto metrics = c.Get("/metrics");
    ASSERT_TRUE(metrics);
    EXPECT_NE(metrics->body.find("tracevol_jobs{state=\"succeeded\"} 1\n"), std::string::npos)
        << metrics->body;
    EXPECT_NE(metrics->body.find("tracevol_stage_seconds_count{stage=\"frames\"} 1\n"),
              std::string::npos);
    EXPECT_NE(metrics->body.find("tracevol_queue_depth 0\n"), std::string::npos);

    const json ready = body(c.Get("/readyz"));
    EXPECT_EQ(ready["ready"], true) << ready.dump();
    EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST_F(ServerTest, ExrFramesAndRangeRequests) {
    Server s(dir_ / "data");
    auto c = s.client();
    std::string both = spec(1);
    both.replace(both.find("\"output\": {"), 11, "\"output\": {\"exr\": true, ");
    const std::string id = submit(c, both);
    ASSERT_EQ(wait_state(c, id, {"succeeded", "failed"})["state"], "succeeded");
    const json frames = body(c.Get("/v1/jobs/" + id + "/frames"));
    ASSERT_EQ(frames["frames"].size(), 2u) << frames.dump();
    auto exr = c.Get("/v1/jobs/" + id + "/frames/0?format=exr");
    ASSERT_TRUE(exr);
    EXPECT_EQ(exr->status, 200);
    EXPECT_EQ(exr->get_header_value("Content-Type"), "image/x-exr");
    EXPECT_EQ(exr->body.substr(0, 4), std::string("\x76\x2f\x31\x01", 4));  // EXR magic
    auto part = c.Get("/v1/jobs/" + id + "/frames/0?format=exr", {{"Range", "bytes=0-3"}});
    ASSERT_TRUE(part);
    EXPECT_EQ(part->status, 206);
    EXPECT_EQ(part->body, exr->body.substr(0, 4));
    EXPECT_EQ(c.Get("/v1/jobs/" + id + "/frames/0?format=tiff")->status, 400);
}

// A browser's <video> seeks with Range requests: the video is an artifact with byte ranges.
TEST_F(ServerTest, AVideoIsAnArtifactABrowserCanSeekIn) {
    Server s(dir_ / "data");
    auto c = s.client();
    std::string video = spec(4);
    video.replace(video.find("\"output\": {"), 11,
                  "\"output\": {\"video\": {\"fps\": 8}, \"frames\": false, ");
    const std::string id = submit(c, video);
    const json done = wait_state(c, id, {"succeeded", "failed"});
    ASSERT_EQ(done["state"], "succeeded") << done.dump();
    ASSERT_EQ(done["report"]["videos"].size(), 1u) << done["report"].dump();
    EXPECT_EQ(done["report"]["videos"][0]["path"], "video.mp4");
    EXPECT_TRUE(body(c.Get("/v1/jobs/" + id + "/frames"))["frames"].empty());  // only the video
    const std::string url = "/v1/jobs/" + id + "/artifacts/video.mp4";
    auto whole = c.Get(url);
    ASSERT_TRUE(whole);
    EXPECT_EQ(whole->status, 200);
    EXPECT_EQ(whole->get_header_value("Content-Type"), "video/mp4");
    EXPECT_EQ(whole->get_header_value("Accept-Ranges"), "bytes");
    const std::size_t size = whole->body.size();
    EXPECT_EQ(size, done["report"]["videos"][0]["bytes"].get<std::size_t>());
    EXPECT_EQ(whole->body.substr(4, 4), "ftyp");  // an MP4 box
    // A range in the middle, an open end and a suffix: 206 with exactly those bytes.
    for (const auto& [range, first, last] :
         {std::tuple{std::string("bytes=100-199"), std::size_t(100), std::size_t(199)},
          std::tuple{"bytes=" + std::to_string(size - 10) + "-", size - 10, size - 1},
          std::tuple{std::string("bytes=-16"), size - 16, size - 1}}) {
        auto part = c.Get(url, {{"Range", range}});
        ASSERT_TRUE(part);
        EXPECT_EQ(part->status, 206) << range;
        EXPECT_EQ(part->get_header_value("Content-Range"), "bytes " + std::to_string(first) + "-" +
                                                               std::to_string(last) + "/" +
                                                               std::to_string(size))
            << range;
        EXPECT_EQ(part->get_header_value("Content-Type"), "video/mp4");
        EXPECT_TRUE(part->body == whole->body.substr(first, last - first + 1)) << range;
    }
    // Past the end: 416 with the size.
    auto beyond = c.Get(url, {{"Range", "bytes=" + std::to_string(size) + "-"}});
    ASSERT_TRUE(beyond);
    EXPECT_EQ(beyond->status, 416);
    EXPECT_EQ(beyond->get_header_value("Content-Range"), "bytes */" + std::to_string(size));
    EXPECT_EQ(body(beyond)["error"], "range_not_satisfiable");
}

TEST_F(ServerTest, UnknownJobsAndRoutesAreJsonErrors) {
    Server s(dir_ / "data");
    auto c = s.client();
    auto r = c.Get("/v1/jobs/00000000-0000-4000-8000-000000000000");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 404);
    EXPECT_EQ(body(r)["error"], "not_found");
    r = c.Get("/v2/whatever");
    EXPECT_EQ(r->status, 404);
    EXPECT_EQ(body(r)["error"], "not_found");
    r = c.Post("/v1/jobs", "spec", "text/plain");
    EXPECT_EQ(r->status, 415);
    EXPECT_EQ(body(r)["error"], "unsupported_media_type");
}

TEST_F(ServerTest, FieldUploadRunsAndBadUploadsAre400) {
    Server s(dir_ / "data");
    auto c = s.client();
    const std::string vtk =
        slurp(fs::path(TRACEVOL_TEST_DATA_DIR) / "vtk" / "legacy_binary_v42.vtk");
    const std::string upload_spec = R"({"version": 1, "field": "uploaded.vtk",
      "lines": {"source": "automatic", "max_lines": 3},
      "output": {"png": false, "lines_vtk": true}})";
    httplib::MultipartFormDataItems items = {
        {"spec", upload_spec, "", "application/json"},
        {"field", vtk, "wind.vtk", "application/octet-stream"}};
    auto r = c.Post("/v1/jobs", items);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 202) << r->body;
    const std::string id = json::parse(r->body)["id"];
    EXPECT_EQ(json::parse(r->body)["upload_bytes"], vtk.size());
    const json done = wait_state(c, id, {"succeeded", "failed"});
    ASSERT_EQ(done["state"], "succeeded") << done.dump();
    EXPECT_TRUE(fs::exists(s.data() / "jobs" / id / "field.vtk"));
    EXPECT_EQ(c.Get("/v1/jobs/" + id + "/artifacts/lines.vtk")->status, 200);

    // A damaged field is refused at submission, naming the client's file.
    items[1].content = vtk.substr(0, vtk.size() / 2);
    r = c.Post("/v1/jobs", items);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << r->body;
    json e = body(r);
    EXPECT_EQ(e["error"], "bad_field");
    EXPECT_NE(e["detail"].get<std::string>().find("wind.vtk"), std::string::npos) << e.dump();
    // A format that needs more than one file.
    items[1].filename = "wind.nhdr";
    EXPECT_EQ(c.Post("/v1/jobs", items)->status, 400);
    // A spec naming a server file without an upload.
    r = c.Post("/v1/jobs", upload_spec, "application/json");
    EXPECT_EQ(r->status, 400);
    EXPECT_EQ(body(r)["pointer"], "/field/source");
    // Nothing of the refused uploads is left behind.
    EXPECT_TRUE(fs::is_empty(s.data() / "uploads"));
    EXPECT_EQ(std::distance(fs::directory_iterator(s.data() / "jobs"), fs::directory_iterator()),
              1);
}

TEST_F(ServerTest, BadSpecIs400WithPointers) {
    Server s(dir_ / "data");
    auto c = s.client();
    auto r = c.Post("/v1/jobs",
                    R"({"version": 1, "views": [{"mode": "trace", "thickness": 0}], "bogus": 1})",
                    "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400);
    const json e = body(r);
    EXPECT_EQ(e["error"], "bad_spec");
    std::set<std::string> pointers;
    for (const json& x : e["errors"]) pointers.insert(x["pointer"]);
    EXPECT_TRUE(pointers.count("/views/0/thickness")) << e.dump();
    EXPECT_TRUE(pointers.count("/bogus")) << e.dump();
    EXPECT_TRUE(pointers.count(e["pointer"].get<std::string>()));
    r = c.Post("/v1/jobs", R"({"version": 1, )", "application/json");
    EXPECT_EQ(r->status, 400);
    EXPECT_NE(body(r)["detail"].get<std::string>().find("line"), std::string::npos);
    EXPECT_TRUE(body(c.Get("/v1/jobs"))["jobs"].empty());
}

TEST_F(ServerTest, BearerTokenIsRequired) {
    const fs::path token = dir_ / "token";
    std::ofstream(token) << "0123456789abcdef0123456789abcdef\n";
    fs::permissions(token, fs::perms::owner_read | fs::perms::owner_write);
    Server s(dir_ / "data", {"--token-file", token.string()});
    auto anon = s.client();
    auto r = anon.Get("/v1/jobs");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 401);
    EXPECT_EQ(body(r)["error"], "unauthorized");
    EXPECT_EQ(r->get_header_value("WWW-Authenticate").rfind("Bearer", 0), 0u);
    EXPECT_EQ(anon.Post("/v1/jobs", kLinesOnly, "application/json")->status, 401);
    EXPECT_EQ(anon.Get("/metrics")->status, 401);
    EXPECT_EQ(anon.Get("/healthz")->status, 200);  // probes need no token
    auto wrong = s.client("0123456789abcdef0123456789abcdeX");
    EXPECT_EQ(wrong.Get("/v1/jobs")->status, 401);
    auto right = s.client("0123456789abcdef0123456789abcdef");
    EXPECT_EQ(right.Get("/v1/jobs")->status, 200);
    submit(right, kLinesOnly);
}

TEST_F(ServerTest, OversizedUploadIs413AndLeavesNothing) {
    Server s(dir_ / "data", {"--max-upload", "4K"});
    auto c = s.client();
    const std::string big(64 * 1024, 'x');
    httplib::MultipartFormDataItems items = {{"spec", kLinesOnly, "", "application/json"},
                                             {"field", big, "big.vtk", "application/octet-stream"}};
    auto r = c.Post("/v1/jobs", items);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 413) << r->body;
    EXPECT_EQ(body(r)["error"], "upload_too_large");
    EXPECT_TRUE(fs::is_empty(s.data() / "uploads"));
    EXPECT_TRUE(fs::is_empty(s.data() / "jobs"));
    // The server is fine afterwards.
    auto c2 = s.client();
    EXPECT_EQ(c2.Get("/healthz")->status, 200);
}

TEST_F(ServerTest, FullQueueIs429WithRetryAfter) {
    Server s(dir_ / "data", {"--max-queue", "2"});
    auto c = s.client();
    const std::string slow = submit(c, spec(2000));
    wait_state(c, slow, {"running"});
    submit(c, kLinesOnly);
    submit(c, kLinesOnly);
    auto r = c.Post("/v1/jobs", kLinesOnly, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 429) << r->body;
    EXPECT_EQ(body(r)["error"], "queue_full");
    ASSERT_TRUE(r->has_header("Retry-After"));
    EXPECT_GE(std::stoi(r->get_header_value("Retry-After")), 1);
    EXPECT_EQ(c.Delete("/v1/jobs/" + slow)->status, 202);
}

TEST_F(ServerTest, CancelStopsARunningJobAndRemovesItsOutputs) {
    Server s(dir_ / "data");
    auto c = s.client();
    const std::string id = submit(c, spec(2000));
    const std::string queued = submit(c, kLinesOnly);
    // Wait until it is drawing frames, so that some are on disk.
    for (;;) {
        const json j = wait_state(c, id, {"running"});
        if (j["stage"] == "frames" && j["progress"].get<double>() > 0) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_TRUE(fs::exists(s.data() / "jobs" / id / "out" / "frames"));
    const auto t0 = Clock::now();
    auto r = c.Delete("/v1/jobs/" + id);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 202) << r->body;
    const json j = wait_state(c, id, {"cancelled", "succeeded", "failed"}, 30);
    const double latency = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_EQ(j["state"], "cancelled") << j.dump();
    EXPECT_EQ(j["error"]["error"], "cancelled");
    RecordProperty("cancel_latency_ms", std::to_string(int(latency * 1000)));
    EXPECT_LT(latency, 5.0);  // a generous bound for loaded CI machines; typically ~0.1 s
    EXPECT_FALSE(fs::exists(s.data() / "jobs" / id / "out"));
    EXPECT_EQ(c.Get("/v1/jobs/" + id + "/frames")->status, 409);
    // The next job runs; cancelling a finished job is a conflict; an unknown one is 404.
    EXPECT_EQ(wait_state(c, queued, {"succeeded", "failed"})["state"], "succeeded");
    EXPECT_EQ(c.Delete("/v1/jobs/" + queued)->status, 409);
    EXPECT_EQ(c.Delete("/v1/jobs/00000000-0000-4000-8000-000000000000")->status, 404);
}

TEST_F(ServerTest, WallTimeLimitFailsTheJobAndRemovesItsOutputs) {
    Server s(dir_ / "data", {"--job-timeout", "0.5"});
    auto c = s.client();
    const std::string id = submit(c, spec(2000));
    const json j = wait_state(c, id, {"failed", "succeeded", "cancelled"}, 30);
    EXPECT_EQ(j["state"], "failed");
    EXPECT_EQ(j["error"]["error"], "timeout") << j.dump();
    EXPECT_FALSE(fs::exists(s.data() / "jobs" / id / "out"));
}

TEST_F(ServerTest, JobsAboveTheMemoryLimitAreRefusedAtSubmission) {
    Server s(dir_ / "data", {"--job-memory", "1M"});
    auto c = s.client();
    auto r = c.Post("/v1/jobs", spec(1), "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 413) << r->body;
    EXPECT_EQ(body(r)["error"], "job_too_large");
    EXPECT_TRUE(body(c.Get("/v1/jobs"))["jobs"].empty());
}

// The case of issue 10: 100 000 seeds under --job-memory 1G were accepted and the server grew
// to 5.7 GB. The estimate counts the lines (about 9 GiB here) and the job is refused.
TEST_F(ServerTest, ManySeedsAreRefusedUnderASmallJobMemory) {
    Server s(dir_ / "data", {"--job-memory", "1G"});
    auto c = s.client();
    std::string seeds;
    for (int i = 0; i < 100000; ++i)
        seeds += (i ? ", [0.5, 0.5, " : "[0.5, 0.5, ") + std::to_string(0.01 + i * 9e-6) + "]";
    const std::string spec = R"({"version": 1, "field": "builtin:tornado:64",
        "lines": {"source": "seeds", "seeds": [)" +
                             seeds + "]}}";
    auto r = c.Post("/v1/jobs", spec, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 413) << r->body.substr(0, 500);
    const json b = body(r);
    EXPECT_EQ(b["error"], "job_too_large");
    EXPECT_NE(b["detail"].get<std::string>().find("lines 9"), std::string::npos) << b.dump();
    EXPECT_TRUE(body(c.Get("/v1/jobs"))["jobs"].empty());
}

// One 1920 x 1080 frame of the coherence volume: about 25 s on llvmpipe, in one draw before
// frames were drawn in bands.
const std::string kBigFrame = R"({"version": 1, "field": "builtin:tornado:32",
  "lines": {"source": "seeds", "seeds": [[0.3, 0.4, 0.5], [0.6, 0.5, 0.4]]},
  "volumes": {"coherence": 128},
  "views": [{"mode": "coherence_volume", "step_voxels": 0.05}],
  "output": {"width": 1920, "height": 1080}})";

// Submits kBigFrame and returns once it has drawn for half a second.
std::string start_big_frame(httplib::Client& c) {
    const std::string id = submit(c, kBigFrame);
    for (;;) {
        const json j = wait_state(c, id, {"running"});
        if (j["stage"] == "frames") break;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    return id;
}

// docs/api.md promises that a DELETE and SIGTERM stop a running job well within a second,
// also inside one long frame. The bound is twice that, for a loaded machine; the test checks
// that the stop comes, not how fast the machine is.
TEST_F(ServerTest, DeleteAndSigtermStopAJobInsideALongFrame) {
    constexpr double kBound = 2.0;
    Server s(dir_ / "data");
    auto c = s.client();
    const std::string id = start_big_frame(c);
    auto t0 = Clock::now();
    auto r = c.Delete("/v1/jobs/" + id);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 202) << r->body;
    const json j = wait_state(c, id, {"cancelled", "succeeded", "failed"}, 60);
    const double cancel_s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_EQ(j["state"], "cancelled") << j.dump();
    EXPECT_EQ(j["error"]["detail"], "cancelled while running (stage frames)") << j.dump();
    RecordProperty("cancel_latency_ms", std::to_string(int(cancel_s * 1000)));
    EXPECT_LT(cancel_s, kBound);

    const std::string again = start_big_frame(c);
    t0 = Clock::now();
    const int st = s.stop(SIGTERM);
    const double term_s = std::chrono::duration<double>(Clock::now() - t0).count();
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << s.log();
    RecordProperty("sigterm_latency_ms", std::to_string(int(term_s * 1000)));
    EXPECT_LT(term_s, kBound) << s.log();
    // The interrupted job runs again at the next start.
    s.start();
    auto c2 = s.client();
    const json k = wait_state(c2, again, {"running"}, 30);
    EXPECT_EQ(k["attempts"], 2) << k.dump();
}

// Two workers, two contexts: two jobs draw frames at the same time.
TEST_F(ServerTest, TwoWorkersRunTwoJobsAtOnce) {
    Server s(dir_ / "data", {"--workers", "2", "--threads", "1"});
    auto c = s.client();
    for (;;) {  // both contexts made
        auto r = c.Get("/readyz");
        if (r && r->status == 200) {
            const json ready = json::parse(r->body);
            ASSERT_EQ(ready["workers"].size(), 2u);
            for (const json& w : ready["workers"]) EXPECT_TRUE(w.contains("gl")) << ready.dump();
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const std::string a = submit(c, spec(2000)), b = submit(c, spec(2000));
    wait_state(c, a, {"running"});
    wait_state(c, b, {"running"});
    // A worker marks itself busy just after it claims its job: poll, briefly.
    bool both_busy = false;
    for (int i = 0; i < 200 && !both_busy; ++i) {
        both_busy = c.Get("/metrics")->body.find("tracevol_workers_busy 2\n") != std::string::npos;
        if (!both_busy) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    EXPECT_TRUE(both_busy);
    EXPECT_EQ(c.Delete("/v1/jobs/" + a)->status, 202);
    EXPECT_EQ(c.Delete("/v1/jobs/" + b)->status, 202);
    EXPECT_EQ(wait_state(c, a, {"cancelled", "failed", "succeeded"})["state"], "cancelled");
    EXPECT_EQ(wait_state(c, b, {"cancelled", "failed", "succeeded"})["state"], "cancelled");
}

TEST_F(ServerTest, CancelQueuedJobIsImmediate) {
    Server s(dir_ / "data");
    auto c = s.client();
    const std::string slow = submit(c, spec(2000));
    wait_state(c, slow, {"running"});
    const std::string queued = submit(c, kLinesOnly);
    auto r = c.Delete("/v1/jobs/" + queued);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
    EXPECT_EQ(body(r)["state"], "cancelled");
    c.Delete("/v1/jobs/" + slow);
}

TEST_F(ServerTest, IdempotencyKeyReturnsTheSameJob) {
    Server s(dir_ / "data");
    auto c = s.client();
    auto a = c.Post("/v1/jobs", {{"Idempotency-Key", "k-1"}}, kLinesOnly, "application/json");
    auto b = c.Post("/v1/jobs", {{"Idempotency-Key", "k-1"}}, kLinesOnly, "application/json");
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->status, 202);
    EXPECT_EQ(b->status, 200);
    EXPECT_EQ(json::parse(a->body)["id"], json::parse(b->body)["id"]);
    auto other = c.Post("/v1/jobs", {{"Idempotency-Key", "k-1"}}, spec(1), "application/json");
    EXPECT_EQ(other->status, 409);
    EXPECT_EQ(body(other)["error"], "idempotency_key_reused");
    EXPECT_EQ(body(c.Get("/v1/jobs"))["jobs"].size(), 1u);
}

// 50 clients at once against a queue of 20: each gets 202 or 429; every accepted job
// finishes; none is lost or appears twice.
TEST_F(ServerTest, FiftyConcurrentSubmissionsAreAllAccountedFor) {
    Server s(dir_ / "data", {"--max-queue", "20"});
    std::vector<int> status(50);
    std::vector<std::string> ids(50);
    std::vector<std::thread> threads;
    for (int i = 0; i < 50; ++i)
        threads.emplace_back([&, i] {
            const auto t0 = Clock::now();
            auto c = s.client();
            auto r = c.Post("/v1/jobs", {{"Idempotency-Key", "client-" + std::to_string(i)}},
                            kLinesOnly, "application/json");
            status[std::size_t(i)] = r ? r->status : -1;
            if (!r)
                ADD_FAILURE() << httplib::to_string(r.error()) << " after "
                              << std::chrono::duration<double>(Clock::now() - t0).count();
            if (r && r->status != 202 && r->status != 429) ADD_FAILURE() << r->body;
            if (r && r->status == 202) ids[std::size_t(i)] = json::parse(r->body)["id"];
        });
    for (auto& t : threads) t.join();
    std::set<std::string> accepted;
    int refused = 0;
    for (int i = 0; i < 50; ++i) {
        EXPECT_TRUE(status[std::size_t(i)] == 202 || status[std::size_t(i)] == 429)
            << status[std::size_t(i)];
        if (status[std::size_t(i)] == 202) accepted.insert(ids[std::size_t(i)]);
        refused += status[std::size_t(i)] == 429;
    }
    EXPECT_EQ(int(accepted.size()) + refused, 50);
    EXPECT_GE(accepted.size(), 20u);
    auto c = s.client();
    for (const std::string& id : accepted)
        EXPECT_EQ(wait_state(c, id, {"succeeded", "failed", "cancelled"})["state"], "succeeded");
    // Page through the listing: exactly the accepted jobs, each once.
    std::multiset<std::string> listed;
    std::string token;
    do {
        const json page =
            body(c.Get("/v1/jobs?limit=7" + (token.empty() ? "" : "&page_token=" + token)));
        for (const json& j : page["jobs"]) listed.insert(j["id"].get<std::string>());
        token = page["next_page_token"].is_null() ? "" : page["next_page_token"].get<std::string>();
    } while (!token.empty());
    EXPECT_EQ(listed, std::multiset<std::string>(accepted.begin(), accepted.end()));
}

// kill -9 while a job renders; the restarted server runs it again to the end.
TEST_F(ServerTest, KilledServerResumesItsJobsAfterRestart) {
    Server s(dir_ / "data");
    auto c = s.client();
    const std::string id = submit(c, spec(150, 160));
    const std::string queued = submit(c, kLinesOnly);
    for (;;) {
        const json j = wait_state(c, id, {"running"});
        if (j["stage"] == "frames") break;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    const int st = s.stop(SIGKILL);
    ASSERT_TRUE(WIFSIGNALED(st));
    s.start();
    auto c2 = s.client();
    const json j = wait_state(c2, id, {"succeeded", "failed"});
    ASSERT_EQ(j["state"], "succeeded") << j.dump() << s.log();
    EXPECT_EQ(j["attempts"], 2);
    EXPECT_EQ(body(c2.Get("/v1/jobs/" + id + "/frames"))["frames"].size(), 150u);
    EXPECT_EQ(wait_state(c2, queued, {"succeeded", "failed"})["state"], "succeeded");
    EXPECT_EQ(body(c2.Get("/v1/jobs"))["jobs"].size(), 2u);
    // A graceful stop (SIGTERM) exits 0.
    const int term = s.stop(SIGTERM);
    EXPECT_TRUE(WIFEXITED(term) && WEXITSTATUS(term) == 0) << s.log();
}

TEST_F(ServerTest, SecondServerOnTheSameDataDirIsRefused) {
    Server s(dir_ / "data");
    const std::string cmd = std::string(TRACEVOL_BINARY) + " serve --port 0 --data-dir " +
                            (dir_ / "data").string() + " 2>" + (dir_ / "second.log").string();
    EXPECT_NE(std::system(cmd.c_str()), 0);
    EXPECT_NE(slurp(dir_ / "second.log").find("another tracevol serve"), std::string::npos);
}

}  // namespace
