#include "core/util/parallel.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <vector>

namespace tracevol {
namespace {

std::size_t threads_of_this_process() {
    std::size_t n = 0;
    for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/task"))
        ++n;
    return n;
}

// Every index visited exactly once, whoever runs it.
bool visits_each_once(std::size_t n, int threads, std::size_t grain = 1) {
    std::vector<std::atomic<int>> seen(n);
    parallel_for(
        n, threads,
        [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) seen[i].fetch_add(1);
        },
        grain);
    for (const auto& s : seen)
        if (s.load() != 1) return false;
    return true;
}

TEST(ParallelFor, VisitsEveryIndexOnceForAnyThreadCountAndGrain) {
    for (int threads : {1, 2, 3, 8})
        for (std::size_t grain : {1, 7, 1000}) {
            EXPECT_TRUE(visits_each_once(1000, threads, grain)) << threads << " " << grain;
            EXPECT_TRUE(visits_each_once(1, threads, grain));
        }
    parallel_for(0, 4, [](std::size_t, std::size_t) { FAIL() << "no work, no call"; });
}

TEST(ParallelFor, ItsKeptWorkersStartNoThreadPerCall) {
    start_parallel_workers(3);
    ASSERT_TRUE(visits_each_once(100, 4));  // a 4th thread: the caller
    // The workers wait between calls: while a call runs there is no thread more than before.
    const std::size_t before = threads_of_this_process();
    std::atomic<std::size_t> most{0};
    for (int i = 0; i < 20; ++i) {
        parallel_for(8, 4, [&](std::size_t, std::size_t) {
            const std::size_t now = threads_of_this_process();
            std::size_t m = most.load();
            while (now > m && !most.compare_exchange_weak(m, now)) {
            }
        });
    }
    EXPECT_EQ(most.load(), before);
}

TEST(ParallelFor, NestedAndConcurrentCallsGetThreadsOfTheirOwn) {
    // A body that calls parallel_for (the pool is taken by its caller) and two callers at once.
    std::atomic<bool> ok{true};
    auto nested = [&] {
        parallel_for(8, 2, [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i)
                if (!visits_each_once(64, 3)) ok = false;
        });
    };
    std::thread other(nested);
    nested();
    other.join();
    EXPECT_TRUE(ok.load());
}

TEST(ParallelFor, RethrowsTheBodysExceptionAndStaysUsable) {
    EXPECT_THROW(parallel_for(100, 3,
                              [](std::size_t b, std::size_t) {
                                  if (b == 42) throw std::runtime_error("chunk 42");
                              }),
                 std::runtime_error);
    EXPECT_TRUE(visits_each_once(100, 3));
}

TEST(ParallelFor, WorksInAForkedChild) {
    start_parallel_workers(2);
    ASSERT_TRUE(visits_each_once(10, 2));
    // The child has none of the parent's workers: it starts its own.
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) _exit(visits_each_once(1000, 3) ? 0 : 1);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
}

}  // namespace
}  // namespace tracevol
