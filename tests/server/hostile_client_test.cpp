// The server against clients that do not play fair, over raw sockets where cpp-httplib's client
// would not send such bytes: slow and idle connections by the hundred, malformed framing,
// ranges and conditional requests at their edges, a second server on a busy port, a storm of
// DELETEs. Each test is bounded in time and sends only to loopback.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include "tests/server/server_support.h"

namespace {

using namespace tracevol_server_test;

int connect_to(int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(std::uint16_t(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        ADD_FAILURE() << "cannot connect to port " << port;
        if (fd >= 0) ::close(fd);
        return -1;
    }
    return fd;
}

// Everything the server sends until it closes or `timeout_s` passes without a byte.
std::string read_all(int fd, double timeout_s) {
    std::string out;
    char buf[65536];
    for (;;) {
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, int(timeout_s * 1000)) <= 0) break;
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n <= 0) break;
        out.append(buf, std::size_t(n));
    }
    return out;
}

// Sends `bytes` on a new connection and returns the whole answer.
std::string exchange(int port, const std::string& bytes, double timeout_s = 5) {
    const int fd = connect_to(port);
    if (fd < 0) return "";
    ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    std::string r = read_all(fd, timeout_s);
    ::close(fd);
    return r;
}

int status_of(const std::string& response) {
    if (response.rfind("HTTP/1.1 ", 0) != 0) return -1;
    return std::atoi(response.c_str() + 9);
}

// A succeeded lines-only job and the name and bytes of its lines.vtk.
struct Finished {
    std::string id, artifact, bytes;
};
Finished finished_job(httplib::Client& c) {
    Finished f;
    f.id = submit(c, kLinesOnly);
    EXPECT_EQ(wait_state(c, f.id, {"succeeded", "failed"})["state"], "succeeded");
    f.artifact = "/v1/jobs/" + f.id + "/artifacts/lines.vtk";
    auto r = c.Get(f.artifact);
    EXPECT_TRUE(r && r->status == 200);
    if (r) f.bytes = r->body;
    return f;
}

TEST_F(ServerTest, HundredsOfSlowClientsDoNotLockOthersOut) {
    Server s(dir_ / "data", {"--http-threads", "4", "--header-timeout", "3"});
    std::vector<int> slow;
    for (int i = 0; i < 200; ++i) {
        const int fd = connect_to(s.port());
        ASSERT_GE(fd, 0);
        ::send(fd, "G", 1, MSG_NOSIGNAL);
        slow.push_back(fd);
    }
    // One header byte each per half second, for two seconds: other clients are answered.
    auto c = s.client();
    c.set_read_timeout(2);
    const char* more = "ET /healthz HTTP/1.1\r\n";
    for (int round = 0; round < 4; ++round) {
        for (int fd : slow) ::send(fd, more + round, 1, MSG_NOSIGNAL);
        auto r = c.Get("/healthz");
        ASSERT_TRUE(r) << "no answer to /healthz while 200 slow clients trickle";
        EXPECT_EQ(r->status, 200);
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    // Past the head timeout each of them is told 408 and closed.
    int timed_out = 0;
    for (int fd : slow) {
        const std::string r = read_all(fd, 5);
        if (status_of(r) == 408) ++timed_out;
        ::close(fd);
    }
    EXPECT_EQ(timed_out, 200);
    EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST_F(ServerTest, SlowBodyIsCutWith408AndIdleConnectionsAreClosed) {
    Server s(dir_ / "data", {"--io-timeout", "1", "--header-timeout", "2"});
    const int fd = connect_to(s.port());
    ASSERT_GE(fd, 0);
    const std::string head =
        "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        "Content-Length: 100000\r\n\r\n{\"version\":";
    ::send(fd, head.data(), head.size(), MSG_NOSIGNAL);
    const auto t0 = Clock::now();
    const std::string r = read_all(fd, 10);
    ::close(fd);
    EXPECT_EQ(status_of(r), 408) << r;
    EXPECT_NE(r.find("too slowly"), std::string::npos) << r;
    EXPECT_LT(Clock::now() - t0, std::chrono::seconds(8));

    const int idle = connect_to(s.port());  // says nothing at all: closed, no answer
    EXPECT_EQ(read_all(idle, 6), "");
    ::close(idle);
}

TEST_F(ServerTest, MalformedFramingIsRefusedBeforeAnyHandler) {
    Server s(dir_ / "data");
    const auto get = [&](const std::string& headers) {
        return exchange(s.port(), "GET /healthz HTTP/1.1\r\n" + headers + "\r\n");
    };
    EXPECT_EQ(status_of(get("Host: x\r\nContent-Length: 1\r\nContent-Length: 2\r\n")), 400);
    EXPECT_EQ(status_of(get("Host: x\r\nContent-Length: 1, 2\r\n")), 400);
    EXPECT_EQ(status_of(get("Host: x\r\nContent-Length: -1\r\n")), 400);
    EXPECT_EQ(status_of(get("Host: x\r\nContent-Length: 0, 0\r\nConnection: close\r\n")),
              200);                                  // one value, twice
    EXPECT_EQ(status_of(get("")), 400);              // no Host
    EXPECT_EQ(status_of(get("Host : x\r\n")), 400);  // white space before the colon
    EXPECT_EQ(status_of(get("Host: x\r\n folded\r\n")), 400);
    EXPECT_EQ(status_of(get("Host: x\r\nX: a\x01z\r\n")), 400);
    EXPECT_EQ(status_of(get("Host: x\r\nX: " + std::string(70000, 'a') + "\r\n")), 431);
    EXPECT_EQ(status_of(exchange(s.port(), "GET /healthz HTTP/2.0\r\nHost: x\r\n\r\n")), 505);

    // A negative chunk size used to hang until the read timeout: chunked bodies are refused.
    const auto t0 = Clock::now();
    const std::string chunked =
        exchange(s.port(),
                 "POST /v1/jobs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                 "Transfer-Encoding: chunked\r\n\r\n-5\r\nabc\r\n");
    EXPECT_EQ(status_of(chunked), 411) << chunked;
    EXPECT_LT(Clock::now() - t0, std::chrono::seconds(3));

    // Media types compare case-insensitively and exactly.
    auto c = s.client();
    EXPECT_EQ(c.Post("/v1/jobs", kLinesOnly, "application/jsonp")->status, 415);
    EXPECT_EQ(c.Post("/v1/jobs", kLinesOnly, "Application/JSON; charset=utf-8")->status, 202);
}

TEST_F(ServerTest, BearerSchemeIsCaseInsensitive) {
    const fs::path token = dir_ / "token";
    std::ofstream(token) << "0123456789abcdef0123\n";
    fs::permissions(token, fs::perms::owner_read | fs::perms::owner_write);
    Server s(dir_ / "data", {"--token-file", token.string()});
    auto c = s.client();
    for (const char* scheme : {"Bearer", "bearer", "BEARER"}) {
        auto r =
            c.Get("/v1/jobs", {{"Authorization", std::string(scheme) + " 0123456789abcdef0123"}});
        ASSERT_TRUE(r);
        EXPECT_EQ(r->status, 200) << scheme;
    }
    EXPECT_EQ(c.Get("/v1/jobs", {{"Authorization", "Basic 0123456789abcdef0123"}})->status, 401);
}

TEST_F(ServerTest, RangesFollowRfc9110) {
    Server s(dir_ / "data");
    auto c = s.client();
    const Finished f = finished_job(c);
    const std::string size = std::to_string(f.bytes.size());
    const auto ranged = [&](const std::string& range) {
        return c.Get(f.artifact, {{"Range", range}});
    };
    auto r = ranged("bytes=0-9");
    EXPECT_EQ(r->status, 206);
    EXPECT_EQ(r->body, f.bytes.substr(0, 10));
    EXPECT_EQ(r->get_header_value("Content-Range"), "bytes 0-9/" + size);
    r = ranged("bytes=-10");
    EXPECT_EQ(r->status, 206);
    EXPECT_EQ(r->body, f.bytes.substr(f.bytes.size() - 10));
    r = ranged("bytes=10-");
    EXPECT_EQ(r->status, 206);
    EXPECT_EQ(r->body, f.bytes.substr(10));
    // Nothing satisfiable: 416 with the size.
    for (const std::string& bad :
         std::vector<std::string>{"bytes=" + size + "-", "bytes=99999999-", "bytes=-0"}) {
        r = ranged(bad);
        EXPECT_EQ(r->status, 416) << bad;
        EXPECT_EQ(r->get_header_value("Content-Range"), "bytes */" + size) << bad;
    }
    // Invalid or foreign ranges are ignored; several disjoint ones get the whole body.
    for (const char* ignored : {"bytes=5-2", "pages=1-2", "bytes=0-1,5-6", "bytes"}) {
        r = ranged(ignored);
        EXPECT_EQ(r->status, 200) << ignored;
        EXPECT_EQ(r->body, f.bytes) << ignored;
    }
    // 400 overlapping ranges are merged into one part, not multiplied.
    std::string many = "bytes=0-4";
    for (int i = 1; i < 400; ++i) many += ",0-4";
    r = ranged(many);
    EXPECT_EQ(r->status, 200);  // over the 100 ranges a client may ask for at once
    many = "bytes=0-4";
    for (int i = 1; i < 50; ++i)
        many.append(",").append(std::to_string(i)).append("-").append(std::to_string(i + 4));
    r = ranged(many);
    EXPECT_EQ(r->status, 206);
    EXPECT_EQ(r->body, f.bytes.substr(0, 54));
    // If-Range with another validator: the whole body.
    r = c.Get(f.artifact, {{"Range", "bytes=0-3"}, {"If-Range", "\"other\""}});
    EXPECT_EQ(r->status, 200);

    // The archive: 416 past its end (no wrap-around), ranges within it.
    const std::string archive = "/v1/jobs/" + f.id + "/archive";
    auto whole = c.Get(archive);
    ASSERT_EQ(whole->status, 200);
    r = c.Get(archive, {{"Range", "bytes=" + std::to_string(whole->body.size()) + "-"}});
    EXPECT_EQ(r->status, 416);
    r = c.Get(archive, {{"Range", "bytes=-1024"}});
    EXPECT_EQ(r->status, 206);
    EXPECT_EQ(r->body, std::string(1024, '\0'));  // the two end blocks
}

TEST_F(ServerTest, ConditionalRequestsAcceptListsWeakTagsAndStar) {
    Server s(dir_ / "data");
    auto c = s.client();
    const Finished f = finished_job(c);
    const std::string etag = c.Get(f.artifact)->get_header_value("ETag");
    ASSERT_FALSE(etag.empty());
    for (const std::string& inm :
         std::vector<std::string>{etag, "*", "W/" + etag, "\"x\", " + etag})
        EXPECT_EQ(c.Get(f.artifact, {{"If-None-Match", inm}})->status, 304) << inm;
    EXPECT_EQ(c.Get(f.artifact, {{"If-None-Match", "\"x\""}})->status, 200);

    const std::string archive = "/v1/jobs/" + f.id + "/archive";
    const std::string tag = c.Get(archive)->get_header_value("ETag");
    ASSERT_FALSE(tag.empty()) << "the archive has no ETag";
    EXPECT_EQ(c.Get(archive, {{"If-None-Match", tag}})->status, 304);
}

TEST_F(ServerTest, SecondServerOnABusyPortFailsAtOnce) {
    Server s(dir_ / "data");
    const std::string cmd = std::string(TRACEVOL_BINARY) + " serve --port " +
                            std::to_string(s.port()) + " --data-dir " + (dir_ / "other").string() +
                            " 2>" + (dir_ / "second.log").string();
    const auto t0 = Clock::now();
    const int st = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 1) << st;
    EXPECT_LT(Clock::now() - t0, std::chrono::seconds(10));
    EXPECT_NE(slurp(dir_ / "second.log").find("in use"), std::string::npos)
        << slurp(dir_ / "second.log");
    auto c = s.client();
    EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST_F(ServerTest, UnknownBackendIsRefusedAtStart) {
    const std::string cmd = std::string(TRACEVOL_BINARY) + " serve --port 0 --backend bogus " +
                            "--data-dir " + (dir_ / "data").string() + " 2>" +
                            (dir_ / "log").string();
    const int st = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 2) << st;
    EXPECT_NE(slurp(dir_ / "log").find("'bogus' is not a GL backend"), std::string::npos)
        << slurp(dir_ / "log");
}

TEST_F(ServerTest, ConcurrentDeletesOfAQueuedJobCancelItOnce) {
    Server s(dir_ / "data");
    auto c = s.client();
    const std::string busy = submit(c, spec(2000));  // holds the one worker
    wait_state(c, busy, {"running"});
    const std::string id = submit(c, spec(1));
    std::map<int, int> statuses;
    std::mutex m;
    std::vector<std::thread> threads;
    for (int t = 0; t < 20; ++t)
        threads.emplace_back([&] {
            auto cc = s.client();
            for (int i = 0; i < 15; ++i) {
                auto r = cc.Delete("/v1/jobs/" + id);
                std::lock_guard lk(m);
                ++statuses[r ? r->status : -1];
            }
        });
    for (auto& t : threads) t.join();
    EXPECT_EQ(statuses[200], 1);
    EXPECT_EQ(statuses[409], 299);
    // A running job: every DELETE either asks it to stop (202) or finds it over (409).
    statuses.clear();
    threads.clear();
    for (int t = 0; t < 20; ++t)
        threads.emplace_back([&] {
            auto cc = s.client();
            for (int i = 0; i < 15; ++i) {
                auto r = cc.Delete("/v1/jobs/" + busy);
                std::lock_guard lk(m);
                ++statuses[r ? r->status : -1];
            }
        });
    for (auto& t : threads) t.join();
    EXPECT_EQ(statuses[200], 0);
    EXPECT_EQ(statuses[202] + statuses[409], 300);
}

TEST_F(ServerTest, RetryAfterCountsDownWithTheRunningJob) {
    Server s(dir_ / "data", {"--max-queue", "1"});
    auto c = s.client();
    const std::string running = submit(c, spec(2000));
    wait_state(c, running, {"running"});
    submit(c, spec(1));  // fills the queue
    const auto retry_after = [&] {
        auto r = c.Post("/v1/jobs", spec(1), "application/json");
        EXPECT_TRUE(r && r->status == 429);
        return r ? std::atoi(r->get_header_value("Retry-After").c_str()) : -1;
    };
    // No job has finished yet, so the running one is expected to take the default 5 s.
    const int first = retry_after();
    std::this_thread::sleep_for(std::chrono::milliseconds(2200));
    const int later = retry_after();
    EXPECT_GE(first, 1);
    EXPECT_LT(later, first);
    EXPECT_GE(later, 1);
}

}  // namespace
