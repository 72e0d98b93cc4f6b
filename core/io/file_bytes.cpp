#include "core/io/file_bytes.h"

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>

#include "core/util/error.h"

namespace tracevol {

namespace {

std::string human_bytes(std::uint64_t b) {
    char buf[64];
    if (b >= (std::uint64_t(1) << 30)) {
        std::snprintf(buf, sizeof buf, "%.2f GiB", double(b) / double(std::uint64_t(1) << 30));
    } else if (b >= (1u << 20)) {
        std::snprintf(buf, sizeof buf, "%.2f MiB", double(b) / double(1u << 20));
    } else {
        std::snprintf(buf, sizeof buf, "%llu bytes", static_cast<unsigned long long>(b));
    }
    return buf;
}

struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
};

}  // namespace

std::uint64_t file_size(const std::string& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        throw Error(ErrorKind::Io, path, "is a directory, expected a file");
    }
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) throw Error(ErrorKind::Io, path, "cannot open: " + ec.message());
    return size;
}

void check_memory_limit(const std::string& context, std::uint64_t bytes, std::uint64_t limit) {
    if (bytes > limit) {
        throw Error(ErrorKind::LimitExceeded, context,
                    "needs " + human_bytes(bytes) + ", more than the memory limit of " +
                        human_bytes(limit));
    }
}

std::uint64_t checked_product(const std::string& context, std::uint64_t limit,
                              std::initializer_list<std::uint64_t> factors) {
    std::uint64_t p = 1;
    for (std::uint64_t f : factors) {
        if (f != 0 && p > std::numeric_limits<std::uint64_t>::max() / f) {
            throw Error(ErrorKind::LimitExceeded, context, "declared size overflows 64 bits");
        }
        p *= f;
    }
    check_memory_limit(context, p, limit);
    return p;
}

std::vector<std::uint8_t> read_file_range(const std::string& path, std::uint64_t offset,
                                          std::uint64_t count, std::uint64_t limit) {
    check_memory_limit(path, count, limit);
    const std::uint64_t size = file_size(path);
    if (offset > size || count > size - offset) {
        throw Error(ErrorKind::Format, at_byte(path, size),
                    "file ends early: needs " + std::to_string(count) + " bytes from byte " +
                        std::to_string(offset) + ", file has " + std::to_string(size));
    }
    std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
    if (!f) throw Error(ErrorKind::Io, path, std::string("cannot open: ") + std::strerror(errno));
    if (offset > 0 && fseeko(f.get(), static_cast<off_t>(offset), SEEK_SET) != 0) {
        throw Error(ErrorKind::Io, at_byte(path, offset), "cannot seek");
    }
    std::vector<std::uint8_t> bytes(count);
    if (count > 0 && std::fread(bytes.data(), 1, count, f.get()) != count) {
        throw Error(ErrorKind::Io, at_byte(path, offset), "short read");
    }
    return bytes;
}

std::vector<std::uint8_t> read_file_bytes(const std::string& path, std::uint64_t limit) {
    const std::uint64_t size = file_size(path);
    return read_file_range(path, 0, size, limit);
}

}  // namespace tracevol
