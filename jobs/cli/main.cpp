#include "jobs/cli/commands.h"
#include "server/serve_command.h"

int main(int argc, char** argv) {
    return tracevol::cli::run_cli(argc, argv, tracevol::cli::server_commands());
}
