#include "jobs/cli/commands.h"

int main(int argc, char** argv) { return tracevol::cli::run_cli(argc, argv); }
