#include "jobs/cli/progress_log.h"

#include <algorithm>
#include <cstdio>

namespace tracevol::cli {

namespace {

double seconds(ProgressLog::Clock::duration d) { return std::chrono::duration<double>(d).count(); }

std::string format(const char* f, double a, double b = 0) {
    char buf[96];
    std::snprintf(buf, sizeof buf, f, a, b);
    return buf;
}

}  // namespace

ProgressLog::ProgressLog(std::function<void(const std::string&)> write, double interval_seconds,
                         bool own_thread)
    : write_(std::move(write)),
      interval_(std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(std::max(interval_seconds, 0.01)))) {
    if (!own_thread) return;
    thread_ = std::thread([this] {
        // Wake a few times per interval, so that a line is at most a quarter interval late.
        const Clock::duration nap =
            std::max<Clock::duration>(interval_ / 4, std::chrono::milliseconds(5));
        std::unique_lock<std::mutex> lock(m_);
        while (!stop_) {
            cv_.wait_for(lock, nap);
            if (stop_) break;
            lock.unlock();
            tick();
            lock.lock();
        }
    });
}

ProgressLog::~ProgressLog() {
    {
        std::lock_guard<std::mutex> lock(m_);
        stop_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
}

void ProgressLog::write_locked(const std::string& line, Clock::time_point now) {
    write_(line);
    last_line_ = now;
}

void ProgressLog::update(const PipelineProgress& p, Clock::time_point now) {
    std::lock_guard<std::mutex> lock(m_);
    // A time animation's stages run per frame time: "lines at t = 2.5".
    const std::string label = p.time ? p.stage + format(" at t = %g", *p.time) : p.stage;
    if (label != stage_) {
        // The frames stage reports its end twice (its last frame, then the stage itself): an
        // end for a stage that is not running is that second one.
        if (p.fraction >= 1) return;
        stage_ = label;
        stage_start_ = now;
        fraction_ = 0;
        eta_seconds_ = -1;
        updated_ = now;
        write_locked("render: " + stage_ + " started", now);
    }
    if (p.fraction >= 1) {
        write_locked("render: " + stage_ + format(" done (%.1f s)", seconds(now - stage_start_)),
                     now);
        stage_.clear();
        return;
    }
    fraction_ = p.fraction;
    eta_seconds_ = p.eta_seconds;
    updated_ = now;
}

void ProgressLog::tick(Clock::time_point now) {
    std::lock_guard<std::mutex> lock(m_);
    if (stage_.empty() || now - last_line_ < interval_) return;
    const double elapsed = seconds(now - stage_start_);
    std::string line = "render: " + stage_;
    if (fraction_ > 0) {
        line += format(" %.0f%% after %.0f s", 100 * fraction_, elapsed);
        // The estimate as of the last update, less the time since.
        const double left = eta_seconds_ - seconds(now - updated_);
        if (eta_seconds_ > 0 && left > 0) line += format(", about %.0f s left", left);
    } else {
        line += format(" running, %.0f s", elapsed);
    }
    write_locked(line, now);
}

}  // namespace tracevol::cli
