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
#include "jobs/cluster/slurm_runner.h"
#include "jobs/pipeline/pipeline.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::cli {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;
using namespace tracevol::slurm;  // the chain's runner, shared with serve --executor slurm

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
        st["why"] = run ? "the spec has views and asks for PNG, EXR or a video (" +
                              std::to_string(tasks.size()) +
                              " Slurm array tasks, their seconds summed)"
                        : std::string(st["why"]);
        st["seconds"] = frames_seconds;
    }
    Json files = Json::array();
    // The frames the spec keeps (a video's source frames went once the videos were written),
    // then what finalize wrote: the videos, lines and volumes.
    for (int f = 0; f < spec.animation.frames; ++f)
        for (const std::string& file : frame_files(spec, f, FrameFiles::Kept))
            files.push_back(file);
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
        // A chain of `serve --executor slurm` reads an upload: it must not open other files.
        o.allow_external_files = chain.value("allow_external_files", true);
        // And it holds the server's --job-memory, as the server's own workers do.
        o.memory_limit = chain.value("memory_limit", o.memory_limit);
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
        // Finalize needs every frame (the videos are encoded from them): a missing one fails it
        // before it writes anything.
        if (job == ChainJob::Finalize) {
            const std::vector<int> missing = missing_frames(spec, out);
            if (!missing.empty()) {
                t["status"] = "failed";
                t["error"] = "frames missing: " + describe_frames(missing) +
                             " (tracevol submit --resume renders them)";
                t["seconds"] =
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                write_json(record_path, t);
                write_failed_report(chain, t, out);
                std::fprintf(stderr, "tracevol finalize: error: %s\n",
                             std::string(t["error"]).c_str());
                return 1;
            }
        }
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
        // The kind and the place, so that `serve --executor slurm` gives its client the error a
        // local run gives (bad_field with the byte, a spec key's pointer), not only the text.
        t["error_kind"] = to_string(e.kind());
        t["error_context"] = e.context();
        t["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        write_json(record_path, t);
        write_failed_report(chain, t, out);
        std::fprintf(stderr, "tracevol %s: error: %s\n", name.c_str(), e.what());
        return 1;
    }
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
        if (spec.field.is_series())
            throw Error(ErrorKind::InvalidArgument, "--field",
                        "the spec's field is a series; --field replaces one field");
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

    const Json jobs = submit_new_chain(plan, spec_path, field, s.tasks);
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
    scancel(ids);
    std::printf("%s: cancelled jobs %s\n", std::string(chain["id"]).c_str(),
                join(ids, " ").c_str());
    return 0;
}

int cmd_slurm_task(const std::vector<std::string>& argv) { return slurm_task(argv); }

}  // namespace tracevol::cli
