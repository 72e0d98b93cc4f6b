#include "jobs/cli/progress_log.h"

#include <gtest/gtest.h>

#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

namespace tracevol::cli {
namespace {

using namespace std::chrono_literals;
using Clock = ProgressLog::Clock;

struct Lines {
    std::mutex m;
    std::vector<std::string> lines;
    std::function<void(const std::string&)> sink() {
        return [this](const std::string& l) {
            std::lock_guard<std::mutex> lock(m);
            lines.push_back(l);
        };
    }
    std::size_t count() {
        std::lock_guard<std::mutex> lock(m);
        return lines.size();
    }
};

TEST(ProgressLog, ALineWhenAStageStartsEndsAndEveryIntervalInside) {
    Lines out;
    ProgressLog log(out.sink(), 5.0, false);
    const Clock::time_point t0 = Clock::now();
    log.update({"seeding", 0, -1, std::nullopt}, t0);
    log.tick(t0 + 4s);  // not yet due
    log.tick(t0 + 5s);
    log.tick(t0 + 7s);  // 2 s after the last line
    log.tick(t0 + 10s);
    log.update({"seeding", 1, 0, std::nullopt}, t0 + 12s);
    log.tick(t0 + 30s);  // between stages: nothing
    EXPECT_EQ(out.lines, (std::vector<std::string>{
                             "render: seeding started",
                             "render: seeding running, 5 s",
                             "render: seeding running, 10 s",
                             "render: seeding done (12.0 s)",
                         }));
}

TEST(ProgressLog, FramesShowTheirFractionAndWhatIsLeft) {
    Lines out;
    ProgressLog log(out.sink(), 5.0, false);
    const Clock::time_point t0 = Clock::now();
    log.update({"frames", 0, -1, std::nullopt}, t0);
    log.update({"frames", 0.25, 12, std::nullopt}, t0 + 4s);  // updates alone write nothing in between
    log.tick(t0 + 6s);
    log.update({"frames", 1, 0, std::nullopt}, t0 + 16s);
    log.update({"frames", 1, 0, std::nullopt}, t0 + 16s);  // the stage's own end after the last frame's
    ASSERT_EQ(out.lines.size(), 3u);
    EXPECT_EQ(out.lines[1], "render: frames 25% after 6 s, about 10 s left");
    EXPECT_EQ(out.lines[2], "render: frames done (16.0 s)");
}

TEST(ProgressLog, ItsThreadWritesInsideALongStage) {
    Lines out;
    {
        ProgressLog log(out.sink(), 0.02);
        log.update({"seeding", 0, -1, std::nullopt});
        // Generous: a loaded machine may wake the thread late, but not for two seconds.
        const Clock::time_point until = Clock::now() + 2s;
        while (out.count() < 3 && Clock::now() < until) std::this_thread::sleep_for(5ms);
        log.update({"seeding", 1, 0, std::nullopt});
    }
    ASSERT_GE(out.lines.size(), 4u);
    EXPECT_EQ(out.lines.front(), "render: seeding started");
    EXPECT_EQ(out.lines[1].rfind("render: seeding running, ", 0), 0u) << out.lines[1];
    EXPECT_EQ(out.lines.back().rfind("render: seeding done", 0), 0u) << out.lines.back();
}

TEST(ProgressLog, ATimeAnimationsStagesSayTheirTime) {
    Lines out;
    ProgressLog log(out.sink(), 5.0, false);
    const Clock::time_point t0 = Clock::now();
    log.update({"lines", 0, -1, 2.5}, t0);
    log.update({"lines", 1, 0, 2.5}, t0 + 1s);
    log.update({"lines", 0, -1, 5.0}, t0 + 1s);  // the same stage at the next time
    EXPECT_EQ(out.lines, (std::vector<std::string>{
                             "render: lines at t = 2.5 started",
                             "render: lines at t = 2.5 done (1.0 s)",
                             "render: lines at t = 5 started",
                         }));
}

}  // namespace
}  // namespace tracevol::cli
