// Decoding of typed sample buffers (integer or floating point, either byte order) into the
// float32 arrays a VectorField holds, from memory or straight from a file region in chunks.
// Shared by the NRRD, OSU .vec, raw and VTK readers. Depends on core/io/file_bytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"

namespace tracevol {

enum class SampleType {
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Float32,
    Float64
};

std::size_t sample_size(SampleType type);
const char* to_string(SampleType type);  // "int8", ..., "float32", "float64"
SampleType to_sample_type(ScalarType type);

// Converts `count` values of `type` at `src` (unaligned) into floats at `dst`. Integers are
// converted by value (large 32/64-bit integers round to the nearest float).
void decode_samples(const std::uint8_t* src, std::size_t count, SampleType type, bool big_endian,
                    float* dst);
// The same into doubles: coordinates and point ids keep their digits (ids exact to 2^53).
void decode_samples(const std::uint8_t* src, std::size_t count, SampleType type, bool big_endian,
                    double* dst);

// Reads `count` values of `type` from `path` starting at byte `offset` and returns them as
// floats. The file must hold them all: a short file is Error(Format) naming where the data
// ends and how many bytes were expected. The result (4 * count bytes) plus a bounded staging
// buffer is checked against `limit` before anything is allocated.
std::vector<float> read_samples(const std::string& path, std::uint64_t offset, std::uint64_t count,
                                SampleType type, bool big_endian, std::uint64_t limit);
// The same as doubles (8 * count bytes against `limit`).
std::vector<double> read_samples_double(const std::string& path, std::uint64_t offset,
                                        std::uint64_t count, SampleType type, bool big_endian,
                                        std::uint64_t limit);

}  // namespace tracevol
