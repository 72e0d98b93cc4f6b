// Strict base64 (RFC 4648 standard alphabet, '=' padding) for the VTK XML reader's inline and
// appended binary data, and an encoder for tests. Decoding errors name the byte offset of the
// first bad character in the file. Depends on core/util/error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace tracevol {

// Decodes `text` into `out`, which must hold 3 * text.size() / 4 bytes, and returns the number
// of bytes written (fewer when the last quartet is padded). `text` must be whole quartets with
// '=' only at the end of the last one; no whitespace. On a bad character, padding in the wrong
// place or a partial quartet, throws Error(Format, at_byte(path, base_offset + i)) where i is
// the offending character's index in `text`.
std::size_t base64_decode(std::string_view text, std::uint8_t* out, const std::string& path,
                          std::uint64_t base_offset);

std::vector<std::uint8_t> base64_decode(std::string_view text, const std::string& path,
                                        std::uint64_t base_offset);

// Bytes that `chars` base64 characters decode to at most.
constexpr std::size_t base64_max_decoded_size(std::size_t chars) { return chars / 4 * 3; }
// Characters that encode `bytes` bytes, padding included.
constexpr std::size_t base64_encoded_size(std::size_t bytes) { return (bytes + 2) / 3 * 4; }

std::string base64_encode(const std::uint8_t* data, std::size_t size);

}  // namespace tracevol
