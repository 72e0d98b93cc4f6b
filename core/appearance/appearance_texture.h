// Appearance textures (paper §4): RGBA8 3D textures the raycaster looks up at
// (U/(2T) + 0.5, V/(2T) + 0.5, l), i.e. across the tube's cross-section in its local frame and
// along the line. Built-in procedural ones and a user texture from a raw RGBA8 file.
// Depends on core/util/error.h and core/io/file_bytes.h.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/field/vector_field.h"

namespace tracevol {

enum class Appearance {
    Strips,     // gray strips across the cross-section (the paper's Fig. 2): shows the twist
    Lines,      // four coloured lines around the tube: twist and the up vector at a glance
    Noise,      // smooth gray value noise, stretched along the line
    Arrows,     // chevrons pointing downstream (increasing l)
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

// A procedural texture; `along` is its resolution along l (the others are 32). Deterministic.
AppearanceTexture make_appearance(Appearance a, int along = 256);

// A user texture: `dims.count()` RGBA8 texels, x fastest, after `header_bytes` bytes.
// Errors name the file and the size expected.
AppearanceTexture read_appearance_raw(const std::string& path, Dims dims,
                                      std::uint64_t header_bytes = 0);

}  // namespace tracevol
