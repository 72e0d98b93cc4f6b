#include "jobs/pipeline/pipeline.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <initializer_list>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>

#include "core/coherence/coherence_volume.h"
#include "core/coherence/display_coherence.h"
#include "core/coherence/nearest_line_field.h"
#include "core/field/builtin/analytic_field.h"
#include "core/field/builtin/analytic_time_field.h"
#include "core/field/field_series.h"
#include "core/field/load_field.h"
#include "core/field/slab_field.h"
#include "core/field/time_adapters.h"
#include "core/image/image_io.h"
#include "core/image/image_io_module.h"
#include "core/io/atomic_file.h"
#include "core/io/vtk_polydata_reader.h"
#include "core/io/vtk_polydata_writer.h"
#include "core/render/gl_context.h"
#include "core/render/raycaster.h"
#include "core/render/shader_cache.h"
#include "core/seeding/temporal_seeding.h"
#include "core/streamline/line_refine.h"
#include "core/streamline/pathline.h"
#include "core/streamline/tracer.h"
#include "core/streamline/up_vector.h"
#include "core/trace/empty_space.h"
#include "core/trace/trace_volume.h"
#include "core/util/content_hash.h"
#include "core/util/error.h"
#include "core/util/large_array.h"
#include "core/util/parallel.h"
#include "core/util/stage_control.h"
#include "core/video/video_module.h"
#include "core/video/video_writer.h"
#include "jobs/cluster/slurm_chain.h"
#include "jobs/pipeline/artifact_cache.h"
#include "jobs/spec/spec_json.h"

namespace tracevol {

namespace fs = std::filesystem;

namespace {

// --- content keys -------------------------------------------------------------------------

using Hasher = ContentHash;

void hash_integration(Hasher& h, const IntegrationOptions& o) {
    h.add(std::int64_t(o.integrator)).add(std::int64_t(o.direction)).add(std::int64_t(o.normalize));
    h.add(o.abs_tolerance).add(o.rel_tolerance).add(o.initial_step).add(o.min_step).add(o.max_step);
    h.add(std::int64_t(o.cell_steps)).add(o.fixed_step).add(o.max_angle_deg).add(o.min_angle_deg);
    h.add(std::int64_t(o.max_steps)).add(o.max_length).add(o.critical_speed);
    h.add(std::int64_t(o.loop_visits)).add(std::int64_t(o.compute_up));
}

void hash_file(Hasher& h, const std::string& path) { h.add_file(path); }

// The field's identity: a builtin's spec string, or a file's bytes and the grid a
// non-uniform file is resampled onto.
std::string field_key(const FieldSpec& f) {
    Hasher h;
    h.add(f.source).add(f.array);
    if (!is_builtin_name(f.source)) {
        hash_file(h, f.source);
        h.add(std::int64_t(f.resample.dims.x)).add(std::int64_t(f.resample.dims.y));
        h.add(std::int64_t(f.resample.dims.z)).add(std::int64_t(f.resample.max_points));
    }
    return h.hex();
}

// The field at a time between two steps of a series: a step's own key at its time, else both
// steps' keys and the weight, so that each step's products are keyed by that step's content.
std::string series_time_key(const std::vector<std::string>& step_keys, const StepInterval& iv) {
    if (iv.weight == 0 || iv.lo == iv.hi) return step_keys[iv.lo];
    if (iv.weight == 1) return step_keys[iv.hi];
    Hasher h;
    h.add(std::string("series-time/1")).add(step_keys[iv.lo]).add(step_keys[iv.hi]).add(iv.weight);
    return h.hex();
}

// The whole series, every step's content and time: what pathlines through it depend on.
std::string series_key(const std::vector<std::string>& step_keys,
                       const std::vector<SeriesStep>& steps) {
    Hasher h;
    h.add(std::string("series/1")).add(std::int64_t(steps.size()));
    for (std::size_t i = 0; i < steps.size(); ++i) h.add(step_keys[i]).add(steps[i].time);
    return h.hex();
}

// `seeding_grid`: the coherence volume's resolution, the grid automatic seeding works on (0 x 0
// x 0: the field's own grid, which the field's key already fixes).
std::string lines_key(const std::string& field, const LinesSpec& l, Dims seeding_grid) {
    Hasher h;
    // 2: lines relative to the field's box corner; 3: candidates crossed by an earlier one left
    // out (SeedingOptions::skip_crossed).
    h.add(std::string("lines/3")).add(field).add(std::int64_t(l.source));
    const SeedingOptions& s = l.seeding;
    if (lines_seed_automatically(l)) {
        h.add(std::int64_t(seeding_grid.x)).add(std::int64_t(seeding_grid.y));
        h.add(std::int64_t(seeding_grid.z));
        h.add(s.theta_deg).add(std::int64_t(s.initial)).add(std::int64_t(s.k_initial));
        h.add(std::int64_t(s.k_min))
            .add(std::int64_t(s.k_max))
            .add(s.k_factor)
            .add(s.k_improvement);
        h.add(std::int64_t(s.insert_per_iteration)).add(std::int64_t(s.score));
        h.add(std::int64_t(s.skip_crossed));
        h.add(std::int64_t(s.max_lines)).add(std::int64_t(s.max_iterations)).add(s.max_seconds);
        h.add(s.min_length_voxels).add(s.min_spacing_voxels);
        for (const Vec3& p : s.seeds) h.add(p);
    }
    for (const Vec3& p : l.seeds) h.add(p);
    if (l.source == LinesSource::File) hash_file(h.add(l.file), l.file);
    if (l.source == LinesSource::Pathlines) {
        h.add(std::int64_t(l.release_time.has_value())).add(l.release_time.value_or(0));
        h.add(std::int64_t(l.duration.has_value())).add(l.duration.value_or(0));
    }
    hash_integration(h, l.source == LinesSource::Automatic ? s.integration : l.integration);
    return h.hex();
}

// --- cache files ----------------------------------------------------------------------------

// 2: a pathline's times after its points.
constexpr char kLinesMagic[8] = {'T', 'V', 'L', 'I', 'N', 'E', 'S', '2'};
constexpr char kTraceMagic[8] = {'T', 'V', 'T', 'R', 'A', 'C', 'E', '1'};

template <typename T>
void put(std::ostream& o, const T& v) {
    o.write(reinterpret_cast<const char*>(&v), sizeof v);
}
template <typename T>
bool get(std::istream& i, T& v) {
    return bool(i.read(reinterpret_cast<char*>(&v), sizeof v));
}

void save_lines(const std::string& path, const std::vector<Streamline>& lines) {
    write_file_atomically(path, [&](std::ostream& o) {
        o.write(kLinesMagic, 8);
        put(o, std::uint64_t(lines.size()));
        for (const Streamline& l : lines) {
            put(o, l.seed);
            put(o, std::uint64_t(l.seed_index));
            put(o, std::int32_t(l.begin_reason));
            put(o, std::int32_t(l.end_reason));
            put(o, std::int32_t(l.steps_backward));
            put(o, std::int32_t(l.steps_forward));
            put(o, std::int32_t(l.rejected_steps));
            put(o, l.field_evals);
            put(o, std::uint64_t(l.points.size()));
            for (const StreamlinePoint& p : l.points) put(o, p);
            put(o, std::uint64_t(l.times.size()));
            for (double t : l.times) put(o, t);
        }
    });
}

// The mean coherence automatic seeding aims at, cos(theta).
double seeding_target(const RenderSpec& spec) {
    return std::cos(spec.lines.seeding.theta_deg * M_PI / 180);
}

std::optional<CoherenceStats> stats_at_target(const RenderSpec& spec,
                                              const CoherenceVolume* coherence) {
    if (!coherence) return {};
    return coherence->stats(seeding_target(spec));
}

// What automatic seeding reports ("seeding": its stop, target, history; "coherence": the mean
// and fraction below target of its volume), kept beside the lines it made (lines-KEY.json): a
// later run that takes those lines from the cache reports them without building the coherence
// volume again, when no view or output needs it.
nlohmann::ordered_json seeding_sections(const RenderSpec& spec, const SeedingResult& seeding,
                                        std::optional<CoherenceStats> stats) {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    if (!seeding.iterations.empty()) {
        auto& it = j["seeding"] = nlohmann::ordered_json::object();
        it["stop"] = std::string(to_string(seeding.stop));
        it["target"] = seeding.target;
        it["reached"] = seeding.iterations.back().mean_coherence;
        it["min_lines"] = spec.lines.seeding.min_lines;
        it["coverage_lines"] = std::count_if(seeding.iterations.begin(), seeding.iterations.end(),
                                             [](const SeedingIteration& s) { return s.coverage; });
        it["traced"] = seeding.traced;
        it["reused"] = seeding.reused;
        it["crossed"] = seeding.crossed;
        auto& h = it["history"] = nlohmann::ordered_json::array();
        for (const SeedingIteration& s : seeding.iterations)
            h.push_back({{"lines", s.lines},
                         {"k", s.k},
                         {"mean_coherence", s.mean_coherence},
                         {"fraction_below", s.fraction_below},
                         {"coverage", s.coverage},
                         {"seconds", s.seconds}});
    }
    if (stats) {
        j["coherence"] = {{"mean", stats->mean},
                          {"fraction_below_target", stats->fraction_below},
                          {"target", seeding_target(spec)}};
    }
    return j;
}

void save_seeding_record(const std::string& path, const nlohmann::ordered_json& sections) {
    write_file_atomically(path, [&](std::ostream& o) { o << json_text(sections); });
}

// Empty unless the file holds both sections (missing, damaged: the coherence stage runs).
std::optional<nlohmann::ordered_json> load_seeding_record(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return {};
    std::ostringstream text;
    text << in.rdbuf();
    nlohmann::ordered_json j = nlohmann::ordered_json::parse(text.str(), nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("seeding") || !j.contains("coherence") ||
        !j["seeding"].is_object() || !j["coherence"].is_object())
        return {};
    return j;
}

// Empty when the file is missing, truncated or of another format: the stage then runs.
std::optional<std::vector<Streamline>> load_lines(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    char magic[8];
    std::uint64_t n = 0;
    if (!in.read(magic, 8) || std::memcmp(magic, kLinesMagic, 8) != 0 || !get(in, n) ||
        n > (1u << 24))
        return {};
    std::vector<Streamline> lines(n);
    for (Streamline& l : lines) {
        std::uint64_t seed_index = 0, points = 0;
        std::int32_t b = 0, e = 0;
        if (!get(in, l.seed) || !get(in, seed_index) || !get(in, b) || !get(in, e) ||
            !get(in, l.steps_backward) || !get(in, l.steps_forward) || !get(in, l.rejected_steps) ||
            !get(in, l.field_evals) || !get(in, points) || points > (1u << 26)) {
            return {};
        }
        l.seed_index = seed_index;
        l.begin_reason = Termination(b);
        l.end_reason = Termination(e);
        l.points.resize(points);
        if (points && !in.read(reinterpret_cast<char*>(l.points.data()),
                               std::streamsize(points * sizeof(StreamlinePoint))))
            return {};
        std::uint64_t times = 0;
        if (!get(in, times) || (times != 0 && times != points)) return {};
        l.times.resize(times);
        if (times && !in.read(reinterpret_cast<char*>(l.times.data()),
                              std::streamsize(times * sizeof(double))))
            return {};
    }
    return lines;
}

void save_trace(const std::string& path, const TraceVolume& t) {
    write_file_atomically(path, [&](std::ostream& o) {
        o.write(kTraceMagic, 8);
        put(o, t.grid.dims);
        put(o, t.grid.origin);
        put(o, t.grid.spacing);
        put(o, t.band);
        put(o, std::uint64_t(t.segments));
        put(o, std::uint64_t(t.inside));
        for (const auto* a : {&t.d, &t.l, &t.u, &t.v})
            o.write(reinterpret_cast<const char*>(a->data()),
                    std::streamsize(a->size() * sizeof(float)));
        o.write(reinterpret_cast<const char*>(t.line.data()),
                std::streamsize(t.line.size() * sizeof(std::int32_t)));
    });
}

std::optional<TraceVolume> load_trace(const std::string& path, const VoxelGrid& grid) {
    std::ifstream in(path, std::ios::binary);
    char magic[8];
    TraceVolume t;
    std::uint64_t segments = 0, inside = 0;
    if (!in.read(magic, 8) || std::memcmp(magic, kTraceMagic, 8) != 0 || !get(in, t.grid.dims) ||
        !get(in, t.grid.origin) || !get(in, t.grid.spacing) || !get(in, t.band) ||
        !get(in, segments) || !get(in, inside) || !(t.grid == grid)) {
        return {};
    }
    t.segments = segments;
    t.inside = inside;
    for (auto* a : {&t.d, &t.l, &t.u, &t.v}) {
        a->resize(grid.count());
        if (!in.read(reinterpret_cast<char*>(a->data()),
                     std::streamsize(a->size() * sizeof(float))))
            return {};
    }
    t.line.resize(grid.count());
    if (!in.read(reinterpret_cast<char*>(t.line.data()),
                 std::streamsize(t.line.size() * sizeof(std::int32_t))))
        return {};
    return t;
}

// Keeps the cache folder under `limit` bytes, dropping the least recently used files.
void trim_cache(const std::string& dir, std::uint64_t limit) {
    std::error_code ec;
    std::vector<std::pair<fs::file_time_type, fs::path>> files;
    std::uint64_t total = 0;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        // Not another process's temporary or lock (hidden names, artifact_cache.h).
        if (!e.is_regular_file(ec) || e.path().filename().string()[0] == '.') continue;
        files.push_back({e.last_write_time(ec), e.path()});
        total += e.file_size(ec);
    }
    std::sort(files.begin(), files.end());
    for (const auto& [t, p] : files) {
        if (total <= limit) break;
        const auto size = fs::file_size(p, ec);
        if (fs::remove(p, ec)) total -= size;
    }
}

// VmHWM of /proc/self/status, in bytes; 0 if unreadable.
std::uint64_t peak_rss() {
    std::ifstream f("/proc/self/status");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::uint64_t(std::atoll(line.c_str() + 6)) * 1024;
    return 0;
}

std::uint64_t lines_bytes(const std::vector<Streamline>& lines) {
    std::uint64_t b = 0;
    for (const Streamline& l : lines) b += line_bytes(l);
    return b;
}

// --- the memory estimate ----------------------------------------------------------------------

// One frame in flight, per pixel: the float framebuffer and first-hit plane (20), the read-back
// kept in the Image (20, its rows flipped in place), the encoder's copy (EXR: half RGBA and a
// float Z, 12), the RGBA32F target of the ray spans pass (16), the previous frame's 8-bit pixels
// while its PNG is written (4, FrameWriter).
constexpr std::uint64_t kFrameBytesPerPixel = 20 + 20 + 12 + 16 + 4;
// A frame's PNG encoded and written on a thread of its own while the next frame is drawn: zlib
// is single-threaded, about 80 ms of a 1080p frame. One write at a time; write() and wait()
// rethrow what the previous write threw (naming its file), and the destructor waits for a
// write still running, so a job that stops leaves none behind (each is atomic anyway).
class FrameWriter {
public:
    FrameWriter() = default;
    FrameWriter(const FrameWriter&) = delete;
    FrameWriter& operator=(const FrameWriter&) = delete;
    ~FrameWriter() {
        if (pending_.valid()) pending_.wait();
    }
    void write(std::string path, Rgba8Image pixels) {
        wait();
        pending_ = std::async(
            std::launch::async,
            [path = std::move(path), pixels = std::move(pixels)] { write_png(path, pixels); });
    }
    void wait() {
        if (pending_.valid()) pending_.get();
    }

private:
    std::future<void> pending_;
};

// Per voxel of the trace grid the raycaster's volumes take, staged in memory for the upload
// and held by the driver once uploaded (llvmpipe keeps textures in memory). Staged: the
// binary16 trace volume (8), its d widened to float (4), the rate of l (2), the seam flags (1)
// and the drawable hull's float per 4 voxels (1), gone once set_volumes returned. In GL: trace
// RGBA16F (8), d R32F (4), the rate R16F (2), the seams R8 (1) and the hull's faces, at most
// one a block of 4^3 voxels, 72 bytes in memory and in GL (3, rounded up).
constexpr std::uint64_t kTraceStagedBytesPerVoxel = 8 + 4 + 2 + 1 + 1;
constexpr std::uint64_t kTraceGlBytesPerVoxel = 8 + 4 + 2 + 1 + 3;
// The most a drawn piece of a line turns (refine_for_drawing), degrees.
constexpr double kDrawnTurnDeg = 10;
// Coherence and distance as one RG32F texture: staged, held, and resampled onto the trace
// grid when the grids differ: 3 x 8.
constexpr std::uint64_t kCoherenceRenderBytesPerVoxel = 24;
// The trace-volume build's scratch per segment: its segment table, the ends' up vectors and l,
// the per-segment offset, and (segment, block) pairs, about 8 of them, 8 bytes each.
constexpr std::uint64_t kTraceBuildBytesPerSegment =
    SegmentTable::kBytesPerSegment + 64 + 8 + 8 * 8;

std::uint64_t voxels(Dims d) { return std::uint64_t(d.x) * d.y * d.z; }

// Points of one line at its longest: per direction max_steps, or max_length walked at the
// largest step (max_step, or the fixed RK4 step), whichever is fewer, plus the clipped last
// point; and the seed. Steps smaller than that make more points, which the budget catches.
std::uint64_t points_per_line(const IntegrationOptions& o, Dims dims, const Box& box) {
    const Vec3 size = box.hi - box.lo;
    double unit = std::numeric_limits<double>::infinity();  // the smallest cell edge
    for (int a = 0; a < 3; ++a)
        if (dims[a] > 1 && size[a] > 0) unit = std::min(unit, size[a] / (dims[a] - 1));
    const double max_len = o.max_length > 0 ? o.max_length : 10 * length(size);
    const double step = (o.integrator == Integrator::Rk4 ? o.fixed_step : o.max_step) * unit;
    double per_direction = o.max_steps;
    if (std::isfinite(step) && step > 0)
        per_direction = std::min(per_direction, std::ceil(max_len / step));
    const std::uint64_t directions = o.direction == Direction::Both ? 2 : 1;
    return 1 + directions * (std::uint64_t(per_direction) + 1);
}

}  // namespace

std::uint64_t MemoryEstimate::Stage::bytes() const {
    return field + lines + seeding + drawn_lines + coherence + trace_volume + normals + frames +
           video;
}

const MemoryEstimate::Stage* MemoryEstimate::peak_stage() const {
    const Stage* most = nullptr;
    for (const Stage& s : stages)
        if (!most || s.bytes() > most->bytes()) most = &s;
    return most;
}

std::uint64_t MemoryEstimate::peak() const {
    const Stage* s = peak_stage();
    return s ? s->bytes() : 0;
}

std::string MemoryEstimate::describe() const {
    auto mib = [](std::uint64_t b) { return std::to_string((b + (1 << 19)) >> 20); };
    const Stage none{"none", 0, 0, 0, 0, 0, 0, 0, 0, 0};
    const Stage& s = peak_stage() ? *peak_stage() : none;
    return mib(s.bytes()) + " MiB at the " + s.name + " stage (field " + mib(s.field) + ", lines " +
           mib(s.lines) + ", seeding " + mib(s.seeding) + ", drawn lines " + mib(s.drawn_lines) +
           ", coherence " + mib(s.coherence) + ", trace volume " + mib(s.trace_volume) +
           ", normals " + mib(s.normals) + ", frames " + mib(s.frames) + ", video " + mib(s.video) +
           ")";
}

// The trace volume's grid and the band it is exact in. The band is render_band of the thickest
// tube, in world units, which the views have only once resolve_field_box ran (the field stage);
// without a trace view (a trace.vti alone), of the default thickness of 1.25 voxels. The grid is
// the trace resolution over the field's box, grown by render_grid past its faces, so that lines
// leaving the box end in round caps.
namespace {
std::pair<VoxelGrid, double> trace_grid_and_band(const RenderSpec& spec, const Box& box) {
    const VoxelGrid over_box = VoxelGrid::spanning(box, spec.volumes.trace);
    double thickest = 0;
    for (const ViewSpec& vs : spec.views)
        if (vs.view.mode == RenderMode::Trace || vs.view.mode == RenderMode::Blend)
            thickest = std::max(thickest, vs.view.thickness);
    if (thickest == 0) thickest = 1.25 * min_component(over_box.spacing);
    const double band = render_band(thickest, over_box);
    return {render_grid(over_box, band), band};
}
}  // namespace

MemoryEstimate estimate_memory(const RenderSpec& spec, Dims field_dims, const Box& box) {
    MemoryEstimate e;
    e.field = voxels(field_dims) * (12 + 1);  // samples and validity
    // A series holds the two steps around the frame's time and the field at that time.
    if (spec.field.is_series()) e.field *= 3;
    // What runs: the same rules as run_pipeline's.
    const bool frames =
        !spec.views.empty() && (spec.output.png || spec.output.exr || spec.output.video);
    bool coherence = spec_uses_coherence_volume(spec) || spec.output.coherence_vti;
    bool trace = spec_uses_trace_volume(spec) || spec.output.trace_vti, lit = false;
    bool draws_coherence = false;  // uploaded for the frames
    for (const ViewSpec& v : spec.views) {
        if (!frames) break;
        draws_coherence |= v.view.mode != RenderMode::Trace;
        coherence |= draws_coherence;
        const bool draws_lines =
            v.view.mode == RenderMode::Trace || v.view.mode == RenderMode::Blend;
        trace |= draws_lines;
        lit |= draws_lines && v.view.lighting;
    }
    const std::uint64_t vc =
        voxels(spec.volumes.coherence.x > 0 ? spec.volumes.coherence : field_dims);
    const std::uint64_t vt = trace ? voxels(trace_grid_and_band(spec, box).first.dims) : 0;

    // Lines: those kept, and for automatic seeding the cached candidates (at most k_max).
    const LinesSpec& ls = spec.lines;
    const bool automatic = lines_seed_automatically(ls);
    const IntegrationOptions& io =
        ls.source == LinesSource::Automatic ? ls.seeding.integration : ls.integration;
    const std::uint64_t per_line = points_per_line(io, field_dims, box);
    std::uint64_t kept_points = 0, candidate_points = 0;
    if (automatic) {
        const SeedingOptions& so = ls.seeding;
        const std::uint64_t initial = so.initial == InitialLines::Centre  ? 1
                                      : so.initial == InitialLines::Seeds ? so.seeds.size()
                                                                          : 0;
        const std::uint64_t kept = so.max_lines > 0 ? std::uint64_t(so.max_lines)
                                   : so.max_iterations > 0
                                       ? initial + std::uint64_t(so.max_iterations) *
                                                       std::uint64_t(so.insert_per_iteration)
                                       : vc;  // each voxel seeds at most one line
        kept_points = kept * per_line;
        candidate_points = std::uint64_t(so.k_max) * per_line;
        e.seeding += vc * (so.skip_crossed ? 2 : 1);  // the seeder's taken and crossed masks
    } else if (ls.source == LinesSource::Seeds || ls.source == LinesSource::Pathlines) {
        kept_points = std::uint64_t(ls.seeds.size()) * per_line;
    } else {
        // A file: at most one point per 12 bytes (three binary floats), the densest VTK form.
        std::error_code ec;
        const auto size = fs::file_size(ls.file, ec);
        kept_points = ec ? 0 : std::uint64_t(size) / 12;
    }
    e.lines += kept_points * sizeof(StreamlinePoint);
    e.seeding += candidate_points * sizeof(StreamlinePoint);
    if (ls.source == LinesSource::Pathlines) e.lines += kept_points * sizeof(double);  // times
    // A time animation holds the pathlines traced and each frame time's cut of them.
    if (ls.source == LinesSource::Pathlines && spec.animation.animates_time())
        e.lines += kept_points * (sizeof(StreamlinePoint) + sizeof(double));
    // Segments are about points: a nearest-line field holds a table of them.
    const std::uint64_t segment_table = kept_points * SegmentTable::kBytesPerSegment;
    if (coherence)
        e.coherence =
            vc * (NearestLineField::kBytesPerVoxel + NearestLineField::kUpdateBytesPerVoxel +
                  CoherenceVolume::bytes_per_voxel(spec.volumes.coherence.x == 0)) +
            segment_table;
    if (trace)
        e.trace_volume =
            vt * TraceVolume::kBytesPerVoxel + kept_points * kTraceBuildBytesPerSegment;
    if (trace && lit) e.normals = vt * 12;
    // The frames stage in three steps, as it charges them: the staging (the float volume's
    // last part until its binary16 copy exists, the CPU normals, the empty-space grid's build,
    // the normals' and coherence's textures), the upload (the trace volume's textures beside
    // the staging; the CPU normals gone once GL holds theirs) and the drawing (GL's copies and
    // one frame's buffers).
    std::uint64_t staged = 0, gl_trace = 0, gl_other = 0, empty_build = 0, pixels = 0;
    if (frames) {
        const std::uint64_t vr = trace ? vt : vc;
        pixels = std::uint64_t(spec.output.width) * spec.output.height * kFrameBytesPerPixel;
        // The empty-space grid: every second voxel, a nearest-line field with its segment table
        // while it is built, then its radius, in memory until the upload and in GL.
        if (trace) {
            staged += vt * kTraceStagedBytesPerVoxel + vt / 8 * 4;
            gl_trace = vt * kTraceGlBytesPerVoxel + vt / 8 * 4;
            empty_build = vt / 8 * (NearestLineField::kBytesPerVoxel + 4) + segment_table;
        }
        if (lit) gl_other += vt * 12;  // the normals' texture
        if (draws_coherence)
            gl_other += vr * kCoherenceRenderBytesPerVoxel + vc * 8;  // + the filtered copy
        e.frames = staged + gl_trace + gl_other + empty_build + pixels;
    }
    if (frames && spec.output.video)
        e.video = std::uint64_t(spec.output.width) * spec.output.height * kVideoBytesPerPixel;

    // What each stage holds at once (run_pipeline's order and what each stage frees). The lines
    // stay to the end, with a copy refined for drawing from the trace volume's stage on (at
    // least as many points); automatic seeding holds its candidates and its coherence volume
    // while it runs; the coherence volume stays only for a view or coherence.vti; the float
    // trace volume and the normals go in the frames stage unless trace.vti is written.
    e.drawn_lines = trace ? kept_points * sizeof(StreamlinePoint) : 0;
    // The coherence volume stays for coherence.vti alone; what the views draw of it (coherence
    // and distance, filtered) from the coherence stage on, counted in the frames' GL part there.
    const std::uint64_t drawn_coherence = draws_coherence ? vc * 8 : 0;
    const std::uint64_t kept_coherence = spec.output.coherence_vti ? e.coherence : 0;
    const bool keeps_trace = spec.output.trace_vti;
    using Stage = MemoryEstimate::Stage;
    const std::uint64_t f = e.field, l = e.lines, dl = e.drawn_lines;
    e.stages.push_back(Stage{"field", f, 0, 0, 0, 0, 0, 0, 0, 0});
    e.stages.push_back(Stage{"lines", f, l, e.seeding, 0, automatic ? e.coherence : 0, 0, 0, 0, 0});
    if (coherence)
        e.stages.push_back(
            Stage{"coherence", f, l, 0, 0, e.coherence + drawn_coherence, 0, 0, 0, 0});
    if (trace)
        e.stages.push_back(Stage{"trace_volume", f, l, 0, dl, kept_coherence + drawn_coherence,
                                 e.trace_volume, 0, 0, 0});
    if (trace && lit)  // with the frames' binary16 copy, made here when the frames follow
        e.stages.push_back(Stage{"normals", f, l, 0, dl, kept_coherence + drawn_coherence,
                                 e.trace_volume + (frames ? vt * 8 : 0), e.normals, 0, 0});
    // Until its binary16 copy is made: all of the float volume, or its d alone where the
    // normals stage made the copy (stage_binary16_early). The normals stay in memory with
    // trace.vti, or go once GL holds them.
    const bool early_binary16 = trace && lit && frames && !keeps_trace;
    const std::uint64_t kept_trace = keeps_trace ? e.trace_volume : 0;
    const std::uint64_t kept_normals = keeps_trace ? e.normals : 0;
    if (frames) {
        e.stages.push_back(Stage{"frames_staging", f, l, 0, dl, kept_coherence,
                                 early_binary16 ? vt * 4 : e.trace_volume, e.normals,
                                 staged + gl_other + empty_build, 0});
        e.stages.push_back(Stage{"frames_upload", f, l, 0, dl, kept_coherence, kept_trace,
                                 kept_normals, staged + gl_trace + gl_other, 0});
        e.stages.push_back(Stage{"frames", f, l, 0, dl, kept_coherence, kept_trace, kept_normals,
                                 gl_trace + gl_other + pixels, 0});
    }
    if (e.video)
        e.stages.push_back(Stage{"outputs", f, l, 0, dl, kept_coherence + drawn_coherence,
                                 keeps_trace ? e.trace_volume : 0, keeps_trace ? e.normals : 0, 0,
                                 e.video});
    return e;
}

namespace {

constexpr char kNormalsMagic[8] = {'T', 'V', 'N', 'O', 'R', 'M', 'S', '1'};

void save_normals(const std::string& path, const std::vector<float>& n) {
    write_file_atomically(path, [&](std::ostream& o) {
        o.write(kNormalsMagic, 8);
        put(o, std::uint64_t(n.size()));
        o.write(reinterpret_cast<const char*>(n.data()), std::streamsize(n.size() * sizeof(float)));
    });
}

std::optional<std::vector<float>> load_normals(const std::string& path, std::size_t count) {
    std::ifstream in(path, std::ios::binary);
    char magic[8];
    std::uint64_t n = 0;
    if (!in.read(magic, 8) || std::memcmp(magic, kNormalsMagic, 8) != 0 || !get(in, n) ||
        n != count)
        return {};
    std::vector<float> v(n);
    if (!in.read(reinterpret_cast<char*>(v.data()), std::streamsize(n * sizeof(float)))) return {};
    return v;
}

// What the frames draw of the coherence volume: its grid, coherence and distance to the
// nearest line. Cached by prepare for the frames tasks (a run of all stages holds the volume
// itself and caches none of it).
struct CoherenceArrays {
    VoxelGrid grid;
    std::vector<float> coherence, distance;
};

constexpr char kCoherenceMagic[8] = {'T', 'V', 'C', 'O', 'H', 'E', 'R', '1'};

void save_coherence(const std::string& path, const VoxelGrid& grid, const std::vector<float>& c,
                    const std::vector<float>& d) {
    write_file_atomically(path, [&](std::ostream& o) {
        o.write(kCoherenceMagic, 8);
        put(o, grid.dims);
        put(o, grid.origin);
        put(o, grid.spacing);
        for (const auto* a : {&c, &d})
            o.write(reinterpret_cast<const char*>(a->data()),
                    std::streamsize(a->size() * sizeof(float)));
    });
}

std::optional<CoherenceArrays> load_coherence(const std::string& path, const VoxelGrid& grid) {
    std::ifstream in(path, std::ios::binary);
    char magic[8];
    CoherenceArrays a;
    if (!in.read(magic, 8) || std::memcmp(magic, kCoherenceMagic, 8) != 0 ||
        !get(in, a.grid.dims) || !get(in, a.grid.origin) || !get(in, a.grid.spacing) ||
        !(a.grid == grid))
        return {};
    for (auto* v : {&a.coherence, &a.distance}) {
        v->resize(grid.count());
        if (!in.read(reinterpret_cast<char*>(v->data()),
                     std::streamsize(v->size() * sizeof(float))))
            return {};
    }
    return a;
}

const char* part_name(PipelinePart p) {
    switch (p) {
        case PipelinePart::All:
            return "all";
        case PipelinePart::Prepare:
            return "prepare";
        case PipelinePart::Frames:
            return "frames";
        case PipelinePart::Finalize:
            return "finalize";
    }
    return "?";
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

// What the frames draw with, made before any volume is there: the GL context, the raycaster
// with the shader variants of the spec's views compiled, and each view's appearance texture.
// run_pipeline makes it on a thread while the CPU stages run (set_up_frames_async); the
// bytes of a frame do not depend on where it was made.
struct FramesSetup {
    std::unique_ptr<GlContext> own_context;  // before raycaster: destroyed after it
    GlContext* context = nullptr;
    std::unique_ptr<Raycaster> raycaster;
    // Each view's appearance with its mip levels: the built-ins shared by every job of the
    // process (builtin_appearance), a file's made for this job.
    std::vector<std::shared_ptr<const MippedAppearance>> appearances;
    // Whether each is carved (appearance_carved: a pass over its texels), found once.
    std::vector<bool> carved;
    FramesSetupReport report;
};

// What the views' shader variants (shader_variant) depend on beyond the spec as given, known
// once the field's box is: the views with their lengths in world units, the grid the
// raycaster draws on and the unit it works in.
struct VariantInputs {
    std::vector<RaycastView> views;
    VoxelGrid grid;
    double unit = 0;
};

VariantInputs variant_inputs(const RenderSpec& spec, const Box& box) {
    VariantInputs in;
    for (const ViewSpec& vs : spec.views) in.views.push_back(vs.view);
    in.grid = trace_grid_and_band(spec, box).first;
    in.unit = min_component(in.grid.spacing);  // as the frames stage's RaycastVolumes::unit
    return in;
}

// With `start_image_io`, the image module's load starts once the context exists (see
// run_pipeline). `inputs` is called once the context and appearances are made (it may wait for
// the field stage).
FramesSetup set_up_frames(const std::vector<ViewSpec>& views, const PipelineOptions& options,
                          const std::function<VariantInputs()>& inputs,
                          bool start_image_io = false) {
    FramesSetup s;
    auto t0 = Clock::now();
    s.context = options.gl_context;
    if (s.context) {
        s.context->make_current();
    } else {
        GlContextOptions go;
        go.backend = options.backend;
        s.own_context = create_gl_context(go);
        s.context = s.own_context.get();
    }
    s.report.context_seconds = seconds_since(t0);
    if (start_image_io) start_image_io_load();
    t0 = Clock::now();
    for (std::size_t vi = 0; vi < views.size(); ++vi) {
        const AppearanceSpec& a = views[vi].appearance;
        if (a.file.empty()) {
            s.appearances.push_back(builtin_appearance(a.builtin));
        } else {
            AppearanceTexture t;
            if (!is_nrrd_appearance(a.file)) {
                t = read_appearance_raw(a.file, a.file_dims);
            } else {
                t = read_appearance_nrrd(a.file, options.allow_external_files);
                if (a.file_dims != Dims{0, 0, 0} && a.file_dims != t.dims) {
                    throw Error(ErrorKind::InvalidArgument,
                                "/views/" + std::to_string(vi) + "/appearance/dims",
                                appearance_dims_disagree(a.file_dims, a.file, t.dims));
                }
            }
            s.appearances.push_back(
                std::make_shared<const MippedAppearance>(with_mip_levels(std::move(t))));
        }
    }
    for (const auto& a : s.appearances) s.carved.push_back(appearance_carved(a->texture));
    s.report.appearance_seconds = seconds_since(t0);
    const ShaderCacheState cache = shader_cache_state();
    s.report.shader_cache = cache.who;
    s.report.shader_cache_files = cache.files;
    s.raycaster = std::make_unique<Raycaster>(*s.context);
    // Only the variants the views draw with, each once.
    const VariantInputs in = inputs();
    for (std::size_t vi = 0; vi < views.size() && vi < in.views.size(); ++vi) {
        const ShaderVariant variant = shader_variant(in.views[vi], s.carved[vi], in.grid, in.unit);
        const std::string name = shader_variant_name(variant);
        if (std::any_of(s.report.compile_seconds.begin(), s.report.compile_seconds.end(),
                        [&](const auto& c) { return c.first == name; }))
            continue;
        t0 = Clock::now();
        s.raycaster->compile(variant);
        s.report.compile_seconds.emplace_back(name, seconds_since(t0));
    }
    return s;
}

// set_up_frames on its own thread, the context released there for the frames stage to take;
// it compiles once `inputs` is ready (a broken promise ends it with the error, never read).
std::future<FramesSetup> set_up_frames_async(std::vector<ViewSpec> views,
                                             const PipelineOptions& options,
                                             std::shared_future<VariantInputs> inputs,
                                             bool start_image_io) {
    return std::async(std::launch::async, [views = std::move(views), &options,
                                           inputs = std::move(inputs), start_image_io] {
        FramesSetup s = set_up_frames(
            views, options, [&] { return inputs.get(); }, start_image_io);
        s.context->release_current();
        s.report.context_on_thread = true;
        return s;
    });
}

// What one run of the pipeline carries from stage to stage. The stages below are functions of
// it, called in order by run_pipeline; a part (prepare, a frame range, finalize) calls the same
// functions and skips, with a reason in the report, the stages another part does.
struct PipelineRun {
    PipelineRun(const RenderSpec& input, const PipelineOptions& o)
        : spec(input), options(o), budget(o.memory_limit), control{o.cancel, &budget} {}

    RenderSpec spec;  // the box-dependent defaults are filled once the field is loaded
    const PipelineOptions& options;
    PipelineResult result;
    const std::chrono::steady_clock::time_point t_start = std::chrono::steady_clock::now();
    std::chrono::steady_clock::time_point stage_start = t_start;
    MemoryBudget budget;
    const StageControl control;
    // The stage running (or about to): a Cancelled error leaves run_pipeline with it as its
    // context, so that whoever reports the stop can say where it was.
    std::string current_stage = "field";

    // What the views and outputs need (plan_stages).
    bool need_coherence = false, need_trace = false, need_normals = false, need_frames = false;
    bool draws_coherence = false;  // a view shows it: the frames stage uploads it
    // Only automatic seeding needs the coherence volume: lines from the cache with their
    // seeding's record (cached_seeding) leave it out.
    bool coherence_for_seeding_only = false;
    std::optional<nlohmann::ordered_json> cached_seeding;
    std::string coherence_why, trace_why;
    fs::path out;
    bool use_cache = false;

    // field
    VectorField field;
    int flat_axis = -1;   // of the field as read: a 2-D field is drawn as a slab
    Vec3 shift{0, 0, 0};  // the field's origin: world = computed + shift
    std::string field_id;
    MemoryEstimate estimate;
    // lines
    std::vector<Streamline> lines;
    SeedingResult seeding;
    std::string lkey;
    // coherence: the volume itself, or (a frames part) what the frames draw of it
    std::unique_ptr<NearestLineField> nearest;
    std::unique_ptr<CoherenceVolume> coherence;
    // The report's statistics of the volume at the seeding's target, kept when the volume
    // itself went after the coherence stage (no coherence.vti): coherence_stats_now().
    std::optional<CoherenceStats> coherence_stats;
    std::optional<CoherenceArrays> coherence_arrays;
    // trace volume, normals
    VoxelGrid trace_grid;
    // The lines as drawn (refine_for_drawing): the trace volume's and the empty-space grid's.
    std::vector<Streamline> drawn_lines;
    double band = 0;
    std::string tkey;
    TraceVolume trace;
    std::vector<float> normals;
    // The binary16 copy of `trace` the frames draw from, when the normals stage made it
    // (stage_binary16_early); empty otherwise.
    std::vector<std::uint16_t> trace16;
    // frames
    int total_frames = 0, first = 0, last = -1;
    std::string gl_backend, gl_renderer, gl_version, gl_device;
    // How long the frames waited for the image module (started in run_pipeline); -1: never.
    double image_io_waited = -1;
    // The frames stage_frames draws in this call: [first, last], or one time's frames.
    int frame_lo = 0, frame_hi = -1;

    // A series: its steps (two held) and each step's content key.
    std::unique_ptr<FieldSeries> series;
    std::vector<std::string> step_keys;
    std::optional<double> field_time;  // the time r.field is at
    // A time animation: the frame time the stages work at (stage reports carry it), and
    // while true the time's volumes may be built in any part (only lines come from prepare).
    std::optional<double> time;
    bool time_volumes = false;
    // Pathlines in a time animation: every line traced once over the animation's times (its key
    // in pathlines_key), cut at each frame's time into `lines`; the duration they ran, when the
    // animation's times end before the field's time range does.
    std::vector<Streamline> pathlines;
    std::string pathlines_key;
    std::optional<double> pathline_duration;
    // Temporal coherence: the previous time's lines' seeds and lines key.
    std::vector<Vec3> previous_seeds;
    std::string previous_lkey;
    bool has_previous = false;
    // Why the lines dropped at this time were dropped (died, merged, over max_lines), when
    // this run seeded them (not read from the cache).
    std::optional<std::array<int, 3>> temporal_drops;
    nlohmann::ordered_json times = nlohmann::ordered_json::array();  // per time, for the report
    // A time animation's per-time outputs: for each of lines, coherence, trace, (time, file).
    std::map<std::string, std::vector<std::pair<double, std::string>>> time_outputs;
    // outputs: the videos written, one per view, and why none was when the spec has one.
    std::vector<std::pair<std::string, VideoInfo>> videos;
    std::string videos_skipped;
    // The GL context and shaders, made on a thread during the CPU stages (run_pipeline);
    // invalid when the frames stage makes them itself.
    std::future<FramesSetup> frames_setup;
    // What the frames draw with, taken from frames_setup or made by the first call of
    // stage_frames and kept to the next (a time animation renders per time).
    std::optional<FramesSetup> setup;

    bool in(std::initializer_list<PipelinePart> parts) const {
        return std::find(parts.begin(), parts.end(), options.part) != parts.end();
    }
    // Frames and finalize read what prepare left; they never build it again.
    bool cache_only() const { return in({PipelinePart::Frames, PipelinePart::Finalize}); }

    std::vector<Vec3> shifted(std::vector<Vec3> points) const {
        translate(&points, -shift);
        return points;
    }
    void cancelled() const { control.throw_if_cancelled(current_stage); }
    void report(const std::string& stage, double fraction) const {
        if (!options.progress) return;
        // A linear estimate from the stage's progress so far; unknown until it has some.
        const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - stage_start).count();
        const double eta = fraction > 0 && fraction < 1 ? elapsed * (1 - fraction) / fraction
                           : fraction >= 1              ? 0.0
                                                        : -1.0;
        options.progress({stage, fraction, eta, time});
    }
    std::string cache_path(const std::string& name) const {
        return use_cache ? (fs::path(options.cache_dir) / name).string() : "";
    }

    // Runs body() as the stage `name` (when `run`), timing it and charging it to the report;
    // body returns whether it came from the cache.
    template <typename Body>
    void stage(const std::string& name, bool run, const std::string& why, Body&& body) {
        StageReport r;
        r.name = name;
        r.run = run;
        r.why = why;
        r.time = time;
        current_stage = name;
        cancelled();
        const auto t0 = std::chrono::steady_clock::now();
        stage_start = t0;
        budget.reset_peak();
        if (run) {
            report(name, 0);
            try {
                r.cached = body();
            } catch (const Error& e) {
                // The core's checks name their loop ("seeding", "frame"); the job names the stage.
                if (e.kind() != ErrorKind::Cancelled || e.context() == name) throw;
                throw Error(ErrorKind::Cancelled, name, "cancelled (in " + e.context() + ")");
            }
            report(name, 1);
        }
        r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        r.memory_bytes = budget.used();
        r.peak_memory_bytes = budget.peak();
        r.process_peak_rss_bytes = options.process_rss ? peak_rss() : 0;
        result.stages.push_back(r);
    }

    // An artifact of the cache: load() it, or build() and save it (one builder at a time
    // across processes and hosts, artifact_cache.h). In a part that only reads (frames,
    // finalize), a missing artifact is an error: prepare should have left it.
    bool cached_or_build(const std::string& path, const std::function<bool()>& load,
                         const std::function<void()>& build) {
        if (!use_cache) {
            build();
            return false;
        }
        if (cache_only() && !time_volumes) {
            if (load()) return true;
            throw Error(ErrorKind::Io, path,
                        std::string("not in the cache: the ") + part_name(options.part) +
                            " part reads what prepare built (run prepare first)");
        }
        return load_or_build(path, load, build, [&] { cancelled(); }) == ArtifactSource::Cache;
    }
};

// The coherence volume's statistics at the seeding's target: from the volume while it is held,
// else those kept when it went after the coherence stage.
std::optional<CoherenceStats> coherence_stats_now(const PipelineRun& r) {
    return r.coherence ? stats_at_target(r.spec, r.coherence.get()) : r.coherence_stats;
}

// What the views and outputs need, and why (the reasons go to the report).
void plan_stages(PipelineRun& r) {
    const RenderSpec& spec = r.spec;
    r.need_coherence = spec.output.coherence_vti;
    r.need_trace = spec.output.trace_vti;
    r.coherence_why = spec.output.coherence_vti ? "output coherence.vti" : "";
    r.trace_why = spec.output.trace_vti ? "output trace.vti" : "";
    r.need_frames =
        !spec.views.empty() && (spec.output.png || spec.output.exr || spec.output.video);
    for (std::size_t i = 0; r.need_frames && i < spec.views.size(); ++i) {
        const RaycastView& v = spec.views[i].view;
        if (v.mode != RenderMode::Trace) {
            r.need_coherence = r.draws_coherence = true;
            if (r.coherence_why.empty())
                r.coherence_why = std::string("view ") + std::to_string(i) + " shows coherence";
        }
        if (v.mode == RenderMode::Trace || v.mode == RenderMode::Blend) {
            r.need_trace = true;
            if (r.trace_why.empty())
                r.trace_why = std::string("view ") + std::to_string(i) + " draws lines";
            r.need_normals |= v.lighting;
        }
    }
    // The same rule the spec parser applies to volume resolutions.
    if (!r.need_coherence && spec_uses_coherence_volume(spec)) {
        r.need_coherence = r.coherence_for_seeding_only = true;
        r.coherence_why = "automatic seeding builds it";
    }
    r.need_trace = r.need_trace || spec_uses_trace_volume(spec);
}

// Temporaries a killed run left behind (hidden ".NAME.tmp..." files) go first; not those of a
// process still writing (another task of the same job, maybe on another host, writes into the
// same folders): is_abandoned_temporary.
void remove_stale_temporaries(const fs::path& out) {
    for (const fs::path& d :
         {out, out / "frames", out / "lines", out / "coherence", out / "trace"}) {
        std::error_code ec;
        for (const auto& e : fs::directory_iterator(d, ec))
            if (is_abandoned_temporary(e.path().string())) fs::remove(e.path(), ec);
    }
}

// 1. Field.
// The first time a series is shown at: the first frame's, or its first step's.
double first_time(const RenderSpec& spec) {
    return spec.animation.frame_times.empty() ? spec.field.steps.front().time
                                              : spec.animation.frame_times.front();
}

// A series: its steps found (where the caller did not), each read once (grids checked, two
// held), each step's content key.
void open_series(PipelineRun& r, const ReadOptions& ro) {
    RenderSpec& spec = r.spec;
    if (spec.field.steps.empty()) {
        // The server finds them itself, confined to the job's uploads (resolve_field_series).
        if (!r.options.allow_external_files)
            throw Error(ErrorKind::InvalidArgument, "/field/series",
                        "the series' steps were not found before the job ran");
        throw_spec_errors(resolve_field_series(&spec), "spec");
    }
    const std::size_t n = spec.field.steps.size();
    r.series = std::make_unique<FieldSeries>(
        spec.field.steps, ro, r.options.threads, r.control,
        [&](std::size_t i) { r.report("field", double(i + 1) / double(n + 1)); });
    for (const SeriesStep& st : spec.field.steps) {
        FieldSpec one = spec.field;
        one.series = {};
        one.steps.clear();
        one.source = st.source;
        r.step_keys.push_back(field_key(one));
    }
}

void stage_field(PipelineRun& r) {
    RenderSpec& spec = r.spec;
    const bool series = spec.field.is_series();
    const std::string why =
        series ? "every stage needs the domain; every step of the series read once to check its "
                 "grid"
               : "every stage needs the domain";
    r.stage("field", true, why, [&] {
        ReadOptions ro;
        ro.memory_limit = std::min(spec.field.max_memory, r.options.memory_limit);
        ro.array_name = spec.field.array;
        ro.resample = spec.field.resample;
        ro.allow_external_files = r.options.allow_external_files;
        if (series) {
            open_series(r, ro);
            r.field_time = first_time(spec);
            r.field = r.series->field_at(*r.field_time);
            // The two steps held beside the field at the frame's time.
            r.control.charge("field", 2 * std::uint64_t(r.series->step_bytes()));
        } else {
            r.field = load_field(spec.field.source, ro, r.options.threads);
        }
        r.flat_axis = r.field.flat_axis();
        // A plane has no depth for the volumes: a slab one cell thick, with the trace volume's
        // layers on its faces and on the plane itself. Its volumes get 3 voxels across the
        // slab once the lengths are resolved; until then 2 (one slab apart), so that a length
        // in voxels is one of the plane's voxels, not a third of the slab.
        auto set_flat = [&](int n) {
            VolumesSpec& v = spec.volumes;
            for (auto [d, longest] : {std::pair{&v.trace, v.trace_longest},
                                      std::pair{&v.coherence, v.coherence_longest}}) {
                // The field's own grid, or one number that resolve_field_box spreads.
                if (d->count() == 0 || longest) continue;
                (r.flat_axis == 0 ? d->x : r.flat_axis == 1 ? d->y : d->z) = n;
            }
        };
        if (r.flat_axis >= 0) {
            r.field = slab_of_flat_field(r.field);
            set_flat(2);
        }
        r.control.charge("field", r.field.memory_bytes());
        r.field_id = series ? series_time_key(r.step_keys, r.series->interval_at(*r.field_time))
                            : field_key(spec.field);
        throw_spec_errors(resolve_field_box(&spec, r.field.bounds(), r.field.dims()),
                          spec.field.source);
        if (r.flat_axis >= 0) set_flat(3);
        // Every later stage works relative to the box's corner: the integrator's steps and the
        // volumes keep double's 16 digits for the box, not for its distance from the world's
        // origin (docs/accuracy.md). Seeds, cameras and clip planes are shifted on the way in,
        // lines and volumes back on the way out; the spec and the report stay in world units.
        r.shift = r.field.move_to_local_frame();
        return false;
    });
    r.result.field_notes = r.field.notes();
    if (series) r.result.field_notes.push_back("series: " + describe_series(spec.field.steps));
    r.estimate = estimate_memory(spec, r.field.dims(), r.field.bounds());
    if (r.estimate.peak() > r.options.memory_limit) {
        throw Error(ErrorKind::LimitExceeded, "render",
                    "the spec needs about " + r.estimate.describe() + ", more than the limit of " +
                        std::to_string(r.options.memory_limit >> 20) + " MiB");
    }
}

std::string num_text(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.6g", v);
    return b;
}

// The field pathlines run on, in the lines' frame (the box's corner at the origin): the series
// itself (a 2-D one as the slab the other stages see), read two steps at a time as the tracer
// walks its intervals; a builtin time-varying field's exact formula; or the field itself,
// steady. *owned keeps what is made here.
TimeSampler& pathline_field(PipelineRun& r, std::unique_ptr<TimeSampler>* owned) {
    if (r.series) {
        r.series->move_to_local_frame();
        if (r.flat_axis < 0) return *r.series;
        *owned = std::make_unique<SlabTimeField>(*r.series, r.flat_axis, r.field.bounds(),
                                                 r.field.cell_size());
        return **owned;
    }
    const std::string& source = r.spec.field.source;
    if (is_builtin_name(source)) {
        const BuiltinSpec b = parse_builtin_spec(source);
        if (is_time_dependent_builtin(b.name)) {
            auto f = make_analytic_time_field(b);
            f->move_to_local_frame();
            *owned = std::move(f);
            return **owned;
        }
    }
    *owned = std::make_unique<SteadyTimeField>(r.field);
    return **owned;
}

// Pathlines from the spec's seeds, or from the automatic seeding (§3.2) of the field at the
// release time: each of its streamlines' seeds releases a particle.
void trace_pathline_stage(PipelineRun& r, TimeSampler& field, const VoxelGrid& grid) {
    const LinesSpec& ls = r.spec.lines;
    PathlineOptions po;
    po.integration = ls.integration;
    po.release_time = *ls.release_time;
    if (ls.duration) po.duration = *ls.duration;
    if (r.pathline_duration) po.duration = *r.pathline_duration;
    std::vector<Vec3> seeds;
    if (!ls.seeds.empty()) {
        seeds = r.shifted(ls.seeds);
    } else {
        field.load(po.release_time);  // a series: the two steps around it
        const FieldAtTime at(field, po.release_time);
        SeedingOptions so = ls.seeding;
        so.integration.direction = Direction::Both;  // the streamlines that choose the seeds
        so.threads = r.options.threads;
        so.control = r.control;
        r.seeding = seed_by_coherence(field.as_steady() ? *field.as_steady() : at, grid, so);
        std::uint64_t held = 0;
        for (const Streamline& l : r.seeding.lines) {
            seeds.push_back(l.seed);
            held += line_bytes(l);
        }
        // Its lines and volumes are the streamlines', not the pathlines drawn: the coherence
        // stage builds its own from these.
        r.seeding.lines.clear();
        r.control.release(held);
        r.seeding.nearest.reset();
        r.seeding.coherence.reset();
    }
    throw_if_stopped(trace_pathlines(field, seeds, po, r.options.threads, r.control, &r.lines,
                                     [&](double f) { r.report("lines", f); }),
                     "lines", r.control);
    if (ls.seeds.empty()) {
        // As the seeding drops streamlines shorter than min_length_voxels: a particle released
        // where the flow leaves the box would draw a dot.
        const double shortest = ls.seeding.min_length_voxels * min_component(grid.spacing);
        std::uint64_t freed = 0;
        std::erase_if(r.lines, [&](const Streamline& l) {
            if (l.length() >= shortest) return false;
            freed += line_bytes(l);
            return true;
        });
        r.control.release(freed);
    }
}

// A time animation of pathlines: the lines are traced once and cut at each frame's time.
bool time_pathlines(const RenderSpec& spec) {
    return spec.animation.animates_time() && spec.lines.source == LinesSource::Pathlines;
}

// How long pathlines in a time animation run per direction: from the release to the frame time
// farthest from it on that direction's side (the spec's duration when shorter), so that no step
// is taken past the last frame. The span is widened by ulps until release + span reaches the
// frame's time in floating point, so that the last frame's lines end on it (a frame at the end
// of the field's time range: the lines run to it, out_of_time there, as without an animation).
double animation_pathline_duration(const RenderSpec& spec) {
    const std::vector<double>& ft = spec.animation.frame_times;
    const double t0 = *spec.lines.release_time;
    const Direction d = spec.lines.integration.direction;
    double span = 0;
    auto widen = [&](double sign, double frame) {
        double s = sign * (frame - t0);
        if (s <= 0) return;
        while (sign > 0 ? t0 + s < frame : t0 - s > frame)
            s = std::nextafter(s, std::numeric_limits<double>::infinity());
        span = std::max(span, s);
    };
    for (double t : ft) {
        if (d != Direction::Backward) widen(+1, t);
        if (d != Direction::Forward) widen(-1, t);
    }
    return std::min(span, spec.lines.duration.value_or(std::numeric_limits<double>::infinity()));
}

// 2. Lines.
// Whether each time's seeding starts from the previous time's lines.
bool temporal_chain(const RenderSpec& spec) {
    return spec.animation.animates_time() && spec.lines.source == LinesSource::Automatic &&
           spec.lines.temporal == TemporalSeeding::Coherent;
}

// The lines' key at r.field_id. Seeded from the previous time's lines, those lines are part of
// it: a chain of keys back to the first time, which needs no lines to compute.
std::string current_lines_key(const PipelineRun& r) {
    const RenderSpec& spec = r.spec;
    // Pathlines through a series run through all of its steps, whatever time the field is at.
    const bool whole = r.series && spec.lines.source == LinesSource::Pathlines;
    std::string key = lines_key(whole ? series_key(r.step_keys, spec.field.steps) : r.field_id,
                                spec.lines, spec.volumes.coherence);
    if (r.pathline_duration) {
        Hasher h;
        h.add(std::string("pathlines-animation/1")).add(key).add(*r.pathline_duration);
        key = h.hex();
    }
    if (!temporal_chain(spec) || !r.has_previous) return key;
    Hasher h;
    h.add(std::string("lines-temporal/1")).add(key).add(r.previous_lkey);
    return h.hex();
}

void stage_lines(PipelineRun& r) {
    const RenderSpec& spec = r.spec;
    std::unique_ptr<TimeSampler> owned;
    TimeSampler* time_field = nullptr;
    if (spec.lines.source == LinesSource::Pathlines) {
        // The release time defaults to the start of the field's time range (0 when it has
        // none); the report echoes the time used.
        time_field = &pathline_field(r, &owned);
        const TimeRange range = time_field->time_range();
        std::optional<double>& t0 = r.spec.lines.release_time;
        if (!t0) t0 = std::isfinite(range.begin) ? range.begin : 0.0;
        if (!range.contains(*t0)) {
            throw Error(ErrorKind::InvalidArgument, "/lines/release_time",
                        num_text(*t0) + " is outside the field's time range [" +
                            num_text(range.begin) + ", " + num_text(range.end) + "]");
        }
        if (time_pathlines(spec)) r.pathline_duration = animation_pathline_duration(spec);
    }
    r.lkey = current_lines_key(r);
    const bool from_previous = temporal_chain(spec) && r.has_previous;
    const std::string lines_cache = r.cache_path("lines-" + r.lkey + ".bin");
    const std::string seeding_record = r.cache_path("lines-" + r.lkey + ".json");
    const bool pathlines = spec.lines.source == LinesSource::Pathlines;
    const char* lines_why = from_previous ? "automatic seeding from the previous time's seeds"
                            : spec.lines.source == LinesSource::Automatic ? "automatic seeding"
                            : spec.lines.source == LinesSource::Seeds     ? "trace the given seeds"
                            : pathlines && spec.lines.seeds.empty()
                                ? "pathlines from automatic seeds at the release time"
                            : pathlines ? "pathlines from the given seeds"
                                        : "read the lines file";
    const VoxelGrid seeding_grid =
        spec.volumes.coherence.x > 0 ? VoxelGrid::spanning(r.field.bounds(), spec.volumes.coherence)
                                     : VoxelGrid::of(r.field);
    bool lines_cached = false;
    r.stage("lines", true, lines_why, [&] {
        auto load = [&] {
            auto cached = load_lines(lines_cache);
            if (!cached) return false;
            r.lines = std::move(*cached);
            r.control.charge("lines", lines_bytes(r.lines));
            if (spec.lines.source == LinesSource::Automatic)
                r.cached_seeding = load_seeding_record(seeding_record);
            return true;
        };
        auto build = [&] {
            if (spec.lines.source == LinesSource::Automatic) {
                SeedingOptions so = spec.lines.seeding;
                so.seeds = r.shifted(so.seeds);
                so.threads = r.options.threads;
                so.control = r.control;
                if (from_previous) {
                    TemporalSeedingResult t =
                        seed_from_previous(r.field, seeding_grid, so, r.previous_seeds);
                    r.seeding = std::move(t.seeding);
                    r.temporal_drops = {t.died, t.merged, t.over_budget};
                } else {
                    r.seeding = seed_by_coherence(r.field, seeding_grid, so);
                }
                r.lines = std::move(r.seeding.lines);
                if (r.use_cache)
                    save_seeding_record(
                        seeding_record,
                        seeding_sections(spec, r.seeding,
                                         stats_at_target(spec, r.seeding.coherence.get())));
            } else if (pathlines) {
                trace_pathline_stage(r, *time_field, seeding_grid);
            } else if (spec.lines.source == LinesSource::Seeds) {
                throw_if_stopped(
                    trace_streamlines(r.field, r.shifted(spec.lines.seeds), spec.lines.integration,
                                      r.options.threads, r.control, &r.lines),
                    "lines", r.control);
            } else {
                r.lines = read_streamlines_vtk(
                    spec.lines.file, std::min(spec.field.max_memory, r.options.memory_limit));
                r.control.charge("lines", lines_bytes(r.lines));
                translate(&r.lines, -r.shift);
                // Files without an up array get the flow-following frame from this field.
                for (Streamline& l : r.lines) {
                    const bool has_up =
                        std::any_of(l.points.begin(), l.points.end(),
                                    [](const StreamlinePoint& p) { return length(p.up) > 0; });
                    if (!has_up && !l.points.empty())
                        compute_up_vectors(r.field, l.points, l.seed_index);
                }
            }
            if (r.use_cache) save_lines(lines_cache, r.lines);
        };
        lines_cached = r.cached_or_build(lines_cache, load, build);
        return lines_cached;
    });
    if (lines_cached) r.result.stages.back().why += " (cached: " + r.lkey + ")";
}

// 3. Coherence volume (the seeding loop's own, when it ran; else from the lines). Prepare
// caches what the frames draw of it when a view draws it; a frames task reads that, and builds
// nothing when no view draws it.
void stage_coherence(PipelineRun& r) {
    const VoxelGrid grid = r.spec.volumes.coherence.x > 0
                               ? VoxelGrid::spanning(r.field.bounds(), r.spec.volumes.coherence)
                               : VoxelGrid::of(r.field);
    Hasher ck;
    // 2: the arrays drawn are filtered for display (display_coherence).
    ck.add(std::string("coherence/2")).add(r.lkey).add(std::int64_t(grid.dims.x));
    ck.add(std::int64_t(grid.dims.y)).add(std::int64_t(grid.dims.z));
    const std::string coherence_cache = r.cache_path("coherence-" + ck.hex() + ".bin");
    // A time animation's frames and finalize parts build each time's volume themselves.
    const PipelinePart part = r.time_volumes ? PipelinePart::All : r.options.part;
    bool run = r.need_coherence;
    std::string why = r.need_coherence ? r.coherence_why : "no view or output shows coherence";
    if (run && r.coherence_for_seeding_only && r.cached_seeding) {
        run = false;
        why = "no view or output shows coherence; the lines and what their seeding reached came "
              "from the cache";
    }
    if (run && r.coherence_for_seeding_only && time_pathlines(r.spec) && r.time) {
        run = false;
        why = "no view or output shows coherence (the pathlines' automatic seeding built its own "
              "at the release time)";
    }
    if (run && part == PipelinePart::Prepare && !r.seeding.coherence && !r.draws_coherence) {
        run = false;
        why = "prepare: no view draws it; finalize builds it (" + r.coherence_why + ")";
    } else if (run && part == PipelinePart::Frames && !r.draws_coherence) {
        run = false;
        why = "frames: no view draws it (" + r.coherence_why + ")";
    }
    bool cached = false;
    r.stage("coherence", run, why, [&] {
        if (part == PipelinePart::Frames) {
            // What prepare left: the arrays the frames draw.
            cached = r.cached_or_build(
                coherence_cache,
                [&] {
                    r.coherence_arrays = load_coherence(coherence_cache, grid);
                    return r.coherence_arrays.has_value();
                },
                [] {});
            return cached;
        }
        if (r.seeding.coherence) {
            r.nearest = std::move(r.seeding.nearest);
            r.coherence = std::move(r.seeding.coherence);
        } else {
            NearestLineOptions no;
            no.threads = r.options.threads;
            no.control = r.control;
            r.nearest = std::make_unique<NearestLineField>(grid, no);
            CoherenceOptions co;
            co.threads = r.options.threads;
            co.control = r.control;
            r.coherence = std::make_unique<CoherenceVolume>(r.field, grid, co);
            r.coherence->add_lines(*r.nearest, r.lines);
        }
        // What the views draw: coherence box-filtered over 3 x 3 x 3 sub-points where the
        // nearest line changes (core/coherence/display_coherence.h: no voxel stairs there).
        if (r.draws_coherence) {
            CoherenceOptions co;
            co.threads = r.options.threads;
            co.control = r.control;
            r.coherence_arrays =
                CoherenceArrays{grid, display_coherence(r.field, *r.nearest, *r.coherence, co),
                                r.nearest->distance()};
        }
        if (part == PipelinePart::Prepare && r.draws_coherence)
            save_coherence(coherence_cache, grid, r.coherence_arrays->coherence,
                           r.coherence_arrays->distance);
        return false;
    });
    if (cached) r.result.stages.back().why += " (cached: " + ck.hex() + ")";
    // Unless coherence.vti is written, the volume goes now, its statistics kept for the report
    // and what the views draw of it in coherence_arrays: at 512^3 the nearest-line field and the
    // coherence volume are 4 GB that the trace volume and the frames would otherwise be built
    // beside.
    if (!r.spec.output.coherence_vti) {
        if (r.coherence) r.coherence_stats = stats_at_target(r.spec, r.coherence.get());
        r.nearest.reset();
        r.coherence.reset();
        r.seeding.nearest.reset();
        r.seeding.coherence.reset();
    }
}

// A trace view's default camera frames what it draws, the lines' points grown by the tube's
// thickness (as ParaView's Reset Camera frames the visible data, not the domain);
// resolve_field_box framed the whole box before the lines existed. The points that lie in the
// box, in world coordinates like the spec's camera.
void frame_trace_cameras(PipelineRun& r) {
    RenderSpec& spec = r.spec;
    if (!std::any_of(spec.views.begin(), spec.views.end(), [](const ViewSpec& vs) {
            return vs.camera_default && vs.view.mode == RenderMode::Trace;
        }))
        return;
    const Box box = r.field.bounds();
    std::vector<Vec3> points;
    for (const Streamline& l : r.lines) {
        for (const StreamlinePoint& p : l.points) {
            if (box.contains(p.position)) points.push_back(p.position + r.shift);
        }
    }
    for (ViewSpec& vs : spec.views) {
        if (!vs.camera_default || vs.view.mode != RenderMode::Trace || points.empty()) continue;
        vs.view.camera = frame_points(points, vs.view.thickness, view_framing(spec, vs));
    }
}

// 4. Trace volume, on the trace grid over the field's box grown past its faces by the band.
void stage_trace_volume(PipelineRun& r) {
    const RenderSpec& spec = r.spec;
    std::tie(r.trace_grid, r.band) = trace_grid_and_band(spec, r.field.bounds());
    const VoxelGrid& trace_grid = r.trace_grid;
    Hasher tk;
    // What the trace volume and the empty-space grid are made from: the lines with points added
    // where a step turns (a tight spiral's steps drawn straight were a polygon in HD frames).
    if (r.need_trace) {
        r.drawn_lines = refine_for_drawing(r.lines, kDrawnTurnDeg);
        r.control.charge("lines", lines_bytes(r.drawn_lines));
    }
    // 2: the grid reaches past the box (render_grid); 3: |(U, V)| = d; 5: refine_for_drawing at
    // the angle that follows
    tk.add(std::string("trace/5"))
        .add(kDrawnTurnDeg)
        .add(r.lkey)
        .add(std::int64_t(trace_grid.dims.x))
        .add(std::int64_t(trace_grid.dims.y));
    tk.add(std::int64_t(trace_grid.dims.z)).add(r.band);
    r.tkey = tk.hex();
    const std::string trace_cache = r.cache_path("trace-" + r.tkey + ".bin");
    bool trace_cached = false;
    r.stage("trace_volume", r.need_trace,
            r.need_trace ? r.trace_why : "no view draws lines and trace.vti is not asked for", [&] {
                const std::uint64_t bytes = trace_grid.count() * TraceVolume::kBytesPerVoxel;
                auto load = [&] {
                    r.control.charge("trace volume", bytes);
                    if (auto cached = load_trace(trace_cache, trace_grid)) {
                        r.trace = std::move(*cached);
                        return true;
                    }
                    // The cached volume's charge, if it was not there: the build charges its own.
                    r.control.release(bytes);
                    return false;
                };
                auto build = [&] {
                    TraceVolumeOptions to;
                    to.band = r.band;
                    to.threads = r.options.threads;
                    to.control = r.control;
                    r.trace = build_trace_volume(r.drawn_lines, trace_grid, to);
                    if (r.use_cache) save_trace(trace_cache, r.trace);
                };
                trace_cached = r.cached_or_build(trace_cache, load, build);
                return trace_cached;
            });
    if (trace_cached) r.result.stages.back().why += " (cached: " + r.tkey + ")";
}

// Whether the normals stage makes the frames' binary16 trace volume first: when this process
// draws lit frames and writes no trace.vti, the float volume's l, U, V and line (16 of its 20
// bytes a voxel) can then go before the normals are made, since the gradient reads only d, so
// that no moment holds the float volume, the normals and the binary16 copy together (the HD
// job's peak, docs/performance.md "The whole HD job's memory"). The same bytes either way.
bool stage_binary16_early(const PipelineRun& r) {
    return r.need_trace && r.need_normals && r.need_frames &&
           r.in({PipelinePart::All, PipelinePart::Frames}) && !r.spec.output.trace_vti;
}

// 5. Normals: the trace volume's distance gradient (eq. 6), cached beside it.
void stage_normals(PipelineRun& r) {
    const std::string normals_cache = r.cache_path("normals-" + r.tkey + ".bin");
    bool normals_cached = false;
    const bool early = stage_binary16_early(r);
    r.stage("normals", r.need_trace && r.need_normals,
            r.need_normals ? "a view is lit (eq. 6)" : "no view is lit", [&] {
                if (early) {
                    // As stage_frames makes it (its frame unit, the trace voxel's smallest side).
                    TraceVolume& t = r.trace;
                    r.control.charge("normals", t.d.size() * 4 * sizeof(std::uint16_t));
                    r.trace16 = t.rgba16f(r.options.threads, min_component(r.trace_grid.spacing));
                    const std::uint64_t before = t.memory_bytes();
                    release(t.l);
                    release(t.u);
                    release(t.v);
                    release(t.line);
                    r.control.release(before - t.memory_bytes());
                }
                auto load = [&] {
                    auto cached = load_normals(normals_cache, 3 * r.trace_grid.count());
                    if (!cached) return false;
                    r.normals = std::move(*cached);
                    r.control.charge("normals", r.normals.size() * sizeof(float));  // as built
                    return true;
                };
                auto build = [&] {
                    r.normals = distance_gradient(r.trace, r.options.threads, r.control);
                    if (r.use_cache) save_normals(normals_cache, r.normals);
                };
                normals_cached = r.cached_or_build(normals_cache, load, build);
                return normals_cached;
            });
    if (normals_cached) r.result.stages.back().why += " (cached: " + r.tkey + ")";
    if (early) r.result.stages.back().why += "; the frames' binary16 trace volume made first";
}

void resolve_frame_range(PipelineRun& r) {
    r.total_frames = r.spec.animation.frames;
    r.first = 0;
    r.last = r.total_frames - 1;
    if (r.options.frames) {
        r.first = r.options.frames->first;
        r.last = r.options.frames->second;
        if (r.first < 0 || r.last >= r.total_frames || r.first > r.last) {
            throw Error(ErrorKind::InvalidArgument, "--frames",
                        std::to_string(r.first) + ":" + std::to_string(r.last) +
                            " is not within 0:" + std::to_string(r.total_frames - 1));
        }
    }
    r.frame_lo = r.first;
    r.frame_hi = r.last;
}

// 6. Frames.
void stage_frames(PipelineRun& r) {
    const RenderSpec& spec = r.spec;
    const PipelineOptions& options = r.options;
    bool run = r.need_frames;
    std::string why = r.need_frames ? "the spec has views and asks for PNG, EXR or a video"
                                    : "no frames asked for";
    if (run && !r.in({PipelinePart::All, PipelinePart::Frames})) {
        run = false;
        why = std::string(part_name(options.part)) + ": the frames tasks render them";
    }
    r.stage("frames", run, why, [&] {
        const bool need_trace = r.need_trace, need_normals = r.need_normals;
        const VoxelGrid& trace_grid = r.trace_grid;
        const TraceVolume& trace = r.trace;
        const Vec3 shift = r.shift;
        // The context, the views' shaders and appearances, once: a time animation's later
        // times draw with the first's.
        const bool first_call = !r.setup;
        if (first_call && r.frames_setup.valid()) {
            const auto t0 = Clock::now();
            r.setup = r.frames_setup.get();  // rethrows what failed there (an appearance file)
            r.setup->report.waited_seconds = seconds_since(t0);
        } else if (first_call) {
            r.setup = set_up_frames(spec.views, options,
                                    [&] { return variant_inputs(spec, r.field.bounds()); });
        }
        FramesSetup& setup = *r.setup;
        // The parts are the first frame's: later times' staging and uploads are not counted.
        FramesSetupReport later;
        FramesSetupReport& parts = first_call ? setup.report : later;
        GlContext* context = setup.context;
        Raycaster& raycaster = *setup.raycaster;
        const auto& appearances = setup.appearances;
        r.gl_backend = context->info().backend;
        r.gl_renderer = context->info().renderer;
        r.gl_version = context->info().version;
        r.gl_device = context->info().device;
        // What this stage holds, charged in the steps the estimate counts (estimate_memory):
        // the staging and the normals' texture now; GL's other copies once the normals are in
        // GL (and their CPU copy gone); the frame's buffers once the staging went. The binary16
        // copy the normals stage made is part of the staging.
        r.control.release(r.trace16.size() * sizeof(std::uint16_t));
        HeldCharge held(r.control), staging(r.control);
        const std::uint64_t vt = need_trace ? trace_grid.count() : 0;
        staging.charge("frames", vt * kTraceStagedBytesPerVoxel + vt / 8 * sizeof(float));
        if (need_normals) held.charge("frames", r.normals.size() * sizeof(float));
        const std::uint64_t trace_gl = vt * kTraceGlBytesPerVoxel + vt / 8 * sizeof(float);
        auto t0 = Clock::now();
        // GL works in trace voxels from the box's corner (RaycastVolumes::unit), so that
        // float32 and binary16 keep their precision at any origin and scale.
        // The coherence volume as drawn: the volume, or (a frames part) prepare's arrays of it.
        const VoxelGrid* coherence_grid = r.coherence_arrays ? &r.coherence_arrays->grid
                                          : r.coherence      ? &r.coherence->grid()
                                                             : nullptr;
        const std::vector<float>* coherence_values = r.coherence_arrays
                                                         ? &r.coherence_arrays->coherence
                                                     : r.coherence ? &r.coherence->coherence()
                                                                   : nullptr;
        const std::vector<float>* coherence_distance = r.coherence_arrays
                                                           ? &r.coherence_arrays->distance
                                                       : r.nearest ? &r.nearest->distance()
                                                                   : nullptr;
        const double frame_unit =
            min_component(need_trace ? trace_grid.spacing : coherence_grid->spacing);
        // Made by the normals stage already (stage_binary16_early), or here.
        std::vector<std::uint16_t> half = !r.trace16.empty() ? std::move(r.trace16)
                                          : need_trace ? trace.rgba16f(options.threads, frame_unit)
                                                       : std::vector<std::uint16_t>{};
        release(r.trace16);
        const float band = need_trace ? float(trace.band / frame_unit) : 0.0f;
        // GL draws from `half` and the normals from here on. Unless trace.vti is written, the
        // float volume (20 bytes a voxel) goes now, before the empty-space grid is built, and
        // the normals (12) once GL holds them (normals_uploaded below), so that no peak holds
        // them all (docs/performance.md, "The whole HD job's memory").
        const bool keep_trace = spec.output.trace_vti;
        if (need_trace && !keep_trace) {
            r.control.release(r.trace.memory_bytes());
            r.trace = TraceVolume{};
        }
        // The normals' memory and their charge go together (GL holds its own copy then).
        auto drop_normals = [&r] {
            r.control.release(r.normals.size() * sizeof(float));
            release(r.normals);
        };
        EmptySpaceVolume empty;
        if (need_trace)
            empty = build_empty_space(r.drawn_lines, trace_grid, 2, options.threads, r.control);
        // The trace volume's grid is the render grid; coherence is drawn from its own grid,
        // so a coherence-only scene uses the coherence grid. The coherence volume is
        // uploaded (and resampled) only for a view that shows it, not because automatic
        // seeding built it.
        RaycastVolumes rv;
        rv.grid = need_trace ? trace_grid : *coherence_grid;
        rv.unit = frame_unit;
        rv.threads = options.threads;
        std::exception_ptr refused;  // by the budget, inside set_volumes
        // Seam flags only for a carved appearance (arrows, particles): a pass over the volume.
        rv.seams = std::find(setup.carved.begin(), setup.carved.end(), true) != setup.carved.end();
        if (need_trace) {
            rv.trace = half.data();
            rv.normals = need_normals ? r.normals.data() : nullptr;
            // Gone once GL holds them (unless trace.vti is written), before the other volumes'
            // staging and GL copies are made: the upload's peak (docs/performance.md).
            if (need_normals && !keep_trace) {
                // Called inside set_volumes: a refusal is thrown once it returned.
                rv.normals_uploaded = [&] {
                    drop_normals();
                    try {
                        held.charge("frames", trace_gl);
                    } catch (...) {
                        refused = std::current_exception();
                    }
                };
            } else {
                held.charge("frames", trace_gl);
            }
            rv.empty_space = &empty;
            rv.band = band;
        }
        // Coherence is drawn from its own grid; a blend view interpolates it onto the trace
        // grid, clear (c = 1) beyond the field's box, where the trace grid reaches.
        std::vector<float> coherence_on_grid, distance_on_grid;
        if (r.draws_coherence) {
            held.charge("frames", rv.grid.count() * kCoherenceRenderBytesPerVoxel);
            if (*coherence_grid == rv.grid) {
                rv.coherence = coherence_values->data();
                rv.coherence_distance = coherence_distance->data();
            } else {
                coherence_on_grid =
                    resample_trilinear(*coherence_values, *coherence_grid, rv.grid, 1, r.control);
                distance_on_grid =
                    resample_trilinear(*coherence_distance, *coherence_grid, rv.grid, 0, r.control);
                rv.coherence = coherence_on_grid.data();
                rv.coherence_distance = distance_on_grid.data();
            }
        }
        parts.staging_seconds = seconds_since(t0);
        t0 = Clock::now();
        raycaster.set_volumes(rv);
        if (refused) std::rethrow_exception(refused);
        parts.upload_seconds = seconds_since(t0);
        release(half);
        empty = EmptySpaceVolume{};
        release(coherence_on_grid);
        release(distance_on_grid);
        if (!keep_trace) drop_normals();
        staging.release(staging.bytes());
        held.charge("frames",
                    std::uint64_t(spec.output.width) * spec.output.height * kFrameBytesPerPixel);
        fs::create_directories(r.out / "frames");
        const std::size_t work = std::size_t(r.frame_hi - r.frame_lo + 1) * spec.views.size();
        std::size_t done = 0;
        // Each view's appearance texture and its mip levels were made (or read) in
        // set_up_frames, on its thread; they are uploaded again only when the view changes.
        std::size_t bound = appearances.size();
        FrameWriter writer;
        for (int f = r.frame_lo; f <= r.frame_hi; ++f) {
            const std::vector<std::string> names = frame_files(spec, f);
            std::size_t next_name = 0;
            for (std::size_t vi = 0; vi < spec.views.size(); ++vi) {
                r.cancelled();
                const ViewSpec& vs = spec.views[vi];
                if (bound != vi) {
                    raycaster.set_appearance(*appearances[vi]);
                    bound = vi;
                }
                RaycastView v = vs.view;
                v.camera.eye = v.camera.eye - shift;
                v.camera.target = v.camera.target - shift;
                // n.(q + shift) + w >= 0 for the unit normal n.
                for (ClipPlane& c : v.clip_planes) c.offset += dot(normalize(c.normal), shift);
                const int axis = std::clamp(v.slice_axis, 0, 2);
                v.slice_position -= shift[axis];
                v.width = spec.output.width;
                v.height = spec.output.height;
                v.l_offset += f * spec.animation.l_offset_per_frame;
                if (spec.animation.orbit_deg_per_frame != 0)
                    v.camera = orbit(v.camera, f * spec.animation.orbit_deg_per_frame,
                                     spec.animation.orbit_axis);
                // Compiled ahead from the same views, grid and unit (set_up_frames); a
                // variant that was not is compiled here and named in the report all the same.
                const ShaderVariant variant =
                    shader_variant(v, setup.carved[vi], rv.grid, rv.unit);
                if (!raycaster.compiled(variant)) {
                    t0 = Clock::now();
                    raycaster.compile(variant);
                    parts.compile_seconds.emplace_back(shader_variant_name(variant),
                                                       seconds_since(t0));
                }
                t0 = Clock::now();
                const Image image = raycaster.render(v, r.control);
                if (parts.first_frame_seconds < 0) parts.first_frame_seconds = seconds_since(t0);
                // The module has loaded on its own thread since run_pipeline began.
                if (r.image_io_waited < 0) image_codec_module(&r.image_io_waited);
                if (spec.output.png || spec.output.video) {  // a video is encoded from them
                    const std::string& name = names[next_name++];
                    writer.write((r.out / name).string(), quantize_rgba8(image, options.threads));
                    r.result.files.push_back(name);
                }
                if (spec.output.exr) {
                    const std::string& name = names[next_name++];
                    write_exr((r.out / name).string(), image);
                    r.result.files.push_back(name);
                }
                r.report("frames", double(++done) / double(work));
            }
        }
        writer.wait();
        if (first_call) r.result.frames_setup = parts;
        return false;
    });
}

// The frames that no view's PNG is on disk for yet (a frame range's run, a finalize before
// every frames task ended): the videos wait for them.
std::vector<int> frames_missing_for_video(const PipelineRun& r) {
    std::vector<int> missing;
    for (int f = 0; f < r.total_frames; ++f) {
        if (r.in({PipelinePart::All}) && f >= r.first && f <= r.last) continue;  // just drawn
        for (const std::string& name : frame_files(r.spec, f)) {
            std::error_code ec;
            if (name.size() > 4 && name.compare(name.size() - 4, 4, ".png") == 0 &&
                !fs::is_regular_file(r.out / name, ec)) {
                missing.push_back(f);
                break;
            }
        }
    }
    return missing;
}

// The videos, one per view, from the PNG frames in OUT/frames (this run's, or those a frame
// range or the frames tasks left), each under a temporary name until complete; then the frame
// files the spec does not keep go.
void write_videos(PipelineRun& r) {
    const RenderSpec& spec = r.spec;
    const std::vector<int> missing = frames_missing_for_video(r);
    if (!missing.empty()) {
        const std::string which = "frames " + describe_frames(missing) + " of 0-" +
                                  std::to_string(r.total_frames - 1) + " are not in frames/";
        // Finalize is there to complete the job; a frame range may be one of several runs.
        if (r.in({PipelinePart::Finalize}))
            throw Error(ErrorKind::Io, "frames",
                        which +
                            ": the frames tasks did not all finish (the videos need every "
                            "frame)");
        r.videos_skipped = which + " yet: a run that draws them writes the videos";
        return;
    }
    HeldCharge held(r.control);
    held.charge("outputs",
                std::uint64_t(spec.output.width) * spec.output.height * kVideoBytesPerPixel);
    if (r.image_io_waited < 0) image_codec_module(&r.image_io_waited);  // to read the frames
    const std::vector<std::string> names = video_files(spec);
    const std::size_t work = names.size() * std::size_t(r.total_frames);
    std::size_t done = 0;
    for (std::size_t vi = 0; vi < names.size(); ++vi) {
        const double* bg = spec.views[vi].view.background;
        const VideoInfo info = write_video(
            (r.out / names[vi]).string(), r.total_frames, spec.output.width, spec.output.height,
            *spec.output.video, {bg[0], bg[1], bg[2]}, [&](int f) {
                r.cancelled();  // every frame: a long encode stops within one
                // This view's PNG: frame_files lists each view's PNG before its EXR.
                const std::vector<std::string> files = frame_files(spec, f);
                const std::string& name = files[vi * (files.size() / spec.views.size())];
                const std::string path = (r.out / name).string();
                Image image = read_image(path);
                if (image.width != spec.output.width || image.height != spec.output.height)
                    throw Error(ErrorKind::Format, path,
                                "is " + std::to_string(image.width) + " x " +
                                    std::to_string(image.height) + ", not the spec's " +
                                    std::to_string(spec.output.width) + " x " +
                                    std::to_string(spec.output.height) +
                                    " (a frame of another render in this folder?)");
                r.report("outputs", double(++done) / double(work));
                return image;
            });
        r.videos.push_back({names[vi], info});
        r.result.files.push_back(names[vi]);
    }
    // Every video is complete: the frames only they needed go.
    for (int f = 0; f < r.total_frames; ++f) {
        const std::vector<std::string> kept = frame_files(spec, f, FrameFiles::Kept);
        for (const std::string& name : frame_files(spec, f)) {
            if (std::find(kept.begin(), kept.end(), name) != kept.end()) continue;
            std::error_code ec;
            fs::remove(r.out / name, ec);
            auto& files = r.result.files;
            files.erase(std::remove(files.begin(), files.end(), name), files.end());
        }
    }
    std::error_code ec;
    if (fs::is_empty(r.out / "frames", ec)) fs::remove(r.out / "frames", ec);  // only videos
}

// 7. Artifacts.
void stage_outputs(PipelineRun& r) {
    const RenderSpec& spec = r.spec;
    const bool run = r.in({PipelinePart::All, PipelinePart::Finalize});
    r.stage("outputs", run,
            run ? std::string(spec.output.video ? "videos, " : "") +
                      "lines, volumes and report.json"
                : std::string(part_name(r.options.part)) + ": the finalize job writes them",
            [&] {
                // A time animation wrote them per time (write_time_outputs).
                const bool per_time = spec.animation.animates_time();
                if (spec.output.lines_vtk && !per_time) {
                    std::vector<Streamline> world = r.lines;  // back to world coordinates
                    translate(&world, r.shift);
                    write_streamlines_vtk((r.out / "lines.vtk").string(), world);
                    r.result.files.push_back("lines.vtk");
                }
                if (spec.output.coherence_vti && r.coherence && !per_time) {
                    write_coherence_vti((r.out / "coherence.vti").string(), *r.nearest,
                                        *r.coherence, r.shift);
                    r.result.files.push_back("coherence.vti");
                }
                if (spec.output.trace_vti && r.need_trace && !per_time) {
                    write_trace_volume_vti((r.out / "trace.vti").string(), r.trace,
                                           r.normals.empty() ? nullptr : &r.normals, r.shift);
                    r.result.files.push_back("trace.vti");
                }
                if (spec.output.video && r.need_frames) write_videos(r);
                return false;
            });
    if (!r.videos_skipped.empty()) r.result.stages.back().why += "; no videos: " + r.videos_skipped;
}

// The report: what ran and why, what it held, what the lines and volumes came to.
void write_report(PipelineRun& r) {
    const RenderSpec& spec = r.spec;
    const PipelineOptions& options = r.options;
    PipelineResult& result = r.result;
    const VectorField& field = r.field;
    nlohmann::ordered_json j;
    j["tracevol"] = {{"version", "0.1.0"}, {"report", 1}};
    if (options.part != PipelinePart::All) j["part"] = part_name(options.part);
    j["spec"] = resolved_spec_json(spec);  // with every default and the box-dependent ones
    j["gl"] = {{"backend", r.gl_backend},
               {"renderer", r.gl_renderer},
               {"version", r.gl_version},
               {"device", r.gl_device}};
    // Modules relative to the executable's folder ("libtracevol_image_oiio.so", or
    // "../lib/tracevol/..."): which copy it was, and no server path in a client's report.
    std::error_code ec;
    const fs::path exe_dir = fs::read_symlink("/proc/self/exe", ec).parent_path();
    auto module_name = [&](const std::string& path) {
        return ec ? fs::path(path).filename().string()
                  : fs::path(path).lexically_relative(exe_dir).string();
    };
    // The image module (OpenImageIO): what its load cost on its own thread, and how long the
    // first frame's write (or a video's first read) waited for it; null when this run wrote
    // and read no frame.
    if (r.image_io_waited >= 0) {
        const ImageModuleLoad m = image_module_load();
        j["image_io"] = {{"module", module_name(m.path)},
                         {"library", m.library},
                         {"load_seconds", m.load_seconds},
                         {"frames_waited_seconds", r.image_io_waited}};
    } else {
        j["image_io"] = nullptr;
    }
    // What the reader made of the file: cell data averaged, points masked, a 2-D plane.
    j["field"] = {
        {"dims", {field.dims().x, field.dims().y, field.dims().z}},
        {"flat_axis", r.flat_axis >= 0 ? nlohmann::ordered_json(std::string(1, "xyz"[r.flat_axis]))
                                       : nlohmann::ordered_json(nullptr)},
        {"invalid_samples", field.stats().invalid_count},
        {"notes", field.notes()}};
    // A series: its steps (file names, not paths) and times; a time animation: each frame time.
    if (r.series) {
        auto& tj = j["time"] = nlohmann::ordered_json::object();
        auto& steps = tj["steps"] = nlohmann::ordered_json::array();
        for (const SeriesStep& st : spec.field.steps) {
            const std::string name =
                is_builtin_name(st.source) ? st.source : fs::path(st.source).filename().string();
            steps.push_back({{"source", name}, {"time", st.time}});
        }
        tj["steps_read"] = r.series->reads();
        tj["frames"] = r.times;
    }
    auto& st = j["stages"] = nlohmann::ordered_json::array();
    bool parts_given = false;  // a time animation's first frames stage has them
    for (const StageReport& s : result.stages) {
        auto& o =
            st.emplace_back(nlohmann::ordered_json{{"name", s.name},
                                                   {"run", s.run},
                                                   {"cached", s.cached},
                                                   {"why", s.why},
                                                   {"seconds", s.seconds},
                                                   {"memory_bytes", s.memory_bytes},
                                                   {"peak_memory_bytes", s.peak_memory_bytes}});
        if (s.time) o["time"] = *s.time;
        if (options.process_rss) o["process_peak_rss_bytes"] = s.process_peak_rss_bytes;
        if (s.name == "frames" && s.run && !parts_given) {
            parts_given = true;
            const FramesSetupReport& f = result.frames_setup;
            auto compile = nlohmann::ordered_json::array();
            for (const auto& [variant, seconds] : f.compile_seconds)
                compile.push_back({{"variant", variant}, {"seconds", seconds}});
            o["parts"] = {{"context_seconds", f.context_seconds},
                          {"context_on_thread", f.context_on_thread},
                          {"waited_seconds", f.waited_seconds},
                          {"shader_cache", {{"folder", f.shader_cache},
                                            {"files_before", f.shader_cache_files},
                                            {"warm", f.shader_cache_files > 0}}},
                          {"compile", compile},
                          {"appearance_seconds", f.appearance_seconds},
                          {"staging_seconds", f.staging_seconds},
                          {"upload_seconds", f.upload_seconds},
                          {"first_frame_seconds", f.first_frame_seconds}};
        }
    }
    j["memory_estimate_bytes"] = r.estimate.peak();
    j["memory"] = {
        {"limit_bytes", options.memory_limit},
        {"peak_bytes", r.budget.peak_since_start()},
        {"estimate",
         {{"peak_stage", r.estimate.peak_stage() ? r.estimate.peak_stage()->name : "none"},
          {"field", r.estimate.field},
          {"lines", r.estimate.lines},
          {"seeding", r.estimate.seeding},
          {"drawn_lines", r.estimate.drawn_lines},
          {"coherence", r.estimate.coherence},
          {"trace_volume", r.estimate.trace_volume},
          {"normals", r.estimate.normals},
          {"frames", r.estimate.frames},
          {"video", r.estimate.video}}}};
    std::map<std::string, int> reasons;
    std::int64_t steps = 0, rejected = 0, evals = 0;
    std::size_t points = 0;
    // A time animation's pathlines: the lines traced, not the last frame's cut of them.
    for (const Streamline& l : r.pathlines.empty() ? r.lines : r.pathlines) {
        ++reasons[std::string(to_string(l.begin_reason))];
        ++reasons[std::string(to_string(l.end_reason))];
        steps += l.steps_backward + l.steps_forward;
        rejected += l.rejected_steps;
        evals += l.field_evals;
        points += l.points.size();
    }
    const IntegrationOptions& io = spec.lines.source == LinesSource::Automatic
                                       ? spec.lines.seeding.integration
                                       : spec.lines.integration;
    j["integration"] = {{"lines", r.pathlines.empty() ? r.lines.size() : r.pathlines.size()},
                        {"points", points},
                        {"accepted_steps", steps},
                        {"rejected_steps", rejected},
                        {"field_evaluations", evals},
                        {"terminations", reasons},
                        {"integrator", std::string(to_string(io.integrator))},
                        // Per-step error bound the controller held (DP5(4)), in world units.
                        {"local_error_bound", io.abs_tolerance * min_component(field.cell_size())}};
    const nlohmann::ordered_json sections =
        seeding_sections(spec, r.seeding, coherence_stats_now(r));
    if (sections.contains("seeding")) {
        j["seeding"] = sections["seeding"];
    } else if (r.cached_seeding) {
        j["seeding"] = (*r.cached_seeding)["seeding"];
        j["seeding"]["cached"] = true;
    }
    if (sections.contains("coherence"))
        j["coherence"] = sections["coherence"];
    else if (r.cached_seeding)
        j["coherence"] = (*r.cached_seeding)["coherence"];
    const Box field_box = field.bounds();
    for (const SpecError& w : spec_warnings(spec, &field_box))
        result.warnings.push_back(w.to_string());
    j["warnings"] = result.warnings;
    auto& views = j["views"] = nlohmann::ordered_json::array();
    for (const ViewSpec& v : spec.views)
        views.push_back({{"name", v.name}, {"mode", std::string(to_string(v.view.mode))}});
    j["frames"] = {{"first", r.first}, {"last", r.last}, {"of", r.total_frames}};
    // The videos (docs/spec.md, "The report"), and the video module's load (null: none written).
    auto& videos = j["videos"] = nlohmann::ordered_json::array();
    for (std::size_t vi = 0; vi < r.videos.size(); ++vi) {
        const auto& [path, v] = r.videos[vi];
        auto& e = videos.emplace_back(nlohmann::ordered_json{
            {"path", path},
            {"view", spec.views[vi].name},
            {"format", to_string(spec.output.video->format)},
            {"codec", v.codec},
            {"encoder", v.encoder},
            {"frames", v.frames},
            {"fps", v.rate.value()},
            {"frame_rate", std::to_string(v.rate.num) + "/" + std::to_string(v.rate.den)},
            {"width", v.width},
            {"height", v.height},
            {"padded", v.padded},
            {"quality", spec.output.video->quality},
            {"bytes", v.bytes}});
        if (v.crf >= 0) e["crf"] = v.crf;
        if (v.qscale >= 0) e["qscale"] = v.qscale;
    }
    if (!r.videos_skipped.empty()) j["videos_skipped"] = r.videos_skipped;
    if (!r.videos.empty()) {
        const VideoModuleLoad m = video_module_load();
        j["video_io"] = {{"module", module_name(m.path)},
                         {"library", m.library},
                         {"load_seconds", m.load_seconds}};
    } else {
        j["video_io"] = nullptr;
    }
    j["files"] = result.files;
    j["seconds"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - r.t_start).count();
    result.report_json = json_text(j, 2) + "\n";
    const std::string path =
        options.report_path.empty() ? (r.out / "report.json").string() : options.report_path;
    write_file_atomically(path, [&](std::ostream& o) { o << result.report_json; });
    if (options.report_path.empty()) result.files.push_back("report.json");
}

// --- time animations -------------------------------------------------------------------------

std::string time_text(double t) {
    char buf[32];
    const auto end = std::to_chars(buf, buf + sizeof buf, t).ptr;
    return std::string(buf, end);
}

// The field at a frame's time: the series' steps around it, linear in time, made into the
// field stage_field made of the first (a slab for a 2-D field, at the box's corner).
void field_at_time(PipelineRun& r, double t) {
    const StepInterval iv = r.series->interval_at(t);
    r.field_id = series_time_key(r.step_keys, iv);
    if (r.field_time && *r.field_time == t) return;
    const std::string lo = std::to_string(iv.lo), hi = std::to_string(iv.hi);
    const std::string why = iv.lo == iv.hi || iv.weight == 0 ? "step " + lo
                            : iv.weight == 1
                                ? "step " + hi
                                : "steps " + lo + " and " + hi + ", linear in time (weight " +
                                      time_text(iv.weight) + ")";
    r.stage("field", true, why, [&] {
        r.field = VectorField();  // two steps and one field at a time
        VectorField f = r.series->field_at(t);
        if (r.flat_axis >= 0) f = slab_of_flat_field(f);
        f.move_to_local_frame();  // the same corner at every time: one grid
        r.field = std::move(f);
        r.field_time = t;
        return false;
    });
}

bool seed_less(const Vec3& a, const Vec3& b) {
    return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
}

// What the report says of one time: its frames, steps, lines and, for automatic seeding, the
// lines kept from the previous time (those through one of its seeds), added and dropped, and
// the coherence reached.
nlohmann::ordered_json time_entry(const PipelineRun& r, int f, int g, double t) {
    const StepInterval iv = r.series->interval_at(t);
    // Pathlines: those drawn at t (released, or a backward line's part before the release).
    const std::size_t lines =
        time_pathlines(r.spec)
            ? std::size_t(std::count_if(r.lines.begin(), r.lines.end(),
                                        [](const Streamline& l) { return !l.points.empty(); }))
            : r.lines.size();
    nlohmann::ordered_json e = {{"time", t},
                                {"frames", {f, g}},
                                {"steps", {iv.lo, iv.hi}},
                                {"weight", iv.weight},
                                {"lines", lines}};
    if (r.spec.lines.source != LinesSource::Automatic) return e;
    std::vector<Vec3> previous = r.previous_seeds;
    std::sort(previous.begin(), previous.end(), seed_less);
    std::size_t kept = 0;
    for (const Streamline& l : r.lines)
        kept += std::binary_search(previous.begin(), previous.end(), l.seed, seed_less);
    e["kept"] = kept;
    e["added"] = r.lines.size() - kept;
    e["dropped"] = r.has_previous ? r.previous_seeds.size() - kept : 0;
    if (r.temporal_drops) {
        e["dropped_because"] = {{"died", (*r.temporal_drops)[0]},
                                {"merged", (*r.temporal_drops)[1]},
                                {"max_lines", (*r.temporal_drops)[2]}};
    }
    e["target"] = seeding_target(r.spec);
    if (!r.seeding.iterations.empty()) {
        e["coherence"] = r.seeding.iterations.back().mean_coherence;
        e["stop"] = std::string(to_string(r.seeding.stop));
    } else if (r.cached_seeding) {
        e["coherence"] = (*r.cached_seeding)["seeding"].value("reached", 0.0);
        e["stop"] = (*r.cached_seeding)["seeding"].value("stop", std::string());
    }
    return e;
}

// The number of a time's files: its first frame's.
std::string time_file(const std::string& kind, int frame, const char* ext) {
    char name[64];
    std::snprintf(name, sizeof name, "%s/%s_%04d%s", kind.c_str(), kind.c_str(), frame, ext);
    return name;
}

// lines.vtk, coherence.vti and trace.vti of one time: lines/lines_NNNN.vtk (ParaView opens the
// numbered files as one series), coherence/coherence_NNNN.vti, trace/trace_NNNN.vti, NNNN the
// time's first frame.
void write_time_outputs(PipelineRun& r, int frame, double t) {
    const RenderSpec& spec = r.spec;
    auto add = [&](const std::string& kind, const std::string& name) {
        r.result.files.push_back(name);
        r.time_outputs[kind].push_back({t, name});
    };
    if (spec.output.lines_vtk) {
        fs::create_directories(r.out / "lines");
        std::vector<Streamline> world = r.lines;
        translate(&world, r.shift);
        const std::string name = time_file("lines", frame, ".vtk");
        write_streamlines_vtk((r.out / name).string(), world);
        add("lines", name);
    }
    if (spec.output.coherence_vti && r.coherence) {
        fs::create_directories(r.out / "coherence");
        const std::string name = time_file("coherence", frame, ".vti");
        write_coherence_vti((r.out / name).string(), *r.nearest, *r.coherence, r.shift);
        add("coherence", name);
    }
    if (spec.output.trace_vti && r.need_trace) {
        fs::create_directories(r.out / "trace");
        const std::string name = time_file("trace", frame, ".vti");
        write_trace_volume_vti((r.out / name).string(), r.trace,
                               r.normals.empty() ? nullptr : &r.normals, r.shift);
        add("trace", name);
    }
}

// A ParaView collection (.pvd) of each time's .vti files, with their times: coherence.pvd,
// trace.pvd. (ParaView's .pvd reads XML datasets only; the legacy lines_NNNN.vtk open as a
// numbered file series, their times in report.json.)
void write_time_collections(PipelineRun& r) {
    for (const char* kind : {"coherence", "trace"}) {
        const auto it = r.time_outputs.find(kind);
        if (it == r.time_outputs.end()) continue;
        const std::string name = std::string(kind) + ".pvd";
        write_file_atomically((r.out / name).string(), [&](std::ostream& o) {
            o << "<?xml version=\"1.0\"?>\n"
                 "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
                 "  <Collection>\n";
            for (const auto& [t, file] : it->second)
                o << "    <DataSet timestep=\"" << time_text(t)
                  << "\" group=\"\" part=\"0\" file=\"" << file << "\"/>\n";
            o << "  </Collection>\n</VTKFile>\n";
        });
        r.result.files.push_back(name);
    }
}

// The pathlines as the frame at time t shows them (cut_pathline): each line swept from its
// release up to t, the lines in the order traced (one before its release has no points, so
// the others keep their index). The cut's key, the whole lines' and t, keys its volumes.
void cut_pathlines_at(PipelineRun& r, double t) {
    const double release = *r.spec.lines.release_time;
    r.stage("lines", true,
            "the pathlines (traced once, " + r.pathlines_key + ") from their release at " +
                time_text(release) + " up to the frame's time",
            [&] {
                r.lines.clear();
                r.lines.reserve(r.pathlines.size());
                for (const Streamline& l : r.pathlines)
                    r.lines.push_back(cut_pathline(l, release, t));
                r.control.charge("lines", lines_bytes(r.lines));
                return false;
            });
    Hasher h;
    h.add(std::string("pathlines-cut/1")).add(r.pathlines_key).add(t);
    r.lkey = h.hex();
}

// What one time held, dropped before the next (its seeds kept for temporal seeding): the
// budget goes back to what the series itself holds.
void end_time(PipelineRun& r, std::uint64_t base) {
    r.lines.clear();
    r.lines.shrink_to_fit();
    r.drawn_lines.clear();
    r.drawn_lines.shrink_to_fit();
    // Pathlines seeded once, before the first time: their seeding's report stays.
    if (!time_pathlines(r.spec)) r.seeding = SeedingResult{};
    r.nearest.reset();
    r.coherence.reset();
    r.coherence_stats.reset();
    r.coherence_arrays.reset();
    r.trace = TraceVolume{};
    release(r.normals);
    release(r.trace16);
    r.temporal_drops.reset();
    r.cached_seeding.reset();
    const std::uint64_t used = r.budget.used();
    if (used > base) r.budget.release(used - base);
}

// A time animation: per frame time, the field at that time, its lines (seeded from the previous
// time's under temporal coherence), its volumes, its frames and its outputs. Prepare seeds every
// time (a chain from the first under temporal coherence); frames and finalize read each time's
// lines from the cache and build its volumes themselves; a frame range of a full run seeds the
// times before it too, so that its lines are those of the whole animation.
void run_time_animation(PipelineRun& r) {
    const RenderSpec& spec = r.spec;
    resolve_frame_range(r);
    const std::vector<double>& ft = spec.animation.frame_times;
    const PipelinePart part = r.options.part;
    int lo = r.first, hi = r.last;
    if (part == PipelinePart::Prepare || part == PipelinePart::Finalize) {
        lo = 0;
        hi = r.total_frames - 1;
    }
    const int start = temporal_chain(spec) && part == PipelinePart::All ? 0 : lo;
    const bool renders = r.in({PipelinePart::All, PipelinePart::Frames});
    const bool writes = r.in({PipelinePart::All, PipelinePart::Finalize});
    const bool pathlines = time_pathlines(spec);
    if (pathlines) {
        // Once, over the whole animation's times, whatever frames this part draws: a frame
        // range cuts the lines a full run cuts.
        stage_lines(r);
        r.pathlines = std::move(r.lines);
        r.lines.clear();
        r.pathlines_key = r.lkey;
    }
    // Only coherence looks at the field at a frame's time when the lines are pathlines.
    const bool field_per_time = !pathlines || (r.need_coherence && !r.coherence_for_seeding_only &&
                                               part != PipelinePart::Prepare);
    const std::uint64_t base = r.budget.used();
    if (temporal_chain(spec) && start > 0) {
        // A part that reads prepare's lines: the chain of keys up to its first time, and the
        // seeds of the time before it (for the lines kept, added and dropped).
        for (int f = 0; f < start; ++f) {
            if (f > 0 && ft[f] == ft[f - 1]) continue;
            r.field_id = series_time_key(r.step_keys, r.series->interval_at(ft[f]));
            r.lkey = current_lines_key(r);
            r.previous_lkey = r.lkey;
            r.has_previous = true;
        }
        if (auto before = load_lines(r.cache_path("lines-" + r.lkey + ".bin"))) {
            for (const Streamline& l : *before) r.previous_seeds.push_back(l.seed);
        }
    }
    for (int f = start; f <= hi;) {
        int g = f;  // the frames at this time
        while (g < hi && ft[g + 1] == ft[f]) ++g;
        const double t = ft[f];
        r.time = t;
        r.cancelled();
        if (field_per_time) field_at_time(r, t);
        if (pathlines)
            cut_pathlines_at(r, t);
        else
            stage_lines(r);
        nlohmann::ordered_json entry = time_entry(r, f, g, t);
        if (g >= lo && part != PipelinePart::Prepare) {
            r.time_volumes = true;
            if (part != PipelinePart::Finalize || spec.output.coherence_vti) stage_coherence(r);
            if (part != PipelinePart::Finalize || spec.output.trace_vti) {
                stage_trace_volume(r);
                stage_normals(r);
            }
            r.time_volumes = false;
            if (renders) {
                r.frame_lo = std::max(f, lo);
                r.frame_hi = g;
                stage_frames(r);
            }
            if (writes) write_time_outputs(r, f, t);
            if (!entry.contains("coherence"))
                if (const auto stats = coherence_stats_now(r)) entry["coherence"] = stats->mean;
        }
        r.times.push_back(entry);
        r.previous_seeds.clear();
        for (const Streamline& l : r.lines) r.previous_seeds.push_back(l.seed);
        r.previous_lkey = r.lkey;
        r.has_previous = true;
        f = g + 1;
        if (f <= hi) end_time(r, base);  // the last time's state stays for the report
    }
    r.time.reset();
    if (writes) write_time_collections(r);
}

}  // namespace

namespace {
// "frame_0007" with one view, else "frame_0007_NAME" (the view's index where it has no name);
// f < 0 gives the view's suffix alone ("" or "_NAME").
std::string frame_stem(const RenderSpec& spec, int f, std::size_t vi) {
    const ViewSpec& vs = spec.views[vi];
    const std::string suffix =
        spec.views.size() == 1 ? "" : "_" + (vs.name.empty() ? std::to_string(vi) : vs.name);
    if (f < 0) return suffix;
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04d", f);
    return name + suffix;
}
}  // namespace

std::vector<std::string> frame_files(const RenderSpec& spec, int f, FrameFiles which) {
    const OutputSpec& o = spec.output;
    const bool kept = which == FrameFiles::Kept;
    const bool png = kept ? o.png && o.frames : o.png || o.video.has_value();
    const bool exr = kept ? o.exr && o.frames : o.exr;
    std::vector<std::string> files;
    for (std::size_t vi = 0; vi < spec.views.size(); ++vi) {
        const std::string name = "frames/" + frame_stem(spec, f, vi);
        if (png) files.push_back(name + ".png");
        if (exr) files.push_back(name + ".exr");
    }
    return files;
}

std::vector<std::string> video_files(const RenderSpec& spec) {
    std::vector<std::string> files;
    if (!spec.output.video) return files;
    for (std::size_t vi = 0; vi < spec.views.size(); ++vi)
        files.push_back("video" + frame_stem(spec, -1, vi) +
                        video_extension(spec.output.video->format));
    return files;
}

PipelineResult run_pipeline(const RenderSpec& input, const PipelineOptions& options) {
    // A bad backend name fails the job now, not after the stages before the frames.
    const bool renders = options.part == PipelinePart::All || options.part == PipelinePart::Frames;
    if (!options.gl_context && renders) resolve_gl_backend(options.backend);
    if (options.part != PipelinePart::All && options.cache_dir.empty()) {
        throw Error(ErrorKind::InvalidArgument, "--part",
                    std::string(part_name(options.part)) +
                        " needs a cache folder: the parts share their artifacts through it");
    }
    // OpenImageIO's ~260 libraries load on their own thread while the CPU stages run (a
    // missing module fails the job now); the server's later jobs find it loaded. A job that
    // fails before its frames still waits for the load on its way out (image_io_module.h):
    // declared before r, this waits after r's frames setup thread, which may start the load,
    // has ended.
    const ImageIoLoadWait wait_for_the_load;
    PipelineRun r(input, options);
    plan_stages(r);
    const bool encodes =
        r.need_frames && r.spec.output.video &&
        (options.part == PipelinePart::All || options.part == PipelinePart::Finalize);
    // The GL context and the views' shaders on a thread of their own while the CPU stages run.
    // A caller's context is current on the caller's thread: made ready in the frames stage.
    const bool setup_on_thread = r.need_frames && renders && !options.gl_context;
    // The CPU stages' workers start before the module's load holds the loader's lock.
    start_parallel_workers(options.threads);
    if (r.need_frames && (renders || encodes)) {
        // Made beside the module's load, the context's own dlopen calls (Mesa's driver,
        // libLLVM) wait for the loader's lock between the module's libraries: 0.05 s alone,
        // up to 0.36 s beside it (docs/performance.md). So that thread starts the load once
        // its context exists.
        if (setup_on_thread)
            image_module_path();
        else
            start_image_io_load();
    }
    if (encodes) video_module_path();  // a missing video module fails the job now, too
    // The shader variants wait for the field's box (shader_variant): promised once the field
    // stage resolved it. Declared after r, so that a job that fails before breaks the promise
    // before r's frames setup thread is waited for.
    std::promise<VariantInputs> variants;
    if (setup_on_thread)
        r.frames_setup =
            set_up_frames_async(input.views, options, variants.get_future().share(), true);
    r.out = fs::path(options.out_dir);
    remove_stale_temporaries(r.out);
    r.use_cache = !options.cache_dir.empty();
    if (r.use_cache) fs::create_directories(options.cache_dir);

    stage_field(r);
    if (setup_on_thread) variants.set_value(variant_inputs(r.spec, r.field.bounds()));
    if (r.spec.animation.animates_time()) {
        // Per frame time; the default camera frames the box, the same at every time.
        run_time_animation(r);
    } else {
        stage_lines(r);
        stage_coherence(r);
        frame_trace_cameras(r);
        stage_trace_volume(r);
        stage_normals(r);
    }
    // Not while other parts of the same job read the cache: the parts' cache is the job's own.
    if (r.use_cache && options.part == PipelinePart::All)
        trim_cache(options.cache_dir, options.cache_limit);
    if (!r.spec.animation.animates_time()) {
        resolve_frame_range(r);
        stage_frames(r);
    }
    stage_outputs(r);
    write_report(r);
    return std::move(r.result);
}

}  // namespace tracevol
