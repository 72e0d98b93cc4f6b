// tracevol seed: place streamlines automatically (coherence seeding, paper §3.2, or a random
// or grid baseline) and write lines.vtk, coherence.vti and seeding.json into a folder.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "core/coherence/coherence_volume.h"
#include "core/field/load_field.h"
#include "core/io/atomic_file.h"
#include "core/io/vtk_polydata_writer.h"
#include "core/seeding/coherence_seeder.h"
#include "core/streamline/tracer.h"
#include "core/util/error.h"
#include "core/util/parallel.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/field_options.h"
#include "jobs/cli/integration_options.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::cli {

namespace {

std::vector<OptionSpec> seed_specs() {
    const SeedingOptions d;
    std::vector<OptionSpec> s = {
        {"field", true, false, "FIELD  file or builtin:NAME[:N] (required)"},
        {"out", true, false, "DIR  output folder: lines.vtk, coherence.vti, seeding.json"},
        {"method", true, false, "NAME  coherence (default), random or grid"},
        {"theta-deg", true, false,
         "DEG  target mean coherence cos(theta) (default " + format_number(d.theta_deg) + ")"},
        {"max-lines", true, false, "N  line budget (random and grid: the line count; required)"},
        {"min-lines", true, false,
         "N  coherence: keep seeding, where the lines are farthest, until N lines even once the "
         "target is met (default 0)"},
        {"max-iterations", true, false,
         "N  iteration budget (default " + std::to_string(d.max_iterations) + ")"},
        {"max-seconds", true, false, "S  wall-time budget (default none)"},
        {"initial", true, false,
         "SET  centre (default: one line through the centre), seeds or none"},
        {"seed", true, true, "X,Y,Z  an initial seed (repeatable; implies --initial seeds)"},
        {"k-initial", true, false,
         "K  first candidate batch (default " + std::to_string(d.k_initial) + ")"},
        {"k-min", true, false, "K  smallest batch (default " + std::to_string(d.k_min) + ")"},
        {"k-max", true, false, "K  largest batch (default " + std::to_string(d.k_max) + ")"},
        {"insert", true, false,
         "M  lines inserted per iteration (default " + std::to_string(d.insert_per_iteration) +
             ")"},
        {"every-candidate", false, false,
         "trace every candidate voxel's line, also where an earlier candidate's line passes "
         "(slower)"},
        {"score", true, false,
         "NAME  accumulated (default: most incoherence repaired) or mean (eq. 2)"},
        {"min-length", true, false,
         "V  shortest acceptable line, voxels (default " + format_number(d.min_length_voxels) +
             ")"},
        {"min-spacing", true, false,
         "V  closest a new seed may be to a line, voxels (default " +
             format_number(d.min_spacing_voxels) + ")"},
        {"resolution", true, false,
         "N|NXxNYxNZ  coherence grid over the field's box (default: the field's grid)"},
        {"rng-seed", true, false, "N  random baseline seed (default 1)"},
        {"json", false, false, "print seeding.json on stdout too"},
        {"help", false, false, "show this help"},
    };
    for (auto& o : integration_option_specs()) s.push_back(o);
    for (auto& o : field_option_specs()) s.push_back(o);
    return s;
}

// N or NXxNYxNZ, each in [2, 4096] (whole numbers; not sscanf's %d, which overflows silently).
Dims parse_resolution(const std::string& text) {
    std::vector<std::string_view> parts;
    for (std::size_t start = 0;;) {
        const std::size_t x = text.find('x', start);
        parts.push_back(std::string_view(text).substr(start, x - start));
        if (x == std::string::npos) break;
        start = x + 1;
    }
    if (parts.size() != 1 && parts.size() != 3) {
        throw Error(ErrorKind::InvalidArgument, "--resolution",
                    "'" + text + "' is not N or NXxNYxNZ");
    }
    int d[3];
    for (std::size_t a = 0; a < parts.size(); ++a) {
        const auto n = parse_integer(parts[a]);
        if (!n) {
            throw Error(ErrorKind::InvalidArgument, "--resolution",
                        "'" + text + "' is not N or NXxNYxNZ");
        }
        if (!(*n >= 2 && *n <= 4096)) {
            throw Error(ErrorKind::InvalidArgument, "--resolution",
                        "'" + text + "': each size must be in [2, 4096]");
        }
        d[a] = static_cast<int>(*n);
    }
    return parts.size() == 1 ? Dims{d[0], d[0], d[0]} : Dims{d[0], d[1], d[2]};
}

nlohmann::ordered_json iteration_json(const SeedingIteration& it) {
    return {{"lines", it.lines},
            {"k", it.k},
            {"mean_coherence", it.mean_coherence},
            {"fraction_below", it.fraction_below},
            {"seconds", it.seconds},
            {"traced", it.traced},
            {"reused", it.reused},
            {"crossed", it.crossed},
            {"changed_voxels", it.changed_voxels},
            {"update_seconds", it.update_seconds},
            {"trace_seconds", it.trace_seconds},
            {"coverage", it.coverage}};
}

}  // namespace

int cmd_seed(const std::vector<std::string>& argv) {
    const auto specs = seed_specs();
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol seed --field FIELD [--method coherence|random|grid] "
                     "[--theta-deg 40] [--max-lines N] --out DIR\n\n"
                  << format_options(specs);
        return 0;
    }
    args.expect_no_positional();
    const std::string field_name = args.required("field");
    const std::string out_dir = args.required("out");
    const std::string method = args.str_or("method", "coherence");
    if (method != "coherence" && method != "random" && method != "grid") {
        throw Error(ErrorKind::InvalidArgument, "--method",
                    "'" + method + "' is not coherence, random or grid");
    }

    SeedingOptions o;
    o.theta_deg = args.number_or("theta-deg", o.theta_deg);
    if (!(o.theta_deg > 0 && o.theta_deg < 90)) {
        throw Error(ErrorKind::InvalidArgument, "--theta-deg", "must be in (0, 90)");
    }
    o.max_lines = args.int_or("max-lines", 0, 1, 1000000);
    o.min_lines = args.int_or("min-lines", 0, 0, 1000000);
    o.max_iterations = args.int_or("max-iterations", o.max_iterations, 1, 100000000);
    o.max_seconds = args.has("max-seconds") ? args.positive_or("max-seconds", 1) : 0;
    o.k_initial = args.int_or("k-initial", o.k_initial, 1, 10000000);
    o.k_min = args.int_or("k-min", std::min(o.k_min, o.k_initial), 1, 10000000);
    o.k_max = args.int_or("k-max", std::max(o.k_max, o.k_initial), 1, 10000000);
    if (o.k_min > o.k_max)
        throw Error(ErrorKind::InvalidArgument, "--k-min", "must not exceed --k-max");
    o.insert_per_iteration = args.int_or("insert", o.insert_per_iteration, 1, 1000);
    o.skip_crossed = !args.has("every-candidate");
    const std::string score = args.str_or("score", "accumulated");
    if (score == "mean") {
        o.score = LineScore::Mean;
    } else if (score != "accumulated") {
        throw Error(ErrorKind::InvalidArgument, "--score",
                    "'" + score + "' is not accumulated or mean");
    }
    // The spec's ranges (docs/spec.md, /lines/min_length_voxels and min_spacing_voxels).
    o.min_length_voxels = args.number_in("min-length", o.min_length_voxels, 0, 1e6);
    o.min_spacing_voxels = args.number_in("min-spacing", o.min_spacing_voxels, 0, 1e6);
    for (const auto& s : args.all("seed")) o.seeds.push_back(parse_vec3(s, "--seed"));
    const std::string initial = args.str_or("initial", o.seeds.empty() ? "centre" : "seeds");
    if (initial == "centre" || initial == "center") {
        o.initial = InitialLines::Centre;
    } else if (initial == "seeds") {
        if (o.seeds.empty())
            throw Error(ErrorKind::InvalidArgument, "--initial", "seeds needs --seed");
        o.initial = InitialLines::Seeds;
    } else if (initial == "none") {
        o.initial = InitialLines::None;
    } else {
        throw Error(ErrorKind::InvalidArgument, "--initial",
                    "'" + initial + "' is not centre, seeds or none");
    }
    o.integration = integration_options_from(args);
    o.threads = threads_from(args);
    const ReadOptions read = read_options_from(args);
    o.memory_limit = read.memory_limit;
    if (method != "coherence" && o.max_lines == 0) {
        throw Error(ErrorKind::InvalidArgument, "--max-lines",
                    "is required with --method " + method);
    }

    const auto t0 = std::chrono::steady_clock::now();
    VectorField field = load_field(field_name, read, o.threads);
    // Seeding works relative to the box's corner, as render does (docs/accuracy.md); what is
    // written and printed is in world coordinates.
    o.integration.max_length =
        resolve_max_length(args, field.bounds(), min_component(field.spacing()));
    const Vec3 shift = field.move_to_local_frame();
    translate(&o.seeds, -shift);
    const VoxelGrid grid =
        args.has("resolution")
            ? VoxelGrid::spanning(field.bounds(), parse_resolution(*args.str("resolution")))
            : VoxelGrid::of(field);
    const auto t1 = std::chrono::steady_clock::now();

    SeedingResult result;
    if (method == "coherence") {
        result = seed_by_coherence(field, grid, o);
    } else {
        o.rng_seed = std::uint64_t(args.int_or("rng-seed", 1, 0, 2147483647));
        result = seed_baseline(field, grid, o,
                               method == "random" ? BaselineSeeding::Random : BaselineSeeding::Grid,
                               o.max_lines);
    }
    const auto t2 = std::chrono::steady_clock::now();

    const std::filesystem::path dir(out_dir);
    PolydataWriteOptions w;
    w.up = o.integration.compute_up;
    translate(&result.lines, shift);
    write_streamlines_vtk((dir / "lines.vtk").string(), result.lines, w);
    write_coherence_vti((dir / "coherence.vti").string(), *result.nearest, *result.coherence,
                        shift);
    const auto t3 = std::chrono::steady_clock::now();
    auto secs = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };

    nlohmann::ordered_json j;
    j["field"] = field_name;
    j["method"] = method;
    j["theta_deg"] = o.theta_deg;
    if (method == "coherence") j["score"] = std::string(to_string(o.score));
    j["target"] = result.target;
    j["stop"] = std::string(to_string(result.stop));
    j["lines"] = result.lines.size();
    j["mean_coherence"] = result.iterations.empty() ? 0.0 : result.iterations.back().mean_coherence;
    j["grid"] = {
        {"dims", {grid.dims.x, grid.dims.y, grid.dims.z}},
        {"origin", {grid.origin.x + shift.x, grid.origin.y + shift.y, grid.origin.z + shift.z}},
        {"spacing", {grid.spacing.x, grid.spacing.y, grid.spacing.z}}};
    j["threads"] = resolve_threads(o.threads);
    j["traced"] = result.traced;
    j["reused"] = result.reused;
    j["crossed"] = result.crossed;
    j["seconds"] = {{"load", secs(t0, t1)}, {"seed", secs(t1, t2)}, {"write", secs(t2, t3)}};
    auto& iters = j["iterations"] = nlohmann::ordered_json::array();
    for (const auto& it : result.iterations) iters.push_back(iteration_json(it));
    auto& seeds = j["seeds"] = nlohmann::ordered_json::array();
    for (const auto& l : result.lines) seeds.push_back({l.seed.x, l.seed.y, l.seed.z});
    const std::string text = json_text(j, 2) + "\n";
    write_file_atomically((dir / "seeding.json").string(), [&](std::ostream& out) { out << text; });
    if (args.flag("json")) std::cout << text;
    std::fprintf(stderr,
                 "%s seeding: %zu lines, mean coherence %.4f (target %.4f), stop: %s, %.2f s; "
                 "wrote %s/{lines.vtk,coherence.vti,seeding.json}\n",
                 method.c_str(), result.lines.size(), j["mean_coherence"].get<double>(),
                 result.target, std::string(to_string(result.stop)).c_str(), secs(t1, t2),
                 out_dir.c_str());
    return 0;
}

}  // namespace tracevol::cli
