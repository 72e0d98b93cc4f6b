// tracevol serve: the HTTP job server (docs/api.md). Binds 127.0.0.1 unless told otherwise,
// runs jobs on a fixed worker pool with state in --data-dir, and stops cleanly on SIGINT or
// SIGTERM (running jobs are queued again for the next start).
#include "server/serve_command.h"

#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "core/io/atomic_file.h"
#include "core/render/gl_context.h"
#include "core/util/error.h"
#include "jobs/cli/args.h"
#include "jobs/cli/field_options.h"
#include "jobs/service/job_service.h"
#include "server/http_server.h"

namespace tracevol::cli {

namespace {

// The token file's first line, without surrounding white space.
std::string read_token(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw Error(ErrorKind::Io, path, "cannot read the token file");
    std::string token;
    std::getline(in, token);
    const auto b = token.find_first_not_of(" \t\r");
    const auto e = token.find_last_not_of(" \t\r");
    token = b == std::string::npos ? "" : token.substr(b, e - b + 1);
    if (token.size() < 16)
        throw Error(ErrorKind::InvalidArgument, path,
                    "the token must be at least 16 characters (e.g. openssl rand -hex 32)");
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && (st.st_mode & S_IROTH))
        std::fprintf(stderr, "tracevol serve: warning: %s is readable by everyone\n", path.c_str());
    return token;
}

bool is_loopback(const std::string& host) {
    return host == "127.0.0.1" || host == "localhost" || host == "::1" ||
           host.rfind("127.", 0) == 0;
}

// Each waiting connection holds a descriptor: take the hard limit, not the usual soft 1024.
void raise_descriptor_limit() {
    rlimit r{};
    if (::getrlimit(RLIMIT_NOFILE, &r) == 0 && r.rlim_cur < r.rlim_max) {
        r.rlim_cur = r.rlim_max;
        ::setrlimit(RLIMIT_NOFILE, &r);
    }
}

// Refuses an unknown --backend now, not at the first job or only in /readyz.
void check_backend_name(const std::string& name) {
    if (name.empty() || name == "auto") return;
    const std::vector<std::string> known = gl_backend_names();
    if (std::find(known.begin(), known.end(), name) != known.end()) return;
    std::string list = "auto";
    for (const auto& k : known) list += ", " + k;
    throw Error(ErrorKind::InvalidArgument, "--backend",
                "'" + name + "' is not a GL backend (" + list + ")");
}

}  // namespace

int cmd_serve(const std::vector<std::string>& argv) {
    const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
    const std::vector<OptionSpec> specs = {
        {"host", true, false, "ADDR  address to listen on (default 127.0.0.1)"},
        {"port", true, false, "N  port (default 8080; 0 = any free port)"},
        {"port-file", true, false, "FILE  write the port there once listening (for scripts)"},
        {"data-dir", true, false, "DIR  job store, uploads and outputs (default ./tracevol-data)"},
        {"workers", true, false,
         "N  jobs run at once, each with its own GL context (default cores/2)"},
        {"threads", true, false, "N  threads per job (default cores/workers)"},
        {"token-file", true, false, "FILE  require 'Authorization: Bearer <first line of FILE>'"},
        {"max-upload", true, false, "BYTES  largest field upload (default 1G; K/M/G)"},
        {"max-queue", true, false, "N  queued jobs before 429 (default 100)"},
        {"job-memory", true, false, "BYTES  refuse jobs estimated above this (default 8G)"},
        {"job-timeout", true, false, "SECONDS  wall-time limit of one job (default 3600)"},
        {"cache-dir", true, false,
         "DIR  artifact cache shared by the workers (default DATA/cache)"},
        {"cache-limit", true, false, "BYTES  size kept in the cache (default 2G)"},
        {"backend", true, false, "NAME  GL backend: egl, osmesa or auto"},
        {"http-threads", true, false,
         "N  requests served at once (default 16; waiting connections hold none)"},
        {"header-timeout", true, false,
         "SECONDS  a request's headers must arrive within this (default 10)"},
        {"io-timeout", true, false,
         "SECONDS  a body or response may take this long plus 1 s per 16 KiB (default 10)"},
        {"help", false, false, "show this help"},
    };
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol serve [options]\n\n" << format_options(specs);
        return 0;
    }
    args.expect_no_positional();
    ServiceOptions so;
    so.data_dir = args.str_or("data-dir", "tracevol-data");
    so.workers = args.int_or("workers", std::max(1, cores / 2), 1, 256);
    so.threads_per_job = args.int_or("threads", 0, 0, 1024);
    if (auto v = args.str("max-upload")) so.max_upload = parse_bytes(*v, "--max-upload");
    so.max_queue = args.int_or("max-queue", 100, 1, 1000000);
    if (auto v = args.str("job-memory")) so.job_memory = parse_bytes(*v, "--job-memory");
    so.job_timeout_s = args.positive_or("job-timeout", 3600);
    so.cache_dir = args.str_or("cache-dir", "");
    if (auto v = args.str("cache-limit")) so.cache_limit = parse_bytes(*v, "--cache-limit");
    so.backend = args.str_or("backend", "");
    check_backend_name(so.backend);
    HttpServerOptions ho;
    ho.host = args.str_or("host", "127.0.0.1");
    ho.port = args.int_or("port", 8080, 0, 65535);
    ho.threads = args.int_or("http-threads", 16, 2, 1024);
    ho.header_timeout_s = args.positive_or("header-timeout", 10);
    ho.io_grace_s = args.positive_or("io-timeout", 10);
    if (auto f = args.str("token-file")) ho.token = read_token(*f);
    if (!is_loopback(ho.host) && ho.token.empty())
        std::fprintf(stderr,
                     "tracevol serve: warning: listening on %s without --token-file: anyone who "
                     "reaches it can submit jobs\n",
                     ho.host.c_str());

    // Signals go to one thread that stops the server; the others never see them.
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    sigaddset(&stop_signals, SIGUSR1);  // our own wake-up when the server stops otherwise
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    raise_descriptor_limit();
    JobService service(so);
    HttpServer http(service, ho);
    const int port = http.bind();
    if (auto f = args.str("port-file"))
        write_file_atomically(*f, [&](std::ostream& o) { o << port << "\n"; });
    std::fprintf(stderr, "tracevol serve: listening on http://%s:%d (%d workers, data in %s)\n",
                 ho.host.c_str(), port, so.workers, so.data_dir.c_str());
    std::thread signal_thread([&] {
        int sig = 0;
        sigwait(&stop_signals, &sig);
        if (sig != SIGUSR1)
            std::fprintf(stderr, "tracevol serve: %s: stopping\n",
                         sig == SIGINT ? "SIGINT" : "SIGTERM");
        http.stop();
    });
    http.run();
    pthread_kill(signal_thread.native_handle(), SIGUSR1);
    signal_thread.join();
    return 0;  // ~JobService stops the workers; their running jobs are queued again
}

std::vector<ExtraCommand> server_commands() {
    return {
        {"serve", "serve [--port N]               HTTP job server (docs/api.md)", cmd_serve},
        {"bench serve",
         "bench serve                    status requests/s, p99 latency, jobs/minute", bench_serve},
    };
}

}  // namespace tracevol::cli
