// A render job as a chain of three Slurm jobs: prepare (one task: field, lines and volumes into
// the output folder's artifact cache) -> frames (a job array, afterok on prepare, one frame
// range per task) -> finalize (afterok on the array: every frame present, one report.json).
// Pure functions: the plan, the batch scripts and the sbatch command lines; running sbatch is
// jobs/cluster/slurm_runner.h's. docs/cluster.md describes the chain. Depends on nothing but std.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace tracevol {

// What a site needs on every job of the chain, passed to sbatch as given.
struct SlurmOptions {
    std::string partition, account, qos, time, mem, cpus_per_task, gpus_per_task, constraint;
    std::vector<std::string> sbatch_args;  // each one sbatch argument ("--exclusive", "--x=y")
};

using FrameRange = std::pair<int, int>;  // [first, last]

// One submission of a chain: the first, or a --resume of what was missing.
struct ChainSubmission {
    int number = 1;                 // 1, 2, ...: names its scripts and task files
    bool prepare = true;            // whether it runs prepare (its artifacts absent or failed)
    std::vector<FrameRange> tasks;  // array task i renders tasks[i]; empty: no frames job
};

struct ChainPlan {
    std::string id;       // "tv-1a2b3c4d": in every job's name and comment
    std::string out_dir;  // absolute; on a filesystem every node sees
    std::string binary;   // the tracevol the jobs run, absolute
    std::string workdir;  // where the jobs start (the submitter's folder)
    std::string label;    // more words for the comment ("job=UUID user=NAME"); "" = none
    SlurmOptions slurm;
};

// A string as one word of POSIX sh: single-quoted, a ' written '\''.
std::string shell_quote(const std::string& s);

// Frames 0..frames-1 as ranges: `tasks` ranges as even as can be (the first ones one longer),
// or ranges of `frames_per_task` (the last shorter); exactly one of the two is > 0. Never more
// ranges than frames.
std::vector<FrameRange> split_frames(int frames, int tasks, int frames_per_task);

// The ranges that cover `missing` (sorted frame numbers): each contiguous run, cut into pieces
// of at most `max_per_task` frames.
std::vector<FrameRange> ranges_of(const std::vector<int>& missing, int max_per_task);

// "0-2,5,7-9" for reports and messages.
std::string describe_frames(const std::vector<int>& frames);

// The chain's folder of its own state, scripts, task reports and logs: OUT/.tracevol.
std::string chain_dir(const std::string& out_dir);

enum class ChainJob { Prepare, Frames, Finalize };
const char* to_string(ChainJob job);

// The batch script of one job of a submission: a bash script that sends its output to the
// chain's log folder and execs `tracevol slurm-task PART OUT SUBMISSION`, every path quoted.
std::string batch_script(const ChainPlan& plan, const ChainSubmission& s, ChainJob job);

// Where that script is written: OUT/.tracevol/s<N>-<job>.sh.
std::string batch_script_path(const ChainPlan& plan, const ChainSubmission& s, ChainJob job);

// The argv of sbatch for that job (without "sbatch"; the script path last): --parsable, the
// job name "tracevol-<id>-<job>" and comment "tracevol:<id>" (then " " and the plan's label),
// --chdir, the array and the
// dependency (on `after_job`, empty for none; --kill-on-invalid-dep so that a failed
// predecessor ends the chain), the pass-through options, then --sbatch-arg's.
std::vector<std::string> sbatch_argv(const ChainPlan& plan, const ChainSubmission& s, ChainJob job,
                                     const std::string& after_job);

}  // namespace tracevol
