// tracevol serve: the HTTP job server (docs/api.md). Binds 127.0.0.1 unless told otherwise,
// runs jobs on a fixed worker pool with state in --data-dir, reloads --token-file on SIGHUP,
// and stops cleanly on SIGINT or SIGTERM (running jobs are queued again for the next start).
#include "server/serve_command.h"

#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>

#include "core/image/image_io_module.h"
#include "core/io/atomic_file.h"
#include "core/render/gl_context.h"
#include "core/render/shader_cache.h"
#include "core/util/error.h"
#include "core/util/parallel.h"
#include "jobs/cli/args.h"
#include "jobs/cli/field_options.h"
#include "jobs/service/job_service.h"
#include "server/http_server.h"
#include "server/token_file.h"

namespace tracevol::cli {

namespace {

// The token file, checked; a warning when anyone may read it.
TokenTable load_tokens(const std::string& path) {
    TokenTable t = read_token_file(path);
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && (st.st_mode & S_IROTH))
        std::fprintf(stderr, "tracevol serve: warning: %s is readable by everyone\n", path.c_str());
    return t;
}

std::string describe(const TokenTable& t) {
    if (!t.named) return "one token";
    int admins = 0;
    for (const TokenEntry& e : t.entries) admins += e.admin;
    return std::to_string(t.entries.size()) + " named tokens (" + std::to_string(admins) +
           " admin)";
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
        {"token-file", true, false,
         "FILE  require 'Authorization: Bearer TOKEN': one token, or 'name token [admin]' a "
         "line (reloaded on SIGHUP)"},
        {"max-upload", true, false, "BYTES  largest field upload (default 1G; K/M/G)"},
        {"max-queue", true, false, "N  queued jobs before 429 (default 100)"},
        {"job-memory", true, false,
         "BYTES  refuse jobs estimated above this, stop a stage that holds more (default 8G)"},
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
        {"executor", true, false,
         "NAME  where jobs run: local (the workers, default) or slurm (a chain of Slurm jobs "
         "each, as `submit --to slurm`; the data dir must be on a filesystem every node sees)"},
        {"slurm-tasks", true, false, "N  frames array tasks per job (default 4)"},
        {"slurm-frames-per-task", true, false,
         "N  frames per array task (instead of --slurm-tasks)"},
        {"slurm-partition", true, false, "NAME  sbatch --partition"},
        {"slurm-account", true, false, "NAME  sbatch --account"},
        {"slurm-qos", true, false, "NAME  sbatch --qos"},
        {"slurm-time", true, false, "LIMIT  sbatch --time, for each job of a chain"},
        {"slurm-mem", true, false, "SIZE  sbatch --mem"},
        {"slurm-cpus-per-task", true, false, "N  sbatch --cpus-per-task (the jobs' threads)"},
        {"slurm-gpus-per-task", true, false, "N  sbatch --gpus-per-task, for the frames tasks"},
        {"slurm-constraint", true, false, "LIST  sbatch --constraint"},
        {"sbatch-arg", true, true, "ARG  one more sbatch argument (repeatable)"},
        {"slurm-poll", true, false, "SECONDS  how often a chain is looked at (default 1)"},
        {"help", false, false, "show this help"},
    };
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout << "usage: tracevol serve [options]\n\n" << format_options(specs);
        return 0;
    }
    args.expect_no_positional();
    ServiceOptions so;
    const std::string executor = args.str_or("executor", "local");
    if (executor != "local" && executor != "slurm")
        throw Error(ErrorKind::InvalidArgument, "--executor",
                    "'" + executor + "': expected local or slurm");
    so.executor = executor == "slurm" ? Executor::Slurm : Executor::Local;
    if (so.executor == Executor::Local) {
        for (const OptionSpec& o : specs)
            if ((o.name.rfind("slurm-", 0) == 0 || o.name == "sbatch-arg") && args.has(o.name))
                throw Error(ErrorKind::InvalidArgument, "--" + o.name,
                            "only with --executor slurm");
    } else {
        if (args.has("slurm-tasks") && args.has("slurm-frames-per-task"))
            throw Error(ErrorKind::InvalidArgument, "--slurm-tasks",
                        "give --slurm-tasks or --slurm-frames-per-task");
        so.slurm.tasks = args.int_or("slurm-tasks", 4, 1, 100000);
        so.slurm.frames_per_task = args.int_or("slurm-frames-per-task", 0, 0, 1 << 30);
        so.slurm.poll_s = args.number_in("slurm-poll", 1, 0.05, 3600);
        SlurmOptions& o = so.slurm.slurm;
        o.partition = args.str_or("slurm-partition", "");
        o.account = args.str_or("slurm-account", "");
        o.qos = args.str_or("slurm-qos", "");
        o.time = args.str_or("slurm-time", "");
        o.mem = args.str_or("slurm-mem", "");
        o.cpus_per_task = args.str_or("slurm-cpus-per-task", "");
        o.gpus_per_task = args.str_or("slurm-gpus-per-task", "");
        o.constraint = args.str_or("slurm-constraint", "");
        o.sbatch_args = args.all("sbatch-arg");
    }
    so.data_dir = args.str_or("data-dir", "tracevol-data");
    // On Slurm a worker only follows a chain: as many as jobs that may be in Slurm at once.
    so.workers = args.int_or("workers",
                             so.executor == Executor::Slurm ? 16 : std::max(1, cores / 2), 1, 256);
    so.threads_per_job = args.int_or("threads", 0, 0, 1024);
    if (auto v = args.str("max-upload")) so.max_upload = parse_bytes(*v, "--max-upload");
    so.max_queue = args.int_or("max-queue", 100, 1, 1000000);
    if (auto v = args.str("job-memory")) so.job_memory = parse_bytes(*v, "--job-memory");
    // Upper bounds keep every deadline a finite clock value: a year, an hour.
    so.job_timeout_s = args.number_in("job-timeout", 3600, 0.001, 365 * 86400);
    so.cache_dir = args.str_or("cache-dir", "");
    if (auto v = args.str("cache-limit")) so.cache_limit = parse_bytes(*v, "--cache-limit");
    so.backend = args.str_or("backend", "");
    // An unknown --backend (or TRACEVOL_GL_BACKEND) is refused now, not at the first job.
    resolve_gl_backend(so.backend);
    HttpServerOptions ho;
    ho.host = args.str_or("host", "127.0.0.1");
    ho.port = args.int_or("port", 8080, 0, 65535);
    ho.threads = args.int_or("http-threads", 16, 2, 1024);
    ho.header_timeout_s = args.number_in("header-timeout", 10, 0.001, 3600);
    ho.io_grace_s = args.number_in("io-timeout", 10, 0.001, 3600);
    const std::optional<std::string> token_file = args.str("token-file");
    if (token_file) ho.tokens = load_tokens(*token_file);
    if (!is_loopback(ho.host) && ho.tokens.entries.empty())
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
    sigaddset(&stop_signals, SIGHUP);   // reload the token file
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    // The image module (OpenImageIO) loads once per process, on its own thread (started after
    // the signal mask, so it never sees them) while the server starts; a missing module is
    // refused now, not at the first job. A server that stops before it has loaded (a port in
    // use) waits for the load on its way out (image_io_module.h).
    const ImageIoLoadWait wait_for_the_load;
    // Mesa's compiled shaders in the data dir (unless the environment names a folder): set
    // before the first thread starts and before any job opens GL.
    use_shader_cache_dir((std::filesystem::path(so.data_dir) / "mesa-shaders").string());
    start_parallel_workers(0);  // before the load holds the loader's lock (parallel.h)
    start_image_io_load();
    raise_descriptor_limit();
    JobService service(so);
    HttpServer http(service, ho);
    const int port = http.bind();
    if (auto f = args.str("port-file"))
        write_file_atomically(*f, [&](std::ostream& o) { o << port << "\n"; });
    std::fprintf(
        stderr, "tracevol serve: listening on http://%s:%d (%d workers%s, data in %s%s%s)\n",
        ho.host.c_str(), port, so.workers,
        so.executor == Executor::Slurm ? " following Slurm chains" : "", so.data_dir.c_str(),
        token_file ? ", " : "", token_file ? describe(ho.tokens).c_str() : "");
    std::thread signal_thread([&] {
        int sig = 0;
        for (;;) {
            sigwait(&stop_signals, &sig);
            if (sig != SIGHUP) break;
            if (!token_file) {
                std::fprintf(stderr, "tracevol serve: SIGHUP: no --token-file to reload\n");
                continue;
            }
            // A file that does not check keeps the tokens in use: a typo must not lock
            // everyone out, nor let anyone in.
            try {
                const TokenTable t = load_tokens(*token_file);
                http.set_tokens(t);
                std::fprintf(stderr, "tracevol serve: SIGHUP: reloaded %s from %s\n",
                             describe(t).c_str(), token_file->c_str());
            } catch (const std::exception& e) {
                std::fprintf(stderr,
                             "tracevol serve: SIGHUP: kept the previous tokens, the file is not "
                             "valid: %s\n",
                             e.what());
            }
        }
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
