// Writing a VTK XML ImageData file (.vti, file version 1.0) that ParaView and VTK open: named
// point arrays (float32, int32 or uint8; 1 or 3 components) stored as little-endian raw bytes
// in one <AppendedData> block with UInt64 size headers, written atomically.
// Depends on core/io/atomic_file.h and core/util/error.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "core/field/vector_field.h"
#include "core/math/vec3.h"

namespace tracevol {

enum class VtiType : std::uint8_t { Float32, Int32, UInt8 };

// One point array: borrowed data, which must stay alive until write_vti returns, or values
// computed while the file is written, a chunk at a time, so that a derived volume never
// exists whole.
struct VtiArray {
    // Writes values [begin, end) of the array (points x components, x fastest), in host byte
    // order, to `out`; begin and end are multiples of components.
    using Generate = std::function<void(std::size_t begin, std::size_t end, std::byte* out)>;

    std::string name;
    VtiType type = VtiType::Float32;
    int components = 1;
    std::span<const std::byte> bytes;  // points x components values, x fastest
    std::size_t generated_values = 0;  // instead of bytes: this many values from generate
    Generate generate;

    static VtiArray of(std::string name, std::span<const float> values, int components = 1);
    static VtiArray of(std::string name, std::span<const std::int32_t> values, int components = 1);
    static VtiArray of(std::string name, std::span<const std::uint8_t> values, int components = 1);
    static VtiArray generated(std::string name, VtiType type, int components, std::size_t values,
                              Generate generate);
    std::size_t byte_size() const;
};

struct VtiImage {
    Dims dims;  // points per axis
    Vec3 origin{0, 0, 0};
    Vec3 spacing{1, 1, 1};
    std::vector<VtiArray> arrays;
    // The arrays ParaView colours by and glyphs with first; empty = none named.
    std::string active_scalars, active_vectors;
};

// Throws Error(InvalidArgument, array name) for an array whose size does not match dims or a
// name XML cannot carry, Error(Io) when the file cannot be written.
void write_vti(const std::string& path, const VtiImage& image);

}  // namespace tracevol
