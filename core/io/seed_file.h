// Seed point lists: a text file with one point per line ("x y z" or "x,y,z"); '#' starts a
// comment, blank lines are skipped. Errors name the file and line. Depends on core/math.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/math/vec3.h"

namespace tracevol {

std::vector<Vec3> read_seed_file(const std::string& path, std::size_t max_seeds = 10'000'000);

}  // namespace tracevol
