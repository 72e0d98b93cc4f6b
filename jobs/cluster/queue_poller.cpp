#include "jobs/cluster/queue_poller.h"

#include <algorithm>
#include <chrono>

#include "core/util/error.h"

namespace tracevol::slurm {

std::string base_job_id(const std::string& queue_id) {
    return queue_id.substr(0, queue_id.find('_'));
}

QueuePoller::QueuePoller(Query query) : query_(std::move(query)) {}

QueuePoller::~QueuePoller() { stop(); }

void QueuePoller::track(const std::string& key, const std::vector<std::string>& ids) {
    std::lock_guard lk(m_);
    tracked_[key] = ids;
}

void QueuePoller::untrack(const std::string& key) {
    std::lock_guard lk(m_);
    tracked_.erase(key);
}

bool QueuePoller::poll() {
    std::set<std::string> ids;
    {
        std::lock_guard lk(m_);
        for (const auto& [key, v] : tracked_) ids.insert(v.begin(), v.end());
    }
    if (ids.empty()) return false;
    // The query runs unlocked: followers keep reading the previous poll meanwhile.
    std::map<std::string, std::vector<QueueEntry>> by_id;
    std::optional<std::string> error;
    try {
        for (QueueEntry& e : query_(std::vector<std::string>(ids.begin(), ids.end())))
            by_id[base_job_id(e.id)].push_back(std::move(e));
    } catch (const Error& e) {
        error = e.message();  // slurmctld restarting: each follower says so, waits for the next
    } catch (const std::exception& e) {
        error = e.what();
    }
    {
        std::lock_guard lk(m_);
        ++generation_;
        ++queries_;
        covered_ = std::move(ids);
        by_id_ = std::move(by_id);
        error_ = std::move(error);
    }
    cv_.notify_all();
    return true;
}

void QueuePoller::start(double interval_s) {
    stop();
    {
        std::lock_guard lk(m_);
        stopping_ = false;
    }
    const auto interval = std::chrono::duration<double>(std::max(0.05, interval_s));
    thread_ = std::thread([this, interval] {
        std::unique_lock lk(m_);
        while (!stopping_) {
            lk.unlock();
            const auto next = std::chrono::steady_clock::now() + interval;
            poll();
            lk.lock();
            cv_.wait_until(lk, next, [&] { return stopping_; });
        }
    });
}

void QueuePoller::stop() {
    {
        std::lock_guard lk(m_);
        stopping_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
}

std::optional<QueuePoller::Snapshot> QueuePoller::next(const std::string& key, std::uint64_t after,
                                                       const std::function<bool()>& cancelled) {
    std::unique_lock lk(m_);
    for (;;) {
        const auto it = tracked_.find(key);
        if (it == tracked_.end())
            throw Error(ErrorKind::Internal, "squeue poller", "chain " + key + " is not tracked");
        bool covered = generation_ > after || it->second.empty();
        for (const std::string& id : it->second) covered = covered && covered_.count(id) > 0;
        if (covered) {
            Snapshot s;
            s.generation = generation_;
            s.error = error_;
            if (error_) return s;
            for (const std::string& id : it->second)
                if (const auto e = by_id_.find(id); e != by_id_.end())
                    s.entries.insert(s.entries.end(), e->second.begin(), e->second.end());
            return s;
        }
        if (cancelled && cancelled()) return std::nullopt;
        cv_.wait_for(lk, std::chrono::milliseconds(50));
    }
}

std::uint64_t QueuePoller::polls() const {
    std::lock_guard lk(m_);
    return queries_;
}

}  // namespace tracevol::slurm
