#include "server/token_file.h"

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "core/util/error.h"

namespace tracevol {

namespace {

constexpr std::size_t kMinToken = 16;

// Constant-time for equal sizes; a size mismatch is not hidden (the sizes are not secret
// enough to matter: every token here is at least 16 random characters).
bool same_secret(const std::string& a, const std::string& b) {
    unsigned char diff = a.size() == b.size() ? 0 : 1;
    for (std::size_t i = 0; i < a.size(); ++i)
        diff |= a[i] ^ b[i % std::max<std::size_t>(1, b.size())];
    return diff == 0;
}

bool good_name(const std::string& n) {
    return !n.empty() && n.size() <= 64 && std::all_of(n.begin(), n.end(), [](unsigned char c) {
        return std::isalnum(c) || c == '_' || c == '-' || c == '.' || c == '@';
    });
}

}  // namespace

std::optional<TokenEntry> TokenTable::find(const std::string& presented) const {
    std::optional<TokenEntry> hit;
    for (const TokenEntry& e : entries)
        if (same_secret(presented, e.token) && !hit) hit = e;
    return hit;
}

TokenTable read_token_file(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw Error(ErrorKind::Io, path, "cannot read the token file");
    struct Line {
        int number;
        std::vector<std::string> words;
    };
    std::vector<Line> lines;
    std::string text;
    for (int n = 1; std::getline(in, text); ++n) {
        std::istringstream words(text);
        Line l{n, {}};
        for (std::string w; words >> w;) l.words.push_back(w);
        if (l.words.empty() || l.words[0][0] == '#') continue;  // blank lines, comments
        lines.push_back(std::move(l));
    }
    if (in.bad()) throw Error(ErrorKind::Io, path, "cannot read the token file");
    const auto at = [&](int line) { return path + ":line " + std::to_string(line); };
    const std::string advice = " (e.g. openssl rand -hex 32)";
    TokenTable t;
    if (lines.empty())
        throw Error(ErrorKind::InvalidArgument, path,
                    "holds no token: one token, or 'name token [admin]' a line");
    // The format from before named tokens: one word on the only line.
    if (lines.size() == 1 && lines[0].words.size() == 1) {
        if (lines[0].words[0].size() < kMinToken)
            throw Error(ErrorKind::InvalidArgument, at(lines[0].number),
                        "the token must be at least 16 characters" + advice);
        t.entries.push_back({"", lines[0].words[0], true});
        return t;
    }
    t.named = true;
    std::set<std::string> names, tokens;
    for (const Line& l : lines) {
        const auto& w = l.words;
        if (w.size() < 2 || w.size() > 3)
            throw Error(ErrorKind::InvalidArgument, at(l.number),
                        "expected 'name token' or 'name token admin' (" + std::to_string(w.size()) +
                            " words)");
        if (!good_name(w[0]))
            throw Error(ErrorKind::InvalidArgument, at(l.number),
                        "a name is 1 to 64 letters, digits or . _ - @");
        if (w[1].size() < kMinToken)
            throw Error(ErrorKind::InvalidArgument, at(l.number),
                        "the token of '" + w[0] + "' must be at least 16 characters" + advice);
        if (w.size() == 3 && w[2] != "admin")
            throw Error(ErrorKind::InvalidArgument, at(l.number),
                        "the third word may only be 'admin', not '" + w[2] + "'");
        if (!names.insert(w[0]).second)
            throw Error(ErrorKind::InvalidArgument, at(l.number),
                        "the name '" + w[0] + "' appears twice");
        if (!tokens.insert(w[1]).second)
            throw Error(ErrorKind::InvalidArgument, at(l.number),
                        "the token of '" + w[0] + "' is also another name's");
        t.entries.push_back({w[0], w[1], w.size() == 3});
    }
    return t;
}

}  // namespace tracevol
