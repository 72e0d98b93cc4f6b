// The render spec's JSON edge (version 1, docs/spec.md): JSON text or a parsed document to the
// plain structs of render_spec.h with every default filled, and back as the resolved spec.
// Unknown keys, keys that have no effect under the chosen variant (lines source, integrator,
// view mode), wrong types and out-of-range values are all reported at once, each with its JSON
// pointer. Depends on nlohmann-json and jobs/spec/render_spec.h.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jobs/spec/render_spec.h"

namespace tracevol {

inline constexpr int kRenderSpecVersion = 1;

struct SpecError {
    std::string pointer;  // JSON pointer ("" for the whole document), or a file:line place
    std::string message;  // "0 is not in (0, 0.5]"
    std::string to_string() const;  // "/views/0/thickness: 0 is not in (0, 0.5]"
};

// Throws Error(InvalidArgument, context) listing every error on its own line, then `note` (if
// any) on the last; no-op if there are no errors.
void throw_spec_errors(const std::vector<SpecError>& errors, const std::string& context,
                       const std::string& note = "");

// JSON text to a document. Text that is not JSON throws Error(InvalidArgument, "NAME:line L,
// column C, byte B"): a syntax error, a byte that is not UTF-8 (shown as \xNN, never raw) or
// a number beyond a double (1e400); no other exception escapes. Duplicate keys (where JSON
// would silently keep the last) are appended to *errors.
nlohmann::ordered_json parse_spec_text(const std::string& text, const std::string& source_name,
                                       std::vector<SpecError>* errors);

// Checks a document and fills *out (when not null) with every default; returns every error, in
// the order of docs/spec.md. *out is only meaningful when the list is empty.
std::vector<SpecError> check_render_spec(const nlohmann::ordered_json& j, RenderSpec* out);
std::vector<SpecError> check_render_spec(const nlohmann::json& j, RenderSpec* out);

// parse_spec_text + check_render_spec; throws Error(InvalidArgument, source_name) with all errors.
RenderSpec parse_render_spec(const std::string& json_text, const std::string& source_name = "spec");

// A spec file's text (at most 16 MiB). A missing file, a folder or a larger file throws
// Error(InvalidArgument, path): naming one is a bad argument; an unreadable one throws Io.
std::string read_spec_file(const std::string& path);

// Reads a spec file (read_spec_file), makes its relative file paths (field, series, lines file,
// appearance textures) relative to the spec's folder, as resolve_spec_paths() does, and finds
// a series' steps (resolve_field_series).
RenderSpec read_render_spec(const std::string& path);

// A series' steps and the frames' times: finds the steps (field.steps, in ascending time;
// field.source becomes the first step's file), checks the times and, for animation.time, sets
// animation.frame_times and animation.frames. With `confine_to` every file must lie in that
// folder (the server: a job's uploads; find_series_steps). Returns the errors at their JSON
// pointers (/field/series, /field/times, /animation/time/...); no-op without a series or
// once the steps are known. Run resolve_spec_paths first.
std::vector<SpecError> resolve_field_series(RenderSpec* spec, const std::string& confine_to = "");

// The frames' times of `a` over a series with these step times (ascending), or an error at its
// JSON pointer: "steps" gives frames_per_step frames per step interval and the last step; a
// range cuts [from, to] at the step times inside it the same way, or spaces `frames` evenly.
std::vector<double> animation_frame_times(const AnimationSpec& a,
                                          const std::vector<double>& step_times, SpecError* error);

// Prefixes relative file paths in the spec with base_dir (a spec's paths are relative to
// where the spec lives, not to the working directory). Builtin field names are left alone.
void resolve_spec_paths(RenderSpec* spec, const std::string& base_dir);

// The resolved spec: every key that has an effect under the spec's variants, with its value,
// in the order of docs/spec.md. Parsing it gives the same spec (and the same JSON) back.
nlohmann::ordered_json resolved_spec_json(const RenderSpec& spec);

// A spec as text for people: two-space indents, arrays of numbers ([x, y, z]) on one line.
std::string format_spec_json(const nlohmann::ordered_json& j);

// A document tracevol writes or answers with (report.json, seeding.json, --json output, error
// bodies) as JSON text. A string in it with bytes that are not UTF-8 (a file name on a Latin-1
// disk, given on the command line) gets U+FFFD for each such byte, where nlohmann's own dump
// throws, which failed a job after all its work was done.
template <typename JsonT>
std::string json_text(const JsonT& j, int indent = -1) {
    return j.dump(indent, ' ', false, JsonT::error_handler_t::replace);
}

// What needs the field's box and grid, once they are known: gives volumes set by one number
// (the longest axis) the box's aspect ratio, turns every length into world units (echoed so
// in the resolved spec; field_dims gives the cells), fills the default cameras
// (default_camera(box), framed for the output's aspect, the view's fov_deg and the animation's
// orbit) and coherence-slice positions (the box's centre), and checks seeds (inside the box),
// thickness (at most half the box's diagonal), fade (at most thickness) and slice positions
// (inside). Running it twice changes nothing.
std::vector<SpecError> resolve_field_box(RenderSpec* spec, const Box& box, Dims field_dims);

// How a view's default camera is framed: the output's aspect, the view's fov_deg, the
// animation's orbit.
Framing view_framing(const RenderSpec& spec, const ViewSpec& vs);

// What a valid spec allows but draws badly, each at its JSON pointer, for validate to print,
// render to log and report.json to list: a ray step above one voxel (rope-like bands across
// the tubes, where samples step over parts of them) and, once resolve_field_box ran on `box`,
// a tube thinner than one trace voxel (it breaks up into dots), with the resolution that would
// draw it.
std::vector<SpecError> spec_warnings(const RenderSpec& spec, const Box* box = nullptr);

// Voxels per axis for `longest` along the box's longest axis, the others in proportion
// (rounded, at least 2), so that voxels are as near cubic as whole numbers allow.
Dims aspect_dims(const Box& box, int longest);

// Files the spec names: the field file (if not builtin) and the lines file exist; an appearance
// texture exists and, raw, holds dims.x * dims.y * dims.z RGBA8 texels, or, NRRD (.nrrd,
// .nhdr), has a header read_appearance_nrrd accepts whose sizes equal dims when dims are given
// (the error is then at /views/I/appearance/dims). Reads no texel data.
std::vector<SpecError> check_spec_files(const RenderSpec& spec);

// The message for appearance dims that disagree with the NRRD header's sizes.
std::string appearance_dims_disagree(Dims given, const std::string& file, Dims header);

// Whether a stage runs: the coherence volume for automatic seeding, coherence views or
// coherence.vti; the trace volume for trace and blend views or trace.vti.
bool spec_uses_coherence_volume(const RenderSpec& spec);
bool spec_uses_trace_volume(const RenderSpec& spec);

// Spec names of enums (strings only at the edge).
std::string_view to_string(LinesSource source);
std::string_view to_string(RenderMode mode);
std::string_view to_string(InitialLines initial);

}  // namespace tracevol
