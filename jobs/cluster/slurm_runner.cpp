#include "jobs/cluster/slurm_runner.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <thread>

#include "core/io/atomic_file.h"
#include "core/util/content_hash.h"
#include "core/util/error.h"
#include "jobs/pipeline/pipeline.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::slurm {

namespace fs = std::filesystem;

namespace {
std::string read_all(int fd) {
    std::string s;
    char buf[4096];
    for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;) s.append(buf, std::size_t(n));
    return s;
}
}  // namespace

// ---- running sbatch, squeue, scancel ------------------------------------------------------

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
    p.label = chain.value("label", std::string());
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

// Frames whose files are not all there: those the frames tasks write, or, once every video is
// written, those the spec keeps (a video is renamed into place only complete, after every frame
// was drawn; the frames only it needed may be gone then).
std::vector<int> missing_frames(const RenderSpec& spec, const std::string& out) {
    const std::vector<std::string> videos = video_files(spec);
    const bool encoded =
        !videos.empty() && std::all_of(videos.begin(), videos.end(), [&](const std::string& v) {
            std::error_code ec;
            return fs::is_regular_file(fs::path(out) / v, ec);
        });
    std::vector<int> missing;
    for (int f = 0; f < spec.animation.frames; ++f) {
        for (const std::string& file :
             frame_files(spec, f, encoded ? FrameFiles::Kept : FrameFiles::Written)) {
            std::error_code ec;
            if (!fs::is_regular_file(fs::path(out) / file, ec)) {
                missing.push_back(f);
                break;
            }
        }
    }
    return missing;
}

// ---- the queue ------------------------------------------------------------------------------

// The chain's jobs still known to slurmctld (any state: squeue -t all keeps a finished job for
// MinJobAge seconds). Without accounting, sacct knows nothing: a job gone from here is over,
// and the task reports say how it ended.
namespace {
// squeue -h -t all with FILTER (-j IDS or -n NAMES): a few tries while slurmctld is busy.
std::vector<QueueEntry> squeue_where(const std::string& filter, const std::string& list) {
    std::vector<QueueEntry> q;
    CommandResult r;
    // slurmctld busy (a burst of submissions, a failover): a few tries before giving up.
    for (int attempt = 0; attempt < 5; ++attempt) {
        r = run_command({"squeue", "-h", "-t", "all", filter, list, "-o", "%i|%T|%N|%j"});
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
        const std::size_t a = line.find('|'), b = line.find('|', a + 1),
                          c = line.find('|', b == std::string::npos ? b : b + 1);
        if (a == std::string::npos || b == std::string::npos || c == std::string::npos) continue;
        q.push_back({line.substr(0, a), line.substr(a + 1, b - a - 1),
                     line.substr(b + 1, c - b - 1), line.substr(c + 1)});
    }
    return q;
}
}  // namespace

std::vector<QueueEntry> squeue(const std::vector<std::string>& ids) {
    if (ids.empty()) return {};
    return squeue_where("-j", join(ids, ","));
}

std::vector<QueueEntry> squeue_by_names(const std::vector<std::string>& names) {
    if (names.empty()) return {};
    return squeue_where("-n", join(names, ","));
}

void scancel(const std::vector<std::string>& ids) {
    if (ids.empty()) return;
    std::vector<std::string> c = {"scancel"};
    c.insert(c.end(), ids.begin(), ids.end());
    const CommandResult r = run_command(c);
    if (r.status != 0) throw Error(ErrorKind::Io, "scancel", trim(r.err.empty() ? r.out : r.err));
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

// The chain's state from the queue, the task reports and progress files, and report.json.
ChainState chain_state(const Json& chain, const std::string& out) {
    return chain_state(chain, out, squeue(chain_job_ids(chain, true)));
}

ChainState chain_state(const Json& chain, const std::string& out,
                       const std::vector<QueueEntry>& q) {
    ChainState st;
    const auto& sub = chain["submissions"].back();
    const int number = sub["number"];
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
    double frames_done = 0;  // tasks, a running one by its frames stage's fraction
    bool frames_started = false;
    for (std::size_t i = 0; i < s.tasks.size(); ++i) {
        const std::string n = task_name(number, ChainJob::Frames, int(i));
        if (auto t = read_json(tasks_dir(out) + "/" + n + ".json")) {
            done += t->value("status", "") == "ok";
            failed += t->value("status", "") == "failed";
            frames_done += 1;
            frames_started = true;
        } else if (auto p = read_json(tasks_dir(out) + "/" + n + ".progress.json")) {
            frames_started = true;
            if (p->value("stage", "") == "frames") frames_done += p->value("fraction", 0.0);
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
    const std::string fin = tasks_dir(out) + "/" + task_name(number, ChainJob::Finalize, 0);
    if (fs::exists(fin + ".json") || fs::exists(fin + ".progress.json")) {
        st.stage = "outputs";
        st.fraction = fs::exists(fin + ".json") ? 1.0 : 0.0;
    } else if (frames_started && !s.tasks.empty()) {
        st.stage = "frames";
        st.fraction = frames_done / double(s.tasks.size());
    } else if (auto p = read_json(tasks_dir(out) + "/" + task_name(number, ChainJob::Prepare, 0) +
                                  ".progress.json")) {
        st.stage = p->value("stage", "");
        st.fraction = p->value("fraction", 0.0);
    }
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

Json submit_new_chain(const ChainPlan& plan, const std::string& spec_path,
                      const std::optional<std::string>& field, const std::vector<FrameRange>& tasks,
                      const Json& extra) {
    const SlurmOptions& so = plan.slurm;
    Json chain = {{"tracevol_chain", 1},
                  {"id", plan.id},
                  {"out", plan.out_dir},
                  {"spec", spec_path},
                  {"spec_hash", spec_hash(spec_path)},
                  {"field", field ? Json(*field) : Json(nullptr)},
                  {"binary", plan.binary},
                  {"workdir", plan.workdir},
                  {"label", plan.label},
                  {"frames", tasks.empty() ? 0 : tasks.back().second + 1},
                  {"frames_per_task", tasks.empty() ? 1 : tasks[0].second - tasks[0].first + 1},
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
    for (const auto& [k, v] : extra.items()) chain[k] = v;
    ChainSubmission s;
    s.tasks = tasks;
    Json entry = {{"number", 1},
                  {"prepare", true},
                  {"tasks", Json::array()},
                  {"jobs", Json::object()},
                  {"submitted", now_utc()}};
    for (const FrameRange& r : s.tasks) entry["tasks"].push_back({r.first, r.second});
    chain["submissions"].push_back(entry);
    fs::create_directories(tasks_dir(plan.out_dir));
    write_json(chain_file(plan.out_dir), chain);
    Json jobs;
    try {
        jobs = sbatch_chain(plan, s, false);
    } catch (...) {
        std::error_code ec;
        fs::remove(chain_file(plan.out_dir), ec);  // nothing in the queue: the folder is free again
        throw;
    }
    chain["submissions"][0]["jobs"] = jobs;
    write_json(chain_file(plan.out_dir), chain);
    return jobs;
}

}  // namespace tracevol::slurm
