// Counters of the job service since it started (uploads, HTTP responses, finished jobs, stage
// and job durations) and their Prometheus text exposition (format 0.0.4), together with the
// store's jobs by state. Thread-safe. Depends on jobs/store for the state names.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include "jobs/store/job_store.h"

namespace tracevol {

class ServiceMetrics {
public:
    void add_upload(std::uint64_t bytes);
    void count_request(int status);
    void count_finished(JobState state);
    void add_stage(const std::string& stage, double seconds);
    void add_job_seconds(double seconds);
    // Mean run time of the jobs finished since start; `fallback` before the first.
    double mean_job_seconds(double fallback) const;

    std::string text(const std::map<JobState, std::int64_t>& jobs_by_state, int workers,
                     int busy_workers) const;

private:
    struct Sum {
        double seconds = 0;
        std::int64_t count = 0;
    };
    mutable std::mutex m_;
    std::uint64_t upload_bytes_ = 0;
    std::map<int, std::uint64_t> requests_;
    std::map<JobState, std::uint64_t> finished_;
    std::map<std::string, Sum> stages_;
    Sum jobs_;
};

}  // namespace tracevol
