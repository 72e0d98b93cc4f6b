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
    constexpr std::size_t kPiece = std::size_t(2) << 20, kPage = 4096;
    if (!p || bytes < 4 * kPiece) return;
    // A write to each page: ordinary page faults. madvise(MADV_POPULATE_WRITE) did the same
    // work, but the 16^3 job, whose critical path is OpenImageIO's load on another thread, got
    // 7-10 ms slower with it (most likely its mmap lock held against the load's mmap calls);
    // with the writes it did not, and the larger jobs gained as much (docs/performance.md).
    auto* storage = static_cast<unsigned char*>(p);
    const std::size_t pieces = (bytes + kPiece - 1) / kPiece;
    parallel_for(pieces, 0, [&](std::size_t b, std::size_t e) {
        const std::size_t hi = std::min(bytes, e * kPiece);
        for (std::size_t at = b * kPiece; at < hi; at += kPage)
            *static_cast<volatile unsigned char*>(storage + at) = 0;
    });
}

}  // namespace tracevol
