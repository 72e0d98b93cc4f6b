// Byte-level helpers shared by the field readers: reading a file (whole or a range) under a
// memory limit, checked size arithmetic, and endian-aware loads. Depends on core/util/error.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace tracevol {

// Default cap on what one field may allocate: 8 GiB. Readers refuse a header that declares
// more before allocating anything.
inline constexpr std::uint64_t kDefaultMemoryLimit = std::uint64_t(8) << 30;

std::uint64_t file_size(const std::string& path);  // throws Error(Io)

// Reads bytes [offset, offset + count) of a file; throws Error(Io) if the file is shorter,
// naming the byte where the data ran out. Refuses counts above `limit` (LimitExceeded).
std::vector<std::uint8_t> read_file_range(const std::string& path, std::uint64_t offset,
                                          std::uint64_t count, std::uint64_t limit);
// The whole file, refused if larger than `limit`.
std::vector<std::uint8_t> read_file_bytes(const std::string& path, std::uint64_t limit);

// a * b * ..., throwing Error(LimitExceeded, context) on overflow or when the product
// exceeds `limit`. Use it for every size computed from header fields.
std::uint64_t checked_product(const std::string& context, std::uint64_t limit,
                              std::initializer_list<std::uint64_t> factors);

// Throws Error(LimitExceeded, context) if `bytes` > `limit`, saying both.
void check_memory_limit(const std::string& context, std::uint64_t bytes, std::uint64_t limit);

inline bool host_is_little_endian() {
    const std::uint16_t one = 1;
    std::uint8_t b;
    std::memcpy(&b, &one, 1);
    return b == 1;
}

// Loads a T stored with the given byte order from unaligned memory.
template <typename T>
T load_scalar(const std::uint8_t* p, bool big_endian) {
    std::uint8_t tmp[sizeof(T)];
    if (big_endian == host_is_little_endian()) {
        for (std::size_t i = 0; i < sizeof(T); ++i) tmp[i] = p[sizeof(T) - 1 - i];
    } else {
        std::memcpy(tmp, p, sizeof(T));
    }
    T value;
    std::memcpy(&value, tmp, sizeof(T));
    return value;
}

}  // namespace tracevol
