// tracevol bench render: trace-volume build times for 20/40/60 tornado lines at 128^3 and
// 256^3 (the paper's Table 2), and ms per 640 x 480 frame of the raycaster, unlit and lit, for
// each GL backend that works here; with --hd, ms per 1920 x 1080 and 3840 x 2160 frame of 256^3
// and 512^3 volumes and what each volume holds on the CPU and in GL. Prints tables and writes CSV.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <utility>
#include <vector>

#include "core/field/builtin/analytic_field.h"
#include "core/streamline/line_refine.h"
#include "core/io/atomic_file.h"
#include "core/render/raycaster.h"
#include "core/seeding/coherence_seeder.h"
#include "core/streamline/tracer.h"
#include "core/trace/empty_space.h"
#include "core/trace/trace_volume.h"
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

// MemAvailable of /proc/meminfo in bytes; 0 if unknown.
std::uint64_t available_memory() {
    std::ifstream f("/proc/meminfo");
    std::string key;
    std::uint64_t kb = 0;
    std::string unit;
    while (f >> key >> kb >> unit)
        if (key == "MemAvailable:") return kb * 1024;
    return 0;
}

// Bytes per voxel of one trace volume as the frames stage holds it. CPU: TraceVolume's d, l,
// U, V (float) and nearest line (int32), the binary16 (d, l, U, V) staged for upload, the
// normals (3 floats) and, while set_volumes runs, d widened to float and l_rate. GL (llvmpipe
// keeps textures in memory): trace RGBA16F 8, distance R32F 4, l_rate R16F 2, normals RGB32F
// 12; the empty-space grid (every second voxel, R32F) adds 0.5 to each. The seam flags (R8, 1
// more in GL and staged) are made for carved appearances only, and the table draws strips.
constexpr double kHdCpuBytesPerVoxel = 20 + 8 + 12 + 0.5, kHdStagingBytesPerVoxel = 4 + 2;
constexpr double kHdGlBytesPerVoxel = 8 + 4 + 2 + 12 + 0.5;

// The items of a comma-separated option value, each parsed by `one` (which returns nullopt for
// an item it refuses): all of them, or Error naming `option` and `what` the list must hold.
template <typename T, typename F>
std::vector<T> parse_list(const std::string& text, const char* option, const std::string& what,
                          F&& one) {
    std::vector<T> items;
    std::stringstream in(text);
    std::string item;
    while (std::getline(in, item, ',')) {
        const std::optional<T> v = item.empty() ? std::nullopt : one(item);
        if (!v) throw Error(ErrorKind::InvalidArgument, option, "'" + text + "' is not " + what);
        items.push_back(*v);
    }
    return items;
}

// "256,512" (--hd-grids): grid sizes in [16, 1024].
std::vector<int> parse_grids(const std::string& text) {
    return parse_list<int>(text, "--hd-grids", "a list of sizes in [16, 1024], e.g. 256,512",
                           [](const std::string& item) -> std::optional<int> {
                               char* end = nullptr;
                               const long n = std::strtol(item.c_str(), &end, 10);
                               if (*end != 0 || n < 16 || n > 1024) return std::nullopt;
                               return int(n);
                           });
}

// "1920x1080,3840x2160" (--hd-sizes): frame sizes in [16, 16384].
std::vector<std::pair<int, int>> parse_sizes(const std::string& text) {
    return parse_list<std::pair<int, int>>(
        text, "--hd-sizes", "a list of WxH in [16, 16384], e.g. 1920x1080",
        [](const std::string& item) -> std::optional<std::pair<int, int>> {
            int w = 0, h = 0, used = 0;
            if (std::sscanf(item.c_str(), "%dx%d%n", &w, &h, &used) != 2 ||
                used != int(item.size()) || w < 16 || h < 16 || w > 16384 || h > 16384)
                return std::nullopt;
            return std::pair{w, h};
        });
}

// "0.003,0" (--hd-fades): fades in [0, 0.006], the table's thickness.
std::vector<double> parse_fades(const std::string& text) {
    return parse_list<double>(text, "--hd-fades", "a list of fades in [0, 0.006], e.g. 0.003,0",
                              [](const std::string& item) -> std::optional<double> {
                                  char* end = nullptr;
                                  const double f = std::strtod(item.c_str(), &end);
                                  if (*end != 0 || !(f >= 0 && f <= 0.006)) return std::nullopt;
                                  return f;
                              });
}

// The HD table: frames of 17 tornado lines (fixed seeds) at thickness 0.006, lit and unlit, at
// each fade (0.003: a ramp wider than a step; 0, the spec's default: hard edges, which draw with
// the surface search, raycast.frag).
void bench_hd(const std::vector<int>& grids, const std::vector<std::pair<int, int>>& sizes,
              const std::vector<double>& fades, int frames, int threads, const std::string& backend,
              std::string* csv) {
    const auto analytic = make_analytic_field("tornado", {});
    const VectorField field = analytic->sample_grid({64, 64, 64});
    const int line_count = 17;
    // Drawn as the pipeline draws them (refine_for_drawing).
    const auto lines = refine_for_drawing(
        trace_streamlines(field, random_seeds(field.bounds(), line_count, 7), {}, threads));
    const double thickness = 0.006;
    const std::uint64_t available = available_memory();
    std::printf(
        "\nHD frames: tornado, %d lines from fixed seeds traced on 64^3, thickness %.3f, "
        "strips texture, step 0.5 voxel; mean of %d frame(s) after one warm-up. "
        "Mpx*samples/s: pixels x (grid size / 0.5 voxel step, the samples of a ray through the "
        "box's depth without skipping) per second.\nmemory per volume: CPU %.1f B/voxel held "
        "(+%.0f staged during upload), GL %.1f B/voxel; MemAvailable %.1f GiB\n",
        line_count, thickness, frames, kHdCpuBytesPerVoxel, kHdStagingBytesPerVoxel,
        kHdGlBytesPerVoxel, available / 1073741824.0);
    std::printf("%-8s %7s %11s %9s %6s %10s %10s %10s %12s %10s %10s\n", "backend", "grid", "frame",
                "lighting", "fade", "ms", "cpu ms", "Mpx/s", "Mpx*smp/s", "CPU GiB", "GL GiB");
    GlContextOptions go;
    go.backend = backend == "all" ? "" : backend;
    std::unique_ptr<GlContext> context = create_gl_context(go);
    Raycaster raycaster(*context);
    raycaster.set_appearance(make_appearance(Appearance::Strips));
    for (int n : grids) {
        const double voxels = double(n) * n * n;
        const double cpu = voxels * (kHdCpuBytesPerVoxel + kHdStagingBytesPerVoxel);
        const double gl = voxels * kHdGlBytesPerVoxel;
        if (available > 0 && cpu + gl > 0.85 * double(available)) {
            std::printf(
                "%-8s %5d^3  skipped: needs %.1f GiB (CPU %.1f + GL %.1f), %.1f GiB "
                "available\n",
                context->backend().c_str(), n, (cpu + gl) / 1073741824.0, cpu / 1073741824.0,
                gl / 1073741824.0, available / 1073741824.0);
            continue;
        }
        const VoxelGrid grid = VoxelGrid::spanning(field.bounds(), {n, n, n});
        TraceVolumeOptions o;
        o.band = render_band(thickness, grid);
        o.threads = threads;
        std::optional<TraceVolume> tv = build_trace_volume(lines, grid, o);
        const std::vector<float> gradient = distance_gradient(*tv, threads);
        const double unit = min_component(grid.spacing);
        const EmptySpaceVolume empty = build_empty_space(lines, grid, 2, threads);
        RaycastVolumes rv;
        rv.grid = grid;
        rv.unit = unit;
        rv.band = float(tv->band / unit);
        rv.threads = threads;
        rv.seams = false;  // strips are not carved: the pipeline leaves the seam pass out too
        {
            const std::vector<std::uint16_t> half = tv->rgba16f(threads, unit);
            rv.trace = half.data();
            rv.empty_space = &empty;
            rv.normals = gradient.data();
            raycaster.set_volumes(rv);
        }
        tv.reset();
        for (const auto& [w, h] : sizes) {
            RaycastView view;
            view.width = w;
            view.height = h;
            view.camera = default_camera(grid.bounds());
            view.thickness = thickness;
            for (int run = 0; run < 2 * int(fades.size()); ++run) {
                const int lit = run % 2;
                view.fade = fades[run / 2];
                view.lighting = lit == 1;
                raycaster.render(view);  // warm-up: shader variant, texture residency
                const auto t0 = std::chrono::steady_clock::now();
                const double c0 = cpu_seconds();
                for (int f = 0; f < frames; ++f) raycaster.render(view);
                const double s = since(t0) / frames, cpu_s = (cpu_seconds() - c0) / frames;
                const double mpx = double(w) * h / 1e6;
                const double samples = n / view.step_voxels;
                std::printf(
                    "%-8s %5d^3 %5dx%-5d %9s %6.4g %10.0f %10.0f %10.2f %12.0f %10.2f %10.2f\n",
                    context->backend().c_str(), n, w, h, lit ? "lit" : "unlit", view.fade, 1e3 * s,
                    1e3 * cpu_s, mpx / s, mpx * samples / s, cpu / 1073741824.0, gl / 1073741824.0);
                std::fflush(stdout);
                char row[256];
                std::snprintf(row, sizeof row, "hd,%s,\"%s\",%d,%d,%d,%g,%.2f,%dx%d,%.2f\n",
                              context->backend().c_str(), context->info().renderer.c_str(), n,
                              line_count, lit, view.fade, 1e3 * s, w, h, 1e3 * cpu_s);
                *csv += row;
            }
        }
    }
}

}  // namespace

int bench_render(const std::vector<std::string>& argv) {
    const std::vector<OptionSpec> specs = {
        {"csv", true, false, "FILE  CSV (default out/bench/render.csv)"},
        {"threads", true, false, "N  threads for the volume builds (default: all cores)"},
        {"frames", true, false, "N  frames timed per setting (default 5)"},
        {"backend", true, false, "NAME  egl, osmesa or all (default all that work here)"},
        {"no-skip", false, false, "turn empty-space skipping off (to measure what it saves)"},
        {"lines", true, false, "N  lines in the frames' volumes (default 60)"},
        {"quick", false, false, "64^3 and 96^3, 160 x 120 frames (for smoke tests)"},
        {"hd", false, false,
         "only the HD table: 1920 x 1080 and 3840 x 2160 frames, lit and unlit, and each "
         "volume's memory"},
        {"hd-grids", true, false, "N,N  the HD table's grids (default 256,512)"},
        {"hd-sizes", true, false, "WxH,WxH  the HD table's frames (default 1920x1080,3840x2160)"},
        {"hd-fades", true, false,
         "F,F  the HD table's fades in world units (default 0.003,0: wider than a step of 256^3, "
         "and hard edges, the spec's default)"},
        {"help", false, false, "show this help"},
    };
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol bench render [options]\n\n" << format_options(specs);
        return 0;
    }
    const int threads = args.int_or("threads", 0, 0, 1024);
    const int frames = args.int_or("frames", 5, 1, 1000);
    const bool quick = args.flag("quick");
    const int frame_lines = args.int_or("lines", 60, 0, 60);
    const std::string csv = args.str_or("csv", "out/bench/render.csv");
    const std::string backend_arg = args.str_or("backend", "all");
    if (args.flag("hd")) {
        const std::vector<int> grids = parse_grids(args.str_or("hd-grids", "256,512"));
        const auto sizes = parse_sizes(args.str_or("hd-sizes", "1920x1080,3840x2160"));
        const std::vector<double> fades = parse_fades(args.str_or("hd-fades", "0.003,0"));
        std::string out = "table,backend,renderer,grid,lines,lighting,fade,ms,frame,cpu_ms\n";
        std::printf("tracevol bench render --hd\nmachine: %s\nthreads: %d (volume builds)\n",
                    machine_description().c_str(), resolve_threads(threads));
        const char* lp = std::getenv("LP_NUM_THREADS");
        std::printf("llvmpipe threads: %s\n", lp ? lp : "LP_NUM_THREADS unset (one per core)");
        bench_hd(grids, sizes, fades, frames, threads, backend_arg, &out);
        write_file_atomically(csv, [&](std::ostream& o) { o << out; });
        std::printf("\nCSV written to %s\n", csv.c_str());
        return 0;
    }
    const std::vector<int> sizes = quick ? std::vector<int>{64, 96} : std::vector<int>{128, 256};
    const int width = quick ? 160 : 640, height = quick ? 120 : 480;

    // 60 tornado lines from fixed random seeds, traced on the 64^3 grid.
    const auto analytic = make_analytic_field("tornado", {});
    const VectorField field = analytic->sample_grid({64, 64, 64});
    const auto all_lines = refine_for_drawing(
        trace_streamlines(field, random_seeds(field.bounds(), 60, 7), {}, threads));
    // Thickness 1.5 voxels of a 128^3 grid, fade half of it; the band is the paper's 3 voxels of
    // a 128^3 grid (Table 2), which covers thickness plus fade.
    const double thickness = 1.5 / 127, fade = 0.5 * thickness, band = 3.0 / 127;

    std::printf(
        "tracevol bench render\nmachine: %s\nthreads: %d (volume builds); lines: tornado, "
        "random seeds, traced on 64^3; thickness %.4f, fade %.4f\n\n",
        machine_description().c_str(), resolve_threads(threads), thickness, fade);
    std::string out = "table,backend,renderer,grid,lines,lighting,ms,cpu_ms\n";

    std::printf(
        "trace-volume build (band = 3 voxels of 128^3, as in the paper's Table 2):\n%-8s %6s %10s "
        "%10s %12s\n",
        "grid", "lines", "seconds", "inside", "MB (half)");
    std::vector<TraceVolume> volumes;
    for (int n : sizes) {
        const VoxelGrid grid = VoxelGrid::spanning(field.bounds(), {n, n, n});
        for (int count : {20, 40, 60}) {
            const std::vector<Streamline> lines(all_lines.begin(), all_lines.begin() + count);
            TraceVolumeOptions o;
            o.band = band;
            o.threads = threads;
            double best = 1e30;
            TraceVolume v;
            for (int rep = 0; rep < 2; ++rep) {
                const auto t0 = std::chrono::steady_clock::now();
                v = build_trace_volume(lines, grid, o);
                best = std::min(best, since(t0));
            }
            std::printf("%5d^3 %6d %10.3f %10zu %12.1f\n", n, count, best, v.inside,
                        grid.count() * TraceVolume::kHalfBytesPerVoxel / 1048576.0);
            char row[160];
            std::snprintf(row, sizeof row, "build,,,%d,%d,,%.3f,\n", n, count, 1e3 * best);
            out += row;
        }
        // The frames draw what render draws: a volume exact in render_band(), which covers
        // every cell a sample filters from (the table's 3 voxels are the paper's, for Table 2).
        TraceVolumeOptions o;
        o.band = render_band(thickness, grid);
        o.threads = threads;
        volumes.push_back(build_trace_volume(
            std::vector<Streamline>(all_lines.begin(), all_lines.begin() + frame_lines), grid, o));
    }

    // llvmpipe renders on LP_NUM_THREADS threads, by default one per core.
    const char* lp_threads = std::getenv("LP_NUM_THREADS");
    std::printf("\nllvmpipe threads: %s\n", lp_threads ? lp_threads
                                                       : ("LP_NUM_THREADS unset (one per core: " +
                                                          std::to_string(resolve_threads(0)) + ")")
                                                             .c_str());
    std::vector<std::string> backends;
    if (backend_arg == "all") {
        backends = gl_backend_names();
    } else {
        backends = {backend_arg};
    }
    std::printf(
        "\nraycasting %d x %d, %d lines, strips texture, step 0.5 voxel (mean of %d frames "
        "after one warm-up; cpu: process CPU ms per frame, all threads):\n%-8s %-36s %8s %10s "
        "%10s %8s %10s %10s\n",
        width, height, frame_lines, frames, "backend", "renderer", "grid", "unlit ms", "lit ms",
        "lit/unlit", "unlit cpu", "lit cpu");
    for (const std::string& b : backends) {
        std::unique_ptr<GlContext> context;
        try {
            GlContextOptions go;
            go.backend = b;
            context = create_gl_context(go);
        } catch (const Error& e) {
            std::printf("%-8s unavailable: %s\n", b.c_str(), e.what());
            continue;
        }
        Raycaster raycaster(*context);
        raycaster.set_appearance(make_appearance(Appearance::Strips));
        for (const TraceVolume& tv : volumes) {
            const std::vector<std::uint16_t> half = tv.rgba16f(threads);
            const std::vector<float> gradient = distance_gradient(tv, threads);
            const EmptySpaceVolume empty = build_empty_space(
                std::vector<Streamline>(all_lines.begin(), all_lines.begin() + frame_lines),
                tv.grid, 2, threads);
            RaycastVolumes rv;
            rv.grid = tv.grid;
            rv.trace = half.data();
            rv.empty_space = &empty;
            rv.band = tv.band;
            rv.normals = gradient.data();
            rv.seams = false;  // strips, as in the HD table
            raycaster.set_volumes(rv);
            RaycastView view;
            view.width = width;
            view.height = height;
            view.camera = default_camera(tv.grid.bounds());
            view.thickness = thickness;
            view.fade = fade;
            view.skip_empty = !args.flag("no-skip");
            double ms[2], cpu_ms[2];
            for (int lit = 0; lit < 2; ++lit) {
                view.lighting = lit == 1;
                raycaster.render(view);  // warm-up: shader variants, texture residency
                const auto t0 = std::chrono::steady_clock::now();
                const double c0 = cpu_seconds();
                for (int f = 0; f < frames; ++f) raycaster.render(view);
                ms[lit] = 1e3 * since(t0) / frames;
                cpu_ms[lit] = 1e3 * (cpu_seconds() - c0) / frames;
                char row[256];
                std::snprintf(row, sizeof row, "frame,%s,\"%s\",%d,%d,%d,%.2f,%.2f\n", b.c_str(),
                              context->info().renderer.c_str(), tv.grid.dims.x, frame_lines, lit,
                              ms[lit], cpu_ms[lit]);
                out += row;
            }
            std::printf("%-8s %-36s %5d^3 %10.1f %10.1f %8.2f %10.1f %10.1f\n", b.c_str(),
                        context->info().renderer.substr(0, 36).c_str(), tv.grid.dims.x, ms[0],
                        ms[1], ms[1] / ms[0], cpu_ms[0], cpu_ms[1]);
        }
    }
    write_file_atomically(csv, [&](std::ostream& o) { o << out; });
    std::printf("\nCSV written to %s\n", csv.c_str());
    return 0;
}

}  // namespace tracevol::cli
