#include "core/io/seed_file.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "core/util/error.h"

namespace tracevol {

std::vector<Vec3> read_seed_file(const std::string& path, std::size_t max_seeds) {
    std::ifstream in(path);
    if (!in) throw Error(ErrorKind::Io, path, std::string("cannot open: ") + std::strerror(errno));
    std::vector<Vec3> seeds;
    std::string line;
    std::size_t number = 0;
    while (std::getline(in, line)) {
        ++number;
        if (const auto hash = line.find('#'); hash != std::string::npos) line.resize(hash);
        for (char& c : line)
            if (c == ',' || c == '\t' || c == '\r') c = ' ';
        double v[3];
        int count = 0;
        const char* p = line.c_str();
        for (;;) {
            while (*p == ' ') ++p;
            if (!*p) break;
            char* end = nullptr;
            errno = 0;
            const double x = std::strtod(p, &end);
            if (end == p || errno == ERANGE || !std::isfinite(x) || (*end && *end != ' ')) {
                throw Error(
                    ErrorKind::Format, at_line(path, number),
                    "expected a number, found '" + std::string(p, std::strcspn(p, " ")) + "'");
            }
            if (count == 3)
                throw Error(ErrorKind::Format, at_line(path, number), "more than 3 coordinates");
            v[count++] = x;
            p = end;
        }
        if (count == 0) continue;
        if (count != 3) {
            throw Error(ErrorKind::Format, at_line(path, number),
                        "expected 3 coordinates, found " + std::to_string(count));
        }
        if (seeds.size() == max_seeds) {
            throw Error(ErrorKind::LimitExceeded, at_line(path, number),
                        "more than " + std::to_string(max_seeds) + " seeds");
        }
        seeds.push_back({v[0], v[1], v[2]});
    }
    if (in.bad()) throw Error(ErrorKind::Io, path, "read failed");
    return seeds;
}

}  // namespace tracevol
