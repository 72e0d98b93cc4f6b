#include "core/util/large_array.h"

#include <algorithm>
#include <cstdint>

#include "core/util/parallel.h"

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace tracevol {

void advise_huge_pages(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    constexpr std::uintptr_t kHuge = std::uintptr_t(2) << 20;
    if (!p || bytes < 2 * kHuge) return;
    // madvise wants a page-aligned start; only whole 2 MiB pieces can become huge pages anyway.
    const auto begin = (reinterpret_cast<std::uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
    const auto end = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(kHuge - 1);
    if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}

void populate_pages(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
    constexpr std::uintptr_t kPiece = std::uintptr_t(2) << 20;
    if (!p || bytes < 4 * kPiece) return;
    const auto begin = reinterpret_cast<std::uintptr_t>(p) & ~(std::uintptr_t(4095));
    const auto end = reinterpret_cast<std::uintptr_t>(p) + bytes;
    const std::size_t pieces = (end - begin + kPiece - 1) / kPiece;
    // A kernel without it says EINVAL at once; the fill then touches the pages as before.
    parallel_for(pieces, 0, [&](std::size_t b, std::size_t e) {
        const std::uintptr_t lo = begin + b * kPiece, hi = std::min(end, begin + e * kPiece);
        (void)madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_POPULATE_WRITE);
    });
#else
    (void)p;
    (void)bytes;
#endif
}

}  // namespace tracevol
