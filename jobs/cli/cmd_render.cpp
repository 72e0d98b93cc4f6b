// tracevol render SPEC.json: runs the pipeline (jobs/pipeline) and writes frames, artifacts and
// report.json into the output folder. Exit codes: 0 ok, 1 the job failed, 2 bad input (spec,
// field, arguments).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>

#include "core/field/builtin/analytic_field.h"
#include "core/util/error.h"
#include "jobs/cli/args.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/field_options.h"
#include "jobs/cli/progress_log.h"
#include "core/render/shader_cache.h"
#include "jobs/pipeline/pipeline.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::cli {

namespace {

// Whole numbers that fit an int (not sscanf's %d, which overflows silently).
std::pair<int, int> parse_frames(const std::string& text) {
    const std::size_t colon = text.find(':');
    const auto a = parse_integer(std::string_view(text).substr(0, colon));
    const auto b =
        colon == std::string::npos ? a : parse_integer(std::string_view(text).substr(colon + 1));
    constexpr long long kMax = std::numeric_limits<int>::max();
    if (a && b && *a >= 0 && *a <= *b && *b <= kMax) return {int(*a), int(*b)};
    throw Error(ErrorKind::InvalidArgument, "--frames",
                "'" + text + "' is not A:B (0 <= A <= B) or A");
}

// $TRACEVOL_CACHE_DIR, else $XDG_CACHE_HOME/tracevol, else ~/.cache/tracevol.
std::string default_cache_dir() {
    if (const char* d = std::getenv("TRACEVOL_CACHE_DIR")) return d;
    if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) return std::string(x) + "/tracevol";
    if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.cache/tracevol";
    return "";
}

}  // namespace

int cmd_render(const std::vector<std::string>& argv) {
    const std::vector<OptionSpec> specs = {
        {"field", true, false, "FILE  use this field instead of the spec's"},
        {"out", true, false, "DIR  output folder (default out/render)"},
        {"frames", true, false, "A:B  render frames A to B only (the same bytes as a full run)"},
        {"backend", true, false,
         "NAME  GL backend: egl, osmesa or auto (default $TRACEVOL_GL_BACKEND or auto)"},
        {"threads", true, false, "N  worker threads (default: all cores)"},
        {"cache-dir", true, false,
         "DIR  artifact cache (default $TRACEVOL_CACHE_DIR or ~/.cache/tracevol); Mesa's "
         "shader cache goes in DIR/mesa-shaders unless $MESA_SHADER_CACHE_DIR is set"},
        {"no-cache", false, false, "compute every stage, keep nothing"},
        {"cache-limit", true, false, "BYTES  size kept in the cache (default 2G; K/M/G)"},
        {"max-memory", true, false,
         "BYTES  refuse specs estimated above this, stop a stage that holds more (default 8G)"},
        {"quiet", false, false, "no progress output"},
        {"help", false, false, "show this help"},
    };
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol render SPEC.json [options]\n\n" << format_options(specs);
        return 0;
    }
    if (args.positional().size() != 1) {
        throw Error(ErrorKind::InvalidArgument, "render", "give exactly one SPEC.json");
    }
    RenderSpec spec = read_render_spec(args.positional()[0]);  // all spec errors at once
    if (auto f = args.str("field")) {
        if (spec.field.is_series())
            throw Error(ErrorKind::InvalidArgument, "--field",
                        "the spec's field is a series; --field replaces one field");
        spec.field.source = *f;
    }
    if (!is_builtin_name(spec.field.source) && !std::filesystem::exists(spec.field.source)) {
        throw Error(ErrorKind::InvalidArgument, spec.field.source, "field file does not exist");
    }
    PipelineOptions o;
    o.out_dir = args.str_or("out", "out/render");
    if (auto f = args.str("frames")) o.frames = parse_frames(*f);
    o.backend = args.str_or("backend", "");
    o.threads = threads_from(args);
    o.cache_dir = args.flag("no-cache") ? "" : args.str_or("cache-dir", default_cache_dir());
    if (auto l = args.str("cache-limit")) o.cache_limit = parse_bytes(*l, "--cache-limit");
    if (auto m = args.str("max-memory")) o.memory_limit = parse_bytes(*m, "--max-memory");
    // Mesa's compiled shaders go beside the artifacts (also with --no-cache, which concerns
    // the stages: a shader cache never changes a byte), before any thread or GL library.
    const std::string cache_home = o.cache_dir.empty() ? default_cache_dir() : o.cache_dir;
    if (!cache_home.empty()) use_shader_cache_dir(cache_home + "/mesa-shaders");
    const bool tty = !args.flag("quiet") && ::isatty(2);
    // In a log (a pipe, a file), a line per stage start and end and one every 5 s inside.
    std::unique_ptr<ProgressLog> log;
    if (!args.flag("quiet") && !tty)
        log = std::make_unique<ProgressLog>(
            [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); }, 5.0);
    o.progress = [&](const PipelineProgress& p) {
        if (tty) {
            const int width = 30, filled = int(p.fraction * width + 0.5);
            std::fprintf(stderr, "\r%-13s [%s%s] %3.0f%%", p.stage.c_str(),
                         std::string(filled, '#').c_str(), std::string(width - filled, ' ').c_str(),
                         100 * p.fraction);
            if (p.eta_seconds > 0) std::fprintf(stderr, "  %.0f s left ", p.eta_seconds);
            if (p.fraction >= 1) std::fputc('\n', stderr);
        } else if (log) {
            log->update(p);
        }
    };
    PipelineResult r;
    try {
        r = run_pipeline(spec, o);
    } catch (const Error& e) {
        log.reset();  // no progress line after the error
        // Bad data is bad input (2); everything else is a failed job (1).
        const bool input = e.kind() == ErrorKind::InvalidArgument ||
                           e.kind() == ErrorKind::Format || e.kind() == ErrorKind::LimitExceeded ||
                           e.kind() == ErrorKind::Unsupported;
        std::fprintf(stderr, "tracevol render: error: %s\n", e.what());
        return input ? 2 : 1;
    }
    // Even with --quiet: a warning is about the picture, not progress.
    for (const std::string& w : r.warnings)
        std::fprintf(stderr, "tracevol render: warning: %s\n", w.c_str());
    if (!args.flag("quiet")) {
        for (const StageReport& s : r.stages)
            std::fprintf(stderr, "  %-13s %-8s %7.2f s  %s\n", s.name.c_str(),
                         !s.run     ? "skipped"
                         : s.cached ? "cached"
                                    : "ran",
                         s.seconds, s.why.c_str());
        for (const std::string& n : r.field_notes) std::fprintf(stderr, "  field: %s\n", n.c_str());
        std::fprintf(stderr, "render: wrote %zu files to %s (report.json lists them)\n",
                     r.files.size(), o.out_dir.c_str());
    }
    return 0;
}

}  // namespace tracevol::cli
