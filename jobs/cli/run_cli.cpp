#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "core/field/builtin/analytic_field.h"
#include "core/util/error.h"
#include "jobs/cli/commands.h"

namespace tracevol::cli {

namespace {

constexpr const char* kUsageHead =
    "usage: tracevol <command> [options]\n"
    "\n"
    "commands:\n";
constexpr const char* kCommands =
    "  info FIELD [--json]            dimensions, bounds, speed range, invalid samples, memory\n"
    "  trace --field FIELD ...        integrate streamlines and write VTK POLYDATA\n"
    "  seed --field FIELD --out DIR   place streamlines by coherence (or random/grid baselines)\n"
    "  render SPEC.json [--out DIR]   run a render spec: lines, volumes, frames, report.json\n"
    "  submit SPEC.json --to slurm --out DIR  prepare, frame-range array, finalize on Slurm\n"
    "  status DIR                     the Slurm chain of `submit --out DIR`: jobs, frames\n"
    "  cancel DIR                     scancel that chain's jobs\n"
    "  validate SPEC [--field FIELD]  check a render spec; print it with every default filled\n"
    "  bench trace                    work-precision table of the integrators\n"
    "  bench seeding                  seeding runs, coherence update times, baselines\n"
    "  bench render                   trace-volume builds and ms per frame per GL backend\n"
    "  compare A B [--metric M]       golden-image test: RMSE, PSNR, SSIM; exit 0 pass, 1 fail\n"
    "";
constexpr const char* kUsageTail =
    "\n"
    "FIELD is a file (.vtk .vti .nrrd .nhdr .vec .raw) or builtin:NAME[:N][:key=value...]\n"
    "Run 'tracevol <command> --help' for a command's options.\n";

std::string usage(const std::vector<ExtraCommand>& extra) {
    std::string u = std::string(kUsageHead) + kCommands;
    for (const ExtraCommand& c : extra)
        if (!c.usage.empty()) u += "  " + c.usage + "\n";  // an empty usage: a hidden command
    return u + kUsageTail;
}

}  // namespace

int run_cli(int argc, char** argv, const std::vector<ExtraCommand>& extra) {
    const std::string help = usage(extra);
    if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
        !std::strcmp(argv[1], "help")) {
        if (argc < 2) {
            std::fputs(help.c_str(), stderr);
            return 2;
        }
        std::printf("%s\nbuilt-in fields:\n%s\n", help.c_str(), builtin_field_help().c_str());
        return 0;
    }
    const std::string command = argv[1];
    const std::vector<std::string> args(argv + 2, argv + argc);
    try {
        for (const ExtraCommand& c : extra) {
            if (c.name == command) return c.run(args);
            if (command == "bench" && !args.empty() && c.name == "bench " + args[0])
                return c.run({args.begin() + 1, args.end()});
        }
        if (command == "info") return cmd_info(args);
        if (command == "trace") return cmd_trace(args);
        if (command == "seed") return cmd_seed(args);
        if (command == "render") return cmd_render(args);
        if (command == "bench") return cmd_bench(args);
        if (command == "validate") return cmd_validate(args);
        if (command == "compare") return cmd_compare(args);
        if (command == "submit") return cmd_submit(args);
        if (command == "status") return cmd_status(args);
        if (command == "cancel") return cmd_cancel(args);
        if (command == "slurm-task") return cmd_slurm_task(args);
        std::fprintf(stderr, "tracevol: unknown command '%s'\n\n%s", command.c_str(), help.c_str());
        return 2;
    } catch (const Error& e) {
        std::fprintf(stderr, "tracevol %s: error: %s\n", command.c_str(), e.what());
        return e.kind() == ErrorKind::InvalidArgument ? 2 : 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "tracevol %s: internal error: %s\n", command.c_str(), e.what());
        return 1;
    }
}

}  // namespace tracevol::cli
