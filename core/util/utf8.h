// Well-formed UTF-8 (RFC 3629), for text that strangers send and that messages and JSON
// documents then show: specs, upload file names. Depends on nothing but the standard library.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace tracevol {

// The length of the well-formed UTF-8 sequence that starts at s[i] (no overlong forms, no
// surrogates, nothing above U+10FFFF; the rules nlohmann's lexer applies), or 0.
std::size_t utf8_sequence(std::string_view s, std::size_t i);

// Where the first byte that is not part of well-formed UTF-8 is, or npos.
std::size_t first_invalid_utf8(std::string_view s);

// At most `max` bytes of s, cut at a character boundary.
std::string_view prefix_of(std::string_view s, std::size_t max);

}  // namespace tracevol
