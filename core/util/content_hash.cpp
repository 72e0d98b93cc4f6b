#include "core/util/content_hash.h"

#include <cstdio>
#include <fstream>
#include <vector>

namespace tracevol {

ContentHash& ContentHash::add_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::vector<char> buf(1 << 20);
    while (in) {
        in.read(buf.data(), std::streamsize(buf.size()));
        bytes(buf.data(), std::size_t(in.gcount()));
    }
    return *this;
}

std::string ContentHash::hex() const {
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
    return b;
}

}  // namespace tracevol
