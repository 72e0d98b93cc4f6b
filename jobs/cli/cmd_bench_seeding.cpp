// tracevol bench seeding: the coherence seeding loop on the tornado at 64^3 to 256^3 and on ABC
// (64^3): lines, iterations, coherence reached, wall and CPU time (and the parts of it that
// trace candidates and update the volumes), peak resident memory per coherence voxel, full and
// incremental coherence updates, candidates traced, reused and left out; the timing
// targets; and the coherence method against the random and grid baselines at every line count.
// Prints tables and writes CSV.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>

#include "core/coherence/coherence_volume.h"
#include "core/field/load_field.h"
#include "core/io/atomic_file.h"
#include "core/seeding/coherence_seeder.h"
#include "core/streamline/tracer.h"
#include "core/util/error.h"
#include "core/util/parallel.h"
#include "jobs/cli/args.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/machine_info.h"

namespace tracevol::cli {

namespace {

double since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Volumes {
    std::unique_ptr<NearestLineField> nearest;
    std::unique_ptr<CoherenceVolume> coherence;
};

// Allocated (and first touched) before any timing starts.
Volumes make_volumes(const FieldSampler& field, const VoxelGrid& grid, int threads) {
    NearestLineOptions no;
    no.threads = threads;
    CoherenceOptions co;
    co.threads = threads;
    return {std::make_unique<NearestLineField>(grid, no),
            std::make_unique<CoherenceVolume>(field, grid, co)};
}

// Seconds to add `lines` and update the coherence of the voxels that changed, block by block
// as the seeding loop does it.
double timed_add(Volumes& v, const std::vector<Streamline>& lines) {
    const auto t0 = std::chrono::steady_clock::now();
    v.coherence->add_lines(*v.nearest, lines);
    return since(t0);
}

}  // namespace

int bench_seeding(const std::vector<std::string>& argv) {
    const std::vector<OptionSpec> specs = {
        {"csv", true, false,
         "FILE  runs table as CSV (default out/bench/seeding.csv; baselines beside it)"},
        {"threads", true, false, "N  threads (default: all cores)"},
        {"size", true, true,
         "N  tornado N^3 (repeatable; default 64, 128, 192 and 256, and ABC 64^3)"},
        {"quick", false, false, "small grids only (for smoke tests)"},
        {"every-candidate", false, false,
         "trace every candidate voxel's line, also where an earlier candidate's line passes (the "
         "paper's loop, for comparison)"},
        {"help", false, false, "show this help"},
    };
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol bench seeding [options]\n\n" << format_options(specs);
        return 0;
    }
    args.expect_no_positional();
    const int threads = args.int_or("threads", 0, 0, 1024);
    const bool quick = args.flag("quick");
    const std::string csv = args.str_or("csv", "out/bench/seeding.csv");
    const std::string csv_baselines = csv.size() > 4 && csv.ends_with(".csv")
                                          ? csv.substr(0, csv.size() - 4) + "_baselines.csv"
                                          : csv + "_baselines";
    struct Case {
        std::string field;
        bool compare;  // also run the baselines at every line count
    };
    std::vector<Case> cases;
    if (args.has("size")) {
        for (const std::string& text : args.all("size")) {
            const std::optional<long long> n = parse_integer(text);
            if (!n || *n < 2 || *n > 1024) {
                throw Error(ErrorKind::InvalidArgument, "--size",
                            "'" + text + "' is not a grid size in [2, 1024]");
            }
            cases.push_back({"builtin:tornado:" + std::to_string(*n), *n == 128});
        }
    } else if (quick) {
        cases = {{"builtin:tornado:24", true}, {"builtin:tornado:32", false}};
    } else {
        cases = {{"builtin:tornado:64", false},
                 {"builtin:tornado:128", true},
                 {"builtin:tornado:192", false},
                 {"builtin:tornado:256", false},
                 {"builtin:abc:64", false}};
    }
    SeedingOptions defaults;
    defaults.threads = threads;
    // Small grids need small batches; the paper's [1000, 3000] is for 128^3 and up.
    if (quick) defaults.k_initial = defaults.k_min = 200, defaults.k_max = 600;
    defaults.skip_crossed = !args.flag("every-candidate");

    std::printf(
        "tracevol bench seeding\nmachine: %s\nthreads: %d; theta %g degrees, K in [%d, %d], "
        "score %s; %s; coherence grid = the field's grid\n\n",
        machine_description().c_str(), resolve_threads(threads), defaults.theta_deg, defaults.k_min,
        defaults.k_max, std::string(to_string(defaults.score)).c_str(),
        defaults.skip_crossed ? "candidates crossed by an earlier one left out"
                              : "every candidate traced");
    const bool rss = reset_peak_rss();
    std::printf(
        "peak MB: the process's resident high-water mark from loading the field to the end of "
        "seeding%s;\nB/voxel: that over the coherence voxels; cpu s: CPU time of all threads\n",
        rss ? " (reset before each case)" : " (could not be reset: the process's so far)");
    std::printf("%-20s %5s %5s %8s %-8s %7s %7s %7s %8s %8s %7s\n", "field", "lines", "iters",
                "mean c", "stop", "total s", "cpu s", "trace s", "update s", "peak MB", "B/voxel");

    std::string runs_csv =
        "field,threads,lines,iterations,mean_coherence,stop,total_seconds,cpu_seconds,"
        "trace_seconds,update_seconds,peak_rss_bytes,bytes_per_voxel,full_update_seconds,"
        "incremental_update_ms,traced,reused,crossed\n";
    std::string base_csv = "field,lines,coherence,random_mean5,grid,beats_both\n";
    std::string updates_table;
    std::vector<std::string> comparisons;
    for (const Case& c : cases) {
        if (rss) {
            release_free_heap();  // what the last case freed, so that its peak is not counted
            reset_peak_rss();
        }
        const VectorField field = load_field(c.field, {}, threads);
        const VoxelGrid grid = VoxelGrid::of(field);
        const SeedingOptions& o = defaults;
        const double cpu0 = cpu_seconds();
        const auto t0 = std::chrono::steady_clock::now();
        SeedingResult r = seed_by_coherence(field, grid, o);
        const double total = since(t0);
        const double cpu = cpu_seconds() - cpu0;
        const std::uint64_t peak = peak_rss_bytes();
        const double per_voxel = double(peak) / double(grid.count());
        double incremental = 0, trace = 0, update = 0;
        int increments = 0;
        for (std::size_t i = 0; i < r.iterations.size(); ++i) {
            trace += r.iterations[i].trace_seconds;
            update += r.iterations[i].update_seconds;
            if (i > 0 && r.iterations[i].update_seconds > 0) {
                incremental += r.iterations[i].update_seconds;
                ++increments;
            }
        }
        incremental = increments ? incremental / increments : 0;
        const double mean = r.iterations.empty() ? 0 : r.iterations.back().mean_coherence;
        std::printf("%-20s %5zu %5zu %8.4f %-8s %7.2f %7.2f %7.2f %8.2f %8.0f %7.1f\n",
                    c.field.c_str(), r.lines.size(), r.iterations.size() - 1, mean,
                    std::string(to_string(r.stop)).c_str(), total, cpu, trace, update,
                    double(peak) / 1e6, per_voxel);
        std::fflush(stdout);
        // The run's volumes go before the rebuild's are made.
        r.nearest.reset();
        r.coherence.reset();
        Volumes v = make_volumes(field, grid, threads);
        const double full = timed_add(v, r.lines);
        char row[512];
        std::snprintf(row, sizeof row, "%-20s %9.3f %9.1f %8zu %8zu %8zu\n", c.field.c_str(), full,
                      1e3 * incremental, r.traced, r.reused, r.crossed);
        updates_table += row;
        std::snprintf(row, sizeof row,
                      "%s,%d,%zu,%zu,%.6f,%s,%.4f,%.4f,%.4f,%.4f,%llu,%.2f,%.4f,%.3f,%zu,%zu,%zu\n",
                      c.field.c_str(), resolve_threads(threads), r.lines.size(),
                      r.iterations.size() - 1, mean, std::string(to_string(r.stop)).c_str(), total,
                      cpu, trace, update, static_cast<unsigned long long>(peak), per_voxel, full,
                      1e3 * incremental, r.traced, r.reused, r.crossed);
        runs_csv += row;

        if (!c.compare) continue;
        std::string table;
        char line[256];
        for (std::size_t n = 4; n <= r.lines.size(); ++n) {
            double ours = 0;
            for (const SeedingIteration& it : r.iterations)
                if (it.lines == int(n)) ours = it.mean_coherence;
            double random = 0;
            SeedingOptions b = o;
            for (b.rng_seed = 1; b.rng_seed <= 5; ++b.rng_seed) {
                random += seed_baseline(field, grid, b, BaselineSeeding::Random, int(n))
                              .iterations[0]
                              .mean_coherence /
                          5;
            }
            const double regular = seed_baseline(field, grid, o, BaselineSeeding::Grid, int(n))
                                       .iterations[0]
                                       .mean_coherence;
            const bool beats = ours > random && ours > regular;
            std::snprintf(line, sizeof line, "%-20s %5zu %10.4f %12.4f %10.4f %6s\n",
                          c.field.c_str(), n, ours, random, regular, beats ? "yes" : "NO");
            table += line;
            std::snprintf(line, sizeof line, "%s,%zu,%.6f,%.6f,%.6f,%d\n", c.field.c_str(), n, ours,
                          random, regular, beats ? 1 : 0);
            base_csv += line;
        }
        comparisons.push_back(table);
    }
    std::printf(
        "\nfull s: adding the final lines to fresh volumes (allocated beforehand); incr ms: the "
        "mean in-run update per inserted line; crossed: candidates left out, an earlier one's line "
        "passing through their voxel\n%-20s %9s %9s %8s %8s %8s\n%s",
        "field", "full s", "incr ms", "traced", "reused", "crossed", updates_table.c_str());

    // The timing targets: a full rebuild from 20 lines and one incremental line.
    const std::string target_field = quick ? "builtin:tornado:32" : "builtin:tornado:128";
    const VectorField field = load_field(target_field, {}, threads);
    const VoxelGrid grid = VoxelGrid::of(field);
    IntegrationOptions io;
    io.compute_up = false;
    const auto lines = trace_streamlines(field, random_seeds(field.bounds(), 21, 42), io, threads);
    const std::vector<Streamline> twenty(lines.begin(), lines.begin() + 20);
    double full = 1e30, incr = 1e30;
    for (int rep = 0; rep < 3; ++rep) {  // best of three, volumes allocated outside the timing
        Volumes v = make_volumes(field, grid, threads);
        full = std::min(full, timed_add(v, twenty));
        incr = std::min(incr, timed_add(v, {lines[20]}));
    }
    std::printf(
        "\ncoherence updates on %s, 20 random lines (best of 3, volumes allocated "
        "beforehand):\n",
        target_field.c_str());
    std::printf("  full rebuild from 20 lines   %8.3f s   (target < 0.3 s at 128^3)\n", full);
    std::printf("  one more line, incremental   %8.1f ms  (target < 30 ms at 128^3)\n", 1e3 * incr);

    for (const std::string& t : comparisons) {
        std::printf(
            "\nmean coherence against the baselines at each line count (random: mean of "
            "5 seeds):\n%-20s %5s %10s %12s %10s %6s\n%s",
            "field", "lines", "coherence", "random", "grid", "beats", t.c_str());
    }
    write_file_atomically(csv, [&](std::ostream& out) { out << runs_csv; });
    write_file_atomically(csv_baselines, [&](std::ostream& out) { out << base_csv; });
    std::printf("\nCSV written to %s and %s\n", csv.c_str(), csv_baselines.c_str());
    return 0;
}

}  // namespace tracevol::cli
