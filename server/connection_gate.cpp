#include "server/connection_gate.h"

#include <arpa/inet.h>
#include <httplib.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include "core/util/error.h"
#include "server/http_head.h"

namespace tracevol {

namespace {

using Clock = std::chrono::steady_clock;

thread_local bool tls_too_slow = false;

double seconds_since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

const char* reason_phrase(int status) {
    switch (status) {
        case 400:
            return "Bad Request";
        case 408:
            return "Request Timeout";
        case 411:
            return "Length Required";
        case 414:
            return "URI Too Long";
        case 431:
            return "Request Header Fields Too Large";
        case 503:
            return "Service Unavailable";
        case 505:
            return "HTTP Version Not Supported";
    }
    return "Error";
}

void close_socket(int fd) {
    ::shutdown(fd, SHUT_RDWR);
    ::close(fd);
}

void address_of(int fd, bool peer, std::string& ip, int& port) {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    const int rc = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len)
                        : ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    ip.clear();
    port = 0;
    if (rc != 0) return;
    char text[INET6_ADDRSTRLEN] = {};
    if (addr.ss_family == AF_INET) {
        const auto* a = reinterpret_cast<const sockaddr_in*>(&addr);
        ::inet_ntop(AF_INET, &a->sin_addr, text, sizeof text);
        port = ntohs(a->sin_port);
    } else if (addr.ss_family == AF_INET6) {
        const auto* a = reinterpret_cast<const sockaddr_in6*>(&addr);
        ::inet_ntop(AF_INET6, &a->sin6_addr, text, sizeof text);
        port = ntohs(a->sin6_port);
    }
    ip = text;
}

// The stream a worker serves one request through: the head from memory (already checked and
// rewritten), then the socket. Every wait is sliced so that a stop is noticed at once, and
// ends when the client has moved fewer bytes than the minimum rate allows for the time since
// the request began (after a grace period).
class GateStream : public httplib::Stream {
public:
    GateStream(int fd, std::string head, std::uint64_t body, const GateOptions& o,
               const std::atomic<bool>& stopping)
        : fd_(fd), head_(std::move(head)), body_(body), options_(o), stopping_(stopping) {}

    bool is_readable() const override {
        return pos_ < head_.size() || wait(POLLIN, received_, read_start_);
    }
    bool is_writable() const override {
        if (!write_started_) write_start_ = Clock::now(), write_started_ = true;
        return wait(POLLOUT, sent_, write_start_);
    }
    ssize_t read(char* ptr, size_t size) override {
        if (pos_ < head_.size()) {
            const std::size_t n = std::min(size, head_.size() - pos_);
            std::memcpy(ptr, head_.data() + pos_, n);
            pos_ += n;
            return ssize_t(n);
        }
        for (;;) {
            if (!wait(POLLIN, received_, read_start_)) return -1;
            const ssize_t n = ::recv(fd_, ptr, size, MSG_DONTWAIT);
            if (n > 0) received_ += std::uint64_t(n);
            if (n >= 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) return n;
        }
    }
    ssize_t write(const char* ptr, size_t size) override {
        if (!write_started_) write_start_ = Clock::now(), write_started_ = true;
        for (;;) {
            if (!wait(POLLOUT, sent_, write_start_)) return -1;
            const ssize_t n = ::send(fd_, ptr, size, MSG_DONTWAIT | MSG_NOSIGNAL);
            if (n > 0) sent_ += std::uint64_t(n);
            if (n >= 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) return n;
        }
    }
    void get_remote_ip_and_port(std::string& ip, int& port) const override {
        address_of(fd_, true, ip, port);
    }
    void get_local_ip_and_port(std::string& ip, int& port) const override {
        address_of(fd_, false, ip, port);
    }
    int socket() const override { return fd_; }

    bool too_slow() const { return too_slow_; }
    // Whether the handler read the whole body: if not, the rest would be taken for the next
    // request, so the connection closes.
    bool body_read() const { return received_ >= body_; }

private:
    // Waits until the socket is ready for `events`, the stop, or the rate deadline of a
    // direction that has moved `moved` bytes since `start`.
    bool wait(short events, std::uint64_t moved, Clock::time_point start) const {
        for (;;) {
            if (stopping_) return false;
            const double allowed = options_.grace_s + double(moved) / options_.min_rate;
            const double left = allowed - seconds_since(start);
            if (left <= 0) {
                too_slow_ = tls_too_slow = true;
                return false;
            }
            pollfd p{fd_, events, 0};
            const int ms = int(std::min(left * 1000.0, 200.0)) + 1;
            const int rc = ::poll(&p, 1, ms);
            if (rc > 0) return (p.revents & (events | POLLHUP | POLLERR)) != 0;
            if (rc < 0 && errno != EINTR) return false;
        }
    }

    int fd_;
    std::string head_;
    std::size_t pos_ = 0;
    std::uint64_t body_;
    const GateOptions& options_;
    const std::atomic<bool>& stopping_;
    Clock::time_point read_start_ = Clock::now();
    mutable Clock::time_point write_start_;
    mutable bool write_started_ = false;
    mutable bool too_slow_ = false;
    std::uint64_t received_ = 0, sent_ = 0;
};

}  // namespace

bool current_request_too_slow() { return tls_too_slow; }

struct ConnectionGate::Impl {
    GateOptions options;
    ServeRequest serve;
    ErrorBody error_body;
    CountStatus count;

    struct Waiting {
        Clock::time_point since;
        int served = 0;  // requests already answered on this connection
    };
    int epoll_fd = -1, wake_fd = -1;
    std::mutex m;  // guards waiting, incoming and stopped
    std::unordered_map<int, Waiting> waiting;
    std::deque<std::pair<int, int>> incoming;  // (fd, served) to register
    bool stopped = false;
    std::atomic<bool> stopping{false};
    std::atomic<int> in_flight{0};  // connections with a worker
    std::thread watcher;
    std::unique_ptr<httplib::ThreadPool> pool;

    Impl(const GateOptions& o, ServeRequest s, ErrorBody e, CountStatus c)
        : options(o), serve(std::move(s)), error_body(std::move(e)), count(std::move(c)) {
        epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
        wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
        if (epoll_fd < 0 || wake_fd < 0)
            throw Error(ErrorKind::Io, "epoll", "cannot create the connection watcher");
        epoll_event ev{};
        ev.events = EPOLLIN;
        ev.data.fd = wake_fd;
        ::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, wake_fd, &ev);
        pool = std::make_unique<httplib::ThreadPool>(std::size_t(std::max(1, options.workers)));
        watcher = std::thread([this] { watch(); });
    }

    void wake() {
        const std::uint64_t one = 1;
        [[maybe_unused]] const auto n = ::write(wake_fd, &one, sizeof one);
    }

    // Writes a whole small response if the socket takes it now, then closes the connection.
    void refuse(int fd, int status, const std::string& code, const std::string& detail) {
        const std::string body = error_body(status, code, detail);
        std::string r =
            "HTTP/1.1 " + std::to_string(status) + " " + reason_phrase(status) +
            "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
            "\r\nConnection: close\r\n";
        if (status == 503) r += "Retry-After: 1\r\n";
        r += "\r\n" + body;
        [[maybe_unused]] const auto n = ::send(fd, r.data(), r.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
        count(status);
        close_socket(fd);
    }

    void add(int fd, int served) {
        {
            std::lock_guard lk(m);
            if (!stopped) {
                incoming.emplace_back(fd, served);
                fd = -1;
            }
        }
        if (fd >= 0) close_socket(fd);
        wake();
    }

    void register_incoming() {
        std::deque<std::pair<int, int>> batch;
        {
            std::lock_guard lk(m);
            batch.swap(incoming);
        }
        for (const auto& [fd, served] : batch) {
            if (int(waiting.size()) >= options.max_waiting) {
                refuse(fd, 503, "too_many_connections",
                       "the server holds too many open connections; try again shortly");
                continue;
            }
            waiting[fd] = Waiting{Clock::now(), served};
            epoll_event ev{};
            ev.events = EPOLLIN | EPOLLRDHUP | EPOLLET;
            ev.data.fd = fd;
            // Level state is reported on ADD, so a pipelined request already there is seen.
            if (::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, fd, &ev) != 0) {
                waiting.erase(fd);
                close_socket(fd);
            }
        }
    }

    void drop(int fd) {
        ::epoll_ctl(epoll_fd, EPOLL_CTL_DEL, fd, nullptr);
        waiting.erase(fd);
    }

    // Looks at what a waiting connection has sent so far, without taking it.
    void inspect(int fd) {
        auto it = waiting.find(fd);
        if (it == waiting.end()) return;
        std::string peek(kMaxRequestHead + 1, '\0');
        const ssize_t n = ::recv(fd, peek.data(), peek.size(), MSG_PEEK | MSG_DONTWAIT);
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return;
        if (n <= 0) {  // closed by the client, or an error
            drop(fd);
            close_socket(fd);
            return;
        }
        peek.resize(std::size_t(n));
        const std::size_t end = request_head_end(peek);
        if (end == std::string::npos) {
            if (peek.size() > kMaxRequestHead) {
                drop(fd);
                refuse(fd, 431, "headers_too_large",
                       "the request head is larger than " + std::to_string(kMaxRequestHead >> 10) +
                           " KiB");
            }
            return;
        }
        const int served = it->second.served;
        drop(fd);
        ++in_flight;
        pool->enqueue([this, fd, end, served] { run(fd, end, served); });
    }

    // Connections that sent no whole head in time: 408 if they sent something, else closed.
    void sweep() {
        std::vector<int> late;
        for (const auto& [fd, w] : waiting)
            if (seconds_since(w.since) > options.header_timeout_s) late.push_back(fd);
        for (int fd : late) {
            char c = 0;
            const bool sent = ::recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT) > 0;
            drop(fd);
            if (sent) {
                refuse(fd, 408, "request_timeout",
                       "the request head did not arrive within " +
                           std::to_string(int(options.header_timeout_s)) + " s");
            } else {
                close_socket(fd);
            }
        }
    }

    void watch() {
        std::vector<epoll_event> events(256);
        auto last_sweep = Clock::now();
        while (!stopping) {
            const int n = ::epoll_wait(epoll_fd, events.data(), int(events.size()), 200);
            for (int i = 0; i < n; ++i) {
                const int fd = events[std::size_t(i)].data.fd;
                if (fd == wake_fd) {
                    std::uint64_t v = 0;
                    [[maybe_unused]] const auto r = ::read(wake_fd, &v, sizeof v);
                    register_incoming();
                } else {
                    inspect(fd);
                }
            }
            if (seconds_since(last_sweep) > 0.25) {
                sweep();
                last_sweep = Clock::now();
            }
        }
        std::lock_guard lk(m);
        for (const auto& [fd, w] : waiting) close_socket(fd);
        waiting.clear();
        for (const auto& [fd, served] : incoming) close_socket(fd);
        incoming.clear();
    }

    // A worker: takes the head off the socket, checks it, serves the request, and gives the
    // connection back to the waiting room if it stays open.
    void run(int fd, std::size_t head_size, int served) {
        tls_too_slow = false;
        std::string raw(head_size, '\0');
        std::size_t got = 0;
        while (got < head_size) {  // peeked before, so it is there
            const ssize_t n = ::recv(fd, raw.data() + got, head_size - got, MSG_DONTWAIT);
            if (n <= 0) break;
            got += std::size_t(n);
        }
        bool keep = false;
        if (got == head_size && !stopping) {
            HeadCheck check = check_request_head(raw);
            if (check.status != 0) {
                refuse(fd, check.status, check.code, check.detail);
                fd = -1;
            } else {
                GateStream stream(fd, std::move(check.head), check.content_length, options,
                                  stopping);
                const bool last = served + 1 >= options.max_requests_per_connection;
                keep = serve(stream, last) && !last && !stream.too_slow() && stream.body_read();
            }
        }
        tls_too_slow = false;
        if (fd >= 0) {
            if (keep && !stopping) {
                add(fd, served + 1);
            } else {
                close_socket(fd);
            }
        }
        --in_flight;
    }

    void stop() {
        {
            std::lock_guard lk(m);
            if (stopped) return;
            stopped = true;
        }
        stopping = true;
        wake();
        if (watcher.joinable()) watcher.join();
        pool->shutdown();
        ::close(epoll_fd);
        ::close(wake_fd);
    }
};

ConnectionGate::ConnectionGate(const GateOptions& options, ServeRequest serve, ErrorBody error_body,
                               CountStatus count)
    : impl_(std::make_unique<Impl>(options, std::move(serve), std::move(error_body),
                                   std::move(count))) {}

ConnectionGate::~ConnectionGate() { stop(); }

void ConnectionGate::add(int fd) {
    int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    impl_->add(fd, 0);
}

void ConnectionGate::stop() { impl_->stop(); }

}  // namespace tracevol
