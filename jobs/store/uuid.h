// Random job ids: version-4 UUIDs (RFC 4122) drawn from the kernel's CSPRNG, and a strict check
// for ids that arrive in URLs. Depends on getrandom(2) (Linux) and core/util/error.h.
#pragma once

#include <string>
#include <string_view>

namespace tracevol {

// A random (version 4, RFC 4122 variant) UUID in lowercase 8-4-4-4-12 form, from getrandom(2)
// (not a seeded PRNG, so ids cannot be guessed from one another). Throws Error(Io) if the
// kernel refuses.
std::string random_uuid();

// Whether text is exactly what random_uuid() makes: 36 characters, lowercase hex in 8-4-4-4-12
// groups, version nibble 4 and variant 8, 9, a or b. Ids from URLs are checked with it before
// they reach the store or the file system (so "../x" never becomes a path).
bool is_uuid(std::string_view text);

}  // namespace tracevol
