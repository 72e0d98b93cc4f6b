// parallel_for: the project's one threading primitive, over std::thread. Work is handed out in
// chunks from an atomic counter; callers write results into per-index slots, so the output
// never depends on the thread count or on scheduling. The first exception thrown by the body
// is rethrown on the calling thread after every worker has stopped. The workers are kept for
// the process and reused (one caller at a time; others start threads of their own).
#pragma once

#include <cstddef>
#include <functional>

namespace tracevol {

// Threads to use for a request: n > 0 is taken as given, 0 means all hardware threads.
int resolve_threads(int requested);

// Starts the kept workers for `threads` (0 = all hardware threads) now, before a stage that
// must not wait for thread starts: starting a thread waits while another thread is inside
// dlopen (OpenImageIO's libraries), so the pipeline calls this before that load begins.
void start_parallel_workers(int threads);

// Calls body(begin, end) over disjoint chunks covering [0, n), at most `grain` indices each,
// on up to `threads` threads (0 = all hardware threads). Runs inline when one thread suffices.
void parallel_for(std::size_t n, int threads,
                  const std::function<void(std::size_t begin, std::size_t end)>& body,
                  std::size_t grain = 1);

}  // namespace tracevol
