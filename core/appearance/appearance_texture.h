// Appearance textures (paper §4): RGBA8 3D textures the raycaster looks up at
// (U/(2T) + 0.5, V/(2T) + 0.5, l), i.e. across the tube's cross-section in its local frame and
// along the line. Built-in procedural ones and user textures from a raw RGBA8 file or from
// NRRD (read through core/field/readers/nrrd_array.h). Depends on core/util and core/io.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/field/vector_field.h"

namespace tracevol {

enum class Appearance {
    Strips,     // gray strips across the cross-section (the paper's Fig. 2): shows the twist
    Lines,      // four coloured lines around the tube: twist and the up vector at a glance
    Noise,      // smooth gray value noise, stretched along the line
    Arrows,     // solid arrows along the axis, pointing downstream (increasing l)
    Bands,      // black and white bands across the line: direction and animation
    Particles,  // bright blobs riding along the line: animation
    Solid,      // plain white, so lighting and halos show alone
};
std::string_view to_string(Appearance a);
// Throws Error(InvalidArgument) listing the names.
Appearance parse_appearance(std::string_view name, const std::string& context);

// x (across U) fastest, then y (across V), then z (along l); 4 bytes per texel, straight alpha.
struct AppearanceTexture {
    Dims dims;
    std::vector<std::uint8_t> rgba;
};

// A procedural texture; `along` is its resolution along l, 0 for the appearance's own (256, 512
// for arrows); across, 32 per axis (64 for arrows). Deterministic.
AppearanceTexture make_appearance(Appearance a, int along = 0);

// The mipmap levels below `t`, each half the one above per axis (rounded down, at least 1),
// down to 1 x 1 x 1: what the raycaster samples where a pixel covers many texels. Each texel is
// the box average of the texels it covers, colour weighted by alpha (straight alpha stays
// right where alpha varies) and the plain average where alpha is 0. Deterministic. Throws
// Error(InvalidArgument) when the bytes do not fill the dims.
std::vector<AppearanceTexture> appearance_mip_levels(const AppearanceTexture& t);

// A texture with its mip levels, as the raycaster uploads it.
struct MippedAppearance {
    AppearanceTexture texture;
    std::vector<AppearanceTexture> levels;  // appearance_mip_levels(texture)
};
MippedAppearance with_mip_levels(AppearanceTexture t);

// The built-in appearance `a` at its own resolution with its levels, made once per process by
// the first call for it (later calls, from any thread, share it), so that a server's jobs do
// not make them again: on the 2-core VM, strips 0.001 s and 0.003 s of levels, arrows 0.046 s
// and 0.02 s. Held until the process ends (at most the seven built-ins, 11 MB for arrows).
std::shared_ptr<const MippedAppearance> builtin_appearance(Appearance a);

// A user texture: `dims.count()` RGBA8 texels, x fastest, after `header_bytes` bytes.
// Errors name the file and the size expected.
AppearanceTexture read_appearance_raw(const std::string& path, Dims dims,
                                      std::uint64_t header_bytes = 0);

// NRRD appearance textures: at most 2048 texels per axis (what GL 4.5 guarantees for 3D
// textures) and 512^3 texels in all (512 MiB of RGBA8, decoded through 2 GiB of floats).
inline constexpr int kMaxNrrdAppearanceAxis = 2048;
inline constexpr std::uint64_t kMaxNrrdAppearanceTexels = std::uint64_t(1) << 27;

// Whether `path` ends in .nrrd or .nhdr (any case), the files read as NRRD.
bool is_nrrd_appearance(const std::string& path);

// A user texture from NRRD (attached or detached; raw, gzip or ascii). Either 4-D with the
// channels on the first axis, sizes C X Y Z, C = 4 (RGBA), 3 (RGB, alpha 255) or 1 (gray: RGB
// = gray, alpha 255), or 3-D gray, sizes X Y Z. Type uchar (0..255) or float/double in [0, 1]
// (times 255, rounded). The sizes are checked against the limits above before anything is
// allocated; errors name the file and its line, byte or texel. With allow_external_files
// false a detached header ("data file:") is refused at that line and no other file is opened
// (ReadOptions::allow_external_files says why).
AppearanceTexture read_appearance_nrrd(const std::string& path, bool allow_external_files = true);
// The texture size an NRRD file declares, checked as read_appearance_nrrd checks the header;
// reads no data.
Dims read_appearance_nrrd_dims(const std::string& path, bool allow_external_files = true);

}  // namespace tracevol
