// tracevol trace: integrate streamlines from seeds and write them as VTK POLYDATA.
#include <array>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "core/field/load_field.h"
#include "core/io/seed_file.h"
#include "core/io/vtk_polydata_writer.h"
#include "core/streamline/tracer.h"
#include "core/util/error.h"
#include "core/util/parallel.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/field_options.h"
#include "jobs/cli/integration_options.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::cli {

namespace {

std::string vec_text(const Vec3& v) {
    char b[96];
    std::snprintf(b, sizeof b, "[%g, %g, %g]", v.x, v.y, v.z);
    return b;
}

std::vector<OptionSpec> trace_specs() {
    std::vector<OptionSpec> s = {
        {"field", true, false, "FIELD  file or builtin:NAME[:N] (required)"},
        {"seed", true, true, "X,Y,Z  a seed point in world coordinates (repeatable)"},
        {"seeds", true, false, "FILE  seed points, one 'x y z' per line"},
        {"out", true, false, "FILE  output .vtk (POLYDATA)"},
        {"ascii", false, false, "write ASCII VTK instead of binary"},
        {"exact", false, false, "builtin fields: integrate the analytic field, not its grid"},
        {"json", false, false, "print a JSON summary on stdout"},
        {"help", false, false, "show this help"},
    };
    for (auto& o : integration_option_specs()) s.push_back(o);
    for (auto& o : field_option_specs()) s.push_back(o);
    return s;
}

}  // namespace

int cmd_trace(const std::vector<std::string>& argv) {
    const auto specs = trace_specs();
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol trace --field FIELD (--seed X,Y,Z ... | --seeds FILE) "
                     "[options] --out lines.vtk\n\n"
                  << format_options(specs);
        return 0;
    }
    args.expect_no_positional();
    const std::string field_name = args.required("field");
    if (!args.has("out") && !args.flag("json")) {
        throw Error(ErrorKind::InvalidArgument, "--out",
                    "is required (or --json for a summary only)");
    }
    std::vector<Vec3> seeds;
    std::vector<std::string> seed_names;  // where each seed came from, for messages
    for (const auto& s : args.all("seed")) {
        seeds.push_back(parse_vec3(s, "--seed"));
        seed_names.push_back("--seed " + s);
    }
    if (auto file = args.str("seeds")) {
        const auto more = read_seed_file(*file);
        seeds.insert(seeds.end(), more.begin(), more.end());
        for (std::size_t i = 0; i < more.size(); ++i)
            seed_names.push_back(*file + ": seed " + std::to_string(i + 1));
    }
    if (seeds.empty()) throw Error(ErrorKind::InvalidArgument, "--seed", "give --seed or --seeds");
    IntegrationOptions options = integration_options_from(args);
    const int threads = threads_from(args);

    const auto t0 = std::chrono::steady_clock::now();
    std::unique_ptr<AnalyticField> exact;
    VectorField grid;
    const FieldSampler* field = nullptr;
    if (args.flag("exact")) {
        exact = load_analytic_field(field_name);
        if (!exact) throw Error(ErrorKind::InvalidArgument, "--exact", "needs a builtin: field");
        field = exact.get();
    } else {
        grid = load_field(field_name, read_options_from(args), threads);
        field = &grid;
    }
    // Seeds and the box's corner in world coordinates; lines are integrated relative to the
    // corner (as render does, docs/accuracy.md) and moved back before they are written.
    const Box box = field->bounds();
    options.max_length = resolve_max_length(args, box, min_component(field->cell_size()));
    Vec3 shift{0, 0, 0};
    std::vector<Vec3> local = seeds;
    if (!exact) {
        shift = grid.move_to_local_frame();
        translate(&local, -shift);
    }
    const auto t1 = std::chrono::steady_clock::now();
    auto lines = trace_streamlines(*field, local, options, threads);
    translate(&lines, shift);
    const auto t2 = std::chrono::steady_clock::now();

    // A seed outside the box gives a line of no points: say so, per seed, as render does for
    // /lines/seeds (there an error; here the other seeds' lines are still worth writing).
    std::size_t outside = 0, with_points = 0;
    for (std::size_t i = 0; i < seeds.size(); ++i) {
        with_points += !lines[i].points.empty();
        if (box.contains(seeds[i])) continue;
        ++outside;
        std::fprintf(stderr,
                     "tracevol trace: %s: %s is outside the field's box %s to %s: no line\n",
                     seed_names[i].c_str(), vec_text(seeds[i]).c_str(), vec_text(box.lo).c_str(),
                     vec_text(box.hi).c_str());
    }
    if (with_points == 0) {
        // Nothing to write; a previous output stays. Every seed outside the box is a bad
        // argument (exit 2), as in render; no points from seeds inside the box (on masked
        // samples, say) is a failed run (1).
        if (outside == seeds.size()) {
            throw Error(ErrorKind::InvalidArgument,
                        args.all("seed").empty() ? *args.str("seeds") : "--seed",
                        "every seed is outside the field's box: no line, nothing written");
        }
        std::fprintf(stderr,
                     "tracevol trace: error: no line has points (%zu of %zu seeds outside the "
                     "field's box); nothing written\n",
                     outside, seeds.size());
        return 1;
    }
    if (auto out = args.str("out")) {
        PolydataWriteOptions w;
        w.binary = !args.flag("ascii");
        w.up = options.compute_up;
        write_streamlines_vtk(*out, lines, w);
    }
    const auto t3 = std::chrono::steady_clock::now();
    auto secs = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };

    std::array<int, kTerminationCount> reasons{};
    std::size_t points = 0;
    std::int64_t evals = 0;
    for (const auto& l : lines) {
        points += l.points.size();
        evals += l.field_evals;
        if (options.direction != Direction::Forward) ++reasons[int(l.begin_reason)];
        if (options.direction != Direction::Backward) ++reasons[int(l.end_reason)];
    }
    if (args.flag("json")) {
        nlohmann::ordered_json j;
        j["field"] = field_name;
        j["exact"] = args.flag("exact");
        j["integrator"] = std::string(to_string(options.integrator));
        j["direction"] = std::string(to_string(options.direction));
        j["threads"] = resolve_threads(threads);
        j["lines"] = lines.size();
        j["points"] = points;
        j["field_evaluations"] = evals;
        nlohmann::ordered_json r = nlohmann::ordered_json::object();
        for (int t = 0; t < kTerminationCount; ++t)
            if (reasons[t]) r[std::string(to_string(Termination(t)))] = reasons[t];
        j["terminations"] = r;
        j["seconds"] = {{"load", secs(t0, t1)}, {"trace", secs(t1, t2)}, {"write", secs(t2, t3)}};
        if (auto out = args.str("out")) j["output"] = *out;
        auto& arr = j["per_line"] = nlohmann::ordered_json::array();
        for (const auto& l : lines) {
            arr.push_back({{"seed", {l.seed.x, l.seed.y, l.seed.z}},
                           {"points", l.points.size()},
                           {"length", l.length()},
                           {"begin", std::string(to_string(l.begin_reason))},
                           {"end", std::string(to_string(l.end_reason))},
                           {"steps", l.steps_backward + l.steps_forward},
                           {"rejected", l.rejected_steps},
                           {"field_evaluations", l.field_evals}});
        }
        std::cout << json_text(j, 2) << "\n";
    } else {
        std::fprintf(stderr, "traced %zu lines (%zu points, %lld field evaluations) in %.3f s",
                     lines.size(), points, static_cast<long long>(evals), secs(t1, t2));
        if (auto out = args.str("out")) std::fprintf(stderr, "; wrote %s", out->c_str());
        std::fprintf(stderr, "\nends:");
        for (int t = 0; t < kTerminationCount; ++t)
            if (reasons[t])
                std::fprintf(stderr, " %s %d", std::string(to_string(Termination(t))).c_str(),
                             reasons[t]);
        std::fprintf(stderr, "\n");
    }
    return 0;
}

}  // namespace tracevol::cli
