#include "server/http_server.h"

#include <arpa/inet.h>
#include <httplib.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <semaphore>

#include "core/util/content_hash.h"
#include "core/util/error.h"
#include "jobs/service/job_service.h"
#include "server/connection_gate.h"
#include "server/http_head.h"

namespace tracevol {

namespace {

constexpr std::size_t kMaxSpecBytes = std::size_t(16) << 20;
constexpr std::uint64_t kMaxOtherBody = 64 << 10;  // of a request other than POST
constexpr const char* kJson = "application/json";
const std::string kId = "([0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12})";

int status_of(ServiceErrorKind kind) {
    switch (kind) {
        case ServiceErrorKind::BadRequest:
            return 400;
        case ServiceErrorKind::NotFound:
            return 404;
        case ServiceErrorKind::Conflict:
            return 409;
        case ServiceErrorKind::TooLarge:
            return 413;
        case ServiceErrorKind::QueueFull:
            return 429;
        case ServiceErrorKind::Internal:
            return 500;
    }
    return 500;
}

void send_error(httplib::Response& res, int status, const std::string& code,
                const std::string& detail) {
    res.status = status;
    res.set_content(ServiceError(ServiceErrorKind::Internal, code, detail).body_json(), kJson);
}

void send_error(httplib::Response& res, const ServiceError& e) {
    res.status = status_of(e.kind());
    if (e.kind() == ServiceErrorKind::QueueFull)
        res.set_header("Retry-After", std::to_string(int(std::ceil(e.retry_after_s))));
    res.set_content(e.body_json(), kJson);
}

// A failure that is not the client's: what it was goes to the server's log, which may name
// server paths; the client hears only that it happened.
void send_internal_error(const httplib::Request& req, httplib::Response& res,
                         const std::string& what) {
    std::fprintf(stderr, "tracevol serve: internal error on %s %s: %s\n", req.method.c_str(),
                 req.path.c_str(), what.c_str());
    send_error(res, 500, "internal", "an internal error; the server's log has the details");
}

// A request whose token stopped being valid between the pre-routing check and its handler
// (a SIGHUP reload in between): answered as any other wrong token.
struct Unauthorized : std::exception {};

void send_unauthorized(const httplib::Request& req, httplib::Response& res) {
    res.set_header("WWW-Authenticate", "Bearer realm=\"tracevol\"");
    send_error(res, 401, "unauthorized",
               req.get_header_value("Authorization").empty()
                   ? "this server wants 'Authorization: Bearer TOKEN'"
                   : "the bearer token is not this server's");
}

// Runs a handler; whatever it throws becomes a JSON error with its status.
template <class F>
void guarded(const httplib::Request& req, httplib::Response& res, F&& f) {
    try {
        f();
    } catch (const Unauthorized&) {
        send_unauthorized(req, res);
    } catch (const ServiceError& e) {
        send_error(res, e);
    } catch (const std::exception& e) {
        send_internal_error(req, res, e.what());
    }
}

using WriteRange =
    std::function<bool(std::uint64_t offset, std::uint64_t length, httplib::DataSink& sink)>;

// A body of known size and ETag, with If-None-Match, If-Range and Range (RFC 9110) answered
// here: the client's Range reaches us renamed (kRangeHeader), so cpp-httplib applies none.
// `content_headers` are those of the content itself (Content-Disposition), sent with 200 and
// 206 only; a 304 repeats the validators and caching headers a 200 would have carried.
void send_body(const httplib::Request& req, httplib::Response& res, std::uint64_t size,
               const std::string& etag, const std::string& content_type,
               const httplib::Headers& content_headers, bool immutable, WriteRange write) {
    const auto validators = [&] {
        res.set_header("ETag", etag);
        if (immutable) res.set_header("Cache-Control", "private, max-age=31536000, immutable");
    };
    if (req.has_header("If-None-Match") &&
        etag_matches_any(req.get_header_value("If-None-Match"), etag)) {
        validators();
        res.status = 304;
        return;
    }
    RangeDecision range;
    if (req.has_header(kRangeHeader) &&
        (!req.has_header("If-Range") || if_range_allows(req.get_header_value("If-Range"), etag)))
        range = decide_range(req.get_header_value(kRangeHeader), size);
    if (range.kind == RangeDecision::Unsatisfiable) {
        res.set_header("Content-Range", "bytes */" + std::to_string(size));
        send_error(res, 416, "range_not_satisfiable",
                   "no range of the request lies within the " + std::to_string(size) +
                       " bytes of this output");
        return;
    }
    validators();
    res.set_header("Accept-Ranges", "bytes");
    for (const auto& [name, value] : content_headers) res.set_header(name, value);
    std::uint64_t first = 0, length = size;
    if (range.kind == RangeDecision::Partial) {
        first = range.first;
        length = range.length;
        res.status = 206;
        res.set_header("Content-Range", "bytes " + std::to_string(first) + "-" +
                                            std::to_string(first + length - 1) + "/" +
                                            std::to_string(size));
    }
    res.set_content_provider(std::size_t(length), content_type,
                             [first, write = std::move(write)](std::size_t offset, std::size_t n,
                                                               httplib::DataSink& sink) {
                                 return write(first + offset, n, sink);
                             });
}

// A finished output file.
void send_file(const httplib::Request& req, httplib::Response& res, const OutputFile& f) {
    const std::string base = std::filesystem::path(f.name).filename().string();
    auto in = std::make_shared<std::ifstream>(f.path, std::ios::binary);
    send_body(req, res, f.size, f.etag, f.content_type,
              {{"Content-Disposition", "inline; filename=\"" + base + "\""}}, true,
              [in](std::uint64_t offset, std::uint64_t length, httplib::DataSink& sink) {
                  std::vector<char> buf(std::size_t(std::min<std::uint64_t>(length, 1 << 16)));
                  in->clear();
                  in->seekg(std::streamoff(offset));
                  in->read(buf.data(), std::streamsize(buf.size()));
                  const auto n = std::size_t(in->gcount());
                  return n > 0 && sink.write(buf.data(), n);
              });
}

// A ustar archive of files, streamed: header, data padded to 512 bytes, per file; two zero
// blocks at the end. Its size is known in advance, so clients see a Content-Length.
struct TarArchive {
    struct Entry {
        OutputFile file;
        std::string header;
        std::uint64_t start = 0;  // of the header in the archive
    };
    std::vector<Entry> entries;
    std::uint64_t size = 0;
    std::string etag;  // from the files' ETags and names: a new output is a new archive

    static std::string header(const std::string& name, std::uint64_t size, std::int64_t mtime) {
        char h[512] = {};
        std::string n = name, prefix;
        if (n.size() > 100) {  // ustar: split at a '/' into prefix (155) and name (100)
            const auto cut = n.rfind('/', n.size() - 1);
            if (cut != std::string::npos && cut <= 155 && n.size() - cut - 1 <= 100) {
                prefix = n.substr(0, cut);
                n = n.substr(cut + 1);
            }
        }
        std::memcpy(h, n.data(), std::min<std::size_t>(n.size(), 100));
        std::snprintf(h + 100, 8, "%07o", 0644);
        std::snprintf(h + 108, 8, "%07o", 0);
        std::snprintf(h + 116, 8, "%07o", 0);
        std::snprintf(h + 124, 12, "%011llo", static_cast<unsigned long long>(size));
        std::snprintf(h + 136, 12, "%011llo", static_cast<unsigned long long>(mtime));
        std::memset(h + 148, ' ', 8);
        h[156] = '0';
        std::memcpy(h + 257, "ustar", 6);
        std::memcpy(h + 263, "00", 2);
        std::memcpy(h + 265, "tracevol", 8);
        std::memcpy(h + 297, "tracevol", 8);
        std::memcpy(h + 345, prefix.data(), std::min<std::size_t>(prefix.size(), 155));
        unsigned sum = 0;
        for (unsigned char c : h) sum += c;
        std::snprintf(h + 148, 8, "%06o", sum);
        h[155] = ' ';
        return std::string(h, 512);
    }

    TarArchive(const std::string& folder, const std::vector<OutputFile>& files) {
        ContentHash h;
        for (const OutputFile& f : files) {
            struct stat st {};
            const std::int64_t mtime = ::stat(f.path.c_str(), &st) == 0 ? st.st_mtime : 0;
            entries.push_back({f, header(folder + "/" + f.name, f.size, mtime), size});
            size += 512 + (f.size + 511) / 512 * 512;
            h.add(f.name).add(f.etag).add(mtime);
        }
        size += 1024;
        etag = "\"" + h.hex() + "\"";
    }

    // Writes up to `length` bytes from `offset`.
    bool write(std::uint64_t offset, std::uint64_t length, httplib::DataSink& sink) const {
        auto it = std::upper_bound(entries.begin(), entries.end(), offset,
                                   [](std::uint64_t o, const Entry& e) { return o < e.start; });
        std::string chunk;
        if (offset >= size) return false;
        if (it == entries.begin()) {  // no files: only the end blocks
            chunk.assign(std::size_t(std::min<std::uint64_t>(size - offset, length)), '\0');
            return sink.write(chunk.data(), chunk.size());
        }
        const Entry& e = *(it - 1);
        const std::uint64_t in_entry = offset - e.start;
        const std::uint64_t data_end = 512 + e.file.size;
        const std::uint64_t padded = 512 + (e.file.size + 511) / 512 * 512;
        if (in_entry < 512) {
            chunk = e.header.substr(std::size_t(in_entry));
        } else if (in_entry < data_end) {
            std::ifstream in(e.file.path, std::ios::binary);
            in.seekg(std::streamoff(in_entry - 512));
            chunk.resize(std::size_t(std::min<std::uint64_t>(data_end - in_entry, 1 << 16)));
            in.read(chunk.data(), std::streamsize(chunk.size()));
            if (std::size_t(in.gcount()) != chunk.size()) return false;  // file changed
        } else if (in_entry < padded) {
            chunk.assign(std::size_t(padded - in_entry), '\0');
        } else {  // the end blocks
            chunk.assign(std::size_t(std::min<std::uint64_t>(size - offset, 1024)), '\0');
        }
        if (chunk.size() > length) chunk.resize(std::size_t(length));
        return sink.write(chunk.data(), chunk.size());
    }
};

// cpp-httplib 0.11 listens with a backlog of 5: a burst of clients (50 at once in the tests)
// overflows it and some connections are dropped after they sent their request. Listening
// again on the bound socket raises the backlog (Linux allows it); the socket is found by its
// port among this process's listening sockets.
void raise_listen_backlog(int port) {
    for (int fd = 3; fd < 4096; ++fd) {
        int listening = 0;
        socklen_t len = sizeof listening;
        if (::getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &len) != 0 || !listening)
            continue;
        sockaddr_storage addr{};
        socklen_t alen = sizeof addr;
        if (::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &alen) != 0) continue;
        int p = -1;
        if (addr.ss_family == AF_INET) p = ntohs(reinterpret_cast<sockaddr_in*>(&addr)->sin_port);
        if (addr.ss_family == AF_INET6)
            p = ntohs(reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port);
        if (p == port) ::listen(fd, SOMAXCONN);
    }
}

// Why binding failed, asked again of the kernel: the library reports only that it did.
std::string why_not_bindable(const std::string& host, int port) {
    addrinfo hints{}, *found = nullptr;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_PASSIVE;
    const std::string service = std::to_string(port);
    if (::getaddrinfo(host.empty() ? nullptr : host.c_str(), service.c_str(), &hints, &found) !=
            0 ||
        !found)
        return "not an address of this host";
    std::string why = "unknown reason";
    const int fd = ::socket(found->ai_family, found->ai_socktype, found->ai_protocol);
    if (fd >= 0) {
        int yes = 1;
        ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
        if (::bind(fd, found->ai_addr, found->ai_addrlen) != 0)
            why = errno == EADDRINUSE      ? "the port is in use by another process"
                  : errno == EACCES        ? "permission denied (ports below 1024 need privileges)"
                  : errno == EADDRNOTAVAIL ? "not an address of this host"
                                           : std::strerror(errno);
        ::close(fd);
    }
    ::freeaddrinfo(found);
    return why;
}

// The gate has checked that a Content-Length is at most 19 digits.
std::uint64_t content_length(const httplib::Request& req) {
    const std::string v = req.get_header_value("Content-Length");
    return v.empty() ? 0 : std::stoull(v);
}

// The methods a path takes, for a 405's Allow; "" when no route has the path.
std::string allowed_methods(const std::string& path) {
    static const std::regex job("/v1/jobs/" + kId);
    static const std::regex outputs("/v1/jobs/" + kId +
                                    "/(frames|frames/[0-9]{1,9}|artifacts/.+|archive)");
    if (path == "/v1/jobs") return "GET, POST";
    if (std::regex_match(path, job)) return "GET, DELETE";
    if (path == "/healthz" || path == "/readyz" || path == "/metrics" ||
        std::regex_match(path, outputs))
        return "GET";
    return "";
}

bool parse_int(const std::string& text, int lo, int hi, int* out) {
    if (text.empty() || text.size() > 9 || !std::all_of(text.begin(), text.end(), ::isdigit))
        return false;
    *out = std::stoi(text);
    return *out >= lo && *out <= hi;
}

// cpp-httplib's accept loop hands each connection to the gate instead of a thread of its own
// (process_and_close_socket is the library's hook for that; SSLServer overrides it too), and
// the gate's workers serve requests through the library's request processing.
class GatedServer : public httplib::Server {
public:
    ConnectionGate* gate = nullptr;
    bool serve(httplib::Stream& stream, bool close) {
        bool closed = false;
        const bool ok = process_request(stream, close, closed, nullptr);
        return ok && !closed;
    }

private:
    bool process_and_close_socket(socket_t sock) override {
        gate->add(sock);
        return true;
    }
};

// The accept loop's "task queue": handing a socket to the gate never blocks, so it runs inline.
struct InlineQueue : httplib::TaskQueue {
    void enqueue(std::function<void()> fn) override { fn(); }
    void shutdown() override {}
};

}  // namespace

struct HttpServer::Impl {
    JobService& service;
    HttpServerOptions options;
    GatedServer http;
    ConnectionGate gate;
    // Request bodies being read at once: the rest of the workers stay free for everyone else
    // however slowly uploads arrive.
    std::counting_semaphore<1024> body_slots;
    int port = -1;

    Impl(JobService& s, const HttpServerOptions& o)
        : service(s),
          options(o),
          gate(
              gate_options(o),
              [this](httplib::Stream& stream, bool close) { return http.serve(stream, close); },
              [](int, const std::string& code, const std::string& detail) {
                  return ServiceError(ServiceErrorKind::Internal, code, detail).body_json();
              },
              [this](int status) { service.count_request(status); }),
          body_slots(std::clamp(o.threads / 2, 1, 1024)),
          tokens(std::make_shared<const TokenTable>(o.tokens)) {
        http.gate = &gate;
        routes();
    }
    static GateOptions gate_options(const HttpServerOptions& o) {
        GateOptions g;
        g.workers = std::max(2, o.threads);
        g.header_timeout_s = o.header_timeout_s;
        g.grace_s = o.io_grace_s;
        g.min_rate = o.min_rate;
        return g;
    }
    void routes();
    std::mutex tokens_mutex;
    std::shared_ptr<const TokenTable> tokens;  // swapped whole by set_tokens()
    std::shared_ptr<const TokenTable> current_tokens() {
        std::lock_guard lk(tokens_mutex);
        return tokens;
    }
    // Who sent the request: no tokens, or the one-token format, is the server's own view (every
    // job, owner ''); a named token is its name, admin or not. Throws Unauthorized.
    Caller who(const httplib::Request& req) {
        const auto t = current_tokens();
        if (t->entries.empty()) return Caller{};
        const std::optional<TokenEntry> e =
            t->find(bearer_token(req.get_header_value("Authorization")));
        if (!e) throw Unauthorized();
        return Caller{e->name, e->admin || !t->named};
    }
    std::uint64_t max_body() const {
        return service.options().max_upload + kMaxSpecBytes + (1 << 20);
    }
    void submit(const httplib::Request& req, httplib::Response& res,
                const httplib::ContentReader& reader);
};

void HttpServer::Impl::routes() {
    http.new_task_queue = [] { return new InlineQueue; };
    // Only for the Keep-Alive header the library writes: the gate enforces both.
    http.set_keep_alive_max_count(std::size_t(GateOptions().max_requests_per_connection));
    http.set_keep_alive_timeout(std::time_t(options.header_timeout_s));
    // SO_REUSEADDR alone (a restart may bind while old connections linger in TIME_WAIT); the
    // library's default adds SO_REUSEPORT, with which a second server shares a busy port.
    http.set_socket_options([](socket_t sock) {
        int yes = 1;
        ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    });
    // Headers and body go out in separate writes: without TCP_NODELAY, Nagle's algorithm and
    // the client's delayed ACK add ~40 ms to every response (bench serve: 43 ms p50 -> below 1 ms).
    http.set_tcp_nodelay(true);
    // Uploads beyond the limit are refused by the handler with 413; the slack covers the
    // spec part and the multipart framing.
    http.set_payload_max_length(std::size_t(max_body()));
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
        // Only a submission has a body worth reading; any other that declares one is refused
        // before a byte of it is read.
        if (req.method != "POST" && content_length(req) > kMaxOtherBody) {
            send_error(res, 413, "body_too_large",
                       "a " + req.method + " request takes no body (at most " +
                           std::to_string(kMaxOtherBody >> 10) + " KiB)");
            return httplib::Server::HandlerResponse::Handled;
        }
        if (req.path == "/healthz" || req.path == "/readyz")
            return httplib::Server::HandlerResponse::Unhandled;
        try {
            who(req);
            return httplib::Server::HandlerResponse::Unhandled;
        } catch (const Unauthorized&) {
            send_unauthorized(req, res);
            return httplib::Server::HandlerResponse::Handled;
        }
    });
    // Statuses httplib sets itself (no route, body too large, bad request) get a JSON body too.
    http.set_error_handler(httplib::Server::HandlerWithResponse(
        [this](const httplib::Request& req, httplib::Response& res) {
            if (!res.body.empty() || res.status == 304)
                return httplib::Server::HandlerResponse::Unhandled;
            if (res.status == 404) {
                const std::string allow = allowed_methods(req.path);
                if (!allow.empty()) {
                    res.set_header("Allow", allow);
                    send_error(res, 405, "method_not_allowed",
                               req.method + " " + req.path + ": this route takes " + allow);
                } else {
                    send_error(res, 404, "not_found", "no route " + req.method + " " + req.path);
                }
            } else if (res.status == 413) {
                send_error(res, 413, "upload_too_large",
                           "the request body (" + req.get_header_value("Content-Length") +
                               " bytes) is larger than the " + std::to_string(max_body()) +
                               " bytes this server reads (--max-upload plus 17 MiB for the "
                               "spec and the multipart framing)");
            } else {
                send_error(
                    res, res.status, "bad_request",
                    "the request could not be handled (HTTP " + std::to_string(res.status) + ")");
            }
            return httplib::Server::HandlerResponse::Handled;
        }));
    http.set_exception_handler(
        [](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
            try {
                std::rethrow_exception(ep);
            } catch (const std::exception& e) {
                send_internal_error(req, res, e.what());
            } catch (...) {
                send_internal_error(req, res, "unknown exception");
            }
        });
    http.set_logger([this](const httplib::Request&, const httplib::Response& res) {
        service.count_request(res.status);
    });

    http.Get("/healthz", [](const httplib::Request&, httplib::Response& res) {
        res.set_content(R"({"status":"ok"})", kJson);
    });
    http.Get("/readyz", [this](const httplib::Request&, httplib::Response& res) {
        const Readiness r = service.readiness();
        res.status = r.ready ? 200 : 503;
        res.set_content(r.json, kJson);
    });
    http.Get("/metrics", [this](const httplib::Request& req, httplib::Response& res) {
        guarded(req, res, [&] {
            res.set_content(service.metrics_text(), "text/plain; version=0.0.4; charset=utf-8");
        });
    });
    http.Post("/v1/jobs", [this](const httplib::Request& req, httplib::Response& res,
                                 const httplib::ContentReader& reader) {
        guarded(req, res, [&] { submit(req, res, reader); });
    });
    http.Get("/v1/jobs", [this](const httplib::Request& req, httplib::Response& res) {
        guarded(req, res, [&] {
            int limit = 50;
            if (req.has_param("limit") && !parse_int(req.get_param_value("limit"), 1, 1000, &limit))
                throw ServiceError(ServiceErrorKind::BadRequest, "bad_query",
                                   "limit must be an integer in [1, 1000]");
            res.set_content(service.list_json(req.get_param_value("state"),
                                              req.get_param_value("page_token"), limit, who(req)),
                            kJson);
        });
    });
    http.Get("/v1/jobs/" + kId, [this](const httplib::Request& req, httplib::Response& res) {
        guarded(req, res,
                [&] { res.set_content(service.job_json(req.matches[1], who(req)), kJson); });
    });
    http.Delete("/v1/jobs/" + kId, [this](const httplib::Request& req, httplib::Response& res) {
        guarded(req, res, [&] {
            const CancelOutcome c = service.cancel(req.matches[1], who(req));
            // 200: this request cancelled it; 202: a running job was asked to stop.
            res.status = c.cancelled_now ? 200 : 202;
            res.set_content(c.job_json, kJson);
        });
    });
    http.Get(
        "/v1/jobs/" + kId + "/frames", [this](const httplib::Request& req, httplib::Response& res) {
            guarded(req, res,
                    [&] { res.set_content(service.frames_json(req.matches[1], who(req)), kJson); });
        });
    http.Get("/v1/jobs/" + kId + "/frames/([0-9]{1,9})",
             [this](const httplib::Request& req, httplib::Response& res) {
                 guarded(req, res, [&] {
                     send_file(req, res,
                               service.frame(req.matches[1], std::stoi(req.matches[2]),
                                             req.get_param_value("format"), who(req)));
                 });
             });
    http.Get("/v1/jobs/" + kId + "/artifacts/(.+)", [this](const httplib::Request& req,
                                                           httplib::Response& res) {
        guarded(req, res, [&] {
            send_file(req, res, service.artifact(req.matches[1], req.matches[2], who(req)));
        });
    });
    http.Get("/v1/jobs/" + kId + "/archive", [this](const httplib::Request& req,
                                                    httplib::Response& res) {
        guarded(req, res, [&] {
            const std::string id = req.matches[1];
            auto tar = std::make_shared<TarArchive>(id, service.outputs(id, who(req)));
            send_body(req, res, tar->size, tar->etag, "application/x-tar",
                      {{"Content-Disposition", "attachment; filename=\"" + id + ".tar\""}}, false,
                      [tar](std::uint64_t offset, std::uint64_t length, httplib::DataSink& sink) {
                          return tar->write(offset, length, sink);
                      });
        });
    });
}

// POST /v1/jobs: multipart/form-data (a "spec" part and an optional "field" part, or "series"
// parts, one per file of a series, each streamed to disk) or application/json (the spec alone).
void HttpServer::Impl::submit(const httplib::Request& req, httplib::Response& res,
                              const httplib::ContentReader& reader) {
    SubmitRequest sr;
    sr.owner = who(req).name;
    sr.idempotency_key = req.get_header_value("Idempotency-Key");
    if (sr.idempotency_key.size() > 255)
        throw ServiceError(ServiceErrorKind::BadRequest, "bad_request",
                           "Idempotency-Key is longer than 255 characters");
    const std::uint64_t max_upload = service.options().max_upload;
    if (!body_slots.try_acquire_for(std::chrono::seconds(1))) {
        res.set_header("Retry-After", "2");
        send_error(res, 503, "busy",
                   "the server is reading as many request bodies as it takes at once; try "
                   "again shortly");
        return;
    }
    struct Slot {  // held while the body is read, not while the job is checked and stored
        std::counting_semaphore<1024>* s;
        void release() {
            if (s) s->release();
            s = nullptr;
        }
        ~Slot() { release(); }
    } slot{&body_slots};
    std::string failure;  // why reading the body stopped, if it did
    int failure_status = 400;
    bool ok = true;
    if (req.is_multipart_form_data()) {
        std::string part, upload;
        bool have_spec = false;
        std::ofstream out;
        ok = reader(
            [&](const httplib::MultipartFormData& file) {
                part = file.name;
                if (part == "spec" && !have_spec) {
                    have_spec = true;
                    return true;
                }
                if ((part == "field" && upload.empty()) || part == "series") {
                    out.close();
                    const std::string path = service.new_upload_path();
                    if (part == "field") {
                        upload = path;
                        sr.field_filename = file.filename;
                    } else {
                        sr.series.push_back({path, file.filename});
                    }
                    out.open(path, std::ios::binary);
                    if (!out) failure_status = 500, failure = "cannot store the upload";
                    return bool(out);
                }
                failure = part == "spec" || part == "field"
                              ? "the '" + part + "' part appears twice"
                              : "unknown part '" + part +
                                    "' (expected 'spec' and 'field', or 'series' parts)";
                return false;
            },
            [&](const char* data, std::size_t n) {
                if (part == "spec") {
                    sr.spec_text.append(data, n);
                    if (sr.spec_text.size() <= kMaxSpecBytes) return true;
                    failure_status = 413, failure = "the spec is larger than 16 MiB";
                    return false;
                }
                sr.upload_bytes += n;
                if (sr.upload_bytes > max_upload) {
                    failure_status = 413;
                    failure = "the upload is larger than the server's limit of " +
                              std::to_string(max_upload) + " bytes";
                    return false;
                }
                out.write(data, std::streamsize(n));
                return bool(out);
            });
        out.close();
        sr.field_path = upload;
        if (ok && !have_spec) ok = false, failure = "no 'spec' part";
    } else if (media_type(req.get_header_value("Content-Type")) == kJson) {
        ok = reader([&](const char* data, std::size_t n) {
            sr.spec_text.append(data, n);
            if (sr.spec_text.size() <= kMaxSpecBytes) return true;
            failure_status = 413, failure = "the spec is larger than 16 MiB";
            return false;
        });
    } else {
        reader([](const char*, std::size_t) { return true; });
        send_error(res, 415, "unsupported_media_type",
                   "send multipart/form-data (parts 'spec' and 'field') or application/json");
        return;
    }
    slot.release();
    service.count_upload(sr.upload_bytes);
    if (!ok) {
        std::error_code ec;
        if (!sr.field_path.empty()) std::filesystem::remove(sr.field_path, ec);
        for (const SeriesUpload& u : sr.series) std::filesystem::remove(u.path, ec);
        if (failure.empty() && res.status == 413) {
            failure_status = 413;
            failure = "the request is larger than the server's upload limit of " +
                      std::to_string(max_upload) + " bytes";
        }
        if (failure.empty() && current_request_too_slow()) {
            failure_status = 408;
            failure = "the request body arrived too slowly";
        }
        if (failure.empty()) failure = "the request body could not be read";
        send_error(res, failure_status,
                   failure_status == 413   ? "upload_too_large"
                   : failure_status == 408 ? "request_timeout"
                                           : "bad_request",
                   failure);
        return;
    }
    const SubmitResult r = service.submit(sr);
    res.status = r.created ? 202 : 200;
    res.set_header("Location", "/v1/jobs/" + r.id);
    res.set_content(r.job_json, kJson);
}

HttpServer::HttpServer(JobService& service, const HttpServerOptions& options)
    : impl_(std::make_unique<Impl>(service, options)) {}
HttpServer::~HttpServer() { stop(); }

int HttpServer::bind() {
    Impl& s = *impl_;
    if (s.options.port == 0) {
        s.port = s.http.bind_to_any_port(s.options.host);
    } else {
        s.port = s.http.bind_to_port(s.options.host, s.options.port) ? s.options.port : -1;
    }
    if (s.port <= 0)
        throw Error(ErrorKind::Io, s.options.host + ":" + std::to_string(s.options.port),
                    "cannot listen there: " + why_not_bindable(s.options.host, s.options.port));
    raise_listen_backlog(s.port);
    return s.port;
}

int HttpServer::port() const { return impl_->port; }
void HttpServer::run() { impl_->http.listen_after_bind(); }
void HttpServer::set_tokens(const TokenTable& tokens) {
    auto t = std::make_shared<const TokenTable>(tokens);
    std::lock_guard lk(impl_->tokens_mutex);
    impl_->tokens = std::move(t);
}
void HttpServer::stop() {
    impl_->http.stop();
    impl_->gate.stop();
}

}  // namespace tracevol
