// The `tracevol` subcommands. Each takes its argument list (after the subcommand name) and
// returns the process exit code; library errors are translated to messages in run_cli().
#pragma once

#include <string>
#include <vector>

namespace tracevol::cli {

// A command defined outside jobs/ (the server's `serve` and `bench serve`), handed to run_cli
// by main() so that jobs/ does not depend on server/. `name` may be "bench NAME".
struct ExtraCommand {
    std::string name;
    std::string usage;  // its line in the command list; "" = hidden
    int (*run)(const std::vector<std::string>& args);
};

int run_cli(int argc, char** argv, const std::vector<ExtraCommand>& extra = {});

int cmd_info(const std::vector<std::string>& args);
int cmd_trace(const std::vector<std::string>& args);
int cmd_seed(const std::vector<std::string>& args);
int cmd_render(const std::vector<std::string>& args);
int cmd_bench(const std::vector<std::string>& args);
int cmd_validate(const std::vector<std::string>& args);
// Exits 0 pass, 1 fail, 2 error: its own rule, not run_cli's (cmd_compare.cpp).
int cmd_compare(const std::vector<std::string>& args);
// `tracevol submit`, `status DIR`, `cancel DIR` and the batch scripts' `slurm-task`
// (cmd_submit.cpp).
int cmd_submit(const std::vector<std::string>& args);
int cmd_status(const std::vector<std::string>& args);
int cmd_cancel(const std::vector<std::string>& args);
int cmd_slurm_task(const std::vector<std::string>& args);
// `submit --to http://...` runs this (jobs/cli/submit_http.cpp, linked into the binary only, so
// that jobs/ holds no HTTP client); main() sets it. Unset, such a submission is refused.
void set_submit_http(int (*run)(const std::vector<std::string>& args));
// `tracevol bench seeding` (cmd_bench_seeding.cpp).
int bench_seeding(const std::vector<std::string>& args);
// `tracevol bench render` (cmd_bench_render.cpp).
int bench_render(const std::vector<std::string>& args);

}  // namespace tracevol::cli
