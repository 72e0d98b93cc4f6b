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
#include "core/math/camera.h"
#include "core/render/raycaster.h"
#include "core/seeding/coherence_seeder.h"
#include "core/streamline/streamline.h"

namespace tracevol {

struct FieldSpec {
    std::string source = "builtin:tornado:64";  // a file path or builtin:NAME[:N]
    std::string array;                          // for files with several vector arrays
    std::uint64_t max_memory = kDefaultMemoryLimit;
};

enum class LinesSource {
    Automatic,  // the coherence seeding loop (seeding options below)
    Seeds,      // trace the given seed points
    File,       // read a VTK POLYDATA file of lines (as `tracevol trace` writes)
};

struct LinesSpec {
    LinesSource source = LinesSource::Automatic;
    SeedingOptions seeding;     // Automatic: theta, K, budgets...; seeding.integration is used
    std::vector<Vec3> seeds;    // Seeds
    std::string file;           // File
    IntegrationOptions integration;  // Seeds (and Automatic, copied into seeding.integration)
};

struct VolumesSpec {
    // Voxels per axis of the coherence and trace volumes over the field's box; 0 = the field's
    // own grid for coherence, 128 for the trace volume.
    Dims coherence{0, 0, 0};
    Dims trace{128, 128, 128};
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
    // False when a coherence slice left its position out: the pipeline uses the centre of the
    // field's box along view.slice_axis (resolve_field_box() in spec_json.h fills both).
    bool slice_position_given = false;
    AppearanceSpec appearance;
};

struct AnimationSpec {
    int frames = 1;
    double l_offset_per_frame = 0;  // added to the views' l_offset at each frame
    double orbit_deg_per_frame = 0; // the camera turns about orbit_axis through its target
    Vec3 orbit_axis{0, 0, 1};
};

struct OutputSpec {
    bool png = true;
    bool exr = false;
    int width = 640, height = 480;  // every view's frame size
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
