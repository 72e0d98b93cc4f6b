#include "server/http_head.h"

#include <gtest/gtest.h>

namespace tracevol {
namespace {

TEST(RequestHead, EndIsFoundAfterTheBlankLine) {
    EXPECT_EQ(request_head_end("GET / HTTP/1.1\r\nHost: x\r\n\r\nbody"), 27u);
    EXPECT_EQ(request_head_end("GET / HTTP/1.1\nHost: x\n\n"), 24u);
    EXPECT_EQ(request_head_end("GET / HTTP/1.1\r\nHost: x\r\n"), std::string::npos);
}

TEST(RequestHead, AcceptableHeadsAreRewrittenForTheLibrary) {
    const HeadCheck h = check_request_head(
        "\r\nGET /a HTTP/1.1\r\nHost: x\r\nRange: bytes=0-1\r\nTracevol-Range: bytes=5-6\r\n"
        "Content-Type: Multipart/Form-Data; boundary=AbC\r\nContent-Length: 7, 7\r\n\r\n");
    ASSERT_EQ(h.status, 0) << h.detail;
    EXPECT_EQ(h.content_length, 7u);
    EXPECT_EQ(h.head,
              "GET /a HTTP/1.1\r\nHost: x\r\nTracevol-Range: bytes=0-1\r\n"
              "Content-Type: multipart/form-data; boundary=AbC\r\nContent-Length: 7\r\n\r\n");
}

TEST(RequestHead, MalformedHeadsAreRefusedWithTheirStatus) {
    const auto status = [](const std::string& head) { return check_request_head(head).status; };
    EXPECT_EQ(status("GET / HTTP/1.1\r\nHost: x\r\nContent-Length: 1\r\nContent-Length: 2\r\n\r\n"),
              400);
    EXPECT_EQ(status("GET / HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n"), 400);
    EXPECT_EQ(status("GET / HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999999999999999\r\n\r\n"),
              400);
    EXPECT_EQ(status("GET / HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n"), 411);
    EXPECT_EQ(status("GET / HTTP/1.1\r\n\r\n"), 400);
    EXPECT_EQ(status("GET / HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n"), 400);
    EXPECT_EQ(status("GET / HTTP/1.0\r\n\r\n"), 0);  // HTTP/1.0 needs no Host
    EXPECT_EQ(status("GET /  HTTP/1.1\r\nHost: x\r\n\r\n"), 400);
    EXPECT_EQ(status("G(T / HTTP/1.1\r\nHost: x\r\n\r\n"), 400);
    EXPECT_EQ(status("GET / HTTP/3\r\nHost: x\r\n\r\n"), 505);
    EXPECT_EQ(status("GET / FTP/1.1\r\nHost: x\r\n\r\n"), 400);
    EXPECT_EQ(status("GET /" + std::string(9000, 'a') + " HTTP/1.1\r\nHost: x\r\n\r\n"), 414);
    EXPECT_EQ(status("GET / HTTP/1.1\r\nHost: x\r\nA: " + std::string(9000, 'a') + "\r\n\r\n"),
              431);
    EXPECT_EQ(status("GET / HTTP/1.1\r\nHost: x\r\nA" + std::string(1, '\0') + ": 1\r\n\r\n"),
              400);
    EXPECT_EQ(status("GET / HTTP/1.1\r\nHost: x\r\nNoColon\r\n\r\n"), 400);
    EXPECT_EQ(status(""), 400);
}

TEST(ByteRanges, FollowRfc9110) {
    using K = RangeDecision::Kind;
    const auto d = [](const char* r, std::uint64_t size = 100) { return decide_range(r, size); };
    EXPECT_EQ(d("bytes=0-9").kind, K::Partial);
    EXPECT_EQ(d("bytes=0-9").length, 10u);
    EXPECT_EQ(d("bytes=90-200").length, 10u);  // clamped to the end
    EXPECT_EQ(d("bytes=-10").first, 90u);
    EXPECT_EQ(d("bytes=-500").first, 0u);
    EXPECT_EQ(d("bytes=99-").length, 1u);
    EXPECT_EQ(d("BYTES = 0-0").kind, K::Partial);
    EXPECT_EQ(d("bytes=100-").kind, K::Unsatisfiable);
    EXPECT_EQ(d("bytes=-0").kind, K::Unsatisfiable);
    EXPECT_EQ(d("bytes=0-", 0).kind, K::Unsatisfiable);
    EXPECT_EQ(d("bytes=18446744073709551616-").kind, K::Unsatisfiable);  // saturates
    EXPECT_EQ(d("bytes=5-2").kind, K::Full);
    EXPECT_EQ(d("bytes=a-b").kind, K::Full);
    EXPECT_EQ(d("bytes=").kind, K::Full);
    EXPECT_EQ(d("items=0-1").kind, K::Full);
    EXPECT_EQ(d("bytes=0-1,5-6").kind, K::Full);  // disjoint: no multipart
    const RangeDecision merged = d("bytes=0-4,3-9,10-12, 200-300");
    EXPECT_EQ(merged.kind, K::Partial);
    EXPECT_EQ(merged.first, 0u);
    EXPECT_EQ(merged.length, 13u);
}

TEST(Validators, IfNoneMatchAndIfRange) {
    const std::string etag = "\"abc\"";
    EXPECT_TRUE(etag_matches_any("\"abc\"", etag));
    EXPECT_TRUE(etag_matches_any(" * ", etag));
    EXPECT_TRUE(etag_matches_any("W/\"abc\"", etag));
    EXPECT_TRUE(etag_matches_any("\"x\", W/\"y\" ,\"abc\"", etag));
    EXPECT_FALSE(etag_matches_any("\"abcd\"", etag));
    EXPECT_FALSE(etag_matches_any("abc", etag));
    EXPECT_FALSE(etag_matches_any("", etag));
    EXPECT_TRUE(if_range_allows("\"abc\"", etag));
    EXPECT_FALSE(if_range_allows("W/\"abc\"", etag));
    EXPECT_FALSE(if_range_allows("Wed, 21 Oct 2015 07:28:00 GMT", etag));
}

TEST(Headers, MediaTypeAndBearer) {
    EXPECT_EQ(media_type(" Application/JSON ; charset=utf-8"), "application/json");
    EXPECT_EQ(media_type("application/jsonp"), "application/jsonp");
    EXPECT_EQ(bearer_token("Bearer abc"), "abc");
    EXPECT_EQ(bearer_token("bEaReR   abc "), "abc");
    EXPECT_EQ(bearer_token("Basic abc"), "");
    EXPECT_EQ(bearer_token("Bearer"), "");
}

}  // namespace
}  // namespace tracevol
