// libFuzzer target: what the server parses of a client's request before and while a route
// runs. The input is raw bytes from a socket: the head goes through check_request_head
// (server/http_head.h) as the connection gate does; an accepted head is checked again (the
// rewrite is a fixed point), its Range is decided against several sizes and its validators
// compared; then head and body run through cpp-httplib's request processing, as the gate's
// workers do, into a submit-like route that reads multipart or JSON bodies with a reader.
#include <httplib.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "server/http_head.h"

namespace {

using namespace tracevol;

// The request from memory; what the server writes is dropped.
class MemoryStream : public httplib::Stream {
public:
    explicit MemoryStream(std::string bytes) : bytes_(std::move(bytes)) {}
    bool is_readable() const override { return pos_ < bytes_.size(); }
    bool is_writable() const override { return true; }
    ssize_t read(char* ptr, size_t size) override {
        const std::size_t n = std::min(size, bytes_.size() - pos_);
        std::copy_n(bytes_.data() + pos_, n, ptr);
        pos_ += n;
        return ssize_t(n);
    }
    ssize_t write(const char*, size_t size) override { return ssize_t(size); }
    void get_remote_ip_and_port(std::string& ip, int& port) const override {
        ip = "127.0.0.1";
        port = 1;
    }
    void get_local_ip_and_port(std::string& ip, int& port) const override {
        ip = "127.0.0.1";
        port = 2;
    }
    socket_t socket() const override { return -1; }

private:
    std::string bytes_;
    std::size_t pos_ = 0;
};

class Server : public httplib::Server {
public:
    Server() {
        Post("/v1/jobs", [](const httplib::Request& req, httplib::Response& res,
                            const httplib::ContentReader& reader) {
            std::size_t bytes = 0;
            int parts = 0;
            if (req.is_multipart_form_data()) {
                reader(
                    [&](const httplib::MultipartFormData& file) {
                        ++parts;
                        return file.name == "spec" || file.name == "field";
                    },
                    [&](const char*, std::size_t n) { return (bytes += n) <= (1 << 20); });
            } else if (media_type(req.get_header_value("Content-Type")) == "application/json") {
                reader([&](const char*, std::size_t n) { return (bytes += n) <= (1 << 20); });
            }
            res.set_content(std::to_string(parts) + " " + std::to_string(bytes), "text/plain");
        });
        Get("/(.*)", [](const httplib::Request& req, httplib::Response& res) {
            const RangeDecision d = decide_range(req.get_header_value(kRangeHeader), 1000);
            res.set_content(std::to_string(int(d.kind)), "text/plain");
        });
    }
    bool serve(MemoryStream& s) {
        bool closed = false;
        return process_request(s, true, closed, nullptr);
    }
};

void check_range(const std::string& range, std::uint64_t size) {
    const RangeDecision d = decide_range(range, size);
    if (d.kind == RangeDecision::Partial &&
        (d.length == 0 || d.first >= size || d.length > size - d.first)) {
        std::fprintf(stderr, "range '%s' on %llu bytes gave [%llu, +%llu)\n", range.c_str(),
                     static_cast<unsigned long long>(size),
                     static_cast<unsigned long long>(d.first),
                     static_cast<unsigned long long>(d.length));
        std::abort();
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string bytes(reinterpret_cast<const char*>(data), size);
    const std::size_t end = request_head_end(bytes);
    if (end == std::string::npos) return 0;
    const HeadCheck check = check_request_head(bytes.substr(0, end));
    if (check.status != 0) {
        if (check.status < 400 || check.status > 505 || check.detail.empty()) std::abort();
        return 0;
    }
    // Checked again, the rewritten head is accepted and unchanged but for the renamed Range,
    // which a client may not send under its new name.
    std::string without_range = check.head;
    const std::string renamed = std::string("\r\n") + kRangeHeader + ":";
    for (std::size_t at; (at = without_range.find(renamed)) != std::string::npos;)
        without_range.erase(at, without_range.find("\r\n", at + 2) - at);
    const HeadCheck again = check_request_head(check.head);
    if (again.status != 0 || again.head != without_range ||
        again.content_length != check.content_length) {
        std::fprintf(stderr, "the rewritten head is not a fixed point:\n%s\n", check.head.c_str());
        std::abort();
    }
    // Header values as the gate's workers see them, for the pure decisions.
    for (std::size_t at = 0; (at = check.head.find("\r\n", at)) != std::string::npos;) {
        at += 2;
        const std::size_t colon = check.head.find(':', at);
        const std::size_t eol = check.head.find("\r\n", at);
        if (colon == std::string::npos || colon > eol) continue;
        const std::string value = check.head.substr(colon + 1, eol - colon - 1);
        for (std::uint64_t n : {0ull, 1ull, 1000ull, 18446744073709551615ull})
            check_range(value, n);
        (void)etag_matches_any(value, "\"0123456789abcdef\"");
        (void)if_range_allows(value, "\"0123456789abcdef\"");
        (void)bearer_token(value);
        (void)media_type(value);
    }
    static Server server;
    MemoryStream stream(check.head + bytes.substr(end));
    server.serve(stream);
    return 0;
}
