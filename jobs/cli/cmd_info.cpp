// tracevol info FIELD [--json]: what a field holds and what it costs.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "core/field/load_field.h"
#include "core/util/error.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/field_options.h"

namespace tracevol::cli {

int cmd_info(const std::vector<std::string>& argv) {
    auto specs = field_option_specs();
    specs.push_back({"json", false, false, "print JSON instead of text"});
    specs.push_back({"help", false, false, "show this help"});
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol info FIELD [options]\n\n" << format_options(specs);
        return 0;
    }
    if (args.positional().size() != 1) {
        throw Error(ErrorKind::InvalidArgument, "info", "expects exactly one FIELD argument");
    }
    const std::string name = args.positional()[0];
    const VectorField f = load_field(name, read_options_from(args), threads_from(args));
    const Box b = f.bounds();
    const FieldStats& s = f.stats();
    const double invalid_pct = 100.0 * double(s.invalid_count) / double(f.num_samples());
    if (args.flag("json")) {
        nlohmann::ordered_json j;
        j["field"] = name;
        j["dims"] = {f.dims().x, f.dims().y, f.dims().z};
        j["samples"] = f.num_samples();
        j["origin"] = {f.origin().x, f.origin().y, f.origin().z};
        j["spacing"] = {f.spacing().x, f.spacing().y, f.spacing().z};
        j["bounds"] = {{b.lo.x, b.hi.x}, {b.lo.y, b.hi.y}, {b.lo.z, b.hi.z}};
        j["speed"] = {{"min", s.min_speed}, {"max", s.max_speed}, {"mean", s.mean_speed}};
        j["invalid_samples"] = s.invalid_count;
        j["memory_bytes"] = f.memory_bytes();
        // A 2-D field (one sample along an axis): the plane's normal axis, else null.
        if (f.flat_axis() >= 0) {
            j["flat_axis"] = std::string(1, "xyz"[f.flat_axis()]);
        } else {
            j["flat_axis"] = nullptr;
        }
        j["notes"] = f.notes();
        std::cout << j.dump(2) << "\n";
        return 0;
    }
    std::printf("field     %s\n", name.c_str());
    std::printf("dims      %d x %d x %d (%zu samples)%s\n", f.dims().x, f.dims().y, f.dims().z,
                f.num_samples(),
                f.flat_axis() == 0   ? ", 2-D: a y-z plane"
                : f.flat_axis() == 1 ? ", 2-D: an x-z plane"
                : f.flat_axis() == 2 ? ", 2-D: an x-y plane"
                                     : "");
    std::printf("origin    %g %g %g\n", f.origin().x, f.origin().y, f.origin().z);
    std::printf("spacing   %g %g %g\n", f.spacing().x, f.spacing().y, f.spacing().z);
    std::printf("bounds    [%g, %g] x [%g, %g] x [%g, %g]\n", b.lo.x, b.hi.x, b.lo.y, b.hi.y,
                b.lo.z, b.hi.z);
    std::printf("speed     min %.6g  max %.6g  mean %.6g\n", s.min_speed, s.max_speed,
                s.mean_speed);
    std::printf("invalid   %zu samples (%.2f%%)\n", s.invalid_count, invalid_pct);
    std::printf("memory    %.2f MiB\n", double(f.memory_bytes()) / (1 << 20));
    for (const std::string& n : f.notes()) std::printf("read      %s\n", n.c_str());
    return 0;
}

}  // namespace tracevol::cli
