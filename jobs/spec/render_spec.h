// The render spec (version 1): what a `tracevol render` job computes and draws, as plain
// structs with every default filled in. jobs/spec/spec_json.h reads it from JSON (rejecting
// unknown keys and out-of-range values with their JSON pointer, all at once) and writes the
// resolved spec back. Depends on the core option structs.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/appearance/appearance_texture.h"
#include "core/field/field_series.h"
#include "core/field/readers/field_reader.h"
#include "core/math/camera.h"
#include "core/render/raycaster.h"
#include "core/seeding/coherence_seeder.h"
#include "core/streamline/streamline.h"
#include "core/video/video_writer.h"

namespace tracevol {

// A length as a spec gives it (docs/spec.md, "Lengths"): world units, a percentage of the
// diagonal of the field's box, voxels of the volume the key is about (the smallest spacing of
// the trace or coherence volume), or cells of the field's grid (its smallest spacing).
// resolve_field_box() turns each into world units once the box is known.
enum class LengthUnit { World, Percent, Voxels, Cells };

struct Length {
    double value = 0;
    LengthUnit unit = LengthUnit::World;
    bool operator==(const Length&) const = default;
};

struct FieldSpec {
    // A file path or builtin:NAME[:N]. For a series of files, empty until
    // resolve_field_series() found the steps, then the first step's file.
    std::string source = "builtin:tornado:64";
    std::string array;  // for files with several vector arrays
    std::uint64_t max_memory = kDefaultMemoryLimit;
    // The uniform grid curvilinear and unstructured files are resampled onto.
    ResampleOptions resample;
    // A time series (field.series: a glob, a list of files or a .pvd; or a builtin source
    // with field.times); kind None for one field. Every step is read with the keys above.
    SeriesSource series;
    // The steps, files and times, once resolve_field_series() found them; empty before.
    std::vector<SeriesStep> steps;
    bool is_series() const { return series.kind != SeriesKind::None; }
};

enum class LinesSource {
    Automatic,  // the coherence seeding loop (seeding options below)
    Seeds,      // trace the given seed points
    File,       // read a VTK POLYDATA file of lines (as `tracevol trace` writes)
    Pathlines,  // trace pathlines, dx/dt = v(x, t), from the seeds or from automatic seeds
};

// The spec's seeding defaults: the core's, with coverage up to 8 lines (docs/spec.md), so
// that the minimal spec shows a flow that one line already represents.
inline SeedingOptions spec_seeding_defaults() {
    SeedingOptions s;
    s.min_lines = 8;
    return s;
}

// How automatic seeding goes from one frame time of a time animation to the next.
enum class TemporalSeeding {
    Coherent,     // from the previous time's seeds, retraced; lines that merged or died
                  // dropped, lines added until the target is met (docs/spec.md)
    Independent,  // each time seeded anew
};

struct LinesSpec {
    LinesSource source = LinesSource::Automatic;
    TemporalSeeding temporal = TemporalSeeding::Coherent;  // automatic, time animations
    // Automatic (and Pathlines without seeds): theta, K, budgets...; seeding.integration is
    // used.
    SeedingOptions seeding = spec_seeding_defaults();
    std::vector<Vec3> seeds;  // Seeds; Pathlines: where particles are released (empty: seeded
                              // automatically in the field at the release time)
    std::string file;         // File
    // Seeds and Pathlines (and Automatic, copied into seeding.integration).
    IntegrationOptions integration;
    // integration.max_length as given; 0 world units means ten times the box diagonal.
    Length max_length{0, LengthUnit::World};
    // Pathlines: when the particles are released (unset: the start of the field's time range,
    // 0 for a steady field) and how long each direction runs (unset: to the end of the range).
    std::optional<double> release_time;
    std::optional<double> duration;
};

// The coherence seeding loop runs: automatic lines, or pathlines from automatic seeds.
inline bool lines_seed_automatically(const LinesSpec& l) {
    return l.source == LinesSource::Automatic ||
           (l.source == LinesSource::Pathlines && l.seeds.empty());
}

struct VolumesSpec {
    // Voxels per axis of the coherence and trace volumes over the field's box; 0 = the field's
    // own grid for coherence, 128 along the longest axis for the trace volume. A single number
    // N (the *_longest flag) is the longest axis: resolve_field_box() gives the others from the
    // box so that voxels stay (nearly) cubic.
    Dims coherence{0, 0, 0};
    Dims trace{128, 128, 128};
    bool coherence_longest = false;
    bool trace_longest = true;
};

struct AppearanceSpec {
    Appearance builtin = Appearance::Strips;
    std::string file;         // a raw RGBA8 or NRRD texture instead of the builtin
    Dims file_dims{0, 0, 0};  // raw: required; NRRD: from the header, 0 unless the spec gives it
};

struct ViewSpec {
    std::string name;  // used in frame file names when there are several views
    RaycastView view;  // camera, mode, thickness, fade, halo, lighting, clipping, background...
    // False: the pipeline uses default_camera(field box) instead of view.camera.
    bool camera_given = false;
    // True once resolve_field_box() filled the camera (framing the box): a trace view's
    // pipeline then frames the lines' bounds instead, once they exist.
    bool camera_default = false;
    // False when a coherence slice left its position out: the pipeline uses the centre of the
    // field's box along view.slice_axis (resolve_field_box() in spec_json.h fills both).
    bool slice_position_given = false;
    // A position given as "N%" of the box along the axis (0 its low face, 100 its high one),
    // until resolve_field_box() turns it into slice_position; negative when not given so.
    double slice_position_percent = -1;
    AppearanceSpec appearance;
    // The lengths as given (view holds their world values once resolve_field_box() ran):
    // thickness and fade in trace voxels by default, distance_scale a share of the diagonal.
    Length thickness{1.25, LengthUnit::Voxels};
    Length fade{0.625, LengthUnit::Voxels};
    Length distance_scale{5, LengthUnit::Percent};
    // One per clip plane: a world offset keeps n.p + offset >= 0; a relative one is measured
    // from the box's centre, n.(p - centre) + offset >= 0.
    std::vector<Length> clip_offsets;
    bool lengths_resolved = false;
};

// animation.time: which times of a series the frames show.
enum class TimeMode {
    None,   // every frame at the field's time (a series: its first step)
    Steps,  // the series' step times, frames_per_step frames per step interval
    Range,  // [time_from, time_to]: cut at the step times inside, frames_per_step per piece,
            // or `frames` evenly spaced when frames is given
};

struct AnimationSpec {
    int frames = 1;
    double l_offset_per_frame = 0;   // added to the views' l_offset at each frame
    double orbit_deg_per_frame = 0;  // the camera turns about orbit_axis through its target
    Vec3 orbit_axis{0, 0, 1};
    TimeMode time = TimeMode::None;
    double time_from = 0, time_to = 0;
    int frames_per_step = 1;
    bool frames_given = false;  // animation.frames was in the spec
    // Each frame's time, once resolve_field_series() ran (then frames == its size); empty for
    // TimeMode::None.
    std::vector<double> frame_times;
    bool animates_time() const { return time != TimeMode::None; }
};

struct OutputSpec {
    bool png = true;
    bool exr = false;
    int width = 640, height = 480;  // every view's frame size
    // One video per view, encoded from the PNG frames in the outputs stage.
    std::optional<VideoSettings> video;
    // False (with a video): no frame file is kept, only the videos.
    bool frames = true;
    bool lines_vtk = false;
    bool coherence_vti = false;
    bool trace_vti = false;
};

struct RenderSpec {
    int version = 1;
    FieldSpec field;
    LinesSpec lines;
    VolumesSpec volumes;
    std::vector<ViewSpec> views{ViewSpec{}};
    AnimationSpec animation;
    OutputSpec output;
};

}  // namespace tracevol
