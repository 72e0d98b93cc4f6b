// Test support: a two-point streamline from a to b whose velocity is b - a (its tangent by
// eq. 1 is the segment's direction). Header-only, for the `*_test.cpp` files.
#pragma once

#include "core/streamline/streamline.h"

namespace tracevol::test_support {

inline Streamline straight(const Vec3& a, const Vec3& b) {
    Streamline s;
    for (const Vec3& p : {a, b}) {
        StreamlinePoint q;
        q.position = p;
        q.velocity = b - a;
        s.points.push_back(q);
    }
    return s;
}

}  // namespace tracevol::test_support
