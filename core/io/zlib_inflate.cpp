#include "core/io/zlib_inflate.h"

#include <zlib.h>

#include <algorithm>

#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol {

std::vector<std::uint8_t> inflate_bytes(const std::uint8_t* data, std::size_t size,
                                        std::uint64_t expected_size, std::uint64_t limit,
                                        const std::string& context) {
    if (expected_size > 0) check_memory_limit(context, expected_size, limit);
    std::vector<std::uint8_t> out;
    out.resize(expected_size > 0 ? expected_size : std::min<std::uint64_t>(limit, 4 * size + 64));

    z_stream zs{};
    // 15 + 32: accept both zlib and gzip headers.
    if (inflateInit2(&zs, 15 + 32) != Z_OK) {
        throw Error(ErrorKind::Internal, context, "zlib initialisation failed");
    }
    struct Guard {
        z_stream* z;
        ~Guard() { inflateEnd(z); }
    } guard{&zs};

    std::size_t in_pos = 0, out_pos = 0;
    for (;;) {
        if (out_pos == out.size()) {
            if (expected_size > 0 || out.size() >= limit) {
                // More output than declared (or allowed): the stream does not match its header.
                throw Error(
                    expected_size > 0 ? ErrorKind::Format : ErrorKind::LimitExceeded, context,
                    expected_size > 0 ? "compressed data inflates to more than the declared " +
                                            std::to_string(expected_size) + " bytes"
                                      : "compressed data inflates past the memory limit");
            }
            out.resize(std::min<std::uint64_t>(limit, 2 * out.size()));
        }
        const std::size_t in_chunk = std::min<std::size_t>(size - in_pos, 1u << 30);
        const std::size_t out_chunk = std::min<std::size_t>(out.size() - out_pos, 1u << 30);
        zs.next_in = const_cast<Bytef*>(data + in_pos);
        zs.avail_in = static_cast<uInt>(in_chunk);
        zs.next_out = out.data() + out_pos;
        zs.avail_out = static_cast<uInt>(out_chunk);
        const int rc = inflate(&zs, Z_NO_FLUSH);
        in_pos += in_chunk - zs.avail_in;
        out_pos += out_chunk - zs.avail_out;
        if (rc == Z_STREAM_END) {
            // A gzip file may hold several members one after another.
            if (in_pos < size && size - in_pos >= 2 && data[in_pos] == 0x1f &&
                data[in_pos + 1] == 0x8b) {
                inflateReset(&zs);
                continue;
            }
            break;
        }
        if (rc == Z_BUF_ERROR && zs.avail_in == 0 && in_pos >= size) {
            throw Error(ErrorKind::Format, context,
                        "compressed data ends early (truncated after " + std::to_string(out_pos) +
                            " output bytes)");
        }
        if (rc != Z_OK && rc != Z_BUF_ERROR) {
            throw Error(
                ErrorKind::Format, context,
                std::string("corrupt compressed data: ") + (zs.msg ? zs.msg : "zlib error"));
        }
    }
    if (expected_size > 0 && out_pos != expected_size) {
        throw Error(ErrorKind::Format, context,
                    "compressed data inflates to " + std::to_string(out_pos) +
                        " bytes, header declares " + std::to_string(expected_size));
    }
    out.resize(out_pos);
    return out;
}

}  // namespace tracevol
