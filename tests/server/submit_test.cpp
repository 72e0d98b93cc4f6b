// `tracevol submit --to http://...` against a real
// `tracevol serve`, and against small fake servers in this process (cpp-httplib) that lose an
// answer, or send hostile names and sizes.
#include <poll.h>
#include <pty.h>

#include <random>
#include <regex>

#include "tests/server/child_process.h"

namespace {

using namespace tracevol_server_test;

// 16^3, two frames of 32 x 24: a second or so.
const std::string kTiny = R"({"version": 1, "field": "builtin:tornado:16",
  "lines": {"source": "seeds", "seeds": [[0.3, 0.5, 0.3], [0.7, 0.5, 0.6]]},
  "volumes": {"trace": 16},
  "views": [{"mode": "trace", "appearance": "strips", "thickness": 0.04}],
  "animation": {"frames": 2, "orbit_deg_per_frame": 5},
  "output": {"width": 32, "height": 24}})";

bool is_uuid_line(const std::string& out) {
    static const std::regex uuid(
        "[0-9a-f]{8}-[0-9a-f]{4}-4[0-9a-f]{3}-[89ab][0-9a-f]{3}-[0-9a-f]{12}\n");
    return std::regex_match(out, uuid);
}

std::string some_uuid() {
    std::random_device rd;
    char buf[40];
    std::snprintf(buf, sizeof buf, "%08x-%04x-4%03x-%04x-%08x%04x", rd(), rd() & 0xffff,
                  rd() & 0xfff, (rd() & 0x3fff) | 0x8000, rd(), rd() & 0xffff);
    return buf;
}

fs::path write_spec(const fs::path& path, const std::string& text) {
    std::ofstream(path) << text;
    return path;
}

std::string url_of(int port) { return "http://127.0.0.1:" + std::to_string(port); }

// Every regular file below `root`, relative, with its bytes.
std::map<std::string, std::string> files_below(const fs::path& root) {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(root))
        if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = slurp(e.path());
    return files;
}

TEST_F(ServerTest, SubmitWaitDownloadsTheFramesOfALocalRender) {
    const fs::path spec = write_spec(dir_ / "tiny.json", kTiny);
    ASSERT_EQ(run_tracevol({"render", spec.string(), "--out", (dir_ / "local").string()},
                           dir_ / "render"),
              0)
        << slurp(dir_ / "render.err");
    Server s(dir_ / "data");
    std::string out, err;
    const int rc = run_tracevol({"submit", spec.string(), "--to", url_of(s.port()), "--out",
                                 (dir_ / "remote").string(), "--wait"},
                                dir_ / "submit", &out, &err);
    ASSERT_EQ(rc, 0) << err;
    EXPECT_TRUE(is_uuid_line(out)) << out;
    // Not a TTY: progress as lines, not a bar.
    EXPECT_NE(err.find("tracevol submit: "), std::string::npos) << err;
    EXPECT_EQ(err.find('\r'), std::string::npos) << err;
    const auto local = files_below(dir_ / "local");
    const auto remote = files_below(dir_ / "remote");
    for (const char* frame : {"frames/frame_0000.png", "frames/frame_0001.png"}) {
        ASSERT_TRUE(remote.count(frame)) << frame;
        ASSERT_TRUE(local.count(frame)) << frame;
        EXPECT_TRUE(remote.at(frame) == local.at(frame)) << frame << " differs";
    }
    ASSERT_TRUE(remote.count("report.json"));
    EXPECT_EQ(json::parse(remote.at("report.json"))["files"],
              json::parse(local.at("report.json"))["files"]);
    for (const auto& [name, bytes] : remote) EXPECT_EQ(name.find(".part"), std::string::npos);
    EXPECT_TRUE(fs::is_empty(dir_ / "data" / "uploads"));

    // An uploaded field file goes up as the 'field' part.
    const fs::path field = fs::path(TRACEVOL_TEST_DATA_DIR) / "vtk" / "legacy_binary_v42.vtk";
    const fs::path lines_spec = write_spec(dir_ / "lines.json", R"({"version": 1,
      "field": "uploaded.vtk", "lines": {"source": "seeds", "seeds": [[1.0, -0.25, 3.5]]},
      "output": {"png": false, "lines_vtk": true}})");
    ASSERT_EQ(run_tracevol({"submit", lines_spec.string(), "--field", field.string(), "--to",
                            url_of(s.port()), "--out", (dir_ / "lines").string(), "--wait"},
                           dir_ / "upload", &out, &err),
              0)
        << err;
    EXPECT_TRUE(fs::exists(dir_ / "lines" / "lines.vtk")) << err;
}

TEST_F(ServerTest, SubmitOfARefusedSpecExitsTwoWithThePointer) {
    const fs::path spec =
        write_spec(dir_ / "bad.json", R"({"version": 1, "field": "builtin:tornado:16",
          "views": [{"mode": "no-such-mode"}]})");
    Server s(dir_ / "data");
    std::string out, err;
    EXPECT_EQ(run_tracevol({"submit", spec.string(), "--to", url_of(s.port()), "--wait"},
                           dir_ / "submit", &out, &err),
              2);
    EXPECT_TRUE(out.empty()) << out;
    EXPECT_NE(err.find("bad_spec"), std::string::npos) << err;
    EXPECT_NE(err.find("at /views/0/mode"), std::string::npos) << err;

    // A wrong token is refused too, a server that is not there is exit 1.
    const fs::path tokens = dir_ / "tokens";
    std::ofstream(tokens) << "alice alice-token-0123456789\n";
    fs::permissions(tokens, fs::perms::owner_read | fs::perms::owner_write);
    Server t(dir_ / "data2", {"--token-file", tokens.string()});
    const fs::path good = write_spec(dir_ / "good.json", kTiny);
    EXPECT_EQ(run_tracevol({"submit", good.string(), "--to", url_of(t.port())}, dir_ / "anon",
                           &out, &err, {"TRACEVOL_TOKEN=wrong-token-0123456789"}),
              2);
    EXPECT_NE(err.find("unauthorized"), std::string::npos) << err;
    EXPECT_EQ(run_tracevol({"submit", good.string(), "--to", url_of(t.port())}, dir_ / "alice",
                           &out, &err, {"TRACEVOL_TOKEN=alice-token-0123456789"}),
              0)
        << err;
    EXPECT_EQ(body(t.client("alice-token-0123456789").Get("/v1/jobs"))["jobs"].size(), 1u);
    const int port = t.port();
    t.stop(SIGTERM);
    const auto t0 = Clock::now();
    EXPECT_EQ(run_tracevol({"submit", good.string(), "--to", url_of(port), "--retries", "2"},
                           dir_ / "gone", &out, &err),
              1);
    EXPECT_NE(err.find("cannot reach"), std::string::npos) << err;
    EXPECT_NE(err.find("(3 of 3)"), std::string::npos) << err;  // 0.5 s, then 1 s
    EXPECT_LT(Clock::now() - t0, std::chrono::seconds(10));
}

// On a terminal the progress is one bar redrawn in place, with an ETA.
TEST_F(ServerTest, SubmitWaitOnATerminalShowsABarWithAnEta) {
    Server s(dir_ / "data");
    const fs::path spec_file = write_spec(dir_ / "some.json", spec(60));
    std::vector<std::string> args = {
        TRACEVOL_BINARY,  "submit", spec_file.string(),      "--to",
        url_of(s.port()), "--out",       (dir_ / "out").string(), "--wait"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int master = -1;
    const pid_t pid = forkpty(&master, nullptr, nullptr, nullptr);
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        execv(argv[0], argv.data());
        _exit(127);
    }
    std::string seen;
    const auto t0 = Clock::now();
    for (;;) {
        pollfd p{master, POLLIN, 0};
        if (::poll(&p, 1, 200) > 0) {
            char buf[4096];
            const ssize_t n = ::read(master, buf, sizeof buf);
            if (n <= 0) break;  // the child closed the terminal
            seen.append(buf, std::size_t(n));
        }
        if (Clock::now() - t0 > std::chrono::seconds(120)) {
            ::kill(pid, SIGKILL);
            ADD_FAILURE() << "still running: " << seen;
            break;
        }
    }
    ::close(master);
    int st = 0;
    ::waitpid(pid, &st, 0);
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << seen;
    EXPECT_NE(seen.find("\r["), std::string::npos) << seen;
    EXPECT_NE(seen.find("% running   frames"), std::string::npos) << seen;
    EXPECT_NE(seen.find("ETA "), std::string::npos) << seen;
    EXPECT_NE(seen.find("100%"), std::string::npos) << seen;
    EXPECT_EQ(seen.find("elapsed"), std::string::npos) << "the line form on a terminal";
    EXPECT_TRUE(fs::exists(dir_ / "out" / "frames" / "frame_0059.png"));
}

// A proxy in front of the real server that forwards the first submission, then answers 503
// as if the answer had been lost: the client's retry carries the same Idempotency-Key, and the
// server makes one job.
TEST_F(ServerTest, ASubmissionRetriedAfterA503MakesOneJob) {
    Server s(dir_ / "data");
    httplib::Server proxy;
    std::mutex m;
    std::vector<std::string> keys;
    proxy.Post("/v1/jobs", [&](const httplib::Request& req, httplib::Response& res) {
        auto c = s.client();
        const std::string key = req.get_header_value("Idempotency-Key");
        auto r = c.Post("/v1/jobs", httplib::Headers{{"Idempotency-Key", key}}, req.body,
                        req.get_header_value("Content-Type"));
        std::lock_guard lk(m);
        keys.push_back(key);
        if (keys.size() == 1 || !r) {
            res.status = 503;
            res.set_header("Retry-After", "1");
            res.set_content(R"({"error": "busy", "detail": "lost"})", "application/json");
            return;
        }
        res.status = r->status;
        res.set_content(r->body, "application/json");
    });
    const int port = proxy.bind_to_any_port("127.0.0.1");
    std::thread serving([&] { proxy.listen_after_bind(); });
    struct Stop {
        httplib::Server& p;
        std::thread& t;
        ~Stop() {
            p.stop();
            t.join();
        }
    } stop{proxy, serving};

    const fs::path spec = write_spec(dir_ / "tiny.json", kTiny);
    std::string out, err;
    const auto t0 = Clock::now();
    ASSERT_EQ(run_tracevol({"submit", spec.string(), "--to", url_of(port)}, dir_ / "submit",
                           &out, &err),
              0)
        << err;
    EXPECT_GE(Clock::now() - t0, std::chrono::milliseconds(900));  // Retry-After: 1 was kept
    EXPECT_NE(err.find("HTTP 503; trying again in 1.0 s"), std::string::npos) << err;
    {
        std::lock_guard lk(m);
        ASSERT_EQ(keys.size(), 2u);
        EXPECT_EQ(keys[0], keys[1]);
        EXPECT_FALSE(keys[0].empty());
    }
    auto c = s.client();
    const json jobs = body(c.Get("/v1/jobs"));
    ASSERT_EQ(jobs["jobs"].size(), 1u) << jobs.dump();
    EXPECT_EQ(jobs["jobs"][0]["id"].get<std::string>() + "\n", out);
}

TEST_F(ServerTest, CtrlCWhileWaitingCancelsTheJobUnlessDetached) {
    Server s(dir_ / "data");
    auto c = s.client();
    const fs::path long_spec = write_spec(dir_ / "long.json", spec(3000));
    for (const bool detach : {false, true}) {
        std::vector<std::string> args = {
            "submit", long_spec.string(),      "--to",  url_of(s.port()),
            "--out",       (dir_ / "out").string(), "--wait"};
        if (detach) args.push_back("--detach");
        Child child(args, dir_ / (detach ? "detached" : "attached"));
        std::string id;
        const auto t0 = Clock::now();
        while (!is_uuid_line(child.out()) && Clock::now() - t0 < std::chrono::seconds(30))
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        ASSERT_TRUE(is_uuid_line(child.out())) << child.err();
        id = child.out().substr(0, 36);
        wait_state(c, id, {"running"});
        child.signal(SIGINT);
        const int rc = child.wait(60);
        if (!detach) {
            EXPECT_EQ(rc, 1) << child.err();
            EXPECT_EQ(get_job(c, id)["state"], "cancelled") << child.err();
            EXPECT_NE(child.err().find("job " + id + " cancelled"), std::string::npos)
                << child.err();
        } else {
            EXPECT_EQ(rc, 130) << child.err();
            const std::string state = get_job(c, id)["state"];
            EXPECT_TRUE(state == "running" || state == "queued") << state;
            c.Delete("/v1/jobs/" + id);
            wait_state(c, id, {"cancelled"});
        }
    }
}

// A server that says a job succeeded and lists hostile output names: nothing may be written
// outside --out, whatever it sends.
class HostileServer {
public:
    HostileServer() {
        const std::string re = "/v1/jobs/([^/]+)";
        http_.Post("/v1/jobs", [this](const httplib::Request&, httplib::Response& res) {
            res.status = 202;
            res.set_content(json({{"id", id}, {"state", "queued"}}).dump(), "application/json");
        });
        http_.Get(re, [](const httplib::Request& req, httplib::Response& res) {
            res.set_content(json({{"id", req.matches[1]}, {"state", "succeeded"}}).dump(),
                            "application/json");
        });
        http_.Get(re + "/artifacts/report.json",
                  [this](const httplib::Request&, httplib::Response& res) {
                      res.set_content(json({{"files", files}}).dump(), "application/json");
                  });
        http_.Get(re + "/artifacts/(.+)", [this](const httplib::Request&, httplib::Response& res) {
            res.set_content(payload, "application/octet-stream");
        });
        port_ = http_.bind_to_any_port("127.0.0.1");
        thread_ = std::thread([this] { http_.listen_after_bind(); });
    }
    ~HostileServer() {
        http_.stop();
        thread_.join();
    }
    int port() const { return port_; }

    std::string id = some_uuid();
    std::vector<std::string> files;
    std::string payload = "written by the server";

private:
    httplib::Server http_;
    std::thread thread_;
    int port_ = 0;
};

TEST_F(ServerTest, AHostileServerCannotWriteOutsideOut) {
    HostileServer h;
    const fs::path spec = write_spec(dir_ / "tiny.json", kTiny);
    const fs::path out = dir_ / "a" / "out";
    fs::create_directories(out);
    fs::create_directory_symlink(dir_, out / "link");  // a link already in --out
    const auto run = [&](const std::vector<std::string>& extra = {}) {
        std::vector<std::string> args = {"submit", spec.string(), "--to",  url_of(h.port()),
                                         "--out",       out.string(),  "--wait"};
        args.insert(args.end(), extra.begin(), extra.end());
        std::string o, err;
        const int rc = run_tracevol(args, dir_ / "submit", &o, &err);
        return std::make_pair(rc, err);
    };
    const auto outside = [&] {
        std::set<std::string> found;
        for (const auto& e : fs::recursive_directory_iterator(dir_))
            if (e.is_regular_file() &&
                e.path().filename().string().find("evil") != std::string::npos)
                found.insert(e.path().string());
        return found;
    };
    const std::vector<std::string> hostile = {
        "../evil",      "../../evil", "frames/../../evil", "/tmp/evil_abs", "link/evil",
        "frames//evil", "./evil",     "a\\..\\evil",       "ev\x1b[2Jil",   ""};
    for (const std::string& name : hostile) {
        h.files = {"frames/frame_0000.png", name};
        const auto [rc, err] = run();
        EXPECT_EQ(rc, 1) << name << ": " << err;
        EXPECT_NE(err.find("would not stay inside"), std::string::npos) << name << ": " << err;
        EXPECT_EQ(err.find('\x1b'), std::string::npos);  // shown escaped
        EXPECT_TRUE(outside().empty()) << name;
        EXPECT_FALSE(fs::exists(out / "frames" / "frame_0000.png")) << "nothing before the check";
    }
    EXPECT_FALSE(fs::exists("/tmp/evil_abs"));

    // A job id that is not a uuid never becomes a folder or a URL.
    h.id = "../../evil";
    h.files = {"frames/frame_0000.png"};
    EXPECT_EQ(run().first, 1);
    h.id = some_uuid();

    // More bytes than --max-download: stopped, and no file (or temporary) is left.
    h.payload = std::string(64 * 1024, 'x');
    const auto [rc, err] = run({"--max-download", "16K"});
    EXPECT_EQ(rc, 1) << err;
    EXPECT_NE(err.find("--max-download"), std::string::npos) << err;
    EXPECT_FALSE(fs::exists(out / "frames" / "frame_0000.png"));
    EXPECT_FALSE(fs::exists(out / "frames" / ".frame_0000.png.part"));

    // Names that are fine are written where they say.
    h.payload = "ok";
    EXPECT_EQ(run().first, 0);
    EXPECT_EQ(slurp(out / "frames" / "frame_0000.png"), "ok");
    EXPECT_TRUE(fs::exists(out / "report.json"));
    EXPECT_TRUE(outside().empty());
}

}  // namespace
