// Running a Slurm chain (jobs/cluster/slurm_chain.h): sbatch, squeue, scancel and the chain's
// state in OUT/.tracevol (chain.json, task reports, progress files). One code path for
// `tracevol submit --to slurm`, `status`, `cancel` (jobs/cli/cmd_submit.cpp) and
// `tracevol serve --executor slurm` (jobs/service). Runs the Slurm commands through $PATH, no
// shell; needs SLURM_CONF or a site's default. Depends on nlohmann::json and the render spec.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "jobs/cluster/slurm_chain.h"
#include "jobs/spec/render_spec.h"

namespace tracevol::slurm {

using Json = nlohmann::ordered_json;

struct CommandResult {
    int status = -1;  // exit status; 127 when it could not be run
    std::string out, err;
};
// argv[0] through $PATH, no shell; stdout and stderr captured.
CommandResult run_command(const std::vector<std::string>& argv);

std::string trim(std::string s);
std::string join(const std::vector<std::string>& v, const std::string& sep);

// OUT/.tracevol/chain.json, OUT/.tracevol/tasks, OUT/.tracevol/cache.
std::string chain_file(const std::string& out);
std::string tasks_dir(const std::string& out);
std::string cache_dir_of(const std::string& out);
// "s1-prepare", "s1-frames-3": a task's report is tasks_dir/NAME.json.
std::string task_name(int submission, ChainJob job, int index);

std::optional<Json> read_json(const std::string& path);
void write_json(const std::string& path, const Json& j);  // atomically (temp + rename)
// OUT's chain.json; Error(InvalidArgument, out) when there is none.
Json load_chain(const std::string& out);
std::string spec_hash(const std::string& path);
std::string now_utc();
double now_epoch();
std::string node_name();
std::string env_or(const char* name, const std::string& fallback);

ChainPlan plan_of(const Json& chain);
ChainSubmission submission_of(const Json& s);
// The spec as the chain's jobs read it: the submitted file (its hash checked), with the field.
RenderSpec chain_spec(const Json& chain);
// Frames whose files are not all in OUT (once the videos are written: the files the spec keeps).
std::vector<int> missing_frames(const RenderSpec& spec, const std::string& out);

struct QueueEntry {
    std::string id, state, node, name;
};
// The jobs with these ids still known to slurmctld, any state (squeue -t all keeps a finished
// job for MinJobAge seconds). Without accounting a job gone from here is over.
std::vector<QueueEntry> squeue(const std::vector<std::string>& ids);
// The jobs with these names (sbatch --job-name), any state: how a restarted server finds a
// chain whose sbatch answers it never stored.
std::vector<QueueEntry> squeue_by_names(const std::vector<std::string>& names);
// A finished job's state from the jobcomp file (JobCompType=jobcomp/filetxt); "" if unknown.
std::string jobcomp_state(const std::string& id);
bool active_state(const std::string& s);
// The job ids of every submission of the chain (or of the latest only).
std::vector<std::string> chain_job_ids(const Json& chain, bool latest_only);
// scancel of these ids; Error(Io, "scancel", its message) when it fails.
void scancel(const std::vector<std::string>& ids);

struct ChainState {
    bool active = false;         // a job of the chain pending or running
    std::string line;            // one line for humans
    std::optional<Json> report;  // OUT/report.json, when it is this chain's
    // Where the chain is, for a progress bar: "field".."normals" while prepare runs, "frames"
    // (fraction: frames present of all), "outputs" once finalize runs; "" before anything.
    std::string stage;
    double fraction = 0;
};
// The chain's state from the queue (one squeue call), the task reports and progress files, and
// report.json.
ChainState chain_state(const Json& chain, const std::string& out);
// The same from `queue`, what squeue said of the jobs of the chain's latest submission (a
// QueuePoller's snapshot: one squeue for many chains).
ChainState chain_state(const Json& chain, const std::string& out,
                       const std::vector<QueueEntry>& queue);

std::string random_id();  // "tv-1a2b3c4d"
std::string absolute(const std::string& p);
std::string self_binary();  // /proc/self/exe
std::string command_line(const std::string& program, const std::vector<std::string>& args);

// Submits the jobs of one submission (dry_run: prints them); on a refusal cancels those
// already in and throws Error(InvalidArgument, "sbatch", ...). Returns {"prepare": id, ...}.
Json sbatch_chain(const ChainPlan& plan, const ChainSubmission& s, bool dry_run);

// A new chain in plan.out_dir (which must hold none): writes chain.json (`extra` keys merged
// into it), submits prepare, the frames array over `tasks` and finalize, and writes their ids
// into chain.json. A refused sbatch leaves no chain.json. Returns the job ids.
Json submit_new_chain(const ChainPlan& plan, const std::string& spec_path,
                      const std::optional<std::string>& field, const std::vector<FrameRange>& tasks,
                      const Json& extra = Json::object());

}  // namespace tracevol::slurm
