// The server's bearer tokens, read from --token-file: either one token on the first line (every
// holder equal, as before named tokens) or several named ones, `name token [admin]` a line.
// Parsed here, swapped in whole on SIGHUP by serve_command.cpp. Depends on core/util/error.h.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace tracevol {

struct TokenEntry {
    std::string name;  // "" in the one-token format
    std::string token;
    bool admin = false;
};

struct TokenTable {
    std::vector<TokenEntry> entries;  // empty: no authentication
    bool named = false;               // false: the one-token format, whose holder sees every job

    // The entry whose token equals `presented`, compared in constant time against every entry
    // (no early exit), so timings tell neither a token's bytes nor which one matched.
    std::optional<TokenEntry> find(const std::string& presented) const;
};

// Reads and checks a token file. Throws Error(InvalidArgument, "FILE:LINE", why) naming the
// line but never showing a token: a token shorter than 16 characters, a bad name, a third
// word other than "admin", a repeated name or token, or no token at all.
TokenTable read_token_file(const std::string& path);

}  // namespace tracevol
