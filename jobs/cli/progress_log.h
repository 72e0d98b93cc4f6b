// Render progress for a log rather than a terminal (stderr a pipe or a file): a line when a
// stage starts and when it ends, and one every few seconds inside a stage, so that a long
// seeding or frames stage shows it is alive. The pipeline reports only at a stage's start and
// end and per frame, so a thread of its own writes the lines in between. Depends on
// jobs/pipeline (PipelineProgress) and the standard library.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "jobs/pipeline/pipeline.h"

namespace tracevol::cli {

class ProgressLog {
public:
    using Clock = std::chrono::steady_clock;

    // `write` gets each line without its newline, one call at a time. With `own_thread`
    // false nothing is written between updates unless tick() is called (for tests).
    ProgressLog(std::function<void(const std::string&)> write, double interval_seconds,
                bool own_thread = true);
    ~ProgressLog();
    ProgressLog(const ProgressLog&) = delete;
    ProgressLog& operator=(const ProgressLog&) = delete;

    // The pipeline's progress callback: "render: NAME started", "render: NAME done (T s)".
    void update(const PipelineProgress& p, Clock::time_point now = Clock::now());
    // Inside a stage, once `interval` has passed since the last line: "render: NAME running,
    // T s" (no fraction known yet) or "render: NAME 40% after T s, about R s left".
    void tick(Clock::time_point now = Clock::now());

private:
    void write_locked(const std::string& line, Clock::time_point now);

    std::function<void(const std::string&)> write_;
    Clock::duration interval_;
    std::mutex m_;
    std::condition_variable cv_;
    bool stop_ = false;
    std::string stage_;  // the stage running, "" between stages
    Clock::time_point stage_start_, last_line_, updated_;
    double fraction_ = 0, eta_seconds_ = -1;  // as of the last update (updated_)
    std::thread thread_;                      // last: it starts once the rest is made
};

}  // namespace tracevol::cli
