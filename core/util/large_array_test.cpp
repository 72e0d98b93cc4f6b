#include "core/util/large_array.h"

#include <gtest/gtest.h>

#if defined(__linux__)
#include <sys/mman.h>
#include <sys/resource.h>
#endif

#include <cstdint>
#include <cstring>
#include <vector>

namespace tracevol {
namespace {

#if defined(__linux__)
long minor_faults() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_minflt;
}

TEST(LargeArray, PopulatedPagesAreNotFaultedInAgainByTheFill) {
    // 32 MiB of fresh pages kept small (no huge pages), so that a fill faults once per 4 KiB
    // page (8192 times) unless populate_pages faulted them in first.
    constexpr std::size_t kBytes = std::size_t(32) << 20;
    const auto map = [] {
        void* p = mmap(nullptr, kBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        EXPECT_NE(p, MAP_FAILED);
        madvise(p, kBytes, MADV_NOHUGEPAGE);
        return static_cast<char*>(p);
    };
    char* plain = map();
    long before = minor_faults();
    std::memset(plain, 1, kBytes);
    const long plain_faults = minor_faults() - before;
    munmap(plain, kBytes);

    char* populated = map();
    populate_pages(populated, kBytes);
    before = minor_faults();
    std::memset(populated, 1, kBytes);
    const long populated_faults = minor_faults() - before;
    munmap(populated, kBytes);

    EXPECT_GT(plain_faults, 4000);  // the fill's own faults, one per page
    EXPECT_LT(populated_faults, 64) << plain_faults;
}
#endif

TEST(LargeArray, AssignLargeFillsAndReusesStorageThatIsLargeEnough) {
    std::vector<float> v;
    assign_large(v, std::size_t(3) << 20, 2.5f);  // 12 MiB: advised and populated
    ASSERT_EQ(v.size(), std::size_t(3) << 20);
    EXPECT_EQ(v.front(), 2.5f);
    EXPECT_EQ(v.back(), 2.5f);
    const float* storage = v.data();
    assign_large(v, std::size_t(1) << 20, -1.0f);
    EXPECT_EQ(v.data(), storage);
    ASSERT_EQ(v.size(), std::size_t(1) << 20);
    EXPECT_EQ(v.back(), -1.0f);
    assign_large(v, 0, 0.0f);
    EXPECT_TRUE(v.empty());
    // Small ranges and null pointers are left alone.
    populate_pages(nullptr, std::size_t(64) << 20);
    std::vector<std::uint8_t> small(100);
    populate_pages(small.data(), small.size());
    advise_huge_pages(small.data(), small.size());
}

TEST(LargeArray, ReleaseFreesTheStorageWhereAssigningBracesKeepsIt) {
    std::vector<float> v(1 << 20, 1.0f);
    v = {};  // operator=(initializer_list): the size goes, the storage stays
    EXPECT_TRUE(v.empty());
    EXPECT_GE(v.capacity(), std::size_t(1) << 20);
    release(v);
    EXPECT_EQ(v.capacity(), 0u);
    std::vector<std::uint16_t> empty;
    release(empty);  // nothing to free
    EXPECT_EQ(empty.capacity(), 0u);
}

}  // namespace
}  // namespace tracevol
