// tracevol bench trace: the integrators' work-precision table. For each field, integrator and
// tolerance (or step), lines from fixed seeds are traced to a fixed length and compared with
// the exact solution (spiral, burgers: closed-form flow maps) or with a reference traced at a
// far tighter tolerance (tornado); pathlines through the time-varying builtins over their
// whole time range, against their closed forms. Prints the tables, writes CSV, and compares
// field evaluations at equal error against fixed-step RK4.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>

#include "core/field/builtin/analytic_field.h"
#include "core/field/builtin/analytic_time_field.h"
#include "core/field/field_series.h"
#include "core/field/load_field.h"
#include "core/io/atomic_file.h"
#include "core/streamline/curve_error.h"
#include "core/streamline/pathline.h"
#include "core/streamline/tracer.h"
#include "core/util/error.h"
#include "core/util/parallel.h"
#include "jobs/cli/args.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/machine_info.h"

namespace tracevol::cli {

namespace {

struct BenchField {
    std::string label;       // as printed
    std::string name;        // builtin name
    bool exact;              // integrate the analytic field (true) or its grid
    double length;           // arc length each line is traced to (forward); pathlines: none
    bool pathlines = false;  // a time-varying builtin: pathlines over its whole time range
};

struct Setting {
    Integrator integrator;
    double value;  // tolerance (dp54), step in cells (rk4), max angle in degrees (rk4-angle)
    bool cell_steps = false;  // dp54 with steps ended at cell faces (grid fields only)
};

std::string integrator_label(const Setting& s) {
    return std::string(to_string(s.integrator)) + (s.cell_steps ? "-cell" : "");
}

struct Row {
    std::string field;
    Setting setting;
    std::size_t lines = 0, points = 0;
    std::int64_t evals = 0, steps = 0;
    double mean_err = 0, max_err = 0, seconds = 0;
};

IntegrationOptions options_for(const Setting& s, double length, double max_step) {
    IntegrationOptions o;
    o.max_step = max_step;
    o.cell_steps = s.cell_steps;
    o.integrator = s.integrator;
    o.direction = Direction::Forward;
    o.max_length = length;
    o.max_steps = 10'000'000;
    o.compute_up = false;  // the table measures the integrator alone
    o.loop_visits = 1'000'000;
    switch (s.integrator) {
        case Integrator::DormandPrince54:
            o.abs_tolerance = s.value;
            o.min_step = 1e-7;
            break;
        case Integrator::Rk4:
            o.fixed_step = s.value;
            break;
        case Integrator::Rk4AngleAdaptive:
            o.max_angle_deg = s.value;
            o.min_angle_deg = s.value / 4;
            o.min_step = 1e-5;
            break;
    }
    return o;
}

// Deterministic seeds well inside the box (a fixed LCG).
std::vector<Vec3> bench_seeds(const Box& box, int count) {
    std::vector<Vec3> seeds;
    std::uint64_t state = 0x9E3779B97F4A7C15ull;
    auto next = [&] {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        return double(state >> 11) / double(1ull << 53);
    };
    for (int i = 0; i < count; ++i) {
        Vec3 p;
        for (int a = 0; a < 3; ++a) p[a] = box.lo[a] + box.size()[a] * (0.2 + 0.6 * next());
        seeds.push_back(p);
    }
    return seeds;
}

std::string setting_label(const Setting& s) {
    char b[48];
    switch (s.integrator) {
        case Integrator::DormandPrince54:
            std::snprintf(b, sizeof b, "tol %.0e", s.value);
            break;
        case Integrator::Rk4:
            std::snprintf(b, sizeof b, "step %g", s.value);
            break;
        case Integrator::Rk4AngleAdaptive:
            std::snprintf(b, sizeof b, "angle %g", s.value);
            break;
    }
    return b;
}

// Field evaluations fixed-step RK4 needs for error `err`, interpolated log-log between the
// bracketing RK4 rows; negative when `err` lies outside their range.
double rk4_evals_at(const std::vector<Row>& rk4, double err) {
    for (std::size_t i = 0; i + 1 < rk4.size(); ++i) {
        const Row& a = rk4[i];
        const Row& b = rk4[i + 1];
        const double lo = std::min(a.max_err, b.max_err), hi = std::max(a.max_err, b.max_err);
        if (err < lo || err > hi || a.max_err <= 0 || b.max_err <= 0) continue;
        const double t =
            (std::log(err) - std::log(a.max_err)) / (std::log(b.max_err) - std::log(a.max_err));
        return std::exp(std::log(double(a.evals)) +
                        t * (std::log(double(b.evals)) - std::log(double(a.evals))));
    }
    return -1;
}

// A row from the lines of one setting; error_of(i) measures line i.
template <class ErrorOf>
Row tally(const std::string& field, const Setting& s, double secs,
          const std::vector<Streamline>& lines, ErrorOf&& error_of) {
    Row r;
    r.field = field;
    r.setting = s;
    r.seconds = secs;
    double err_sum = 0;
    std::size_t err_points = 0;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        const Streamline& l = lines[i];
        ++r.lines;
        r.points += l.points.size();
        r.evals += l.field_evals;
        r.steps += l.steps_forward + l.steps_backward;
        const CurveError e = error_of(i);
        err_sum += e.mean * double(e.points);
        err_points += e.points;
        r.max_err = std::max(r.max_err, e.max);
    }
    r.mean_err = err_points ? err_sum / double(err_points) : 0;
    return r;
}

// `time`: the time column's value (ms for the batch, or us per line).
void print_row(const Row& r, double time, int threads) {
    const double per_core = double(r.steps) / (r.seconds * resolve_threads(threads));
    std::printf("%-18s %-10s %-13s %7zu %10zu %10lld %10.2e %10.2e %9.2f %12.3g\n", r.field.c_str(),
                integrator_label(r.setting).c_str(), setting_label(r.setting).c_str(), r.lines,
                r.points, static_cast<long long>(r.evals), r.mean_err, r.max_err, time, per_core);
}

int bench_trace(const std::vector<std::string>& argv) {
    const std::vector<OptionSpec> specs = {
        {"csv", true, false, "FILE  write the table as CSV (default out/bench/trace.csv)"},
        {"seeds", true, false, "N  lines per field (default 16)"},
        {"threads", true, false, "N  threads (default 1, so times are per core)"},
        {"max-step", true, false, "H  largest adaptive step, cells (default 2, as in trace)"},
        {"quick", false, false, "fewer settings (for smoke tests)"},
        {"help", false, false, "show this help"},
    };
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol bench trace [options]\n\n" << format_options(specs);
        return 0;
    }
    const int nseeds = args.int_or("seeds", 16, 1, 10000);
    const int threads = args.int_or("threads", 1, 0, 1024);
    const bool quick = args.flag("quick");
    const double max_step = args.positive_or("max-step", IntegrationOptions{}.max_step);
    const std::string csv_path = args.str_or("csv", "out/bench/trace.csv");

    const std::vector<BenchField> fields = {
        {"spiral (exact)", "builtin:spiral", true, 4.0},
        {"burgers (exact)", "builtin:burgers", true, 2.0},
        {"tornado (exact)", "builtin:tornado", true, 1.5},
        {"tornado 64^3 grid", "builtin:tornado:64", false, 1.5},
        {"vortex", "builtin:translating_vortex", true, 0, true},
        {"rotating", "builtin:rotating_uniform", true, 0, true},
    };
    std::vector<Setting> settings;
    const std::vector<double> tols =
        quick ? std::vector<double>{1e-2, 1e-4}
              : std::vector<double>{1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7};
    const std::vector<double> steps =
        quick ? std::vector<double>{1, 0.25}
              : std::vector<double>{2, 1, 0.5, 0.25, 0.125, 0.0625, 0.03125, 0.015625};
    const std::vector<double> angles =
        quick ? std::vector<double>{8} : std::vector<double>{16, 8, 4, 2, 1};
    for (double t : tols) settings.push_back({Integrator::DormandPrince54, t});
    for (double t : tols) settings.push_back({Integrator::DormandPrince54, t, true});
    for (double s : steps) settings.push_back({Integrator::Rk4, s});
    for (double a : angles) settings.push_back({Integrator::Rk4AngleAdaptive, a});
    // Pathlines: RK4 from 16 cells, where its error on these smooth fields shows.
    std::vector<Setting> path_settings;
    for (double t : tols) path_settings.push_back({Integrator::DormandPrince54, t});
    for (double s :
         quick ? std::vector<double>{8, 2} : std::vector<double>{16, 8, 4, 2, 1, 0.5, 0.25, 0.125})
        path_settings.push_back({Integrator::Rk4, s});
    for (double a : angles) path_settings.push_back({Integrator::Rk4AngleAdaptive, a});
    // The second step limit of the pathline rows (cells; the spec's largest max_step).
    constexpr double kWideStep = 100;

    std::printf(
        "tracevol bench trace\nmachine: %s\nthreads: %d, %d seeds per field, lines "
        "traced forward to a fixed arc length; errors in world units\n",
        machine_description().c_str(), resolve_threads(threads), nseeds);
    std::printf("reference: closed-form flow map (exact fields) or DP5(4) at tol 1e-10 (grid)\n\n");
    auto header = [](bool pathlines) {
        std::printf("%-18s %-10s %-13s %7s %10s %10s %10s %10s %9s %12s\n", "field", "integrator",
                    "setting", "lines", "points", "evals", "mean err", "max err",
                    pathlines ? "us/line" : "ms", "steps/s/core");
    };
    header(false);

    std::vector<Row> rows;
    bool pathline_header = false;
    for (const BenchField& bf : fields) {
        if (bf.pathlines) {
            if (!pathline_header) {
                std::printf(
                    "pathlines (vortex: builtin:translating_vortex, rotating: "
                    "builtin:rotating_uniform), released at the start of the field's time range, "
                    "forward to its end (or out of the box), with the largest step of max N "
                    "cells; error: distance to the exact position at each point's time; time: "
                    "best of 5 runs; 'series N': the field on 32^3 grids at N times, linear in "
                    "time between them, the steps' reads included\n");
                header(true);
                pathline_header = true;
            }
            const BuiltinSpec b = parse_builtin_spec(bf.name);
            const auto field = make_analytic_time_field(b);
            const auto seeds = bench_seeds(field->bounds(), nseeds);
            // At the default limit these smooth fields' pathlines are exact to round-off at any
            // tolerance (DP5(4) only); with it lifted the tolerance sets the step.
            for (const double limit : {max_step, kWideStep}) {
                char label[64];
                std::snprintf(label, sizeof label, "%s max %g", bf.label.c_str(), limit);
                for (const Setting& s : path_settings) {
                    if (limit != kWideStep && s.integrator != Integrator::DormandPrince54) continue;
                    PathlineOptions o;
                    o.integration = options_for(s, bf.length, limit);
                    o.release_time = field->time_range().begin;
                    // Rows of microseconds: the best of five runs, against a shared machine.
                    std::vector<Streamline> lines;
                    double secs = std::numeric_limits<double>::infinity();
                    for (int run = 0; run < 5; ++run) {
                        const auto t0 = std::chrono::steady_clock::now();
                        lines = trace_pathlines(*field, seeds, o, threads);
                        secs = std::min(secs, std::chrono::duration<double>(
                                                  std::chrono::steady_clock::now() - t0)
                                                  .count());
                    }
                    Row r = tally(label, s, secs, lines,
                                  [&](std::size_t i) { return pathline_error(*field, lines[i]); });
                    print_row(r, 1e6 * secs / double(lines.size()), threads);
                    rows.push_back(r);
                }
                std::printf("\n");
            }
            // The same field as a series of 32^3 grids at N evenly spaced times, linear in time
            // between them (the pathlines walk its intervals, two steps held): the error of
            // the data's time spacing, and the time with the steps' reads.
            for (const int n : quick ? std::vector<int>{5, 17} : std::vector<int>{5, 9, 17, 33}) {
                const TimeRange range = field->time_range();
                std::vector<double> times;
                for (int i = 0; i < n; ++i)
                    times.push_back(range.begin + (range.end - range.begin) * i / (n - 1));
                FieldSeries series(
                    find_series_steps(
                        {SeriesKind::Builtin, "builtin:" + b.name + ":32", {}, times}),
                    {}, threads);
                const Setting s{Integrator::DormandPrince54, 1e-3};
                PathlineOptions o;
                o.integration = options_for(s, bf.length, max_step);
                o.release_time = range.begin;
                std::vector<Streamline> lines;
                double secs = std::numeric_limits<double>::infinity();
                for (int run = 0; run < 5; ++run) {
                    const auto t0 = std::chrono::steady_clock::now();
                    lines = trace_pathlines(series, seeds, o, threads);
                    secs = std::min(
                        secs, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                                  .count());
                }
                char label[64];
                std::snprintf(label, sizeof label, "%s series %d", bf.label.c_str(), n);
                Row r = tally(label, s, secs, lines,
                              [&](std::size_t i) { return pathline_error(*field, lines[i]); });
                print_row(r, 1e6 * secs / double(lines.size()), threads);
                rows.push_back(r);
            }
            std::printf("\n");
            continue;
        }
        const auto analytic = load_analytic_field(bf.name);
        VectorField grid;
        const FieldSampler* field = analytic.get();
        if (!bf.exact) {
            grid = load_field(bf.name, {}, threads);
            field = &grid;
        }
        const auto seeds = bench_seeds(field->bounds(), nseeds);
        std::vector<Streamline> reference;
        if (!analytic->has_flow_map() || !bf.exact) {
            Setting ref{Integrator::DormandPrince54, 1e-10};
            IntegrationOptions o = options_for(ref, bf.length, max_step);
            o.min_step = 1e-9;
            // Short steps keep the reference polyline's own chord error (h^2 curvature / 8)
            // far below the errors measured against it.
            o.max_step = 0.005;
            reference = trace_streamlines(*field, seeds, o, threads);
        }
        for (const Setting& s : settings) {
            if (s.cell_steps && bf.exact) continue;  // smooth fields have no cell faces
            const IntegrationOptions o = options_for(s, bf.length, max_step);
            const auto t0 = std::chrono::steady_clock::now();
            const auto lines = trace_streamlines(*field, seeds, o, threads);
            const double secs =
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            Row r = tally(bf.label, s, secs, lines, [&](std::size_t i) {
                return reference.empty() ? flow_curve_error(*analytic, lines[i])
                                         : polyline_error(reference[i], lines[i]);
            });
            print_row(r, 1e3 * secs, threads);
            rows.push_back(r);
        }
        std::printf("\n");
    }

    // Equal-error comparison: DP5(4) and angle-adaptive RK4 against fixed-step RK4.
    std::printf("field evaluations at equal max error, relative to fixed-step RK4:\n");
    std::printf("%-18s %-10s %-13s %10s %12s %12s %8s\n", "field", "integrator", "setting",
                "max err", "evals", "rk4 evals", "ratio");
    std::vector<std::string> labels;  // the rows' fields, in order
    for (const Row& r : rows)
        if (labels.empty() || labels.back() != r.field) labels.push_back(r.field);
    for (const std::string& label : labels) {
        std::vector<Row> rk4;
        for (const Row& r : rows)
            if (r.field == label && r.setting.integrator == Integrator::Rk4) rk4.push_back(r);
        if (rk4.empty()) continue;  // the pathlines' default-limit rows: DP5(4) alone
        for (const Row& r : rows) {
            if (r.field != label || r.setting.integrator == Integrator::Rk4) continue;
            const double e = rk4_evals_at(rk4, r.max_err);
            if (e < 0) {
                std::printf("%-18s %-10s %-13s %10.2e %12lld %12s %8s\n", r.field.c_str(),
                            integrator_label(r.setting).c_str(), setting_label(r.setting).c_str(),
                            r.max_err, static_cast<long long>(r.evals), "out of range", "-");
                continue;
            }
            std::printf("%-18s %-10s %-13s %10.2e %12lld %12.0f %7.1fx\n", r.field.c_str(),
                        integrator_label(r.setting).c_str(), setting_label(r.setting).c_str(),
                        r.max_err, static_cast<long long>(r.evals), e, e / double(r.evals));
        }
    }

    write_file_atomically(csv_path, [&](std::ostream& out) {
        out << "field,integrator,setting,value,lines,points,field_evals,steps,mean_err,max_err,"
               "seconds\n";
        for (const Row& r : rows) {
            char buf[320];
            std::snprintf(buf, sizeof buf, "%s,%s,%s,%g,%zu,%zu,%lld,%lld,%.6e,%.6e,%.6f\n",
                          r.field.c_str(), integrator_label(r.setting).c_str(),
                          setting_label(r.setting).c_str(), r.setting.value, r.lines, r.points,
                          static_cast<long long>(r.evals), static_cast<long long>(r.steps),
                          r.mean_err, r.max_err, r.seconds);
            out << buf;
        }
    });
    std::printf("\nCSV written to %s\n", csv_path.c_str());
    return 0;
}

}  // namespace

int cmd_bench(const std::vector<std::string>& argv) {
    if (argv.empty() || argv[0] == "--help") {
        std::cout << "usage: tracevol bench trace|seeding|render|serve [options]\n";
        return argv.empty() ? 2 : 0;
    }
    if (argv[0] == "trace") return bench_trace({argv.begin() + 1, argv.end()});
    if (argv[0] == "seeding") return bench_seeding({argv.begin() + 1, argv.end()});
    if (argv[0] == "render") return bench_render({argv.begin() + 1, argv.end()});
    throw Error(ErrorKind::InvalidArgument, argv[0],
                "unknown benchmark (known: trace, seeding, render, serve)");
}

}  // namespace tracevol::cli
