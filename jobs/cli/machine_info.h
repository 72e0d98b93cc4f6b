// A one-line description of the machine for benchmark output: CPU model, cores, host.
#pragma once

#include <string>

namespace tracevol::cli {

std::string machine_description();

}  // namespace tracevol::cli
