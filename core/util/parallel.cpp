#include "core/util/parallel.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include <unistd.h>

namespace tracevol {

namespace {

thread_local bool t_pool_worker = false;

// Workers kept for the process, so that a parallel_for starts no thread. Starting one waits for
// the dynamic loader's lock, which a dlopen holds through each library's load and constructors
// (libopenvdb's alone: 50 ms), so a loop that started threads beside OpenImageIO's load stalled.
// One caller at a time: another caller at the same moment (the server's jobs, the frames
// set-up thread), a call from a worker (nesting) and a forked child get threads of their own.
// Never destroyed: its workers wait until the process ends.
class Pool {
public:
    // Calls job() on `extra` workers (starting the missing ones) and on the calling thread, and
    // returns when all are done; false, having called nothing, when the pool is taken.
    bool run(std::size_t extra, const std::function<void()>& job) {
        if (t_pool_worker || ::getpid() != pid_) return false;
        bool expected = false;
        if (!taken_.compare_exchange_strong(expected, true, std::memory_order_acquire))
            return false;
        {
            std::lock_guard<std::mutex> lock(m_);
            try {
                grow(extra);
            } catch (...) {  // a thread that cannot start: the pool stays usable
                taken_.store(false, std::memory_order_release);
                throw;
            }
            job_ = &job;
            wanted_ = extra;
            running_ = extra;
            ++generation_;
        }
        wake_.notify_all();
        job();
        {
            std::unique_lock<std::mutex> lock(m_);
            done_.wait(lock, [&] { return running_ == 0; });
            job_ = nullptr;
        }
        taken_.store(false, std::memory_order_release);
        return true;
    }

    void reserve(std::size_t workers) {
        if (t_pool_worker || ::getpid() != pid_) return;
        std::lock_guard<std::mutex> lock(m_);
        grow(workers);
    }

private:
    // Holding m_.
    void grow(std::size_t workers) {
        while (threads_.size() < workers) {
            const std::size_t index = threads_.size();
            threads_.emplace_back([this, index, seen = generation_] { work(index, seen); });
        }
    }

    void work(std::size_t index, std::uint64_t seen) {
        t_pool_worker = true;
        std::unique_lock<std::mutex> lock(m_);
        for (;;) {
            wake_.wait(lock, [&] { return generation_ != seen; });
            seen = generation_;
            if (index >= wanted_) continue;
            const std::function<void()>* job = job_;
            lock.unlock();
            (*job)();  // parallel_for's loop catches what the body throws
            lock.lock();
            if (--running_ == 0) done_.notify_one();
        }
    }

    const pid_t pid_ = ::getpid();
    std::atomic<bool> taken_{false};
    std::mutex m_;
    std::condition_variable wake_, done_;
    std::vector<std::thread> threads_;
    const std::function<void()>* job_ = nullptr;
    std::size_t wanted_ = 0, running_ = 0;
    std::uint64_t generation_ = 0;
};

Pool& pool() {
    static Pool* p = new Pool;
    return *p;
}

}  // namespace

int resolve_threads(int requested) {
    if (requested > 0) return requested;
    const unsigned hw = std::thread::hardware_concurrency();
    return hw == 0 ? 1 : static_cast<int>(hw);
}

void start_parallel_workers(int threads) {
    pool().reserve(std::size_t(std::max(resolve_threads(threads), 1) - 1));
}

void parallel_for(std::size_t n, int threads,
                  const std::function<void(std::size_t, std::size_t)>& body, std::size_t grain) {
    if (n == 0) return;
    grain = std::max<std::size_t>(grain, 1);
    const std::size_t chunks = (n + grain - 1) / grain;
    const std::size_t workers = std::min<std::size_t>(resolve_threads(threads), chunks);
    if (workers <= 1) {
        body(0, n);
        return;
    }
    std::atomic<std::size_t> next{0};
    std::atomic<bool> failed{false};
    std::exception_ptr error;
    std::mutex error_mutex;
    const std::function<void()> run = [&] {
        while (!failed.load(std::memory_order_relaxed)) {
            const std::size_t c = next.fetch_add(1, std::memory_order_relaxed);
            if (c >= chunks) return;
            const std::size_t begin = c * grain;
            try {
                body(begin, std::min(n, begin + grain));
            } catch (...) {
                std::lock_guard<std::mutex> lock(error_mutex);
                if (!error) error = std::current_exception();
                failed = true;
            }
        }
    };
    if (!pool().run(workers - 1, run)) {
        std::vector<std::thread> own;
        own.reserve(workers - 1);
        for (std::size_t t = 1; t < workers; ++t) own.emplace_back(run);
        run();
        for (auto& t : own) t.join();
    }
    if (error) std::rethrow_exception(error);
}

}  // namespace tracevol
