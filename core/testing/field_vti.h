// Test support: a field written as the point ImageData ParaView saves (a "velocity" array of
// float32 vectors, active), so that a test can make the .vti files of a series. Header-only,
// for the `*_test.cpp` files; the core library does not include it.
#pragma once

#include <filesystem>

#include "core/field/vector_field.h"
#include "core/io/vti_writer.h"

namespace tracevol::test_support {

inline void write_field_vti(const std::filesystem::path& path, const VectorField& f) {
    VtiImage img;
    img.dims = f.dims();
    img.origin = f.origin();
    img.spacing = f.spacing();
    img.arrays.push_back(VtiArray::of("velocity", f.data(), 3));
    img.active_vectors = "velocity";
    write_vti(path.string(), img);
}

}  // namespace tracevol::test_support
