#include "jobs/cli/commands.h"

namespace tracevol::cli {
int cmd_trace(const std::vector<std::string>&) { return 1; }
}  // namespace tracevol::cli
