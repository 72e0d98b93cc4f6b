// Decompression of zlib- and gzip-wrapped deflate streams (VTK XML compressed blocks, NRRD
// gzip encoding), with the output size capped so a corrupt or hostile header cannot make us
// allocate without bound. Depends on zlib (linked privately by tracevol_core).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tracevol {

// Inflates `size` bytes at `data` (zlib or gzip header, detected automatically; concatenated
// gzip members are read in sequence). When `expected_size` is non-zero the output must be
// exactly that long. The output never exceeds `limit` bytes. Errors name `context`.
std::vector<std::uint8_t> inflate_bytes(const std::uint8_t* data, std::size_t size,
                                        std::uint64_t expected_size, std::uint64_t limit,
                                        const std::string& context);

}  // namespace tracevol
