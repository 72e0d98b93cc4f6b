// The HTTP edge of the job service: cpp-httplib routes for /v1/jobs (submit, status, list,
// cancel, frames, artifacts, archive), /healthz, /readyz and /metrics; bearer-token checks;
// upload streaming to disk with its size limit; and the one place where ServiceErrors become
// status codes with JSON bodies. Depends on jobs/service and cpp-httplib.
#pragma once

#include <memory>
#include <string>

#include "server/token_file.h"

namespace tracevol {

class JobService;

struct HttpServerOptions {
    std::string host = "127.0.0.1";
    int port = 8080;               // 0: any free port (see HttpServer::port())
    TokenTable tokens;             // no entries: no authentication
    int threads = 16;              // requests served at once (idle and slow connections hold none)
    double header_timeout_s = 10;  // a request head must arrive whole within this
    double io_grace_s = 10;        // a body or response may take this long, plus ...
    double min_rate = 16 * 1024;   // ... a second per this many bytes moved
};

class HttpServer {
public:
    HttpServer(JobService& service, const HttpServerOptions& options);
    ~HttpServer();
    HttpServer(const HttpServer&) = delete;
    HttpServer& operator=(const HttpServer&) = delete;

    // Binds and listens; throws Error(Io) when the address cannot be bound. Returns the port.
    int bind();
    int port() const;
    // Serves until stop() (from any thread or a signal-handling thread).
    void run();
    void stop();
    // Replaces the tokens for the requests that follow (SIGHUP); safe from any thread.
    void set_tokens(const TokenTable& tokens);

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace tracevol
