// Command-line options that fill IntegrationOptions (shared by trace and, later, seed/render).
#pragma once

#include <vector>

#include "core/streamline/streamline.h"
#include "jobs/cli/args.h"

namespace tracevol::cli {

std::vector<OptionSpec> integration_option_specs();
// Leaves max_length 0 (ten box diagonals) when --max-length is relative to the field, which
// resolve_max_length() turns into world units once the field is known.
IntegrationOptions integration_options_from(const Args& args);

// --max-length as world units: a plain number is world units already, "N%" a share of the
// field's box diagonal, "N cells" N times its smallest spacing (as the spec's lengths); 0 when
// not given. Throws Error(InvalidArgument) naming --max-length for anything else.
double resolve_max_length(const Args& args, const Box& box, double cell);

Integrator parse_integrator(const std::string& text, const std::string& context);

}  // namespace tracevol::cli
