#include "core/util/stage_control.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "core/util/error.h"

namespace tracevol {
namespace {

TEST(MemoryBudget, RefusesWhatWouldPassTheLimitAndSaysWhat) {
    MemoryBudget b(100);
    EXPECT_TRUE(b.try_charge(60));
    EXPECT_FALSE(b.try_charge(41));  // 101 > 100: nothing added
    EXPECT_EQ(b.used(), 60u);
    EXPECT_TRUE(b.try_charge(40));
    EXPECT_EQ(b.used(), 100u);
    b.release(70);
    EXPECT_EQ(b.used(), 30u);
    EXPECT_EQ(b.peak(), 100u);
    b.reset_peak();
    EXPECT_EQ(b.peak(), 30u);
    EXPECT_EQ(b.peak_since_start(), 100u);
}

TEST(MemoryBudget, TheErrorNamesTheStageAndTheAmounts) {
    constexpr std::uint64_t MiB = 1 << 20;
    MemoryBudget b(10 * MiB);
    b.charge("field", 4 * MiB);
    try {
        b.charge("trace volume", 7 * MiB);
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded);
        EXPECT_STREQ(e.what(),
                     "trace volume: needs 7.00 MiB more while the job holds 4.00 MiB, over the "
                     "job's memory limit of 10.00 MiB");
    }
    // A hot loop's refusal (try_charge) is what the error after it reports.
    MemoryBudget loop(10 * MiB);
    EXPECT_TRUE(loop.try_charge(8 * MiB));
    EXPECT_FALSE(loop.try_charge(3 * MiB));
    StageControl c;
    c.budget = &loop;
    try {
        throw_if_stopped(StageStatus::OverBudget, "lines", c);
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::LimitExceeded);
        EXPECT_STREQ(e.what(),
                     "lines: needs 3.00 MiB more while the job holds 8.00 MiB, over the "
                     "job's memory limit of 10.00 MiB");
    }
}

TEST(MemoryBudget, ChargesFromManyThreadsNeverPassTheLimit) {
    MemoryBudget b(1000);
    std::vector<std::thread> threads;
    std::atomic<int> granted{0};
    for (int t = 0; t < 8; ++t)
        threads.emplace_back([&] {
            for (int i = 0; i < 1000; ++i)
                if (b.try_charge(3)) ++granted;
        });
    for (auto& t : threads) t.join();
    EXPECT_EQ(granted.load(), 333);  // floor(1000 / 3)
    EXPECT_EQ(b.used(), 999u);
    EXPECT_EQ(b.peak(), 999u);
}

TEST(StageControl, WithoutABudgetOrFlagNothingStops) {
    const StageControl none;
    EXPECT_FALSE(none.cancelled());
    EXPECT_TRUE(none.try_charge(~std::uint64_t(0)));
    EXPECT_NO_THROW(throw_if_stopped(StageStatus::Done, "x", none));
    std::atomic<bool> flag{true};
    StageControl c;
    c.cancel = &flag;
    EXPECT_TRUE(c.cancelled());
    EXPECT_THROW(c.throw_if_cancelled("x"), Error);
    try {
        throw_if_stopped(StageStatus::Cancelled, "lines", c);
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::Cancelled);
        EXPECT_EQ(e.context(), "lines");
    }
}

}  // namespace
}  // namespace tracevol
