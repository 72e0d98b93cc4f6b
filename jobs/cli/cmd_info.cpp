// tracevol info FIELD [--json]: what a field holds and what it costs; on a series (a glob, a
// .pvd, several files, a builtin with --times), its steps, their times and the grid.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/field/field_series.h"
#include "core/field/load_field.h"
#include "core/util/error.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/field_options.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::cli {

namespace {

// The series the arguments name, or kind None for one field: a glob ("flow_*.vti", quoted
// against the shell), a .pvd, several files, or a builtin with --times.
SeriesSource series_of(const Args& args) {
    const std::vector<std::string>& names = args.positional();
    SeriesSource s;
    if (const auto t = args.str("times")) {
        std::stringstream in(*t);
        std::string part;
        while (std::getline(in, part, ',')) s.times.push_back(parse_number(part, "--times"));
        if (s.times.empty()) throw Error(ErrorKind::InvalidArgument, "--times", "names no time");
    }
    const std::string& first = names[0];
    const std::string ext = std::filesystem::path(first).extension().string();
    if (names.size() > 1) {
        s.kind = SeriesKind::List;
        s.files = names;
    } else if (is_builtin_name(first)) {
        if (!s.times.empty()) s.kind = SeriesKind::Builtin;
    } else if (ext == ".pvd" || ext == ".PVD") {
        s.kind = SeriesKind::Pvd;
    } else if (first.find_first_of("*?[") != std::string::npos) {
        s.kind = SeriesKind::Glob;
    }
    if (s.kind == SeriesKind::None && !s.times.empty())
        throw Error(ErrorKind::InvalidArgument, "--times",
                    "is for a series: a glob, a .pvd, several files or a builtin field with t");
    s.pattern = first;
    return s;
}

int info_series(const Args& args, const SeriesSource& source) {
    std::vector<SeriesStep> steps;
    SeriesTimes times_from = SeriesTimes::Index;
    try {
        steps = find_series_steps(source, "", &times_from);
    } catch (const Error& e) {
        if (e.context() != "times") throw;
        throw Error(e.kind(), "--times", e.message());  // the times are the option's
    }
    FieldSeries series(steps, read_options_from(args), threads_from(args));
    const Box b = series.bounds();
    const Dims d = series.dims();
    const Vec3 o = series.origin(), sp = series.spacing();
    auto shown = [](const std::string& source) {
        return is_builtin_name(source) ? source : std::filesystem::path(source).filename().string();
    };
    if (args.flag("json")) {
        nlohmann::ordered_json j;
        auto& js = j["series"] = nlohmann::ordered_json::array();
        for (std::size_t i = 0; i < steps.size(); ++i) {
            const FieldStats& st = series.info(i).stats;
            js.push_back(
                {{"source", steps[i].source},
                 {"time", steps[i].time},
                 {"speed", {{"min", st.min_speed}, {"max", st.max_speed}, {"mean", st.mean_speed}}},
                 {"invalid_samples", st.invalid_count},
                 {"notes", series.info(i).notes}});
        }
        j["times"] = {{"first", steps.front().time},
                      {"last", steps.back().time},
                      {"from", to_string(times_from)}};
        j["dims"] = {d.x, d.y, d.z};
        j["samples"] = d.count();
        j["origin"] = {o.x, o.y, o.z};
        j["spacing"] = {sp.x, sp.y, sp.z};
        j["bounds"] = {{b.lo.x, b.hi.x}, {b.lo.y, b.hi.y}, {b.lo.z, b.hi.z}};
        j["max_speed"] = series.max_speed();
        j["step_memory_bytes"] = series.step_bytes();
        std::cout << json_text(j, 2) << "\n";
        return 0;
    }
    std::printf("series    %s\n", describe_series(steps).c_str());
    std::printf("times     %s\n", describe(times_from));
    for (std::size_t i = 0; i < steps.size(); ++i) {
        const FieldStats& st = series.info(i).stats;
        std::printf("step %-4zu t = %-10g %s  (speed max %.6g, %zu invalid)\n", i, steps[i].time,
                    shown(steps[i].source).c_str(), st.max_speed, st.invalid_count);
    }
    std::printf("dims      %d x %d x %d (%zu samples), every step\n", d.x, d.y, d.z, d.count());
    std::printf("origin    %g %g %g\n", o.x, o.y, o.z);
    std::printf("spacing   %g %g %g\n", sp.x, sp.y, sp.z);
    std::printf("bounds    [%g, %g] x [%g, %g] x [%g, %g]\n", b.lo.x, b.hi.x, b.lo.y, b.hi.y,
                b.lo.z, b.hi.z);
    std::printf("speed     max %.6g over the steps\n", series.max_speed());
    std::printf("memory    %.2f MiB a step; a render holds two and the field between them\n",
                double(series.step_bytes()) / (1 << 20));
    for (const std::string& n : series.info(0).notes) std::printf("read      %s\n", n.c_str());
    return 0;
}

}  // namespace

int cmd_info(const std::vector<std::string>& argv) {
    auto specs = field_option_specs();
    specs.push_back(
        {"times", true, false,
         "T0,T1,...  a series' times (a glob or several files: default each file's TimeValue, "
         "else 0, 1, 2, ...; "
         "a builtin field with a time parameter t: required)"});
    specs.push_back({"json", false, false, "print JSON instead of text"});
    specs.push_back({"help", false, false, "show this help"});
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol info FIELD [options]\n"
                     "       tracevol info 'flow_*.vti' | run.pvd | A.vti B.vti ... [--times "
                     "T0,T1,...]\n"
                     "       tracevol info builtin:tornado:64 --times 0,5,10\n\n"
                     "A series (a glob, quoted, in numeric order of the names; a ParaView .pvd; "
                     "several\nfiles; a builtin field at several t) prints its steps, their times, "
                     "where the\ntimes came from and the grid they share; every step is read once "
                     "to check it.\n\n"
                  << format_options(specs);
        return 0;
    }
    if (args.positional().empty()) {
        throw Error(ErrorKind::InvalidArgument, "info", "expects a FIELD argument (or a series)");
    }
    if (const SeriesSource series = series_of(args); series.kind != SeriesKind::None)
        return info_series(args, series);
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
        std::cout << json_text(j, 2) << "\n";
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
