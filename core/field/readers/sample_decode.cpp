#include "core/field/readers/sample_decode.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <type_traits>

#include "core/io/file_bytes.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

// Staging buffer for converted reads: big enough to amortise fread, small next to any field
// worth streaming.
constexpr std::uint64_t kStagingBytes = std::uint64_t(4) << 20;

struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
};

// Doubles beyond float range become +-inf (a plain cast would be undefined); the validity
// mask then treats them like any other non-finite sample.
float to_float(double v) {
    constexpr double kMax = std::numeric_limits<float>::max();
    if (v > kMax) return std::numeric_limits<float>::infinity();
    if (v < -kMax) return -std::numeric_limits<float>::infinity();
    return static_cast<float>(v);
}

template <typename T, typename Out>
void decode_as(const std::uint8_t* src, std::size_t count, bool big_endian, Out* dst) {
    for (std::size_t i = 0; i < count; ++i) {
        const T v = load_scalar<T>(src + i * sizeof(T), big_endian);
        if constexpr (std::is_same_v<T, double> && std::is_same_v<Out, float>) {
            dst[i] = to_float(v);
        } else {
            dst[i] = static_cast<Out>(v);
        }
    }
}

template <typename Out>
void decode_into(const std::uint8_t* src, std::size_t count, SampleType type, bool big_endian,
                 Out* dst) {
    switch (type) {
        case SampleType::Int8:
            return decode_as<std::int8_t>(src, count, big_endian, dst);
        case SampleType::UInt8:
            return decode_as<std::uint8_t>(src, count, big_endian, dst);
        case SampleType::Int16:
            return decode_as<std::int16_t>(src, count, big_endian, dst);
        case SampleType::UInt16:
            return decode_as<std::uint16_t>(src, count, big_endian, dst);
        case SampleType::Int32:
            return decode_as<std::int32_t>(src, count, big_endian, dst);
        case SampleType::UInt32:
            return decode_as<std::uint32_t>(src, count, big_endian, dst);
        case SampleType::Int64:
            return decode_as<std::int64_t>(src, count, big_endian, dst);
        case SampleType::UInt64:
            return decode_as<std::uint64_t>(src, count, big_endian, dst);
        case SampleType::Float32:
            return decode_as<float>(src, count, big_endian, dst);
        case SampleType::Float64:
            return decode_as<double>(src, count, big_endian, dst);
    }
}

}  // namespace

std::size_t sample_size(SampleType type) {
    switch (type) {
        case SampleType::Int8:
        case SampleType::UInt8:
            return 1;
        case SampleType::Int16:
        case SampleType::UInt16:
            return 2;
        case SampleType::Int32:
        case SampleType::UInt32:
        case SampleType::Float32:
            return 4;
        case SampleType::Int64:
        case SampleType::UInt64:
        case SampleType::Float64:
            return 8;
    }
    return 1;
}

const char* to_string(SampleType type) {
    switch (type) {
        case SampleType::Int8:
            return "int8";
        case SampleType::UInt8:
            return "uint8";
        case SampleType::Int16:
            return "int16";
        case SampleType::UInt16:
            return "uint16";
        case SampleType::Int32:
            return "int32";
        case SampleType::UInt32:
            return "uint32";
        case SampleType::Int64:
            return "int64";
        case SampleType::UInt64:
            return "uint64";
        case SampleType::Float32:
            return "float32";
        case SampleType::Float64:
            return "float64";
    }
    return "?";
}

SampleType to_sample_type(ScalarType type) {
    return type == ScalarType::Float64 ? SampleType::Float64 : SampleType::Float32;
}

void decode_samples(const std::uint8_t* src, std::size_t count, SampleType type, bool big_endian,
                    float* dst) {
    decode_into(src, count, type, big_endian, dst);
}

void decode_samples(const std::uint8_t* src, std::size_t count, SampleType type, bool big_endian,
                    double* dst) {
    decode_into(src, count, type, big_endian, dst);
}

namespace {

template <typename Out>
std::vector<Out> read_samples_as(const std::string& path, std::uint64_t offset, std::uint64_t count,
                                 SampleType type, bool big_endian, std::uint64_t limit) {
    const std::size_t elem = sample_size(type);
    const std::uint64_t out_bytes = checked_product(path, limit, {count, sizeof(Out)});
    const std::uint64_t data_bytes = checked_product(path, UINT64_MAX, {count, elem});
    // Float32 in host order is read straight into the result; anything else goes through a
    // staging buffer.
    const bool direct = std::is_same_v<Out, float> && type == SampleType::Float32 &&
                        big_endian != host_is_little_endian();
    const std::uint64_t staging = direct ? 0 : std::min(data_bytes, kStagingBytes);
    check_memory_limit(path, out_bytes + staging, limit);

    const std::uint64_t size = file_size(path);
    if (offset > size || data_bytes > size - offset) {
        const std::uint64_t have = offset > size ? 0 : size - offset;
        throw Error(ErrorKind::Format, at_byte(path, size),
                    "data ends early: " + std::to_string(count) + " " + to_string(type) +
                        " values need " + std::to_string(data_bytes) + " bytes from byte " +
                        std::to_string(offset) + ", the file has " + std::to_string(have) +
                        " (file size " + std::to_string(size) + ")");
    }
    std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
    if (!f) throw Error(ErrorKind::Io, path, std::string("cannot open: ") + std::strerror(errno));
    if (offset > 0 && fseeko(f.get(), static_cast<off_t>(offset), SEEK_SET) != 0) {
        throw Error(ErrorKind::Io, at_byte(path, offset), "cannot seek");
    }

    std::vector<Out> out(count);
    if (direct) {
        if (count > 0 && std::fread(out.data(), sizeof(float), count, f.get()) != count) {
            throw Error(ErrorKind::Io, at_byte(path, offset), "short read");
        }
        return out;
    }
    std::vector<std::uint8_t> buf(staging);
    const std::uint64_t per_chunk = staging / elem;
    for (std::uint64_t done = 0; done < count;) {
        const std::uint64_t n = std::min(per_chunk, count - done);
        if (std::fread(buf.data(), elem, n, f.get()) != n) {
            throw Error(ErrorKind::Io, at_byte(path, offset + done * elem), "short read");
        }
        decode_samples(buf.data(), n, type, big_endian, out.data() + done);
        done += n;
    }
    return out;
}

}  // namespace

std::vector<float> read_samples(const std::string& path, std::uint64_t offset, std::uint64_t count,
                                SampleType type, bool big_endian, std::uint64_t limit) {
    return read_samples_as<float>(path, offset, count, type, big_endian, limit);
}

std::vector<double> read_samples_double(const std::string& path, std::uint64_t offset,
                                        std::uint64_t count, SampleType type, bool big_endian,
                                        std::uint64_t limit) {
    return read_samples_as<double>(path, offset, count, type, big_endian, limit);
}

}  // namespace tracevol
