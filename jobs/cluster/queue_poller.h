// One squeue for every chain a server follows (`tracevol serve --executor slurm`): followers
// track their chains' job ids, one poll (one `squeue -j` call listing all of them) reads the
// queue for every chain at once, and each follower takes its own entries from the latest poll
// that covered its ids. A server following 500 chains asks slurmctld once per interval, not
// 500 times. Depends on slurm_runner.h (QueueEntry, squeue).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "jobs/cluster/slurm_runner.h"

namespace tracevol::slurm {

class QueuePoller {
public:
    // What one poll runs: the queue's entries for these ids (default: squeue, one call).
    using Query = std::function<std::vector<QueueEntry>(const std::vector<std::string>&)>;

    explicit QueuePoller(Query query = squeue);
    ~QueuePoller();  // stops the thread of start(), if any
    QueuePoller(const QueuePoller&) = delete;
    QueuePoller& operator=(const QueuePoller&) = delete;

    // The job ids (sbatch's, an array job's base id) of the chain that `key` follows; replaces
    // what `key` tracked before. untrack: no longer polled for.
    void track(const std::string& key, const std::vector<std::string>& ids);
    void untrack(const std::string& key);

    // One query for every tracked id; none when nothing is tracked. Returns whether it queried.
    // A failed query (squeue's Error) is kept for the followers it was for, not thrown here.
    bool poll();

    // Runs poll() every `interval_s` seconds on a thread of its own, until stop().
    void start(double interval_s);
    void stop();

    struct Snapshot {
        std::vector<QueueEntry> entries;   // those of key's ids ("12", "12_3", "12_[4-7]")
        std::uint64_t generation = 0;      // pass it back as `after` to wait for a newer poll
        std::optional<std::string> error;  // that poll's squeue failed: why (entries empty)
    };
    // The entries of key's ids from the first poll after poll number `after` that covered all of
    // them: waits for it, looking at `cancelled` every 50 ms (nullopt once it is true). A key
    // with no ids gets an empty snapshot at once.
    std::optional<Snapshot> next(const std::string& key, std::uint64_t after,
                                 const std::function<bool()>& cancelled);

    std::uint64_t polls() const;  // queries run so far

private:
    Query query_;
    mutable std::mutex m_;
    std::condition_variable cv_;
    std::map<std::string, std::vector<std::string>> tracked_;
    // The latest poll: its number, the ids it asked for, their entries by base id, its error.
    std::uint64_t generation_ = 0, queries_ = 0;
    std::set<std::string> covered_;
    std::map<std::string, std::vector<QueueEntry>> by_id_;
    std::optional<std::string> error_;
    bool stopping_ = false;
    std::thread thread_;
};

// "12" for "12", "12_3", "12_[0-3]": the id sbatch answered for the job (or array job).
std::string base_job_id(const std::string& queue_id);

}  // namespace tracevol::slurm
