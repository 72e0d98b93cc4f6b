// `tracevol submit --to slurm` without a cluster: --dry-run's scripts and command lines, and
// bad input refused before any sbatch (the chain itself: tests/slurm, label slurm).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/e2e/e2e_support.h"

namespace tracevol::e2e {
namespace {

namespace fs = std::filesystem;

const std::string kSpec =
    std::string(TRACEVOL_DOCS_DIR) + "/examples/animation_l_offset_orbit.json";

TEST(SubmitCli, DryRunPrintsTheThreeJobsWithQuotedPathsAndSubmitsNothing) {
    const fs::path dir = work_dir();
    const fs::path out = dir / "out dir 'q'";
    const Result r = tracevol("submit " + kSpec + " --to slurm --out \"" + out.string() +
                              "\" --tasks 3 --partition gpu --gpus-per-task 1 "
                              "--sbatch-arg=--exclusive --dry-run");
    ASSERT_EQ(r.status, 0) << r.err;
    for (const char* s :
         {"# prepare", "# frames", "# finalize", "'--array=0-2'", "'--partition=gpu'",
          "'--exclusive'", "'--kill-on-invalid-dep=yes'", "slurm-task frames",
          "array task i renders frame range i of 3: 0:5 6:10 11:15"})
        EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
    // The folder, shell-quoted: its ' written '\''.
    EXPECT_NE(r.out.find("out dir '\\''q'\\''"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(out));
}

TEST(SubmitCli, BadInputIsRefusedBeforeAnySbatch) {
    const fs::path dir = work_dir();
    const std::string out = " --out " + (dir / "out").string();
    struct Case {
        std::string args, message;
    } cases[] = {
        // --to http goes to the HTTP client, which refuses https before any connection.
        {"submit " + kSpec + " --to https://127.0.0.1:1" + out, "https is not supported"},
        {"submit " + kSpec + " --to pbs" + out, "expected slurm or http://HOST:PORT"},
        {"submit " + kSpec + " --to slurm", "--out"},
        {"submit " + kSpec + " --to slurm --tasks 2 --frames-per-task 3" + out, "--tasks"},
        {"submit " + kSpec + " --to slurm --field /no/such.vti" + out, "field file does not exist"},
        {"submit " + kSpec + " --to slurm --tasks 0" + out, "--tasks"},
        {"status " + dir.string(), "holds no tracevol chain"},
        {"submit --resume " + dir.string(), "holds no tracevol chain"},
    };
    for (const Case& c : cases) {
        const Result r = tracevol(c.args);
        EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
        EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
    }
    EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace
}  // namespace tracevol::e2e
