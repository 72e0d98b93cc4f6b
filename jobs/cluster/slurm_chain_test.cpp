// The chain's batch scripts and sbatch command lines: quoting of paths with spaces and quotes
// (run through a real bash), pass-through options, dependencies, frame ranges.
#include "jobs/cluster/slurm_chain.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace tracevol {
namespace {

namespace fs = std::filesystem;

ChainPlan plan_in(const std::string& out) {
    ChainPlan p;
    p.id = "tv-0000abcd";
    p.out_dir = out;
    p.binary = "/opt/trace vol/bin/tracevol";
    p.workdir = "/home/me/my 'proj'";
    return p;
}

bool has(const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
}

TEST(SlurmChain, ShellQuoteSurvivesBash) {
    for (const std::string s :
         {"plain", "with space", "it's", "'", "$HOME `x` \"q\" \\ ;|&*?", "new\nline", ""}) {
        const std::string cmd = "bash -c 'printf %s \"$1\"' _ " + shell_quote(s);
        FILE* p = ::popen(cmd.c_str(), "r");
        ASSERT_TRUE(p);
        std::string got;
        char buf[256];
        for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) got.append(buf, n);
        ::pclose(p);
        EXPECT_EQ(got, s);
    }
}

// The script run by bash with a fake tracevol that prints its argv, one per line.
TEST(SlurmChain, ScriptsPassPathsWithSpacesAndQuotesIntact) {
    const fs::path root =
        fs::temp_directory_path() / ("tracevol chain 'test' " + std::to_string(::getpid()));
    fs::remove_all(root);
    fs::create_directories(root / "bin dir");
    const fs::path fake = root / "bin dir" / "trace'vol";
    std::ofstream(fake) << "#!/bin/sh\nfor a in \"$@\"; do printf '%s\\n' \"$a\"; done\n";
    fs::permissions(fake, fs::perms::owner_all);
    ChainPlan p = plan_in((root / "out dir $x").string());
    p.binary = fake.string();
    ChainSubmission s;
    s.number = 2;
    s.tasks = {{0, 3}, {4, 7}};
    for (ChainJob job : {ChainJob::Prepare, ChainJob::Frames, ChainJob::Finalize}) {
        const std::string script = (root / "job.sh").string();
        std::ofstream(script) << batch_script(p, s, job);
        ASSERT_EQ(std::system(("SLURM_ARRAY_TASK_ID=1 bash " + shell_quote(script)).c_str()), 0);
        const fs::path log =
            fs::path(chain_dir(p.out_dir)) / "logs" /
            (job == ChainJob::Frames ? "s2-frames-1.out"
                                     : "s2-" + std::string(to_string(job)) + ".out");
        std::ifstream in(log);
        ASSERT_TRUE(in) << log;
        std::vector<std::string> args;
        for (std::string l; std::getline(in, l);) args.push_back(l);
        EXPECT_EQ(args, (std::vector<std::string>{"slurm-task", to_string(job), p.out_dir, "2"}));
    }
    fs::remove_all(root);
}

TEST(SlurmChain, SbatchArgvCarriesTheIdDependencyAndPassThroughOptions) {
    ChainPlan p = plan_in("/scratch/out dir");
    p.slurm.partition = "gpu";
    p.slurm.account = "lab 1";
    p.slurm.qos = "normal";
    p.slurm.time = "00:10:00";
    p.slurm.mem = "4G";
    p.slurm.cpus_per_task = "8";
    p.slurm.gpus_per_task = "1";
    p.slurm.constraint = "a100|h100";
    p.slurm.sbatch_args = {"--exclusive", "--mail-type=END"};
    ChainSubmission s;
    s.tasks = split_frames(48, 4, 0);
    const auto prep = sbatch_argv(p, s, ChainJob::Prepare, "");
    const auto frames = sbatch_argv(p, s, ChainJob::Frames, "101");
    const auto fin = sbatch_argv(p, s, ChainJob::Finalize, "102");
    for (const auto* a : {&prep, &frames, &fin}) {
        EXPECT_TRUE(has(*a, "--parsable"));
        EXPECT_TRUE(has(*a, "--comment=tracevol:tv-0000abcd"));
        EXPECT_TRUE(has(*a, "--chdir=/home/me/my 'proj'"));  // one argv word: no shell between
        EXPECT_TRUE(has(*a, "--partition=gpu"));
        EXPECT_TRUE(has(*a, "--account=lab 1"));
        EXPECT_TRUE(has(*a, "--qos=normal"));
        EXPECT_TRUE(has(*a, "--time=00:10:00"));
        EXPECT_TRUE(has(*a, "--mem=4G"));
        EXPECT_TRUE(has(*a, "--cpus-per-task=8"));
        EXPECT_TRUE(has(*a, "--constraint=a100|h100"));
        EXPECT_TRUE(has(*a, "--exclusive"));
        EXPECT_TRUE(has(*a, "--mail-type=END"));
    }
    EXPECT_TRUE(has(prep, "--job-name=tracevol-tv-0000abcd-prepare"));
    EXPECT_TRUE(has(frames, "--job-name=tracevol-tv-0000abcd-frames"));
    EXPECT_TRUE(has(fin, "--job-name=tracevol-tv-0000abcd-finalize"));
    // GPUs for the tasks that draw; prepare and finalize use no GL.
    EXPECT_FALSE(has(prep, "--gpus-per-task=1"));
    EXPECT_TRUE(has(frames, "--gpus-per-task=1"));
    EXPECT_FALSE(has(fin, "--gpus-per-task=1"));
    EXPECT_TRUE(has(frames, "--array=0-3"));
    EXPECT_FALSE(std::any_of(prep.begin(), prep.end(),
                             [](const std::string& a) { return a.rfind("--dependency", 0) == 0; }));
    EXPECT_TRUE(has(frames, "--dependency=afterok:101"));
    EXPECT_TRUE(has(frames, "--kill-on-invalid-dep=yes"));
    EXPECT_TRUE(has(fin, "--dependency=afterok:102"));
    EXPECT_EQ(fin.back(), "/scratch/out dir/.tracevol/s1-finalize.sh");
    // An option left empty is not passed at all.
    const auto bare = sbatch_argv(plan_in("/o"), s, ChainJob::Prepare, "");
    EXPECT_FALSE(std::any_of(bare.begin(), bare.end(),
                             [](const std::string& a) { return a.rfind("--partition", 0) == 0; }));
}

TEST(SlurmChain, FramesSplitEvenlyOrByFramesPerTask) {
    EXPECT_EQ(split_frames(10, 4, 0), (std::vector<FrameRange>{{0, 2}, {3, 5}, {6, 7}, {8, 9}}));
    EXPECT_EQ(split_frames(3, 8, 0), (std::vector<FrameRange>{{0, 0}, {1, 1}, {2, 2}}));
    EXPECT_EQ(split_frames(10, 0, 4), (std::vector<FrameRange>{{0, 3}, {4, 7}, {8, 9}}));
    EXPECT_EQ(split_frames(1, 4, 0), (std::vector<FrameRange>{{0, 0}}));
}

TEST(SlurmChain, MissingFramesBecomeRangesOfAtMostATasksLength) {
    EXPECT_EQ(ranges_of({3, 4, 5, 9, 10, 11, 12, 13}, 3),
              (std::vector<FrameRange>{{3, 5}, {9, 11}, {12, 13}}));
    EXPECT_EQ(describe_frames({0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
}

}  // namespace
// serve --executor slurm: the comment names the server's job and its user after the chain id.
TEST(SlurmChain, ThePlansLabelFollowsTheChainIdInTheComment) {
    ChainPlan p;
    p.id = "tv-5b0c1d2e";
    p.out_dir = "/data/jobs/x/out";
    p.binary = "/usr/bin/tracevol";
    p.workdir = "/data/jobs/x";
    p.label = "job=5b0c1d2e-0000-4000-8000-000000000000 user=alice";
    ChainSubmission s;
    s.tasks = split_frames(4, 2, 0);
    const auto a = sbatch_argv(p, s, ChainJob::Frames, "7");
    EXPECT_NE(std::find(a.begin(), a.end(),
                        "--comment=tracevol:tv-5b0c1d2e job=5b0c1d2e-0000-4000-8000-000000000000 "
                        "user=alice"),
              a.end());
    EXPECT_NE(std::find(a.begin(), a.end(), "--job-name=tracevol-tv-5b0c1d2e-frames"), a.end());
}

}  // namespace tracevol
