// The `--to http://HOST:PORT` half of `tracevol submit`: uploads a spec (and a field file) to a
// `tracevol serve`, prints the job id, and with --wait follows it and downloads its outputs.
// Treats the server as untrusted (names, sizes, ids). Depends on cpp-httplib and jobs/cli/args.
#pragma once

#include <string>
#include <vector>

namespace tracevol::cli {

// `args` are the arguments after `submit`: SPEC.json [--field FILE] --to http://HOST:PORT
// [--out DIR] [--wait] [--detach] [--token-file F] [--max-download BYTES] [--retries N]. Exit: 0
// the job was accepted (without --wait) or succeeded; 1 it failed or was cancelled, or the server
// could not be reached or misbehaved; 2 the server refused it (its error and JSON pointer are
// printed) or the arguments are wrong; 130 Ctrl-C with --detach (the job goes on).
int run_submit_http(const std::vector<std::string>& args);

}  // namespace tracevol::cli
