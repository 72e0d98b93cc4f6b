#include "core/io/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/util/error.h"

namespace tracevol {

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
