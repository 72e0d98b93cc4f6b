// Allocating the big per-voxel arrays: on Linux their storage is reserved first and marked for
// transparent huge pages (madvise), so that first touching it costs one page fault per 2 MiB
// instead of one per 4 KiB. On some VMs those faults cost 20 to 50 times the fill itself
// (336 MB of a 256^3 trace volume: 1.5 s against 0.05 s). The kernel then clears each page as
// it is first written, which is most of what is left: the pages are faulted in on all threads
// at once, not one by one by the fill. Off Linux, or where the kernel says no to huge pages,
// the same with small pages. Depends on core/util/parallel.h.
#pragma once

#include <cstddef>
#include <type_traits>
#include <vector>

namespace tracevol {

// Asks the kernel to back [p, p + bytes) with huge pages; does nothing off Linux, for small
// ranges, or when refused.
void advise_huge_pages(void* p, std::size_t bytes);

// Faults in the pages of [p, p + bytes), fresh storage not yet holding objects, by writing a
// zero byte to each, 2 MiB pieces on all hardware threads, so that the kernel clears them in
// parallel rather than one by one under a fill; does nothing below 8 MiB, where threads would
// cost more than they save.
void populate_pages(void* p, std::size_t bytes);

// v.assign(n, value), with fresh storage advised for huge pages and populated before it is
// first touched. Storage that is already large enough is reused as it is.
template <typename T>
void assign_large(std::vector<T>& v, std::size_t n, const T& value) {
    static_assert(std::is_trivially_copyable_v<T>, "the storage is written before assign");
    if (v.capacity() < n) {
        std::vector<T>().swap(v);
        v.reserve(n);
        advise_huge_pages(v.data(), n * sizeof(T));
        populate_pages(v.data(), n * sizeof(T));
    }
    v.assign(n, value);
}

// Frees v's storage now. `v = {}` does not: it assigns an empty initializer list, which keeps
// the capacity as clear() does (the HD job held 367 MiB of staging that way until its end).
template <typename T>
void release(std::vector<T>& v) {
    std::vector<T>().swap(v);
}

}  // namespace tracevol
