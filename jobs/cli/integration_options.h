// Command-line options that fill IntegrationOptions (shared by trace and, later, seed/render).
#pragma once

#include <vector>

#include "core/streamline/streamline.h"
#include "jobs/cli/args.h"

namespace tracevol::cli {

std::vector<OptionSpec> integration_option_specs();
IntegrationOptions integration_options_from(const Args& args);

Integrator parse_integrator(const std::string& text, const std::string& context);

}  // namespace tracevol::cli
