// What the server decides from a request's head before any handler runs, and from the
// conditional and range headers of a download: pure functions over strings, so that they are
// unit-tested and fuzzed without a socket (tests/fuzz/fuzz_http_head.cpp). RFC 9110 / 9112.
// Depends on the standard library only.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace tracevol {

// The largest request head (request line and headers) the server reads.
constexpr std::size_t kMaxRequestHead = 64 * 1024;
// The name the server gives a client's Range header before cpp-httplib sees the request, so
// that ranges are answered by decide_range below and not by the library.
constexpr const char* kRangeHeader = "Tracevol-Range";

// Offset of the first byte after the head's blank line ("\r\n\r\n" or, leniently, "\n\n"),
// or npos while the head is incomplete.
std::size_t request_head_end(std::string_view bytes);

struct HeadCheck {
    int status = 0;    // 0: acceptable; else the status to answer with (400, 411, 414, 431, 501)
    std::string code;  // the error code of the JSON body ("bad_request", ...)
    std::string detail;
    std::string head;  // when acceptable: the head to hand on (Range renamed, media type lowered)
    std::uint64_t content_length = 0;
};

// Checks a complete head (ending with its blank line): the request line; header syntax (no
// white space before a colon, no obsolete line folding, no control bytes); Content-Length
// digits only and, when repeated, one value; no Transfer-Encoding (the server wants a
// Content-Length: 411); sizes within kMaxRequestHead and the URI limit.
HeadCheck check_request_head(std::string_view head);

struct RangeDecision {
    enum Kind { Full, Partial, Unsatisfiable } kind = Full;
    std::uint64_t first = 0, length = 0;  // Partial: the bytes to send
};

// RFC 9110 §14: a "bytes=" Range on a representation of `size` bytes. Syntax it does not
// understand, other units and several disjoint ranges are ignored (Full: the whole body);
// overlapping or adjacent ranges are merged into one; none satisfiable gives Unsatisfiable
// (416 with "Content-Range: bytes */size").
RangeDecision decide_range(std::string_view range, std::uint64_t size);

// If-None-Match against a strong ETag ("\"...\""): "*", a comma-separated list, weak
// validators (W/"...") compared weakly, as RFC 9110 §13.1.2 says for If-None-Match.
bool etag_matches_any(std::string_view if_none_match, std::string_view etag);

// If-Range: the range applies only when the validator is this ETag, strongly compared (an
// HTTP-date never matches: our outputs have ETags).
bool if_range_allows(std::string_view if_range, std::string_view etag);

// The media type of a Content-Type value, lower case, without parameters or white space.
std::string media_type(std::string_view content_type);

// "Bearer TOKEN" with the scheme in any case (RFC 9110 §11.1); "" when it is not a bearer
// credential.
std::string bearer_token(std::string_view authorization);

}  // namespace tracevol
