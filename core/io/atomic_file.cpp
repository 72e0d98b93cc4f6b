#include "core/io/atomic_file.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/util/error.h"

namespace tracevol {

namespace {

// The host name as one token of a temporary's name: no '.', '-' or '/'.
const std::string& host_token() {
    static const std::string token = [] {
        char h[256] = {0};
        std::string t = ::gethostname(h, sizeof h - 1) == 0 && h[0] ? h : "host";
        for (char& c : t)
            if (c == '.' || c == '-' || c == '/') c = '_';
        return t;
    }();
    return token;
}

}  // namespace

void write_named_file_atomically(const std::string& path,
                                 const std::function<void(const std::string& tmp_path)>& write) {
    namespace fs = std::filesystem;
    static std::atomic<unsigned> counter{0};
    const fs::path target(path);
    std::error_code ec;
    if (target.has_parent_path()) {
        fs::create_directories(target.parent_path(), ec);
        if (ec)
            throw Error(
                ErrorKind::Io, path,
                "cannot create folder " + target.parent_path().string() + ": " + ec.message());
    }
    // Hidden, beside the target (same file system, so the rename is atomic): a run killed
    // mid-write leaves at most a dot file, never a partial file under the target's name. It
    // keeps the target's extension for writers that choose the format by it.
    std::string name = ".";
    name += target.stem().string();
    name += ".tmp-";
    name += host_token();
    name += '-';
    name += std::to_string(::getpid());
    name += '-';
    name += std::to_string(counter.fetch_add(1));
    name += target.extension().string();
    const fs::path tmp = target.parent_path() / name;
    try {
        write(tmp.string());
        fs::rename(tmp, target, ec);
        if (ec) throw Error(ErrorKind::Io, path, "cannot rename into place: " + ec.message());
    } catch (...) {
        fs::remove(tmp, ec);
        throw;
    }
}

bool is_abandoned_temporary(const std::string& path, int stale_minutes) {
    namespace fs = std::filesystem;
    const std::string n = fs::path(path).filename().string();
    const std::size_t at = n.find(".tmp-");
    if (n.size() < 2 || n[0] != '.' || at == std::string::npos) return false;
    std::error_code ec;
    const auto t = fs::last_write_time(path, ec);
    if (ec) return false;
    if (fs::file_time_type::clock::now() - t > std::chrono::minutes(stale_minutes)) return true;
    // ".stem.tmp-HOST-PID-N.ext": ours, and its writer gone.
    const std::string rest = n.substr(at + 5);
    const std::size_t d1 = rest.find('-'), d2 = rest.find('-', d1 + 1);
    if (d1 == std::string::npos || d2 == std::string::npos) return false;
    if (rest.substr(0, d1) != host_token()) return false;
    const std::string pid = rest.substr(d1 + 1, d2 - d1 - 1);
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) return false;
    return ::kill(pid_t(std::stol(pid)), 0) != 0 && errno == ESRCH;
}

void write_file_atomically(const std::string& path,
                           const std::function<void(std::ostream&)>& write) {
    write_named_file_atomically(path, [&](const std::string& tmp) {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out)
            throw Error(ErrorKind::Io, path,
                        std::string("cannot open for writing: ") + std::strerror(errno));
        write(out);
        out.flush();
        if (!out) throw Error(ErrorKind::Io, path, "write failed (disk full?)");
    });
}

}  // namespace tracevol
