// Command-line options shared by every subcommand that loads a field: the memory limit, the
// array name and the layout of headerless raw files, and --threads.
#pragma once

#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "jobs/cli/args.h"

namespace tracevol::cli {

std::vector<OptionSpec> field_option_specs();
ReadOptions read_options_from(const Args& args);
int threads_from(const Args& args);

// Byte count with an optional K/M/G suffix (binary units): "512M", "8G", "1000".
std::uint64_t parse_bytes(const std::string& text, const std::string& context);

}  // namespace tracevol::cli
