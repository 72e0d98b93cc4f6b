// The GLSL sources in shaders/, embedded into the binary at build time by
// shaders/embed_shaders.cmake, so nothing is looked up on disk at run time.
#pragma once

#include <string_view>

namespace tracevol {

// The source of the shader file `name` (e.g. "raycast.frag"); empty if there is none.
std::string_view shader_source(std::string_view name);

}  // namespace tracevol
