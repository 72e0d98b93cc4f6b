// The shared squeue poller: a fake squeue on PATH logs each call; N tracked chains cost one
// call per poll, each follower reads its own chains' entries, a follower whose ids the last
// poll did not cover waits for the next, and a failing squeue reaches the followers as an error.
#include "jobs/cluster/queue_poller.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "core/testing/scratch_dir.h"
#include "core/util/error.h"

namespace tracevol::slurm {
namespace {

class QueuePollerTest : public test_support::ScratchDirTest {
protected:
    void SetUp() override {
        ScratchDirTest::SetUp();
        log_ = (dir_ / "squeue.log").string();
        const auto fake = dir_ / "squeue";
        // One line per call (its argv); every job asked for is RUNNING, an array job as two
        // entries the way squeue lists one (a running task and the pending rest).
        std::ofstream(fake) << "#!/bin/bash\n"
                               "echo \"$*\" >>'"
                            << log_
                            << "'\n"
                               "while [[ $# -gt 0 ]]; do [[ $1 == -j ]] && ids=$2; shift; done\n"
                               "IFS=, read -ra all <<<\"$ids\"\n"
                               "for i in \"${all[@]}\"; do\n"
                               "  if [[ $i == 9* ]]; then echo \"${i}_0|RUNNING|n1|tracevol-x\";\n"
                               "    echo \"${i}_[1-3]|PENDING||tracevol-x\";\n"
                               "  else echo \"$i|RUNNING|n1|tracevol-x\"; fi\n"
                               "done\n";
        std::filesystem::permissions(fake, std::filesystem::perms::owner_all);
        old_path_ = std::getenv("PATH") ? std::getenv("PATH") : "";
        ::setenv("PATH", dir_.string().c_str(), 1);  // the fake only
    }
    void TearDown() override {
        ::setenv("PATH", old_path_.c_str(), 1);
        ScratchDirTest::TearDown();
    }
    std::vector<std::string> calls() const {
        std::ifstream in(log_);
        std::vector<std::string> v;
        for (std::string line; std::getline(in, line);) v.push_back(line);
        return v;
    }
    std::string log_, old_path_;
};

// Chain c: prepare "1c0", frames array "9c0" (listed as tasks), finalize "1c1".
std::vector<std::string> chain_ids(int c) {
    return {"1" + std::to_string(c) + "0", "9" + std::to_string(c) + "0",
            "1" + std::to_string(c) + "1"};
}

TEST_F(QueuePollerTest, ManyChainsCostOneSqueuePerPoll) {
    QueuePoller poller;
    const int chains = 20, polls = 4;
    for (int c = 0; c < chains; ++c) poller.track("job" + std::to_string(c), chain_ids(c));
    std::vector<std::uint64_t> seen(chains, 0);
    for (int round = 1; round <= polls; ++round) {
        ASSERT_TRUE(poller.poll());
        for (int c = 0; c < chains; ++c) {
            const auto s = poller.next("job" + std::to_string(c), seen[std::size_t(c)], nullptr);
            ASSERT_TRUE(s);
            ASSERT_FALSE(s->error) << *s->error;
            EXPECT_EQ(s->generation, std::uint64_t(round));
            seen[std::size_t(c)] = s->generation;
            // Its own jobs only: prepare, finalize, and the array's two entries.
            ASSERT_EQ(s->entries.size(), 4u);
            for (const QueueEntry& e : s->entries) {
                const std::string base = base_job_id(e.id);
                const auto ids = chain_ids(c);
                EXPECT_NE(std::find(ids.begin(), ids.end(), base), ids.end()) << e.id;
            }
        }
    }
    const std::vector<std::string> log = calls();
    ASSERT_EQ(log.size(), std::size_t(polls));  // not chains * polls
    for (const std::string& call : log) {       // each lists every chain's jobs
        const std::size_t at = call.find(" -j ");
        ASSERT_NE(at, std::string::npos) << call;
        std::set<std::string> listed;
        std::istringstream list(call.substr(at + 4, call.find(' ', at + 4) - at - 4));
        for (std::string id; std::getline(list, id, ',');) listed.insert(id);
        EXPECT_EQ(listed.size(), std::size_t(3 * chains)) << call;
        for (int c = 0; c < chains; ++c)
            for (const std::string& id : chain_ids(c)) EXPECT_TRUE(listed.count(id)) << id;
    }
    EXPECT_EQ(poller.polls(), std::uint64_t(polls));
}

TEST_F(QueuePollerTest, NothingTrackedRunsNoSqueue) {
    QueuePoller poller;
    EXPECT_FALSE(poller.poll());
    poller.track("a", chain_ids(1));
    poller.untrack("a");
    EXPECT_FALSE(poller.poll());
    EXPECT_TRUE(calls().empty());
}

// A chain tracked after a poll is not in it: its follower waits for the next poll rather than
// read "not in the queue" (which would end the chain).
TEST_F(QueuePollerTest, AChainTrackedAfterAPollWaitsForTheNext) {
    QueuePoller poller;
    poller.track("a", chain_ids(1));
    ASSERT_TRUE(poller.poll());
    poller.track("b", chain_ids(2));
    EXPECT_FALSE(poller.next("b", 0, [] { return true; }));  // gave up waiting: not covered
    ASSERT_TRUE(poller.poll());
    const auto s = poller.next("b", 0, nullptr);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->entries.size(), 4u);
    EXPECT_EQ(calls().size(), 2u);
}

// The thread of start(): followers on their own threads, each waiting for fresh polls, are
// all served by the poller's calls; none makes a call of its own.
TEST_F(QueuePollerTest, FollowersOnTheirOwnThreadsShareThePollersCalls) {
    QueuePoller poller;
    const int chains = 8, reads = 3;
    for (int c = 0; c < chains; ++c) poller.track("job" + std::to_string(c), chain_ids(c));
    poller.start(0.05);
    std::atomic<int> fresh{0};
    std::vector<std::thread> followers;
    for (int c = 0; c < chains; ++c)
        followers.emplace_back([&, c] {
            std::uint64_t seen = 0;
            for (int i = 0; i < reads; ++i) {
                const auto s = poller.next("job" + std::to_string(c), seen, nullptr);
                if (s && !s->error && s->generation > seen && s->entries.size() == 4) ++fresh;
                if (s) seen = s->generation;
            }
        });
    for (std::thread& t : followers) t.join();
    poller.stop();
    EXPECT_EQ(fresh.load(), chains * reads);
    EXPECT_EQ(calls().size(), poller.polls());  // every call is one of the poller's polls
    EXPECT_GE(poller.polls(), std::uint64_t(reads));
}

TEST_F(QueuePollerTest, AFailingSqueueReachesTheFollowersAsAnError) {
    QueuePoller poller([](const std::vector<std::string>&) -> std::vector<QueueEntry> {
        throw Error(ErrorKind::Io, "squeue", "Unable to contact slurm controller");
    });
    poller.track("a", chain_ids(1));
    ASSERT_TRUE(poller.poll());
    const auto s = poller.next("a", 0, nullptr);
    ASSERT_TRUE(s);
    ASSERT_TRUE(s->error);
    EXPECT_EQ(*s->error, "Unable to contact slurm controller");
    EXPECT_TRUE(s->entries.empty());
}

TEST(QueuePollerIds, BaseJobIdOfArrayTasks) {
    EXPECT_EQ(base_job_id("12"), "12");
    EXPECT_EQ(base_job_id("12_3"), "12");
    EXPECT_EQ(base_job_id("12_[0-3]"), "12");
}

}  // namespace
}  // namespace tracevol::slurm
