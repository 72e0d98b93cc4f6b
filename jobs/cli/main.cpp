#include "jobs/cli/commands.h"
#include "jobs/cli/submit_http.h"
#include "server/serve_command.h"

int main(int argc, char** argv) {
    std::vector<tracevol::cli::ExtraCommand> extra = tracevol::cli::server_commands();
    tracevol::cli::set_submit_http(tracevol::cli::run_submit_http);
    return tracevol::cli::run_cli(argc, argv, extra);
}
