#include "server/http_head.h"

#include <algorithm>
#include <vector>

namespace tracevol {

namespace {

constexpr std::size_t kMaxUri = 8192;
constexpr std::size_t kMaxHeaderLine = 8192;

bool is_tchar(unsigned char c) {
    if (c >= '0' && c <= '9') return true;
    if ((c | 0x20) >= 'a' && (c | 0x20) <= 'z') return true;
    return std::string_view("!#$%&'*+-.^_`|~").find(char(c)) != std::string_view::npos;
}

bool is_token(std::string_view s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return is_tchar(c); });
}

char lower_char(char c) { return c >= 'A' && c <= 'Z' ? char(c + 32) : c; }

std::string lower(std::string_view s) {
    std::string out(s);
    for (char& c : out) c = lower_char(c);
    return out;
}

bool iequals(std::string_view a, std::string_view b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
               return lower_char(x) == lower_char(y);
           });
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
    return s;
}

// Splits at commas, trimming each element; empty elements are kept (callers decide).
std::vector<std::string_view> split_list(std::string_view s) {
    std::vector<std::string_view> out;
    for (;;) {
        const auto comma = s.find(',');
        out.push_back(trim(s.substr(0, comma)));
        if (comma == std::string_view::npos) return out;
        s.remove_prefix(comma + 1);
    }
}

// Non-negative decimal; saturates at UINT64_MAX. False unless every character is a digit.
bool parse_digits(std::string_view s, std::uint64_t* out) {
    if (s.empty()) return false;
    std::uint64_t v = 0;
    for (char c : s) {
        if (c < '0' || c > '9') return false;
        const std::uint64_t d = std::uint64_t(c - '0');
        v = v > (UINT64_MAX - d) / 10 ? UINT64_MAX : v * 10 + d;
    }
    *out = v;
    return true;
}

HeadCheck refuse(int status, std::string code, std::string detail) {
    HeadCheck h;
    h.status = status;
    h.code = std::move(code);
    h.detail = std::move(detail);
    return h;
}

// A field value may hold visible bytes, obs-text, spaces and tabs: no other control byte.
bool valid_field_value(std::string_view v) {
    return std::all_of(v.begin(), v.end(), [](char ch) {
        const auto c = static_cast<unsigned char>(ch);
        return c == '\t' || c >= 0x20 ? c != 0x7f : false;
    });
}

// An entity-tag's opaque part ("\"abc\"" of W/"abc"), or "" when it is not one.
std::string_view opaque_tag(std::string_view tag, bool* weak) {
    *weak = tag.size() >= 2 && tag[0] == 'W' && tag[1] == '/';
    if (*weak) tag.remove_prefix(2);
    if (tag.size() < 2 || tag.front() != '"' || tag.back() != '"') return {};
    return tag;
}

}  // namespace

std::size_t request_head_end(std::string_view bytes) {
    const auto crlf = bytes.find("\r\n\r\n");
    const auto lf = bytes.find("\n\n");
    std::size_t end = std::string_view::npos;
    if (crlf != std::string_view::npos) end = crlf + 4;
    if (lf != std::string_view::npos) end = std::min(end, lf + 2);
    return end;
}

HeadCheck check_request_head(std::string_view head) {
    if (head.size() > kMaxRequestHead)
        return refuse(
            431, "headers_too_large",
            "the request head is larger than " + std::to_string(kMaxRequestHead >> 10) + " KiB");
    std::vector<std::string_view> lines;
    for (std::string_view rest = head; !rest.empty();) {
        const auto nl = rest.find('\n');
        std::string_view line = rest.substr(0, nl);
        rest.remove_prefix(nl == std::string_view::npos ? rest.size() : nl + 1);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        lines.push_back(line);
    }
    // RFC 9112 §2.2: empty lines before the request line are ignored.
    std::size_t i = 0;
    while (i < lines.size() && lines[i].empty()) ++i;
    if (i == lines.size()) return refuse(400, "bad_request", "the request has no request line");

    // The request line: method SP target SP HTTP-version.
    const std::string_view request_line = lines[i++];
    const auto sp1 = request_line.find(' ');
    const auto sp2 = sp1 == std::string_view::npos ? sp1 : request_line.find(' ', sp1 + 1);
    if (sp2 == std::string_view::npos || request_line.find(' ', sp2 + 1) != std::string_view::npos)
        return refuse(400, "bad_request", "the request line is not 'METHOD TARGET HTTP/1.1'");
    const std::string_view method = request_line.substr(0, sp1);
    const std::string_view target = request_line.substr(sp1 + 1, sp2 - sp1 - 1);
    const std::string_view version = request_line.substr(sp2 + 1);
    if (!is_token(method)) return refuse(400, "bad_request", "the request method is not a token");
    if (target.size() > kMaxUri)
        return refuse(414, "uri_too_long",
                      "the request target is longer than " + std::to_string(kMaxUri) + " bytes");
    if (target.empty() || !std::all_of(target.begin(), target.end(), [](char c) {
            return static_cast<unsigned char>(c) > 0x20 && static_cast<unsigned char>(c) < 0x7f;
        }))
        return refuse(400, "bad_request", "the request target holds spaces or control bytes");
    if (version != "HTTP/1.1" && version != "HTTP/1.0") {
        if (version.rfind("HTTP/", 0) == 0)
            return refuse(505, "http_version_not_supported", "this server speaks HTTP/1.1");
        return refuse(400, "bad_request", "the request line does not end in HTTP/1.1");
    }

    HeadCheck ok;
    ok.head.reserve(head.size() + 16);
    ok.head.append(request_line).append("\r\n");
    std::string content_length;  // the one value, once seen
    int hosts = 0;
    for (; i < lines.size(); ++i) {
        const std::string_view line = lines[i];
        if (line.empty()) break;  // the blank line that ends the head
        if (line.size() > kMaxHeaderLine)
            return refuse(
                431, "headers_too_large",
                "a header line is longer than " + std::to_string(kMaxHeaderLine) + " bytes");
        if (line.front() == ' ' || line.front() == '\t')
            return refuse(400, "bad_request", "obsolete line folding in the headers");
        const auto colon = line.find(':');
        if (colon == std::string_view::npos)
            return refuse(400, "bad_request", "a header line has no colon");
        const std::string_view name = line.substr(0, colon);
        const std::string_view value = trim(line.substr(colon + 1));
        if (!is_token(name))
            return refuse(400, "bad_request",
                          "a header name is not a token (white space before the colon?)");
        if (!valid_field_value(value))
            return refuse(400, "bad_request",
                          "the header '" + std::string(name) + "' holds control bytes");
        if (iequals(name, "Transfer-Encoding"))
            return refuse(411, "length_required",
                          "send the body with a Content-Length; this server takes no "
                          "Transfer-Encoding (chunked) requests");
        if (iequals(name, "Content-Length")) {
            for (std::string_view v : split_list(value)) {
                std::uint64_t n = 0;
                if (!parse_digits(v, &n) || v.size() > 19)
                    return refuse(
                        400, "bad_request",
                        "Content-Length '" + std::string(value) + "' is not a number of bytes");
                if (content_length.empty()) content_length = std::string(v), ok.content_length = n;
                if (content_length != v)
                    return refuse(400, "bad_request", "two different Content-Length values");
            }
            ok.head.append("Content-Length: ").append(content_length).append("\r\n");
            continue;
        }
        if (iequals(name, "Host")) ++hosts;
        if (iequals(name, kRangeHeader)) continue;  // only the server sets it
        if (iequals(name, "Range")) {
            ok.head.append(kRangeHeader).append(": ").append(value).append("\r\n");
            continue;
        }
        if (iequals(name, "Content-Type")) {
            // cpp-httplib compares media types case-sensitively; they are case-insensitive.
            const auto semi = value.find(';');
            ok.head.append("Content-Type: ")
                .append(lower(trim(value.substr(0, semi))))
                .append(semi == std::string_view::npos ? std::string_view() : value.substr(semi))
                .append("\r\n");
            continue;
        }
        ok.head.append(line).append("\r\n");
    }
    if (version == "HTTP/1.1" && hosts != 1)
        return refuse(
            400, "bad_request",
            hosts == 0 ? "an HTTP/1.1 request needs a Host header" : "more than one Host header");
    ok.head.append("\r\n");
    return ok;
}

RangeDecision decide_range(std::string_view range, std::uint64_t size) {
    RangeDecision full;
    const auto eq = range.find('=');
    if (eq == std::string_view::npos || !iequals(trim(range.substr(0, eq)), "bytes")) return full;
    const std::vector<std::string_view> specs = split_list(range.substr(eq + 1));
    if (specs.size() > 100) return full;  // a client this eager gets the whole body
    std::vector<std::pair<std::uint64_t, std::uint64_t>> wanted;  // [first, last]
    bool any = false;
    for (std::string_view spec : specs) {
        if (spec.empty()) continue;  // "bytes=0-1,,2-3": RFC 9110's list rule allows it
        const auto dash = spec.find('-');
        if (dash == std::string_view::npos) return full;
        std::uint64_t first = 0, last = 0;
        const std::string_view a = spec.substr(0, dash), b = spec.substr(dash + 1);
        if (a.empty()) {  // suffix: the last b bytes
            if (!parse_digits(b, &last)) return full;
            any = true;
            if (last == 0 || size == 0) continue;
            wanted.push_back({size - std::min(last, size), size - 1});
            continue;
        }
        if (!parse_digits(a, &first)) return full;
        if (b.empty()) {
            last = UINT64_MAX;
        } else if (!parse_digits(b, &last) || last < first) {
            return full;  // an invalid range-spec: the header is ignored
        }
        any = true;
        if (first >= size) continue;
        wanted.push_back({first, std::min(last, size - 1)});
    }
    if (!any) return full;
    if (wanted.empty()) return {RangeDecision::Unsatisfiable, 0, 0};
    std::sort(wanted.begin(), wanted.end());
    std::uint64_t first = wanted.front().first, last = wanted.front().second;
    for (const auto& [f, l] : wanted) {
        if (f > last + 1) return full;  // disjoint ranges: no multipart, the whole body
        last = std::max(last, l);
    }
    return {RangeDecision::Partial, first, last - first + 1};
}

bool etag_matches_any(std::string_view if_none_match, std::string_view etag) {
    if_none_match = trim(if_none_match);
    if (if_none_match == "*") return true;
    bool weak = false;
    const std::string_view mine = opaque_tag(etag, &weak);
    if (mine.empty()) return false;
    for (std::string_view tag : split_list(if_none_match)) {
        const std::string_view theirs = opaque_tag(tag, &weak);
        if (!theirs.empty() && theirs == mine) return true;
    }
    return false;
}

bool if_range_allows(std::string_view if_range, std::string_view etag) {
    if_range = trim(if_range);
    return !if_range.empty() && if_range.front() == '"' && if_range == etag;
}

std::string media_type(std::string_view content_type) {
    return lower(trim(content_type.substr(0, content_type.find(';'))));
}

std::string bearer_token(std::string_view authorization) {
    authorization = trim(authorization);
    const auto sp = authorization.find(' ');
    if (sp == std::string_view::npos || !iequals(authorization.substr(0, sp), "Bearer")) return "";
    return std::string(trim(authorization.substr(sp + 1)));
}

}  // namespace tracevol
