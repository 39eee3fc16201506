#include "server/request_head.h"

#include <cctype>
#include <optional>
#include <string_view>
#include <vector>

#include "server/content_coding.h"

namespace pdeface::server {

namespace {

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// True when the comma-separated `list` holds `token` (case-insensitive).
bool has_token(std::string_view list, std::string_view token) {
  while (!list.empty()) {
    const size_t comma = list.find(',');
    if (iequals(trim(list.substr(0, comma)), token)) return true;
    if (comma == std::string_view::npos) break;
    list.remove_prefix(comma + 1);
  }
  return false;
}

// "http://host:port/p?q" -> "/p?q" (and "/" for "http://host"); false for any other form.
bool absolute_form_path(std::string_view target, std::string_view& path) {
  size_t scheme = 0;
  if (target.size() >= 7 && iequals(target.substr(0, 7), "http://")) scheme = 7;
  if (target.size() >= 8 && iequals(target.substr(0, 8), "https://")) scheme = 8;
  if (scheme == 0) return false;
  const size_t slash = target.find_first_of("/?", scheme);
  if (slash == std::string_view::npos) {
    path = "/";
  } else if (target[slash] == '?') {
    static thread_local std::string rooted;
    rooted = "/" + std::string(target.substr(slash));
    path = rooted;
  } else {
    path = target.substr(slash);
  }
  return true;
}

bool is_body_method(std::string_view method) { return method == "POST" || method == "PUT" || method == "PATCH"; }

// The request line's parts: METHOD SP target SP HTTP/x.y.
struct RequestLine {
  std::string_view method, target, version;
  std::string_view path_target;  // the target, or an absolute-form target's path and query
  bool absolute = false;         // an absolute-form target (RFC 9112 3.2.2)
};

// What the header fields said, for the framing checks and the rewrite.
struct HeaderFields {
  size_t host_count = 0, length_count = 0, te_count = 0;
  std::string_view content_length, transfer_encoding, content_encoding;
  size_t range_line = 0, range_count = 0;
  std::string accept_encoding, if_none_match, connection;
  size_t accept_count = 0, inm_count = 0, connection_count = 0;
};

// The head's lines (CRLF or LF), up to the empty line ending it.
std::vector<std::string_view> head_lines(std::string_view rest) {
  std::vector<std::string_view> lines;
  while (!rest.empty()) {
    const size_t nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) break;  // the empty line ending the head
    lines.push_back(line);
  }
  return lines;
}

// The request line's length, the head's size and its number of header fields.
std::optional<HeadVerdict> check_sizes(const std::vector<std::string_view>& lines, const std::string& head,
                                       const FrontLimits& limits) {
  if (lines.empty()) return head_refusal(400, "bad_request", "empty request", "");
  const std::string_view request_line = lines[0];
  if (request_line.size() > limits.max_request_line) {
    return head_refusal(414, "uri_too_long", "the request line is over " + std::to_string(limits.max_request_line) + " bytes", "path");
  }
  if (head.size() > limits.max_head_bytes) {
    return head_refusal(431, "header_fields_too_large", "the request head is over " + std::to_string(limits.max_head_bytes) + " bytes", "headers");
  }
  if (lines.size() - 1 > limits.max_header_count) {
    return head_refusal(431, "header_fields_too_large", "more than " + std::to_string(limits.max_header_count) + " header fields", "headers");
  }
  return std::nullopt;
}

// Splits and checks the request line: its form, the version, the target's bytes and the method.
std::optional<HeadVerdict> parse_request_line(std::string_view request_line, RequestLine& rl) {
  const size_t sp1 = request_line.find(' ');
  const size_t sp2 = sp1 == std::string_view::npos ? sp1 : request_line.find(' ', sp1 + 1);
  if (sp1 == std::string_view::npos || sp2 == std::string_view::npos || request_line.find(' ', sp2 + 1) != std::string_view::npos) {
    return head_refusal(400, "bad_request", "malformed request line", "");
  }
  const std::string_view method = rl.method = request_line.substr(0, sp1);
  const std::string_view target = rl.target = request_line.substr(sp1 + 1, sp2 - sp1 - 1);
  const std::string_view version = rl.version = request_line.substr(sp2 + 1);
  if (version != "HTTP/1.1" && version != "HTTP/1.0") {
    return head_refusal(400, "bad_request", "unsupported HTTP version (HTTP/1.0 and HTTP/1.1 are served)", "");
  }
  for (const char c : target) {
    if (static_cast<unsigned char>(c) <= 0x20 || c == 0x7f) return head_refusal(400, "bad_request", "control character in the target", "path");
  }
  // An absolute-form target (RFC 9112 3.2.2): served as its path and query.
  rl.path_target = target;
  rl.absolute = absolute_form_path(target, rl.path_target);
  const bool known_method = method == "GET" || method == "HEAD" || method == "POST" || method == "PUT" ||
                            method == "DELETE" || method == "OPTIONS" || method == "PATCH";
  if (method == "TRACE" || method == "CONNECT") {
    HeadVerdict v = head_refusal(405, "method_not_allowed", std::string(method) + " is not served here", "method");
    v.path = std::string(rl.path_target.substr(0, rl.path_target.find('?')));
    return v;
  }
  if (!known_method) {
    return head_refusal(501, "not_implemented", "the method " + std::string(method.substr(0, 16)) + " is not implemented", "method");
  }
  for (size_t i = 0; i + 2 < target.size(); ++i) {
    // A percent-encoded NUL would cut the path short where it meets the file system.
    if (target[i] == '%' && target[i + 1] == '0' && target[i + 2] == '0') {
      return head_refusal(400, "bad_request", "NUL (%00) in the target", "path");
    }
  }
  return std::nullopt;
}

// Checks each header field line and gathers the fields the framing and the rewrite look at.
std::optional<HeadVerdict> read_fields(const std::vector<std::string_view>& lines, const FrontLimits& limits,
                                       HeaderFields& f) {
  auto append_list = [](std::string& list, std::string_view value) {
    if (value.empty()) return;
    if (!list.empty()) list += ", ";
    list.append(value);
  };
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::string_view line = lines[i];
    if (line.size() > limits.max_header_line) {
      return head_refusal(431, "header_fields_too_large", "a header field is over " + std::to_string(limits.max_header_line) + " bytes", "headers");
    }
    if (line.front() == ' ' || line.front() == '\t') return head_refusal(400, "bad_request", "obsolete line folding in the headers", "headers");
    const size_t colon = line.find(':');
    if (colon == std::string_view::npos || colon == 0) return head_refusal(400, "bad_request", "malformed header field", "headers");
    const std::string_view name = line.substr(0, colon);
    for (const char c : name) {
      if (c == ' ' || c == '\t' || static_cast<unsigned char>(c) < 0x21 || c == 0x7f) {
        return head_refusal(400, "bad_request", "malformed header field name", "headers");
      }
    }
    const std::string_view value = trim(line.substr(colon + 1));
    for (const char c : value) {
      if ((static_cast<unsigned char>(c) < 0x20 && c != '\t') || c == 0x7f) {
        return head_refusal(400, "bad_request", "control character in a header value", std::string(name));
      }
    }
    if (iequals(name, "Host")) {
      ++f.host_count;
    } else if (iequals(name, "Content-Length")) {
      ++f.length_count;
      f.content_length = value;
    } else if (iequals(name, "Transfer-Encoding")) {
      ++f.te_count;
      f.transfer_encoding = value;
    } else if (iequals(name, "Content-Encoding")) {
      f.content_encoding = value;
    } else if (iequals(name, "Range")) {
      f.range_line = i;
      ++f.range_count;
    } else if (iequals(name, "Accept-Encoding")) {
      ++f.accept_count;
      append_list(f.accept_encoding, value);
    } else if (iequals(name, "If-None-Match")) {
      ++f.inm_count;
      append_list(f.if_none_match, value);
    } else if (iequals(name, "Connection")) {
      ++f.connection_count;
      append_list(f.connection, value);
    }
  }
  return std::nullopt;
}

// Host, the body's framing (Content-Length or chunked, within the cap), a body only on a body
// method, no Content-Encoding: sets `ok`'s chunked and content_length.
std::optional<HeadVerdict> check_framing(const HeaderFields& f, const RequestLine& rl, const FrontLimits& limits,
                                         HeadVerdict& ok) {
  const std::string_view version = rl.version;
  if (version == "HTTP/1.1" && f.host_count == 0) return head_refusal(400, "bad_request", "HTTP/1.1 request without Host", "Host");
  if (f.host_count > 1) return head_refusal(400, "bad_request", "more than one Host", "Host");
  if (f.length_count > 1) return head_refusal(400, "bad_request", "more than one Content-Length", "Content-Length");
  if (f.te_count > 1) return head_refusal(400, "bad_request", "more than one Transfer-Encoding", "Transfer-Encoding");
  if (f.te_count && f.length_count) {
    return head_refusal(400, "bad_request", "both Content-Length and Transfer-Encoding", "Transfer-Encoding");
  }
  if (f.te_count) {
    if (!iequals(f.transfer_encoding, "chunked")) {
      return head_refusal(501, "not_implemented", "only Transfer-Encoding: chunked is understood", "Transfer-Encoding");
    }
    if (version == "HTTP/1.0") return head_refusal(400, "bad_request", "Transfer-Encoding in an HTTP/1.0 request", "Transfer-Encoding");
    ok.chunked = true;
  }
  if (f.length_count) {
    const std::string_view content_length = f.content_length;
    if (content_length.empty() || content_length.size() > 19 ||
        content_length.find_first_not_of("0123456789") != std::string_view::npos) {
      return head_refusal(400, "bad_request", "Content-Length is not a decimal number", "Content-Length");
    }
    ok.content_length = std::stoull(std::string(content_length));
    if (ok.content_length > limits.max_body_bytes) {
      return head_refusal(413, "payload_too_large",
                          "the request body is over the limit of " + std::to_string(limits.max_body_bytes) + " bytes", "body");
    }
  }
  const bool has_body = ok.chunked || ok.content_length > 0;
  if (has_body && !is_body_method(rl.method)) {
    // httplib would read no body for these and parse it as the next request.
    return head_refusal(400, "bad_request", std::string(rl.method.substr(0, 16)) + " requests carry no body here", "body");
  }
  if (!f.content_encoding.empty() && !iequals(f.content_encoding, "identity")) {
    // httplib would inflate gzip/deflate/br bodies without a bound.
    return head_refusal(415, "unsupported_media_type", "compressed request bodies (Content-Encoding) are not accepted",
                        "Content-Encoding");
  }
  return std::nullopt;
}

// Sets `ok.close` and rewrites `head` into the form httplib reads as the server means it.
void normalise_head(std::string& head, const std::vector<std::string_view>& lines, const RequestLine& rl,
                    const HeaderFields& f, HeadVerdict& ok) {
  size_t range_line = f.range_line;
  if (f.range_count > 1) {
    range_line = 0;  // several Range fields: none is honoured
  }
  // Rewrite the head: drop a Range of several ranges (or several Range fields), and give a
  // body method without framing an explicit empty body.
  const bool drop_range =
      f.range_count > 1 || (f.range_count == 1 && lines[range_line].find(',') != std::string_view::npos);
  const bool add_length = is_body_method(rl.method) && !f.length_count && !f.te_count;
  // The codings the server would apply, in its order: httplib picks the first it finds.
  std::string codings;
  if (f.accept_count) {
    if (accepts_coding(f.accept_encoding, "br")) codings = "br";
    if (accepts_coding(f.accept_encoding, "gzip")) codings += codings.empty() ? "gzip" : ", gzip";
  }
  const bool fix_accept = f.accept_count > 1 || (f.accept_count == 1 && codings != f.accept_encoding);
  const bool fix_inm = f.inm_count > 1;
  // Connection: HTTP/1.0 closes unless the client asked to keep alive; httplib keeps a 1.0
  // connection only for exactly "Keep-Alive".
  const bool keep_alive_token = has_token(f.connection, "keep-alive");
  ok.close = has_token(f.connection, "close") || (rl.version == "HTTP/1.0" && !keep_alive_token);
  const bool fix_connection = rl.version == "HTTP/1.0" && keep_alive_token && !ok.close && f.connection != "Keep-Alive";
  // httplib ends a head only at CRLF CRLF (a bare LF line is skipped, and it would read on into
  // the body): bare LF line ends are rewritten as CRLF.
  bool bare_lf = false;
  for (size_t i = 0; i < head.size(); ++i) {
    if (head[i] == '\n' && (i == 0 || head[i - 1] != '\r')) bare_lf = true;
  }
  if (drop_range || add_length || bare_lf || rl.absolute || fix_accept || fix_inm || fix_connection) {
    std::string out;
    out.reserve(head.size() + 24);
    for (size_t i = 0; i < lines.size(); ++i) {
      if (i == 0 && rl.absolute) {
        out.append(rl.method).append(" ").append(rl.path_target).append(" ").append(rl.version).append("\r\n");
        continue;
      }
      if (i > 0) {
        const std::string_view line = lines[i];
        const std::string_view name = line.substr(0, line.find(':'));
        if (drop_range && iequals(name, "Range")) continue;
        if (fix_accept && iequals(name, "Accept-Encoding")) continue;
        if (fix_inm && iequals(name, "If-None-Match")) continue;
        if (fix_connection && iequals(name, "Connection")) continue;
      }
      out.append(lines[i]);
      out.append("\r\n");
    }
    if (add_length) out.append("Content-Length: 0\r\n");
    if (fix_accept && !codings.empty()) out.append("Accept-Encoding: ").append(codings).append("\r\n");
    if (fix_inm) out.append("If-None-Match: ").append(f.if_none_match).append("\r\n");
    if (fix_connection) out.append("Connection: Keep-Alive\r\n");
    out.append("\r\n");
    head.swap(out);
  }
}

}  // namespace

HeadVerdict head_refusal(int status, std::string code, std::string message, std::string field) {
  HeadVerdict v;
  v.status = status;
  v.code = std::move(code);
  v.message = std::move(message);
  v.field = std::move(field);
  return v;
}

HeadVerdict check_request_head(std::string& head, const FrontLimits& limits) {
  const std::vector<std::string_view> lines = head_lines(head);
  if (auto refused = check_sizes(lines, head, limits)) return *refused;
  RequestLine rl;
  if (auto refused = parse_request_line(lines[0], rl)) return *refused;
  HeaderFields fields;
  if (auto refused = read_fields(lines, limits, fields)) return *refused;
  HeadVerdict ok;
  if (auto refused = check_framing(fields, rl, limits, ok)) return *refused;
  normalise_head(head, lines, rl, fields, ok);
  return ok;
}

}  // namespace pdeface::server
