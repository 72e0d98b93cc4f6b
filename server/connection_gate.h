// The waiting room of the HTTP server's connections. A connection costs no thread until its
// request head has arrived whole: one epoll thread watches every waiting socket (peeking, so
// the bytes stay for cpp-httplib to read), refuses heads that are malformed, too large or too
// slow, and hands complete ones to a fixed pool of workers. A worker reads the body and
// writes the response through a stream that fails once the client falls below a minimum
// rate, then gives a kept-alive connection back to the waiting room. So slow or idle clients,
// hundreds of them, hold a file descriptor each and never the threads that answer others.
// Depends on cpp-httplib (its Stream and ThreadPool) and Linux epoll.
#pragma once

#include <functional>
#include <memory>
#include <string>

namespace httplib {
class Stream;
}

namespace tracevol {

struct GateOptions {
    double header_timeout_s = 10;  // from accept (or the previous response) to a whole head
    double grace_s = 10;           // a body or response may take this long, plus ...
    double min_rate = 16 * 1024;   // ... one second per this many bytes it has moved
    int workers = 16;              // requests served at once
    int max_waiting = 4096;        // connections waiting for their head; more are refused
    int max_requests_per_connection = 100;
};

// Serves one request whose head is complete in `stream`; close: the last on its connection
// (send "Connection: close"). Returns whether the connection may stay open.
using ServeRequest = std::function<bool(httplib::Stream& stream, bool close)>;
// The JSON body of an error the gate answers itself (400, 408, 411, 414, 431, 503, 505).
using ErrorBody =
    std::function<std::string(int status, const std::string& code, const std::string& detail)>;
// Called with the status of every response the gate writes itself.
using CountStatus = std::function<void(int status)>;

class ConnectionGate {
public:
    ConnectionGate(const GateOptions& options, ServeRequest serve, ErrorBody error_body,
                   CountStatus count);
    ~ConnectionGate();
    ConnectionGate(const ConnectionGate&) = delete;
    ConnectionGate& operator=(const ConnectionGate&) = delete;

    // Takes an accepted socket (and closes it in the end). Thread-safe.
    void add(int fd);
    // Closes every waiting connection, makes the workers' streams fail within a fraction of a
    // second and joins the threads. Idempotent.
    void stop();

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

// True while the calling worker thread serves a request whose body or response stopped
// because the client was too slow (so a handler answers 408, not 400).
bool current_request_too_slow();

}  // namespace tracevol
