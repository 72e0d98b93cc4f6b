// tracevol bench serve: a server on loopback in this process, loaded over real HTTP by
// cpp-httplib clients. Table 1: status polling (GET /v1/jobs/{id}) by N concurrent clients,
// with the workers idle and with them rendering; requests/s and latency percentiles.
// Table 2: jobs per minute for a small builtin spec, submit to download of its frame.
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <random>
#include <thread>

#include "core/io/atomic_file.h"
#include "core/util/error.h"
#include "jobs/cli/args.h"
#include "jobs/cli/machine_info.h"
#include "jobs/service/job_service.h"
#include "server/http_server.h"
#include "server/serve_command.h"

namespace tracevol::cli {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, std::size_t(p * double(v.size() - 1) + 0.5))];
}

// The small job of table 2 (and the background load of table 1): a 32^3 tornado, four seeds,
// one 160 x 120 lit frame.
std::string small_spec(int frames) {
    return R"({"version": 1, "field": {"source": "builtin:tornado:32"},
  "lines": {"source": "seeds", "seeds": [[0.3, 0.5, 0.2], [0.7, 0.5, 0.2], [0.5, 0.3, 0.5], [0.5, 0.7, 0.5]]},
  "volumes": {"trace": [48, 48, 48]},
  "output": {"width": 160, "height": 120},
  "animation": {"frames": )" +
           std::to_string(frames) + R"(, "orbit_deg_per_frame": 3},
  "views": [{"mode": "trace", "appearance": "strips", "thickness": 0.03, "lighting": true}]})";
}

std::string field_of(const std::string& json, const std::string& key) {
    const auto at = json.find("\"" + key + "\":\"");
    if (at == std::string::npos) return "";
    const auto b = at + key.size() + 4;
    return json.substr(b, json.find('"', b) - b);
}

struct PollResult {
    double seconds = 0;
    std::vector<double> latencies_ms;
    int errors = 0;
};

PollResult poll(int port, const std::string& id, int clients, double seconds) {
    PollResult r;
    std::vector<std::vector<double>> lat{std::size_t(clients)};
    std::atomic<int> errors{0};
    const auto t0 = Clock::now();
    std::vector<std::thread> threads;
    for (int c = 0; c < clients; ++c)
        threads.emplace_back([&, c] {
            httplib::Client cli("127.0.0.1", port);
            cli.set_keep_alive(true);
            cli.set_tcp_nodelay(true);
            while (since(t0) < seconds) {
                const auto t = Clock::now();
                auto res = cli.Get("/v1/jobs/" + id);
                if (!res || res->status != 200) ++errors;
                lat[std::size_t(c)].push_back(since(t) * 1e3);
            }
        });
    for (auto& t : threads) t.join();
    r.seconds = since(t0);
    for (auto& l : lat) r.latencies_ms.insert(r.latencies_ms.end(), l.begin(), l.end());
    r.errors = errors;
    return r;
}

}  // namespace

int bench_serve(const std::vector<std::string>& argv) {
    const std::vector<OptionSpec> specs = {
        {"workers", true, false, "N  server workers (default 1)"},
        {"clients", true, false, "N  concurrent polling clients (default 8)"},
        {"seconds", true, false, "S  polling time per row (default 5)"},
        {"jobs", true, false, "N  jobs for the jobs/minute row (default 12)"},
        {"csv", true, false, "FILE  CSV (default out/bench/serve.csv)"},
        {"help", false, false, "show this help"},
    };
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol bench serve [options]\n\n" << format_options(specs);
        return 0;
    }
    args.expect_no_positional();
    const int workers = args.int_or("workers", 1, 1, 64);
    const int clients = args.int_or("clients", 8, 1, 256);
    const double seconds = args.positive_or("seconds", 5);
    const int jobs = args.int_or("jobs", 12, 1, 10000);

    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() /
                         ("tracevol_bench_serve_" + std::to_string(std::random_device{}()));
    std::string csv = "table,setting,value,unit\n";
    {
        ServiceOptions so;
        so.data_dir = dir.string();
        so.workers = workers;
        so.max_queue = 100000;
        JobService service(so);
        HttpServerOptions ho;
        ho.port = 0;
        ho.threads = std::max(16, clients + 4);
        HttpServer http(service, ho);
        const int port = http.bind();
        std::thread server([&] { http.run(); });
        httplib::Client cli("127.0.0.1", port);

        auto submit = [&](const std::string& spec) {
            auto res = cli.Post("/v1/jobs", spec, "application/json");
            if (!res || res->status != 202)
                throw Error(
                    ErrorKind::Internal, "bench serve",
                    "submission failed: " + (res ? res->body : httplib::to_string(res.error())));
            return field_of(res->body, "id");
        };
        std::printf("tracevol bench serve — %s\n", machine_description().c_str());
        std::printf("server: %d worker(s), %d HTTP threads; %d polling clients with keep-alive\n\n",
                    workers, ho.threads, clients);

        // Table 2 first: it also warms the cache and leaves a finished job to poll.
        const auto t0 = Clock::now();
        std::vector<std::string> ids;
        for (int i = 0; i < jobs; ++i) ids.push_back(submit(small_spec(1)));
        std::vector<double> turnaround;
        int failed = 0;
        for (const std::string& id : ids) {
            if (service.wait(id, 600) != "succeeded") ++failed;
            auto res = cli.Get("/v1/jobs/" + id + "/frames/0");
            if (!res || res->status != 200) ++failed;
            turnaround.push_back(since(t0));
        }
        const double total = since(t0);

        std::printf("%-44s %10s %10s %10s %10s %8s\n", "status polling (GET /v1/jobs/{id})",
                    "req/s", "p50 ms", "p99 ms", "max ms", "errors");
        auto row = [&](const char* name, const PollResult& r) {
            const double rps = double(r.latencies_ms.size()) / r.seconds;
            const double p50 = percentile(r.latencies_ms, 0.5),
                         p99 = percentile(r.latencies_ms, 0.99);
            const double mx = percentile(r.latencies_ms, 1.0);
            std::printf("%-44s %10.0f %10.2f %10.2f %10.2f %8d\n", name, rps, p50, p99, mx,
                        r.errors);
            char b[256];
            std::snprintf(b, sizeof b, "poll,%s,%.1f,req/s\npoll,%s,%.3f,p99 ms\n", name, rps, name,
                          p99);
            csv += b;
        };
        row("workers idle", poll(port, ids.front(), clients, seconds));
        // Background load: long jobs keep every worker rendering while the clients poll.
        std::vector<std::string> load;
        for (int w = 0; w < workers; ++w) load.push_back(submit(small_spec(400)));
        while (service.job_json(load.front()).find("\"frames\"") == std::string::npos &&
               service.job_json(load.front()).find("\"running\"") == std::string::npos)
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        row("workers rendering", poll(port, ids.front(), clients, seconds));
        // Cancellation latency: DELETE of a job that is drawing frames, until it is cancelled.
        std::vector<double> cancel_ms;
        for (const std::string& id : load) {
            const auto tc = Clock::now();
            cli.Delete("/v1/jobs/" + id);
            service.wait(id, 60);
            cancel_ms.push_back(since(tc) * 1e3);
        }

        std::printf("\n%-44s %10s %10s %10s %8s\n", "jobs (submit .. frame downloaded)", "jobs/min",
                    "p50 s", "last s", "failed");
        char name[96];
        std::snprintf(name, sizeof name, "%d x 32^3 tornado, 4 lines, 160x120 lit", jobs);
        std::printf("%-44s %10.1f %10.2f %10.2f %8d\n", name, 60.0 * jobs / total,
                    percentile(turnaround, 0.5), total, failed);
        char b[128];
        std::snprintf(b, sizeof b, "jobs,%s,%.2f,jobs/min\n", name, 60.0 * jobs / total);
        csv += b;
        std::printf("\ncancel a running job (DELETE .. state cancelled): max %.0f ms over %zu\n",
                    percentile(cancel_ms, 1.0), cancel_ms.size());
        std::snprintf(b, sizeof b, "cancel,running job,%.1f,max ms\n", percentile(cancel_ms, 1.0));
        csv += b;
        http.stop();
        server.join();
    }
    std::error_code ec;
    fs::remove_all(dir, ec);
    const std::string out = args.str_or("csv", "out/bench/serve.csv");
    write_file_atomically(out, [&](std::ostream& o) { o << csv; });
    std::printf("\nCSV: %s\n", out.c_str());
    return 0;
}

}  // namespace tracevol::cli
