#include "jobs/cli/submit_http.h"

#include <httplib.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "core/util/error.h"
#include "jobs/cli/args.h"
#include "jobs/cli/field_options.h"
#include "jobs/store/uuid.h"

namespace tracevol::cli {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr int kExitOk = 0, kExitFailed = 1, kExitRefused = 2, kExitDetached = 130;
constexpr const char* kWho = "tracevol submit";

// Retries of one request: never sleeping longer than the cap, whatever Retry-After says (a
// hostile or confused server cannot park the client forever); --retries of them (default 7:
// about a minute in all when the server is gone).
constexpr double kMaxRetryWait_s = 30;
constexpr std::size_t kMaxJsonBody = std::size_t(16) << 20;  // a status, listing or error

std::atomic<int> g_interrupts{0};
extern "C" void on_sigint(int) { g_interrupts.fetch_add(1); }

// Text from the server goes to a terminal: control bytes (escape sequences) are shown escaped.
std::string printable(const std::string& s, std::size_t max = 2000) {
    std::string out;
    for (unsigned char c : s.substr(0, max)) {
        if (c < 0x20 || c == 0x7f) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", c);
            out += buf;
        } else {
            out += char(c);
        }
    }
    if (s.size() > max) out += "...";
    return out;
}

struct Target {
    std::string host;
    int port = 0;
};

Target parse_target(const std::string& url) {
    const std::string scheme = "http://";
    if (url.rfind("https://", 0) == 0)
        throw Error(ErrorKind::InvalidArgument, "--to",
                    "'" + url +
                        "': https is not supported; use http:// on a trusted network or through a "
                        "tunnel (ssh -L) to the server");
    if (url.rfind(scheme, 0) != 0)
        throw Error(ErrorKind::InvalidArgument, "--to", "'" + url + "' is not http://HOST:PORT");
    std::string rest = url.substr(scheme.size());
    if (!rest.empty() && rest.back() == '/') rest.pop_back();
    const auto colon = rest.rfind(':');
    Target t;
    if (rest.empty() || rest.find('/') != std::string::npos || colon == std::string::npos ||
        colon == 0)
        throw Error(ErrorKind::InvalidArgument, "--to", "'" + url + "' is not http://HOST:PORT");
    t.host = rest.substr(0, colon);
    if (t.host.size() > 2 && t.host.front() == '[' && t.host.back() == ']')
        t.host = t.host.substr(1, t.host.size() - 2);
    const auto port = parse_integer(rest.substr(colon + 1));
    if (!port || *port < 1 || *port > 65535)
        throw Error(ErrorKind::InvalidArgument, "--to", "'" + url + "': the port is not 1..65535");
    t.port = int(*port);
    return t;
}

// --token-file (its first non-blank line, one word), else $TRACEVOL_TOKEN, else none.
std::string read_client_token(const std::optional<std::string>& file) {
    std::string token;
    if (file) {
        std::ifstream in(*file);
        if (!in) throw Error(ErrorKind::Io, *file, "cannot read the token file");
        for (std::string line; std::getline(in, line);) {
            std::istringstream words(line);
            std::vector<std::string> w;
            for (std::string x; words >> x;) w.push_back(x);
            if (w.empty()) continue;
            if (w.size() != 1)
                throw Error(ErrorKind::InvalidArgument, *file,
                            "expected the token alone on its first line");
            token = w[0];
            break;
        }
        if (token.empty()) throw Error(ErrorKind::InvalidArgument, *file, "holds no token");
    } else if (const char* t = std::getenv("TRACEVOL_TOKEN")) {
        token = t;
    }
    return token;
}

std::string read_whole(const std::string& path, std::uint64_t max) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(ErrorKind::Io, path, "cannot read it");
    std::ostringstream s;
    s << in.rdbuf();
    if (s.str().size() > max) throw Error(ErrorKind::LimitExceeded, path, "larger than 16 MiB");
    return s.str();
}

// A relative name the server sent, as a path below `root`, or nullopt when it would not stay
// there: absolute, empty or "." / ".." components, backslashes, control bytes, or a parent
// that is a symbolic link leading out.
std::optional<fs::path> safe_path_below(const fs::path& root, const std::string& name) {
    if (name.empty() || name.size() > 1024 || name.front() == '/') return std::nullopt;
    int depth = 0;
    std::size_t start = 0;
    for (;;) {
        const std::size_t slash = name.find('/', start);
        const std::string part = name.substr(start, slash - start);
        if (part.empty() || part == "." || part == ".." || part.size() > 255) return std::nullopt;
        for (unsigned char c : part)
            if (c < 0x20 || c == 0x7f || c == '\\') return std::nullopt;
        if (++depth > 8) return std::nullopt;
        if (slash == std::string::npos) break;
        start = slash + 1;
    }
    const fs::path p = root / name;
    std::error_code ec;
    const fs::path real_root = fs::weakly_canonical(root, ec);
    const fs::path real_parent = fs::weakly_canonical(p.parent_path(), ec);
    if (ec) return std::nullopt;
    const auto r = real_parent.lexically_relative(real_root);
    if (r.empty() || *r.begin() == "..") return std::nullopt;
    return p;
}

std::string url_encode_path(const std::string& name) {
    std::string out;
    for (unsigned char c : name) {
        if (std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.' || c == '~') {
            out += char(c);
        } else {
            char buf[4];
            std::snprintf(buf, sizeof buf, "%%%02X", c);
            out += buf;
        }
    }
    return out;
}

// A server's answer, read to memory up to kMaxJsonBody.
struct Reply {
    int status = 0;  // 0: no answer (connection error)
    std::string body;
    std::string error;  // the transport's error, when status is 0
    httplib::Headers headers;
    double retry_after_s = -1;  // from Retry-After, -1 when absent
};

class Session {
public:
    Session(const Target& t, std::string token, int retries)
        : target_(t), token_(std::move(token)), tries_(retries + 1) {}

    httplib::Client client() const {
        httplib::Client c(target_.host, target_.port);
        c.set_connection_timeout(10, 0);
        c.set_read_timeout(60, 0);
        c.set_write_timeout(60, 0);
        c.set_keep_alive(false);
        if (!token_.empty()) c.set_bearer_token_auth(token_);
        return c;
    }

    // One request, retried on connection errors and on 429 / 503 (honouring Retry-After,
    // capped), up to tries_ times; `send` makes it once with a fresh client. The last reply (or
    // connection error) is returned.
    template <class Send>
    Reply with_retries(const char* what, Send send, bool quiet = false) {
        Reply r;
        double backoff = 0.5;
        for (int attempt = 1;; ++attempt) {
            r = send();
            const bool transient = r.status == 0 || r.status == 429 || r.status == 503;
            if (!transient || attempt >= tries_ || g_interrupts.load() > 1) return r;
            double wait = r.retry_after_s >= 0 ? r.retry_after_s : backoff;
            wait = std::min(std::max(wait, 0.1), kMaxRetryWait_s);
            backoff = std::min(backoff * 2, kMaxRetryWait_s);
            if (!quiet)
                std::fprintf(
                    stderr, "%s: %s: %s; trying again in %.1f s (%d of %d)\n", kWho, what,
                    r.status ? ("HTTP " + std::to_string(r.status)).c_str() : r.error.c_str(), wait,
                    attempt + 1, tries_);
            sleep_for(wait);
        }
    }

    Reply get_json(const std::string& path) {
        return with_retries(
            "GET",
            [&] {
                Reply r;
                bool too_big = false;
                auto c = client();
                auto res = c.Get(
                    path, httplib::Headers{}, [&](const httplib::Response&) { return true; },
                    [&](const char* d, std::size_t n) {
                        if (r.body.size() + n > kMaxJsonBody) return too_big = true, false;
                        r.body.append(d, n);
                        return true;
                    });
                return fill(r, res, too_big);
            },
            true);
    }

    static Reply fill(Reply& r, const httplib::Result& res, bool too_big = false) {
        if (too_big) {
            r.status = 0;
            r.error = "the answer is larger than the client reads";
            return r;
        }
        if (!res) {
            r.status = 0;
            r.error = httplib::to_string(res.error());
            return r;
        }
        r.status = res->status;
        if (r.body.empty()) r.body = res->body;
        r.headers = res->headers;
        if (res->has_header("Retry-After")) {
            const auto v = parse_integer(res->get_header_value("Retry-After"));
            if (v && *v >= 0) r.retry_after_s = double(std::min<long long>(*v, 1000000));
        }
        return r;
    }

    // Sleeps, waking early on Ctrl-C.
    static void sleep_for(double s) {
        const auto end = Clock::now() + std::chrono::duration<double>(s);
        const int seen = g_interrupts.load();
        while (Clock::now() < end && g_interrupts.load() == seen)
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }

private:
    Target target_;
    std::string token_;
    int tries_;
};

json parse_json(const Reply& r) { return json::parse(r.body, nullptr, false); }

// "409 idempotency_key_reused: ... (at /views/0/mode)" and every further spec error.
void print_server_error(const char* what, const Reply& r) {
    const json j = parse_json(r);
    if (!j.is_object() || !j.contains("error")) {
        std::fprintf(stderr, "%s: %s: HTTP %d: %s\n", kWho, what, r.status,
                     printable(r.body, 300).c_str());
        return;
    }
    const auto str = [](const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); };
    std::fprintf(stderr, "%s: %s: HTTP %d %s: %s\n", kWho, what, r.status,
                 printable(str(j["error"])).c_str(),
                 printable(j.contains("detail") ? str(j["detail"]) : "").c_str());
    if (j.contains("pointer"))
        std::fprintf(stderr, "  at %s\n", printable(str(j["pointer"])).c_str());
    if (j.contains("errors") && j["errors"].is_array() && j["errors"].size() > 1)
        for (const json& e : j["errors"])
            if (e.is_object())
                std::fprintf(stderr, "  %s: %s\n",
                             printable(e.contains("pointer") ? str(e["pointer"]) : "").c_str(),
                             printable(e.contains("message") ? str(e["message"]) : "").c_str());
}

std::string job_error_text(const json& job) {
    if (!job.contains("error") || !job["error"].is_object()) return "";
    const json& e = job["error"];
    std::string s = e.value("error", std::string("?")) + ": " + e.value("detail", std::string());
    if (e.contains("pointer") && e["pointer"].is_string())
        s += " (at " + e["pointer"].get<std::string>() + ")";
    return printable(s);
}

// The pipeline's stages in order, for one overall fraction (stages differ in cost: the ETA is
// a rough guide).
double overall_progress(const json& job) {
    static const std::vector<std::string> kStages = {
        "field", "lines", "coherence", "trace_volume", "normals", "frames", "outputs"};
    const std::string stage =
        job.value("stage", json()).is_string() ? job["stage"].get<std::string>() : "";
    double p = job.value("progress", json()).is_number() ? job["progress"].get<double>() : 0;
    p = std::clamp(std::isfinite(p) ? p : 0, 0.0, 1.0);
    for (std::size_t i = 0; i < kStages.size(); ++i)
        if (kStages[i] == stage) return (double(i) + p) / double(kStages.size());
    return 0;
}

std::string clock_text(double s) {
    if (!std::isfinite(s) || s < 0) return "--:--";
    const long t = long(s + 0.5);
    char buf[32];
    if (t >= 3600)
        std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
    else
        std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
    return buf;
}

class ProgressView {
public:
    ProgressView() : tty_(::isatty(2) != 0), start_(Clock::now()) {}

    void show(const json& job) {
        const std::string state = job.value("state", std::string("?"));
        const std::string stage =
            job.value("stage", json()).is_string() ? job["stage"].get<std::string>() : "";
        const double f = state == "succeeded" ? 1.0 : overall_progress(job);
        const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
        if (state == "running" && run_start_ < 0) run_start_ = elapsed;
        const double ran = run_start_ < 0 ? 0 : elapsed - run_start_;
        const double eta = f > 0.02 ? ran * (1 - f) / f : NAN;
        if (tty_) {
            constexpr int kWidth = 30;
            const int filled = int(f * kWidth);
            std::string bar(std::size_t(filled), '#');
            bar += std::string(std::size_t(kWidth - filled), '.');
            std::fprintf(stderr, "\r[%s] %3d%% %-9s %-12s ETA %s   ", bar.c_str(), int(f * 100),
                         printable(state, 20).c_str(), printable(stage, 20).c_str(),
                         clock_text(eta).c_str());
            shown_ = true;
        } else if (last_line_ < 0 || elapsed - last_line_ >= 5 || state != last_state_) {
            std::fprintf(stderr, "%s: %s %s %d%% (%s elapsed, ETA %s)\n", kWho,
                         printable(state, 20).c_str(), printable(stage, 20).c_str(), int(f * 100),
                         clock_text(elapsed).c_str(), clock_text(eta).c_str());
            last_line_ = elapsed;
        }
        last_state_ = state;
    }
    void end() {
        if (tty_ && shown_) std::fputc('\n', stderr);
        shown_ = false;
    }

private:
    bool tty_;
    Clock::time_point start_;
    double run_start_ = -1, last_line_ = -1;
    std::string last_state_;
    bool shown_ = false;
};

// Downloads one output into `dest` (through a temporary name beside it, renamed at the end),
// counting against `budget` bytes. Returns "" or why it failed.
std::string download(Session& session, const std::string& url, const fs::path& dest,
                     std::uint64_t* budget) {
    const fs::path tmp = dest.parent_path() / ("." + dest.filename().string() + ".part");
    std::string why;
    Reply r = session.with_retries(
        "download",
        [&] {
            Reply rep;
            std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
            if (!out) {
                rep.status = -1;
                why = "cannot write " + tmp.string();
                return rep;
            }
            std::uint64_t got = 0;
            bool over = false;
            int head_status = 0;
            auto c = session.client();
            auto res = c.Get(
                url, httplib::Headers{},
                [&](const httplib::Response& head) {
                    head_status = head.status;
                    if (head.status != 200) return true;  // an error body: read to memory below
                    const std::string len = head.get_header_value("Content-Length");
                    const auto n = parse_integer(len);
                    if (n && (*n < 0 || std::uint64_t(*n) > *budget)) return over = true, false;
                    return true;
                },
                [&](const char* d, std::size_t n) {
                    got += n;
                    if (got > *budget) return over = true, false;
                    if (head_status != 200) {  // an error's body, for the message
                        if (rep.body.size() < 4096)
                            rep.body.append(d, std::min<std::size_t>(n, 4096));
                        return true;
                    }
                    out.write(d, std::streamsize(n));
                    return bool(out);
                });
            out.close();
            if (over) {
                rep.status = -1;
                why = "larger than the download limit (--max-download) allows";
                return rep;
            }
            Session::fill(rep, res);
            if (rep.status == 200) *budget -= got;
            return rep;
        },
        true);
    std::error_code ec;
    if (!why.empty() || r.status != 200) {
        fs::remove(tmp, ec);
        if (why.empty())
            why = r.status ? "HTTP " + std::to_string(r.status) + ": " + printable(r.body, 300)
                           : r.error;
        return why;
    }
    fs::rename(tmp, dest, ec);
    if (ec) {
        fs::remove(tmp, ec);
        return "cannot rename into " + dest.string();
    }
    return "";
}

// Every output of a succeeded job into out_dir: report.json first read to learn the names,
// each name checked, the files downloaded, report.json written last (a complete folder has it).
int download_outputs(Session& session, const std::string& id, const fs::path& out_dir,
                     std::uint64_t budget) {
    const std::string base = "/v1/jobs/" + id + "/artifacts/";
    const Reply rr = session.get_json(base + "report.json");
    if (rr.status != 200) {
        print_server_error("reading report.json", rr);
        return kExitFailed;
    }
    const json report = parse_json(rr);
    if (!report.is_object() || !report.contains("files") || !report["files"].is_array()) {
        std::fprintf(stderr, "%s: the server's report.json has no list of files\n", kWho);
        return kExitFailed;
    }
    std::vector<std::pair<std::string, fs::path>> files;
    for (const json& f : report["files"]) {
        const std::string name = f.is_string() ? f.get<std::string>() : f.dump();
        if (name == "report.json") continue;
        const std::optional<fs::path> p = safe_path_below(out_dir, name);
        if (!p) {
            std::fprintf(stderr,
                         "%s: the server named an output '%s', which would not stay inside %s; "
                         "nothing was downloaded\n",
                         kWho, printable(name, 200).c_str(), out_dir.string().c_str());
            return kExitFailed;
        }
        files.emplace_back(name, *p);
    }
    if (rr.body.size() > budget) {
        std::fprintf(stderr, "%s: report.json is larger than --max-download\n", kWho);
        return kExitFailed;
    }
    budget -= rr.body.size();
    for (const auto& [name, path] : files) {
        if (g_interrupts.load() > 0) {  // the job succeeded: nothing to cancel, stop here
            std::fprintf(stderr, "%s: interrupted: the outputs in %s are incomplete\n", kWho,
                         out_dir.string().c_str());
            return kExitFailed;
        }
        std::error_code ec;
        fs::create_directories(path.parent_path(), ec);
        // Created folders are checked again: a name cannot go out through a link made meanwhile.
        if (ec || !safe_path_below(out_dir, name)) {
            std::fprintf(stderr, "%s: cannot make the folder for %s\n", kWho,
                         printable(name).c_str());
            return kExitFailed;
        }
        const std::string why = download(session, base + url_encode_path(name), path, &budget);
        if (!why.empty()) {
            std::fprintf(stderr, "%s: downloading %s: %s\n", kWho, printable(name).c_str(),
                         why.c_str());
            return kExitFailed;
        }
    }
    const fs::path report_path = out_dir / "report.json";
    const fs::path tmp = out_dir / ".report.json.part";
    {
        std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
        o << rr.body;
        if (!o) {
            std::fprintf(stderr, "%s: cannot write %s\n", kWho, tmp.string().c_str());
            return kExitFailed;
        }
    }
    std::error_code ec;
    fs::rename(tmp, report_path, ec);
    if (ec) {
        std::fprintf(stderr, "%s: cannot write %s\n", kWho, report_path.string().c_str());
        return kExitFailed;
    }
    std::fprintf(stderr, "%s: %zu files and report.json in %s\n", kWho, files.size(),
                 out_dir.string().c_str());
    return kExitOk;
}

// Ctrl-C while waiting: the job is cancelled (DELETE) and followed until it says so, unless a
// second Ctrl-C comes first.
int cancel_job(Session& session, const std::string& id, ProgressView& view) {
    view.end();
    std::fprintf(stderr, "%s: interrupted: cancelling job %s (Ctrl-C again to stop waiting)\n",
                 kWho, id.c_str());
    const std::string path = "/v1/jobs/" + id;
    const Reply d = session.with_retries("cancel", [&] {
        Reply r;
        auto c = session.client();
        return Session::fill(r, c.Delete(path));
    });
    if (d.status != 200 && d.status != 202 && d.status != 409) {
        print_server_error("cancelling", d);
        return kExitFailed;
    }
    const auto t0 = Clock::now();
    while (g_interrupts.load() < 2 && Clock::now() - t0 < std::chrono::seconds(30)) {
        const Reply r = session.get_json(path);
        const json j = parse_json(r);
        if (r.status == 200 && j.is_object()) {
            const std::string state = j.value("state", std::string());
            if (state == "cancelled" || state == "failed" || state == "succeeded") {
                std::fprintf(stderr, "%s: job %s %s\n", kWho, id.c_str(), state.c_str());
                return state == "succeeded" ? kExitOk : kExitFailed;
            }
        }
        Session::sleep_for(0.2);
    }
    std::fprintf(stderr, "%s: job %s was asked to stop\n", kWho, id.c_str());
    return kExitFailed;
}

// Installs the Ctrl-C handler for the wait (no SA_RESTART: sleeps and reads wake up) and puts
// the old one back after.
struct SigintGuard {
    struct sigaction old {};
    SigintGuard() {
        g_interrupts = 0;
        struct sigaction sa {};
        sa.sa_handler = on_sigint;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, &old);
    }
    ~SigintGuard() { sigaction(SIGINT, &old, nullptr); }
};

}  // namespace

int run_submit_http(const std::vector<std::string>& argv) {
    const std::vector<OptionSpec> specs = {
        {"field", true, false, "FILE  the field to upload (.vtk .vti .vtr .nrrd .vec)"},
        {"to", true, false, "http://HOST:PORT  the tracevol serve to submit to"},
        {"out", true, false, "DIR  where --wait puts the outputs (default ./JOB_ID)"},
        {"wait", false, false, "follow the job, then download its outputs"},
        {"detach", false, false, "with --wait: Ctrl-C stops waiting but leaves the job running"},
        {"token-file", true, false, "FILE  the bearer token (default $TRACEVOL_TOKEN)"},
        {"max-download", true, false, "BYTES  most bytes downloaded in all (default 8G; K/M/G)"},
        {"retries", true, false,
         "N  tries again after a connection error, 429 or 503, per request (default 7)"},
        {"help", false, false, "show this help"},
    };
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol submit SPEC.json [--field FILE] --to http://HOST:PORT "
                     "[--out DIR] [--wait] [--detach] [--token-file F]\n\n"
                  << format_options(specs);
        return kExitOk;
    }
    if (args.positional().size() != 1)
        throw Error(ErrorKind::InvalidArgument, "SPEC.json",
                    args.positional().empty()
                        ? "name one spec file"
                        : "only one spec file, not '" + args.positional()[1] + "' too");
    const Target target = parse_target(args.required("to"));
    const std::string spec_text = read_whole(args.positional()[0], kMaxJsonBody);
    const std::optional<std::string> field = args.str("field");
    std::uint64_t field_size = 0;
    if (field) {
        std::error_code ec;
        field_size = fs::file_size(*field, ec);
        if (ec || !fs::is_regular_file(*field))
            throw Error(ErrorKind::Io, *field, "cannot read the field file");
    }
    const std::uint64_t max_download =
        parse_bytes(args.str_or("max-download", "8G"), "--max-download");
    const bool wait = args.flag("wait"), detach = args.flag("detach");
    Session session(target, read_client_token(args.str("token-file")),
                    args.int_or("retries", 7, 0, 100));

    // One key for every try of this submission: a retry after a lost answer, a 503 or a 429
    // finds the job the first try made instead of making a second.
    const std::string key = random_uuid();
    const std::string boundary = "tracevol-" + random_uuid();
    std::string head, tail;
    if (field) {
        const std::string fname = fs::path(*field).filename().string();
        std::string quoted;
        for (char c : fname) quoted += (c == '"' || c == '\\' || c == '\r' || c == '\n') ? '_' : c;
        head = "--" + boundary +
               "\r\nContent-Disposition: form-data; name=\"spec\"\r\nContent-Type: "
               "application/json\r\n\r\n" +
               spec_text + "\r\n--" + boundary +
               "\r\nContent-Disposition: form-data; name=\"field\"; filename=\"" + quoted +
               "\"\r\nContent-Type: application/octet-stream\r\n\r\n";
        tail = "\r\n--" + boundary + "--\r\n";
    }
    const Reply sub = session.with_retries("submitting", [&] {
        Reply r;
        auto c = session.client();
        const httplib::Headers h = {{"Idempotency-Key", key}};
        if (!field) return Session::fill(r, c.Post("/v1/jobs", h, spec_text, "application/json"));
        // The upload is streamed from the file (a retry starts it again from offset 0).
        auto in = std::make_shared<std::ifstream>(*field, std::ios::binary);
        const std::uint64_t total = head.size() + field_size + tail.size();
        auto res = c.Post(
            "/v1/jobs", h, std::size_t(total),
            [&, in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                std::string chunk;
                if (offset < head.size()) {
                    chunk = head.substr(offset, length);
                } else if (offset < head.size() + field_size) {
                    chunk.resize(std::min<std::size_t>(length, 1 << 16));
                    in->clear();
                    in->seekg(std::streamoff(offset - head.size()));
                    in->read(chunk.data(), std::streamsize(chunk.size()));
                    chunk.resize(std::size_t(in->gcount()));
                    if (chunk.empty()) return false;  // the file shrank
                } else {
                    chunk = tail.substr(offset - head.size() - field_size, length);
                }
                return sink.write(chunk.data(), chunk.size());
            },
            "multipart/form-data; boundary=" + boundary);
        return Session::fill(r, res);
    });
    if (sub.status == 0) {
        std::fprintf(stderr, "%s: cannot reach %s:%d: %s\n", kWho, target.host.c_str(), target.port,
                     sub.error.c_str());
        return kExitFailed;
    }
    if (sub.status == 429 || sub.status == 503 || sub.status >= 500) {
        print_server_error("the server did not take the job", sub);
        return kExitFailed;
    }
    if (sub.status != 200 && sub.status != 202) {
        print_server_error("refused", sub);
        return kExitRefused;
    }
    const json job = parse_json(sub);
    const std::string id = job.is_object() && job.contains("id") && job["id"].is_string()
                               ? job["id"].get<std::string>()
                               : "";
    if (!is_uuid(id)) {  // it names URLs and the default output folder
        std::fprintf(stderr, "%s: the server answered %d without a job id one can use: %s\n", kWho,
                     sub.status, printable(sub.body, 300).c_str());
        return kExitFailed;
    }
    std::printf("%s\n", id.c_str());
    std::fflush(stdout);
    if (!wait) return kExitOk;

    const fs::path out_dir = args.str_or("out", id);
    {
        std::error_code ec;
        fs::create_directories(out_dir, ec);
        if (ec) throw Error(ErrorKind::Io, out_dir.string(), "cannot create the folder");
    }
    SigintGuard sigint;
    ProgressView view;
    const std::string path = "/v1/jobs/" + id;
    int lost = 0;
    for (;;) {
        if (g_interrupts.load() > 0) {
            if (detach) {
                view.end();
                std::fprintf(stderr,
                             "%s: stopped waiting; job %s goes on (GET %s, DELETE to cancel)\n",
                             kWho, id.c_str(), path.c_str());
                return kExitDetached;
            }
            return cancel_job(session, id, view);
        }
        const Reply r = session.get_json(path);
        const json j = parse_json(r);
        if (r.status != 200 || !j.is_object() || !j.contains("state")) {
            // get_json has retried already; a few more rounds before giving up on the server.
            if (r.status != 0 && r.status != 429 && r.status != 503) {
                view.end();
                print_server_error("following the job", r);
                return kExitFailed;
            }
            if (++lost > 3) {
                view.end();
                std::fprintf(stderr, "%s: lost the server (%s); job %s may still run\n", kWho,
                             r.error.c_str(), id.c_str());
                return kExitFailed;
            }
            continue;
        }
        lost = 0;
        view.show(j);
        const std::string state = j.value("state", std::string());
        if (state == "succeeded") {
            view.end();
            return download_outputs(session, id, out_dir, max_download);
        }
        if (state == "failed" || state == "cancelled") {
            view.end();
            std::fprintf(stderr, "%s: job %s %s: %s\n", kWho, id.c_str(), state.c_str(),
                         job_error_text(j).c_str());
            return kExitFailed;
        }
        Session::sleep_for(::isatty(2) ? 0.25 : 0.5);
    }
}

}  // namespace tracevol::cli
