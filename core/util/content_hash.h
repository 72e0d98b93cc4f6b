// ContentHash: FNV-1a (64 bits) over bytes, strings, numbers and files, as a content key for
// caches, ETags and idempotency checks. Not a security boundary: whoever controls the inputs
// can make collisions. Depends on the standard library only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "core/math/vec3.h"

namespace tracevol {

struct ContentHash {
    std::uint64_t h = 0xcbf29ce484222325ull;
    void bytes(const void* p, std::size_t n) {
        const auto* b = static_cast<const unsigned char*>(p);
        for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
    }
    // Strings are length-prefixed, so ("ab", "c") and ("a", "bc") differ.
    ContentHash& add(const std::string& s) {
        const std::uint64_t n = s.size();
        bytes(&n, sizeof n);
        bytes(s.data(), s.size());
        return *this;
    }
    ContentHash& add(double v) {
        bytes(&v, sizeof v);
        return *this;
    }
    ContentHash& add(std::int64_t v) {
        bytes(&v, sizeof v);
        return *this;
    }
    ContentHash& add(const Vec3& v) { return add(v.x).add(v.y).add(v.z); }
    // Adds a file's bytes (nothing if it cannot be read; callers check existence first).
    ContentHash& add_file(const std::string& path);
    std::string hex() const;  // 16 lowercase hex digits
};

}  // namespace tracevol
