// The server's subcommands for the `tracevol` binary: `serve` (the HTTP job server) and
// `bench serve` (its load benchmark). main() hands them to run_cli, so jobs/ stays free of HTTP.
#pragma once

#include <string>
#include <vector>

#include "jobs/cli/commands.h"

namespace tracevol::cli {

int cmd_serve(const std::vector<std::string>& args);
int bench_serve(const std::vector<std::string>& args);

std::vector<ExtraCommand> server_commands();

}  // namespace tracevol::cli
