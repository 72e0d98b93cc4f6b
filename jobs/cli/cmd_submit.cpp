// tracevol submit SPEC.json --to slurm --out DIR: the job as a chain of Slurm jobs
// (jobs/cluster/slurm_chain.h): prepare -> frames array -> finalize, all reading and filling
// DIR/.tracevol/cache. Also `tracevol status DIR`, `tracevol cancel DIR`, and `slurm-task`,
// the command the chain's batch scripts run. Exit codes: 0 ok (with --wait: the chain
// succeeded), 1 the chain failed or was cancelled, 2 bad input or sbatch refused.
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "core/field/builtin/analytic_field.h"
#include "core/io/atomic_file.h"
#include "core/util/content_hash.h"
#include "core/util/error.h"
#include "jobs/cli/args.h"
#include "jobs/cli/commands.h"
#include "jobs/cluster/slurm_chain.h"
#include "jobs/pipeline/pipeline.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::cli {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

// ---- running sbatch, squeue, scancel ------------------------------------------------------

struct CommandResult {
    int status = -1;  // exit status; 127 when it could not be run
    std::string out, err;
};

std::string read_all(int fd) {
    std::string s;
    char buf[4096];
    for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;) s.append(buf, std::size_t(n));
    return s;
}

// argv[0] through $PATH, no shell; stdout and stderr captured (stderr to a temp file, so that
// neither pipe can fill and block the child).
CommandResult run_command(const std::vector<std::string>& argv) {
    CommandResult r;
    int out[2];
    if (::pipe(out) != 0) return r;
    char err_name[] = "/tmp/tracevol-cmd-XXXXXX";
    const int err_fd = ::mkstemp(err_name);
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::dup2(out[1], 1);
        if (err_fd >= 0) ::dup2(err_fd, 2);
        ::close(out[0]);
        std::vector<char*> a;
        for (const std::string& s : argv) a.push_back(const_cast<char*>(s.c_str()));
        a.push_back(nullptr);
        ::execvp(a[0], a.data());
        std::fprintf(stderr, "cannot run %s\n", a[0]);
        ::_exit(127);
    }
    ::close(out[1]);
    r.out = read_all(out[0]);
    ::close(out[0]);
    int st = 0;
    ::waitpid(pid, &st, 0);
    r.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    if (err_fd >= 0) {
        ::lseek(err_fd, 0, SEEK_SET);
        r.err = read_all(err_fd);
        ::close(err_fd);
        ::unlink(err_name);
    }
    return r;
}

std::string trim(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ' || s.back() == '\r')) s.pop_back();
    return s;
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
    std::string s;
    for (const std::string& x : v) s += (s.empty() ? "" : sep) + x;
    return s;
}

// ---- the chain's state on disk ---------------------------------------------------------------

std::string chain_file(const std::string& out) { return chain_dir(out) + "/chain.json"; }
std::string tasks_dir(const std::string& out) { return chain_dir(out) + "/tasks"; }
std::string cache_dir_of(const std::string& out) { return chain_dir(out) + "/cache"; }

std::string task_name(int submission, ChainJob job, int index) {
    std::string n = "s" + std::to_string(submission) + "-" + to_string(job);
    if (job == ChainJob::Frames) n += "-" + std::to_string(index);
    return n;
}

std::optional<Json> read_json(const std::string& path) {
    std::ifstream in(path);
    if (!in) return {};
    try {
        return Json::parse(in);
    } catch (const std::exception&) {
        return {};
    }
}

void write_json(const std::string& path, const Json& j) {
    write_file_atomically(path, [&](std::ostream& o) { o << j.dump(2) << "\n"; });
}

Json load_chain(const std::string& out) {
    auto j = read_json(chain_file(out));
    if (!j || !j->contains("id"))
        throw Error(ErrorKind::InvalidArgument, out,
                    "holds no tracevol chain (no .tracevol/chain.json): not an --out of "
                    "`tracevol submit --to slurm`");
    return *j;
}

std::string spec_hash(const std::string& path) { return ContentHash().add_file(path).hex(); }

std::string now_utc() {
    const std::time_t t = std::time(nullptr);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
    return buf;
}

double now_epoch() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

std::string node_name() {
    if (const char* n = std::getenv("SLURMD_NODENAME")) return n;
    char h[256] = {0};
    return ::gethostname(h, sizeof h - 1) == 0 ? h : "unknown";
}

std::string env_or(const char* name, const std::string& fallback) {
    const char* v = std::getenv(name);
    return v && *v ? v : fallback;
}

ChainPlan plan_of(const Json& chain) {
    ChainPlan p;
    p.id = chain["id"];
    p.out_dir = chain["out"];
    p.binary = chain["binary"];
    p.workdir = chain["workdir"];
    const Json& s = chain["slurm"];
    auto get = [&](const char* k) { return s.value(k, std::string()); };
    p.slurm.partition = get("partition");
    p.slurm.account = get("account");
    p.slurm.qos = get("qos");
    p.slurm.time = get("time");
    p.slurm.mem = get("mem");
    p.slurm.cpus_per_task = get("cpus_per_task");
    p.slurm.gpus_per_task = get("gpus_per_task");
    p.slurm.constraint = get("constraint");
    for (const auto& a : s["sbatch_args"]) p.slurm.sbatch_args.push_back(a);
    return p;
}

ChainSubmission submission_of(const Json& s) {
    ChainSubmission c;
    c.number = s["number"];
    c.prepare = s["prepare"];
    for (const auto& t : s["tasks"]) c.tasks.push_back({t[0], t[1]});
    return c;
}

// The spec as the chain's jobs read it: the submitted file, with --field.
RenderSpec chain_spec(const Json& chain) {
    const std::string path = chain["spec"];
    if (spec_hash(path) != chain["spec_hash"])
        throw Error(ErrorKind::InvalidArgument, path,
                    "changed since it was submitted; submit it again to a new --out");
    RenderSpec spec = read_render_spec(path);
    if (chain.contains("field") && chain["field"].is_string()) spec.field.source = chain["field"];
    return spec;
}

// Frames whose files are not all there.
std::vector<int> missing_frames(const RenderSpec& spec, const std::string& out) {
    std::vector<int> missing;
    for (int f = 0; f < spec.animation.frames; ++f) {
        for (const std::string& file : frame_files(spec, f)) {
            std::error_code ec;
            if (!fs::is_regular_file(fs::path(out) / file, ec)) {
                missing.push_back(f);
                break;
            }
        }
    }
    return missing;
}

// ---- slurm-task: what the batch scripts run ---------------------------------------------------

// The task's own report: where it ran, how long, what the pipeline said, or its error.
Json task_record(const Json& chain, int submission, ChainJob job, int index) {
    Json t;
    t["chain"] = chain["id"];
    t["submission"] = submission;
    t["part"] = to_string(job);
    if (job == ChainJob::Frames) t["task"] = index;
    t["node"] = node_name();
    t["job_id"] = env_or("SLURM_JOB_ID", "");
    if (job == ChainJob::Frames) {
        t["array_job_id"] = env_or("SLURM_ARRAY_JOB_ID", "");
        t["array_task_id"] = env_or("SLURM_ARRAY_TASK_ID", "");
    }
    return t;
}

// A failed prepare or frames job ends the chain (its dependents are cancelled by Slurm, so no
// finalize runs): the chain's report.json says so, with the error.
void write_failed_report(const Json& chain, const Json& task, const std::string& out) {
    Json j;
    j["tracevol"] = {{"version", "0.1.0"}, {"report", 1}};
    j["status"] = "failed";
    j["error"] = task.value("error", std::string());
    j["failed"] = task;
    j["cluster"] = {{"scheduler", "slurm"}, {"id", chain["id"]}};
    write_json((fs::path(out) / "report.json").string(), j);
}

std::vector<Json> task_reports(const std::string& out, const std::string& prefix_part) {
    std::vector<Json> r;
    std::error_code ec;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(tasks_dir(out), ec)) {
        const std::string n = e.path().filename().string();
        if (n[0] != '.' && e.path().extension() == ".json" &&
            n.find(".pipeline.") == std::string::npos && n.find(".progress.") == std::string::npos)
            files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& p : files)
        if (auto j = read_json(p.string()); j && j->value("part", "") == prefix_part)
            r.push_back(*j);
    return r;
}

Json stage_summary(const Json& report) {
    Json s = Json::array();
    if (!report.contains("stages")) return s;
    for (const auto& st : report["stages"])
        s.push_back({{"name", st["name"]},
                     {"run", st["run"]},
                     {"cached", st["cached"]},
                     {"seconds", st["seconds"]}});
    return s;
}

// finalize: every frame there, the tasks' reports merged into the pipeline's own.
Json merge_reports(const Json& chain, const RenderSpec& spec, const std::string& out,
                   Json final_report, const Json& finalize_task) {
    Json tasks = Json::array();
    double frames_seconds = 0;
    Json gl;
    // The frames each task rendered, the latest submission's task for a frame counting.
    for (const Json& t : task_reports(out, "frames")) {
        if (t.value("status", "") != "ok") continue;
        Json e = t;
        e.erase("report");
        e["stages"] = stage_summary(t["report"]);
        for (const auto& st : t["report"]["stages"])
            if (st["name"] == "frames") frames_seconds += st["seconds"].get<double>();
        if (gl.is_null() && t["report"].contains("gl")) gl = t["report"]["gl"];
        tasks.push_back(e);
    }
    Json prepare;
    for (const Json& t : task_reports(out, "prepare"))
        if (t.value("status", "") == "ok") {
            prepare = t;
            prepare.erase("report");
            prepare["stages"] = stage_summary(t["report"]);
        }
    Json& j = final_report;
    j.erase("part");
    if (!gl.is_null()) j["gl"] = gl;
    for (auto& st : j["stages"]) {
        if (st["name"] != "frames") continue;
        const bool run = !tasks.empty();
        st["run"] = run;
        st["why"] = run ? "the spec has views and asks for PNG or EXR (" +
                              std::to_string(tasks.size()) +
                              " Slurm array tasks, their seconds summed)"
                        : std::string(st["why"]);
        st["seconds"] = frames_seconds;
    }
    Json files = Json::array();
    for (int f = 0; f < spec.animation.frames; ++f)
        for (const std::string& file : frame_files(spec, f)) files.push_back(file);
    for (const auto& f : j["files"]) files.push_back(f);
    files.push_back("report.json");
    j["frames"] = {
        {"first", 0}, {"last", spec.animation.frames - 1}, {"of", spec.animation.frames}};
    j["files"] = files;
    double first_start = finalize_task.value("started", now_epoch());
    if (prepare.contains("started")) first_start = prepare["started"];
    for (const auto& t : tasks) first_start = std::min(first_start, t["started"].get<double>());
    j["status"] = "ok";
    j["cluster"] = {{"scheduler", "slurm"},
                    {"id", chain["id"]},
                    {"submissions", chain["submissions"]},
                    {"prepare", prepare},
                    {"tasks", tasks},
                    {"finalize", finalize_task},
                    {"wall_seconds", now_epoch() - first_start}};
    return j;
}

int slurm_task(const std::vector<std::string>& argv) {
    if (argv.size() != 3)
        throw Error(ErrorKind::InvalidArgument, "slurm-task",
                    "usage: tracevol slurm-task prepare|frames|finalize OUT SUBMISSION (run by the "
                    "batch scripts of `tracevol submit --to slurm`)");
    const std::string part = argv[0], out = argv[1];
    const int number = std::stoi(argv[2]);
    const ChainJob job = part == "prepare"  ? ChainJob::Prepare
                         : part == "frames" ? ChainJob::Frames
                         : part == "finalize"
                             ? ChainJob::Finalize
                             : throw Error(ErrorKind::InvalidArgument, "slurm-task", part);
    const Json chain = load_chain(out);
    const Json* sub = nullptr;
    for (const auto& s : chain["submissions"])
        if (s["number"] == number) sub = &s;
    if (!sub) throw Error(ErrorKind::InvalidArgument, out, "no submission " + argv[2]);
    const ChainSubmission s = submission_of(*sub);
    int index = 0;
    if (job == ChainJob::Frames) {
        index = std::stoi(env_or("SLURM_ARRAY_TASK_ID", "0"));
        if (index < 0 || index >= int(s.tasks.size()))
            throw Error(ErrorKind::InvalidArgument, "SLURM_ARRAY_TASK_ID",
                        std::to_string(index) + " is not a task of submission " + argv[2]);
    }
    const std::string name = task_name(number, job, index);
    const std::string record_path = tasks_dir(out) + "/" + name + ".json";
    Json t = task_record(chain, number, job, index);
    t["started"] = now_epoch();
    const auto t0 = std::chrono::steady_clock::now();
    std::fprintf(stderr, "tracevol %s: chain %s on %s, job %s\n", name.c_str(),
                 std::string(chain["id"]).c_str(), node_name().c_str(),
                 env_or("SLURM_JOB_ID", "?").c_str());
    try {
        const RenderSpec spec = chain_spec(chain);
        PipelineOptions o;
        o.out_dir = out;
        o.cache_dir = cache_dir_of(out);
        o.cache_limit = std::numeric_limits<std::uint64_t>::max();  // the job's own cache
        o.threads = std::atoi(env_or("SLURM_CPUS_PER_TASK", "0").c_str());
        o.part = job == ChainJob::Prepare  ? PipelinePart::Prepare
                 : job == ChainJob::Frames ? PipelinePart::Frames
                                           : PipelinePart::Finalize;
        o.report_path = tasks_dir(out) + "/" + name + ".pipeline.json";
        if (job == ChainJob::Frames) {
            o.frames = s.tasks[std::size_t(index)];
            t["frames"] = {s.tasks[std::size_t(index)].first, s.tasks[std::size_t(index)].second};
        }
        // Progress for `submit --wait` and `status`: the stage and its fraction, twice a second.
        const std::string progress_path = tasks_dir(out) + "/" + name + ".progress.json";
        auto last = std::chrono::steady_clock::now() - std::chrono::seconds(1);
        o.progress = [&](const PipelineProgress& p) {
            const auto now = std::chrono::steady_clock::now();
            if (p.fraction > 0 && p.fraction < 1 && now - last < std::chrono::milliseconds(500))
                return;
            last = now;
            write_json(progress_path,
                       {{"stage", p.stage}, {"fraction", p.fraction}, {"updated", now_epoch()}});
        };
        const PipelineResult r = run_pipeline(spec, o);
        t["report"] = Json::parse(r.report_json);
        if (job == ChainJob::Prepare) {
            // What frames and finalize will read: absent later, --resume runs prepare again.
            Json a = Json::array();
            std::error_code ec;
            for (const auto& e : fs::directory_iterator(o.cache_dir, ec))
                if (e.path().filename().string()[0] != '.')
                    a.push_back(e.path().filename().string());
            t["artifacts"] = a;
        }
        t["status"] = "ok";
        t["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (job == ChainJob::Finalize) {
            const std::vector<int> missing = missing_frames(spec, out);
            if (!missing.empty()) {
                t["status"] = "failed";
                t["error"] = "frames missing: " + describe_frames(missing) +
                             " (tracevol submit --resume renders them)";
                write_json(record_path, t);
                write_failed_report(chain, t, out);
                std::fprintf(stderr, "tracevol finalize: error: %s\n",
                             std::string(t["error"]).c_str());
                return 1;
            }
            write_json(record_path, t);
            Json finalize = t;
            finalize.erase("report");
            finalize["stages"] = stage_summary(t["report"]);
            write_json((fs::path(out) / "report.json").string(),
                       merge_reports(chain, spec, out, t["report"], finalize));
            std::fprintf(stderr, "tracevol finalize: all %d frames present; report.json written\n",
                         spec.animation.frames);
            return 0;
        }
        write_json(record_path, t);
        return 0;
    } catch (const Error& e) {
        t["status"] = "failed";
        t["error"] = e.what();
        t["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        write_json(record_path, t);
        write_failed_report(chain, t, out);
        std::fprintf(stderr, "tracevol %s: error: %s\n", name.c_str(), e.what());
        return 1;
    }
}

// ---- the queue ------------------------------------------------------------------------------

struct QueueEntry {
    std::string id, state, node;
};

// The chain's jobs still known to slurmctld (any state: squeue -t all keeps a finished job for
// MinJobAge seconds). Without accounting, sacct knows nothing: a job gone from here is over,
// and the task reports say how it ended.
std::vector<QueueEntry> squeue(const std::vector<std::string>& ids) {
    std::vector<QueueEntry> q;
    if (ids.empty()) return q;
    CommandResult r;
    // slurmctld busy (a burst of submissions, a failover): a few tries before giving up.
    for (int attempt = 0; attempt < 5; ++attempt) {
        r = run_command({"squeue", "-h", "-t", "all", "-j", join(ids, ","), "-o", "%i|%T|%N"});
        if (r.status == 0 || r.status == 127 || r.err.find("Invalid job id") != std::string::npos)
            break;
        std::this_thread::sleep_for(std::chrono::seconds(1));
    }
    if (r.status != 0) {
        // An id slurmctld has forgotten makes squeue fail: the job is long over.
        if (r.err.find("Invalid job id") != std::string::npos) return q;
        throw Error(ErrorKind::Io, "squeue", trim(r.err.empty() ? r.out : r.err));
    }
    std::istringstream in(r.out);
    for (std::string line; std::getline(in, line);) {
        const std::size_t a = line.find('|'), b = line.find('|', a + 1);
        if (a == std::string::npos || b == std::string::npos) continue;
        q.push_back({line.substr(0, a), line.substr(a + 1, b - a - 1), line.substr(b + 1)});
    }
    return q;
}

// Without accounting, a finished job's state is in the jobcomp file where the site keeps one
// (JobCompType=jobcomp/filetxt): "JobId=12 ... JobState=FAILED ..." a line. Empty when unknown.
std::string jobcomp_state(const std::string& id) {
    static const std::string file = [] {
        const CommandResult c = run_command({"scontrol", "show", "config"});
        std::istringstream in(c.out);
        std::string type, loc;
        for (std::string line; std::getline(in, line);) {
            const std::size_t eq = line.find('=');
            if (eq == std::string::npos) continue;
            const std::string k = trim(line.substr(0, line.find_first_of(" =")));
            std::string v = line.substr(eq + 1);
            v.erase(0, v.find_first_not_of(' '));
            if (k == "JobCompType") type = trim(v);
            if (k == "JobCompLoc") loc = trim(v);
        }
        return type == "jobcomp/filetxt" ? loc : std::string();
    }();
    if (file.empty()) return "";
    std::ifstream in(file);
    std::string state;
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("JobId=" + id + " ", 0) != 0) continue;
        const std::size_t at = line.find(" JobState=");
        if (at != std::string::npos)
            state = line.substr(at + 10, line.find(' ', at + 10) - at - 10);
    }
    return state;
}

bool active_state(const std::string& s) {
    return s == "PENDING" || s == "RUNNING" || s == "CONFIGURING" || s == "COMPLETING" ||
           s == "SUSPENDED" || s == "REQUEUED" || s == "RESIZING" || s == "SIGNALING" ||
           s == "STAGE_OUT";
}

std::vector<std::string> chain_job_ids(const Json& chain, bool latest_only) {
    std::vector<std::string> ids;
    const auto& subs = chain["submissions"];
    for (std::size_t i = latest_only && !subs.empty() ? subs.size() - 1 : 0; i < subs.size(); ++i)
        for (const auto& [k, v] : subs[i]["jobs"].items())
            if (v.is_string() && !std::string(v).empty()) ids.push_back(v);
    return ids;
}

struct ChainState {
    bool active = false;  // a job of the chain pending or running
    std::string line;     // one line for humans
    std::optional<Json> report;
};

// The chain's state from the queue, the task reports and progress files, and report.json.
ChainState chain_state(const Json& chain, const std::string& out) {
    ChainState st;
    const auto& sub = chain["submissions"].back();
    const int number = sub["number"];
    const std::vector<QueueEntry> q = squeue(chain_job_ids(chain, true));
    std::map<std::string, std::string> job_state;  // "prepare" / "frames" / "finalize"
    int running_tasks = 0, pending_tasks = 0;
    for (const auto& [k, v] : sub["jobs"].items()) {
        const std::string id = v;
        for (const QueueEntry& e : q) {
            const bool of_job = e.id == id || e.id.rfind(id + "_", 0) == 0;
            if (!of_job) continue;
            if (active_state(e.state)) st.active = true;
            if (k == "frames") {
                running_tasks += e.state == "RUNNING";
                pending_tasks += e.state == "PENDING";
            }
            if (job_state[k].empty() || active_state(e.state)) job_state[k] = e.state;
        }
    }
    const ChainSubmission s = submission_of(sub);
    int done = 0, failed = 0;
    std::string stages;
    for (std::size_t i = 0; i < s.tasks.size(); ++i) {
        const std::string n = task_name(number, ChainJob::Frames, int(i));
        if (auto t = read_json(tasks_dir(out) + "/" + n + ".json")) {
            done += t->value("status", "") == "ok";
            failed += t->value("status", "") == "failed";
        } else if (auto p = read_json(tasks_dir(out) + "/" + n + ".progress.json")) {
            char buf[64];
            std::snprintf(buf, sizeof buf, " [task %zu: %s %.0f%%]", i,
                          p->value("stage", "?").c_str(), 100 * p->value("fraction", 0.0));
            stages += buf;
        }
    }
    auto state_of = [&](const char* k, ChainJob job) -> std::string {
        if (!sub["jobs"].contains(k)) return "not submitted";
        if (auto t = read_json(tasks_dir(out) + "/" + task_name(number, job, 0) + ".json"))
            return t->value("status", "") == "ok" ? "done" : "failed";
        std::string q = job_state[k];
        if (q.empty()) q = jobcomp_state(sub["jobs"][k]);
        return q.empty() ? "gone from the queue" : q == "COMPLETED" ? "done" : q;
    };
    std::string line = "prepare " + state_of("prepare", ChainJob::Prepare);
    if (sub["jobs"].contains("frames")) {
        line += "; frames " + std::to_string(done) + "/" + std::to_string(s.tasks.size()) +
                " tasks done";
        if (running_tasks) line += ", " + std::to_string(running_tasks) + " running";
        if (pending_tasks) line += ", " + std::to_string(pending_tasks) + " pending";
        if (failed) line += ", " + std::to_string(failed) + " failed";
        line += stages;
    }
    line += "; finalize " + state_of("finalize", ChainJob::Finalize);
    st.line = line;
    if (auto r = read_json((fs::path(out) / "report.json").string());
        r && r->contains("cluster") && (*r)["cluster"].value("id", "") == chain["id"])
        st.report = *r;
    return st;
}

// ---- submit ---------------------------------------------------------------------------------

std::string random_id() {
    std::random_device rd;
    char buf[16];
    std::snprintf(buf, sizeof buf, "tv-%08x", unsigned(rd()));
    return buf;
}

std::string absolute(const std::string& p) { return fs::absolute(p).lexically_normal().string(); }

std::string self_binary() {
    std::error_code ec;
    const fs::path p = fs::read_symlink("/proc/self/exe", ec);
    return ec ? "tracevol" : p.string();
}

std::string command_line(const std::string& program, const std::vector<std::string>& args) {
    std::string s = program;
    for (const std::string& a : args) s += " " + shell_quote(a);
    return s;
}

// Submits the jobs of one submission; on a refusal cancels those already in. Returns the ids.
Json sbatch_chain(const ChainPlan& plan, const ChainSubmission& s, bool dry_run) {
    Json jobs = Json::object();
    std::vector<std::string> submitted;
    std::string after;
    for (ChainJob job : {ChainJob::Prepare, ChainJob::Frames, ChainJob::Finalize}) {
        if (job == ChainJob::Prepare && !s.prepare) continue;
        if (job == ChainJob::Frames && s.tasks.empty()) continue;
        const std::string script = batch_script(plan, s, job);
        const std::string path = batch_script_path(plan, s, job);
        if (dry_run) {
            const std::string dep = after.empty() ? "" : "<" + after + ">";
            std::printf("# %s\n%s\n# %s:\n%s\n", to_string(job),
                        command_line("sbatch", sbatch_argv(plan, s, job, dep)).c_str(),
                        path.c_str(), script.c_str());
            after = std::string(to_string(job)) + " job id";
            continue;
        }
        write_file_atomically(path, [&](std::ostream& o) { o << script; });
        fs::permissions(path, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
        std::vector<std::string> argv = sbatch_argv(plan, s, job, after);
        argv.insert(argv.begin(), "sbatch");
        const CommandResult r = run_command(argv);
        if (r.status == 127)
            throw Error(ErrorKind::InvalidArgument, "sbatch",
                        "not found on PATH: submit from a Slurm login node (or --dry-run)");
        const std::string id = trim(r.out).substr(0, trim(r.out).find(';'));
        if (r.status != 0 || id.empty() ||
            id.find_first_not_of("0123456789") != std::string::npos) {
            if (!submitted.empty()) {
                std::vector<std::string> c = {"scancel"};
                c.insert(c.end(), submitted.begin(), submitted.end());
                run_command(c);
            }
            throw Error(ErrorKind::InvalidArgument, "sbatch",
                        std::string(to_string(job)) +
                            " job refused: " + trim(r.err.empty() ? r.out : r.err));
        }
        jobs[to_string(job)] = id;
        submitted.push_back(id);
        after = id;
    }
    return jobs;
}

int follow(const std::string& out) {
    std::string last_line;
    auto last_print = std::chrono::steady_clock::now() - std::chrono::seconds(60);
    for (;;) {
        const Json chain = load_chain(out);
        const ChainState st = chain_state(chain, out);
        const auto now = std::chrono::steady_clock::now();
        if (st.line != last_line || now - last_print > std::chrono::seconds(10)) {
            std::fprintf(stderr, "%s: %s\n", std::string(chain["id"]).c_str(), st.line.c_str());
            last_line = st.line;
            last_print = now;
        }
        if (!st.active) {
            if (st.report && st.report->value("status", "") == "ok") {
                std::fprintf(stderr, "%s: done: %s/report.json\n", std::string(chain["id"]).c_str(),
                             out.c_str());
                return 0;
            }
            const std::string error = st.report ? st.report->value("error", std::string())
                                                : "the chain ended without a report (cancelled?)";
            std::fprintf(stderr, "%s: failed: %s\n", std::string(chain["id"]).c_str(),
                         error.c_str());
            return 1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
}

const std::vector<OptionSpec>& submit_options() {
    static const std::vector<OptionSpec> specs = {
        // Shared by every target (--to http is jobs/cli/submit_http.cpp's).
        {"to", true, false, "TARGET  slurm, or http://HOST:PORT of a `tracevol serve`"},
        {"field", true, false, "FILE  use this field instead of the spec's"},
        {"out", true, false, "DIR  output folder (for slurm: on a filesystem every node sees)"},
        {"wait", false, false, "follow the job; exit 0 only when it succeeded"},
        {"dry-run", false, false,
         "print what would be submitted (the batch scripts), submit nothing"},
        // Slurm.
        {"resume", true, false, "DIR  resubmit what an earlier chain left missing"},
        {"tasks", true, false, "N  frame ranges, one array task each (default 4)"},
        {"frames-per-task", true, false, "N  frames per array task (instead of --tasks)"},
        {"partition", true, false, "NAME  sbatch --partition"},
        {"account", true, false, "NAME  sbatch --account"},
        {"qos", true, false, "NAME  sbatch --qos"},
        {"time", true, false, "LIMIT  sbatch --time, for each job of the chain"},
        {"mem", true, false, "SIZE  sbatch --mem"},
        {"cpus-per-task", true, false, "N  sbatch --cpus-per-task (the pipeline's threads)"},
        {"gpus-per-task", true, false, "N  sbatch --gpus-per-task, for the frames tasks"},
        {"constraint", true, false, "LIST  sbatch --constraint"},
        {"sbatch-arg", true, true, "ARG  one more sbatch argument (repeatable)"},
        {"help", false, false, "show this help"},
    };
    return specs;
}

bool is_http_target(const std::string& to) {
    return to.rfind("http://", 0) == 0 || to.rfind("https://", 0) == 0;
}

int submit_resume(const Args& args) {
    const std::string out = absolute(*args.str("resume"));
    Json chain = load_chain(out);
    ChainPlan plan = plan_of(chain);
    for (const char* o : {"tasks", "frames-per-task", "field", "to"})
        if (args.has(o))
            throw Error(ErrorKind::InvalidArgument, std::string("--") + o,
                        "not with --resume: the chain keeps what it was submitted with");
    const std::vector<std::string> active_ids = [&] {
        std::vector<std::string> a;
        for (const QueueEntry& e : squeue(chain_job_ids(chain, false)))
            if (active_state(e.state)) a.push_back(e.id);
        return a;
    }();
    if (!active_ids.empty() && !args.flag("dry-run"))
        throw Error(ErrorKind::InvalidArgument, out,
                    "chain " + std::string(chain["id"]) + " still has jobs in the queue (" +
                        join(active_ids, " ") + "): wait for them or `tracevol cancel` it");
    const RenderSpec spec = chain_spec(chain);
    // Prepare again only when its artifacts are not all there.
    bool prepared = false;
    for (const Json& t : task_reports(out, "prepare")) {
        if (t.value("status", "") != "ok") continue;
        bool all = true;
        for (const auto& a : t["artifacts"])
            all = all && fs::exists(fs::path(cache_dir_of(out)) / std::string(a));
        prepared = all;
    }
    const std::vector<int> missing = missing_frames(spec, out);
    const auto report = read_json((fs::path(out) / "report.json").string());
    const bool finalized = report && report->value("status", "") == "ok";
    if (prepared && missing.empty() && finalized) {
        std::printf("%s: nothing missing: every frame and report.json are there\n",
                    std::string(chain["id"]).c_str());
        return 0;
    }
    ChainSubmission s;
    s.number = int(chain["submissions"].size()) + 1;
    s.prepare = !prepared;
    s.tasks = ranges_of(missing, chain.value("frames_per_task", 1 << 30));
    if (!args.flag("dry-run")) {
        // The new submission's numbers before its jobs can start (they read chain.json).
        Json entry = {{"number", s.number},
                      {"prepare", s.prepare},
                      {"tasks", Json::array()},
                      {"jobs", Json::object()},
                      {"submitted", now_utc()}};
        for (const FrameRange& r : s.tasks) entry["tasks"].push_back({r.first, r.second});
        chain["submissions"].push_back(entry);
        write_json(chain_file(out), chain);
        // A failed run's report.json is the old chain's word, not this one's.
        std::error_code ec;
        fs::remove(fs::path(out) / "report.json", ec);
    }
    Json jobs;
    try {
        jobs = sbatch_chain(plan, s, args.flag("dry-run"));
    } catch (...) {
        if (!args.flag("dry-run")) {  // nothing of it in the queue: the chain as it was
            chain["submissions"].erase(chain["submissions"].size() - 1);
            write_json(chain_file(out), chain);
        }
        throw;
    }
    if (args.flag("dry-run")) return 0;
    chain["submissions"].back()["jobs"] = jobs;
    write_json(chain_file(out), chain);
    std::printf("%s: resubmitted%s %zu task(s) for frames %s: jobs %s\n",
                std::string(chain["id"]).c_str(), s.prepare ? " prepare and" : "", s.tasks.size(),
                missing.empty() ? "(none)" : describe_frames(missing).c_str(), jobs.dump().c_str());
    std::fflush(stdout);
    return args.flag("wait") ? follow(out) : 0;
}

}  // namespace

// The --to of an argument list, before any parsing: an http target's options are
// submit_http.cpp's own (--token-file, --detach), unknown to submit_options().
std::string target_of(const std::vector<std::string>& argv) {
    for (std::size_t i = 0; i < argv.size(); ++i) {
        if (argv[i] == "--to" && i + 1 < argv.size()) return argv[i + 1];
        if (argv[i].rfind("--to=", 0) == 0) return argv[i].substr(5);
    }
    return "";
}

namespace {
int (*g_submit_http)(const std::vector<std::string>&) = nullptr;
}  // namespace

void set_submit_http(int (*run)(const std::vector<std::string>& args)) { g_submit_http = run; }

int cmd_submit(const std::vector<std::string>& argv) {
    if (is_http_target(target_of(argv))) {
        if (g_submit_http) return g_submit_http(argv);
        std::fprintf(stderr, "tracevol submit: error: --to http: this program has no HTTP client\n");
        return 2;
    }
    const Args args(argv, submit_options());
    if (args.flag("help")) {
        std::cout << "usage: tracevol submit SPEC.json --to slurm --out DIR [options]\n"
                     "       tracevol submit --resume DIR [--wait] [--dry-run]\n\n"
                  << format_options(submit_options());
        return 0;
    }
    if (args.has("resume")) {
        if (!args.positional().empty())
            throw Error(ErrorKind::InvalidArgument, "--resume", "takes the DIR, not a SPEC");
        return submit_resume(args);
    }
    const std::string to = args.required("to");
    if (to != "slurm")
        throw Error(ErrorKind::InvalidArgument, "--to",
                    "'" + to + "': expected slurm or http://HOST:PORT");
    if (args.positional().size() != 1)
        throw Error(ErrorKind::InvalidArgument, "submit", "give exactly one SPEC.json");
    if (args.has("tasks") && args.has("frames-per-task"))
        throw Error(ErrorKind::InvalidArgument, "--tasks", "give --tasks or --frames-per-task");
    const std::string spec_path = absolute(args.positional()[0]);
    RenderSpec spec = read_render_spec(spec_path);  // every spec error now, not on a node
    std::optional<std::string> field;
    if (auto f = args.str("field")) {
        field = is_builtin_name(*f) ? *f : absolute(*f);
        spec.field.source = *field;
    }
    if (!is_builtin_name(spec.field.source) && !fs::exists(spec.field.source))
        throw Error(ErrorKind::InvalidArgument, spec.field.source, "field file does not exist");
    const std::string out = absolute(args.required("out"));
    if (fs::exists(chain_file(out)))
        throw Error(ErrorKind::InvalidArgument, out,
                    "already holds chain " + load_chain(out).value("id", std::string("?")) +
                        ": `tracevol submit --resume " + out + "` or another --out");

    const int frames = spec.animation.frames;
    const int tasks = args.int_or("tasks", 4, 1, 100000);
    const int per_task = args.int_or("frames-per-task", 0, 0, 1 << 30);
    ChainPlan plan;
    plan.id = random_id();
    plan.out_dir = out;
    plan.binary = self_binary();
    plan.workdir = fs::current_path().string();
    SlurmOptions& so = plan.slurm;
    so.partition = args.str_or("partition", "");
    so.account = args.str_or("account", "");
    so.qos = args.str_or("qos", "");
    so.time = args.str_or("time", "");
    so.mem = args.str_or("mem", "");
    so.cpus_per_task = args.str_or("cpus-per-task", "");
    so.gpus_per_task = args.str_or("gpus-per-task", "");
    so.constraint = args.str_or("constraint", "");
    so.sbatch_args = args.all("sbatch-arg");
    ChainSubmission s;
    s.tasks = split_frames(frames, tasks, per_task);
    if (args.flag("dry-run")) {
        sbatch_chain(plan, s, true);
        return 0;
    }

    Json chain = {
        {"tracevol_chain", 1},
        {"id", plan.id},
        {"out", out},
        {"spec", spec_path},
        {"spec_hash", spec_hash(spec_path)},
        {"field", field ? Json(*field) : Json(nullptr)},
        {"binary", plan.binary},
        {"workdir", plan.workdir},
        {"frames", frames},
        {"frames_per_task", s.tasks.empty() ? 1 : s.tasks[0].second - s.tasks[0].first + 1},
        {"slurm",
         {{"partition", so.partition},
          {"account", so.account},
          {"qos", so.qos},
          {"time", so.time},
          {"mem", so.mem},
          {"cpus_per_task", so.cpus_per_task},
          {"gpus_per_task", so.gpus_per_task},
          {"constraint", so.constraint},
          {"sbatch_args", so.sbatch_args}}},
        {"submissions", Json::array()}};
    Json entry = {{"number", 1},
                  {"prepare", true},
                  {"tasks", Json::array()},
                  {"jobs", Json::object()},
                  {"submitted", now_utc()}};
    for (const FrameRange& r : s.tasks) entry["tasks"].push_back({r.first, r.second});
    chain["submissions"].push_back(entry);
    fs::create_directories(tasks_dir(out));
    write_json(chain_file(out), chain);
    Json jobs;
    try {
        jobs = sbatch_chain(plan, s, false);
    } catch (...) {
        std::error_code ec;
        fs::remove(chain_file(out), ec);  // nothing in the queue: the folder is free again
        throw;
    }
    chain["submissions"][0]["jobs"] = jobs;
    write_json(chain_file(out), chain);
    std::printf(
        "%s: prepare job %s, frames job %s (%zu tasks), finalize job %s; "
        "tracevol status %s\n",
        plan.id.c_str(), std::string(jobs.value("prepare", "")).c_str(),
        std::string(jobs.value("frames", "")).c_str(), s.tasks.size(),
        std::string(jobs.value("finalize", "")).c_str(), shell_quote(out).c_str());
    std::fflush(stdout);
    return args.flag("wait") ? follow(out) : 0;
}

int cmd_status(const std::vector<std::string>& argv) {
    const std::vector<OptionSpec> specs = {{"help", false, false, "show this help"}};
    const Args args(argv, specs);
    if (args.flag("help") || args.positional().size() != 1) {
        std::cout << "usage: tracevol status DIR   (the --out of `tracevol submit --to slurm`)\n";
        return args.flag("help") ? 0 : 2;
    }
    const std::string out = absolute(args.positional()[0]);
    const Json chain = load_chain(out);
    const ChainState st = chain_state(chain, out);
    const Json& sub = chain["submissions"].back();
    std::printf("chain %s in %s, submission %d (jobs %s)\n", std::string(chain["id"]).c_str(),
                out.c_str(), int(sub["number"]), sub["jobs"].dump().c_str());
    std::printf("  %s\n", st.line.c_str());
    const RenderSpec spec = chain_spec(chain);
    const std::vector<int> missing = missing_frames(spec, out);
    std::printf("  frames: %d of %d present%s%s\n", spec.animation.frames - int(missing.size()),
                spec.animation.frames, missing.empty() ? "" : "; missing ",
                describe_frames(missing).c_str());
    const std::string state = st.active                                             ? "running"
                              : st.report && st.report->value("status", "") == "ok" ? "done"
                                                                                    : "failed";
    std::printf("  state: %s", state.c_str());
    if (!st.active && st.report && st.report->contains("error"))
        std::printf(" (%s)", std::string((*st.report)["error"]).c_str());
    std::printf("\n");
    return 0;
}

int cmd_cancel(const std::vector<std::string>& argv) {
    const std::vector<OptionSpec> specs = {{"help", false, false, "show this help"}};
    const Args args(argv, specs);
    if (args.flag("help") || args.positional().size() != 1) {
        std::cout << "usage: tracevol cancel DIR   (scancel the chain's jobs)\n";
        return args.flag("help") ? 0 : 2;
    }
    const std::string out = absolute(args.positional()[0]);
    const Json chain = load_chain(out);
    std::vector<std::string> ids = chain_job_ids(chain, false);
    std::vector<std::string> c = {"scancel"};
    c.insert(c.end(), ids.begin(), ids.end());
    const CommandResult r = run_command(c);
    if (r.status != 0) throw Error(ErrorKind::Io, "scancel", trim(r.err.empty() ? r.out : r.err));
    std::printf("%s: cancelled jobs %s\n", std::string(chain["id"]).c_str(),
                join(ids, " ").c_str());
    return 0;
}

int cmd_slurm_task(const std::vector<std::string>& argv) { return slurm_task(argv); }

}  // namespace tracevol::cli
