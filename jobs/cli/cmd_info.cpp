#include "jobs/cli/commands.h"

namespace tracevol::cli {
int cmd_info(const std::vector<std::string>&) { return 1; }
}  // namespace tracevol::cli
