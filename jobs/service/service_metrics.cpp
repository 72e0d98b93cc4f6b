#include "jobs/service/service_metrics.h"

#include <cstdio>

namespace tracevol {

namespace {

void family(std::string& out, const char* name, const char* type, const char* help) {
    out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
}

void sample(std::string& out, const std::string& name, const std::string& labels, double value) {
    char b[64];
    std::snprintf(b, sizeof b, "%.17g", value);
    out += name + (labels.empty() ? "" : "{" + labels + "}") + " " + b + "\n";
}

const JobState kStates[] = {JobState::Queued, JobState::Running, JobState::Succeeded,
                            JobState::Failed, JobState::Cancelled};

}  // namespace

void ServiceMetrics::add_upload(std::uint64_t bytes) {
    std::lock_guard lk(m_);
    upload_bytes_ += bytes;
}

void ServiceMetrics::count_request(int status) {
    std::lock_guard lk(m_);
    ++requests_[status];
}

void ServiceMetrics::count_finished(JobState state) {
    std::lock_guard lk(m_);
    ++finished_[state];
}

void ServiceMetrics::add_stage(const std::string& stage, double seconds) {
    std::lock_guard lk(m_);
    stages_[stage].seconds += seconds;
    ++stages_[stage].count;
}

void ServiceMetrics::add_job_seconds(double seconds) {
    std::lock_guard lk(m_);
    jobs_.seconds += seconds;
    ++jobs_.count;
}

double ServiceMetrics::mean_job_seconds(double fallback) const {
    std::lock_guard lk(m_);
    return jobs_.count ? jobs_.seconds / double(jobs_.count) : fallback;
}

std::string ServiceMetrics::text(const std::map<JobState, std::int64_t>& jobs_by_state, int workers,
                                 int busy_workers) const {
    std::lock_guard lk(m_);
    std::string o;
    family(o, "tracevol_jobs", "gauge", "Jobs in the store by state.");
    for (JobState s : kStates) {
        const auto it = jobs_by_state.find(s);
        sample(o, "tracevol_jobs", "state=\"" + std::string(to_string(s)) + "\"",
               double(it == jobs_by_state.end() ? 0 : it->second));
    }
    family(o, "tracevol_queue_depth", "gauge", "Jobs waiting for a worker.");
    const auto q = jobs_by_state.find(JobState::Queued);
    sample(o, "tracevol_queue_depth", "", double(q == jobs_by_state.end() ? 0 : q->second));
    family(o, "tracevol_workers", "gauge", "Workers in the pool.");
    sample(o, "tracevol_workers", "", workers);
    family(o, "tracevol_workers_busy", "gauge", "Workers running a job.");
    sample(o, "tracevol_workers_busy", "", busy_workers);
    family(o, "tracevol_jobs_finished_total", "counter",
           "Jobs that reached a final state since the server started.");
    for (JobState s : {JobState::Succeeded, JobState::Failed, JobState::Cancelled}) {
        const auto it = finished_.find(s);
        sample(o, "tracevol_jobs_finished_total", "state=\"" + std::string(to_string(s)) + "\"",
               double(it == finished_.end() ? 0 : it->second));
    }
    family(o, "tracevol_stage_seconds", "summary",
           "Time in pipeline stages of the jobs that succeeded since the server started.");
    for (const auto& [stage, sum] : stages_) {
        sample(o, "tracevol_stage_seconds_sum", "stage=\"" + stage + "\"", sum.seconds);
        sample(o, "tracevol_stage_seconds_count", "stage=\"" + stage + "\"", double(sum.count));
    }
    family(o, "tracevol_job_seconds", "summary", "Run time of the jobs that succeeded.");
    sample(o, "tracevol_job_seconds_sum", "", jobs_.seconds);
    sample(o, "tracevol_job_seconds_count", "", double(jobs_.count));
    family(o, "tracevol_upload_bytes_total", "counter", "Bytes of field uploads received.");
    sample(o, "tracevol_upload_bytes_total", "", double(upload_bytes_));
    family(o, "tracevol_http_responses_total", "counter", "HTTP responses by status code.");
    for (const auto& [code, n] : requests_)
        sample(o, "tracevol_http_responses_total", "code=\"" + std::to_string(code) + "\"",
               double(n));
    return o;
}

}  // namespace tracevol
