#include "server/http_front.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "server/connection_pool.h"
#include "server/content_coding.h"
#include "server/http_errors.h"

namespace pdeface::server {

namespace {

using Clock = std::chrono::steady_clock;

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

HeadVerdict refuse(int status, std::string code, std::string message, std::string field) {
  HeadVerdict v;
  v.status = status;
  v.code = std::move(code);
  v.message = std::move(message);
  v.field = std::move(field);
  return v;
}

const char* reason(int status) {
  switch (status) {
    case 400: return "Bad Request";
    case 408: return "Request Timeout";
    case 411: return "Length Required";
    case 413: return "Payload Too Large";
    case 405: return "Method Not Allowed";
    case 414: return "URI Too Long";
    case 415: return "Unsupported Media Type";
    case 431: return "Request Header Fields Too Large";
    case 501: return "Not Implemented";
    case 503: return "Service Unavailable";
    default: return status >= 500 ? "Internal Server Error" : "Bad Request";
  }
}

int remaining_ms(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left <= 0 ? 0 : int(std::min<long long>(left, 1 << 30));
}

// Per-thread view of the connection being served, for the error handler (httplib calls it on
// this thread, inside process_request).
thread_local bool t_body_over = false;
thread_local bool t_timed_out = false;
thread_local bool t_buffers_full = false;
thread_local size_t t_body_sent = 0;
thread_local const char* t_abort = nullptr;

// Connections above which an idle keep-alive connection's thread hands its unused stack
// pages back (a few microseconds a request; below it they cost little in all).
constexpr size_t kTrimStacksAbove = 16;

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

}  // namespace

// What shed_waiting() needs of a connection. `state` is the handshake between the owner
// thread and a shedding one: only a connection the owner marked waiting (1) can be taken (2).
struct FrontServer::Connection {
  int sock = -1;
  std::atomic<int> state{0};        // 0: busy, 1: waiting on the client, 2: shed
  std::atomic<bool> idle{false};    // waiting between requests (keep-alive)
  std::atomic<int64_t> since{0};    // when the idle wait, or the request's head, began
};

namespace {

// The connection's Stream: one read buffer for the connection's life (pipelined requests
// survive), poll() instead of select() (no FD_SETSIZE limit), reads bounded by the request's
// deadline and by its body cap.
class FrontStream final : public httplib::Stream {
 public:
  FrontStream(int sock, const FrontLimits& limits, FrontServer& server, FrontServer::Connection& conn)
      : sock_(sock), limits_(limits), server_(server), conn_(conn) {}
  ~FrontStream() override {
    end_request();
    if (reserved_) server_.give_buffer(reserved_);
  }

  enum class Head { kOk, kClosed, kTimeout, kLineTooLong, kTooLarge, kBusy, kError };

  // Waits up to `wait` for the next request's first byte (or until `wake` is readable).
  // `idle`: between requests (shed first). False also when the connection was shed.
  bool wait_for_request(std::chrono::milliseconds wait, int wake, bool idle) {
    if (pos_ < buf_.size()) return true;
    // Nothing pending: the buffer goes back while the connection waits, and with many
    // connections so do the stack pages the last request touched.
    std::string().swap(buf_);
    pos_ = base_ = 0;
    settle();
    if (idle && server_.connection_count() > kTrimStacksAbove) release_unused_stack();
    conn_.idle = idle;
    conn_.since = now_ns();
    if (!begin_wait()) return false;
    pollfd fds[2] = {{sock_, POLLIN, 0}, {wake, POLLIN, 0}};
    int n;
    do {
      n = ::poll(fds, wake >= 0 ? 2 : 1, int(wait.count()));
    } while (n < 0 && errno == EINTR);
    const bool kept = end_wait();
    conn_.idle = false;
    if (!kept || n <= 0) return false;
    if (wake >= 0 && (fds[1].revents & POLLIN)) return false;
    return (fds[0].revents & (POLLIN | POLLHUP | POLLERR)) != 0;
  }

  // Reads the next request head into `head` (the buffer keeps it, and what follows) before
  // the deadline.
  Head read_head(std::string& head) {
    deadline_ = Clock::now() + limits_.request_timeout;
    conn_.since = now_ns();
    buf_.erase(0, pos_);
    pos_ = base_ = 0;
    settle();
    size_t scanned = 0;
    for (;;) {
      // Empty lines before a request line are ignored (RFC 9112 2.2).
      size_t start = 0;
      while (start < buf_.size() && (buf_[start] == '\r' || buf_[start] == '\n')) ++start;
      if (start > 0) {
        buf_.erase(0, start);
        scanned = 0;
      }
      size_t end = std::string::npos;
      for (size_t i = scanned > 3 ? scanned - 3 : 0; i < buf_.size(); ++i) {
        if (buf_[i] != '\n') continue;
        if (i >= 1 && buf_[i - 1] == '\n') {
          end = i + 1;
          break;
        }
        if (i >= 2 && buf_[i - 1] == '\r' && buf_[i - 2] == '\n') {
          end = i + 1;
          break;
        }
      }
      scanned = buf_.size();
      if (end != std::string::npos) {
        head.assign(buf_, 0, end);
        return Head::kOk;
      }
      const size_t first_line = buf_.find('\n');
      if (first_line == std::string::npos && buf_.size() > limits_.max_request_line) return Head::kLineTooLong;
      if (buf_.size() > limits_.max_head_bytes) return Head::kTooLarge;
      // Within the allowance first (a trickled head takes nothing from the budget), then in
      // steps of 16 KiB up to the head's cap.
      const size_t allowance = limits_.connection_allowance;
      const size_t step = buf_.size() + 512 < allowance ? allowance - buf_.size() : 16384;
      const int got = fill(std::min<size_t>(step, limits_.max_head_bytes + 4 - buf_.size()));
      if (got == 0) return buf_.empty() ? Head::kClosed : Head::kError;
      if (got < 0) return t_buffers_full ? Head::kBusy : t_timed_out ? Head::kTimeout : Head::kError;
    }
  }

  // Replaces the head just read (maybe rewritten) and starts the request: httplib reads the
  // head again from the buffer, then at most `body_cap` bytes of body. False (nothing
  // changed) when the buffer budget cannot take httplib's copy of the head and body.
  bool begin_request(const std::string& original, const std::string& head, size_t body_cap) {
    const size_t copy = 2 * head.size() + 2 * body_cap;
    const size_t need = copy > limits_.connection_allowance ? copy - limits_.connection_allowance : 0;
    if (need && !server_.take_buffer(need)) {
      t_buffers_full = true;
      return false;
    }
    request_reserved_ = need;
    buf_.replace(0, original.size(), head);
    pos_ = base_ = 0;
    head_len_ = head.size();
    body_cap_ = body_cap;
    return true;
  }
  // After process_request: httplib's copies are gone.
  void end_request() {
    if (request_reserved_) server_.give_buffer(request_reserved_);
    request_reserved_ = 0;
  }
  size_t consumed() const { return base_ + pos_; }
  size_t head_len() const { return head_len_; }

  bool is_readable() const override { return pos_ < buf_.size() || poll_one(POLLIN, remaining_ms(deadline_)); }
  bool is_writable() const override { return poll_one(POLLOUT, int(limits_.write_timeout.count())); }

  ssize_t read(char* ptr, size_t size) override {
    const size_t limit = head_len_ + body_cap_;
    const size_t at = base_ + pos_;
    if (at >= limit) {
      if (at >= head_len_) t_body_over = true;
      return -1;
    }
    size = std::min(size, limit - at);
    if (pos_ >= buf_.size()) {
      // Drop what httplib has read (the head and body consumed so far stay counted in base_).
      base_ += buf_.size();
      buf_.clear();
      pos_ = 0;
      const int got = fill(std::max<size_t>(4096, std::min<size_t>(size, 16384)));
      if (got <= 0) return got;
    }
    const size_t n = std::min(size, buf_.size() - pos_);
    std::memcpy(ptr, buf_.data() + pos_, n);
    pos_ += n;
    return ssize_t(n);
  }

  // Starts the reply of the next request: the head's end is looked for again and the rate
  // is measured from its first write.
  void begin_reply() {
    writing_ = false;
    head_match_ = 0;
    t_body_sent = 0;
    t_abort = nullptr;
  }

  ssize_t write(const char* ptr, size_t size) override {
    if (t_abort) return -1;
    if (!writing_) {
      writing_ = true;
      window_start_ = Clock::now();
      window_bytes_ = 0;
    }
    // Never blocking in send(): a blocking send of a large body waits until all of it is
    // queued, however slowly the client reads, and the rate would never be looked at.
    ssize_t n;
    for (;;) {
      if (!wait_writable()) return -1;
      n = ::send(sock_, ptr, size, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0 && (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK)) continue;
      break;
    }
    if (n <= 0) {
      t_abort = "client_closed";
      return n;
    }
    count_sent(ptr, size_t(n));
    window_bytes_ += size_t(n);
    if (!rate_ok(Clock::now())) {
      t_abort = "slow_reader";
      return -1;
    }
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(true, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(false, ip, port); }
  // httplib's process_request answers 500 for a socket >= FD_SETSIZE, because its own
  // SocketStream uses select(); this Stream uses poll() only, and httplib uses socket() for
  // nothing else on the server side, so it gets a number below FD_SETSIZE.
  socket_t socket() const override { return sock_ < FD_SETSIZE ? sock_ : 0; }

  // Appends up to `want` bytes from the socket, waiting until the deadline. 0: closed (or
  // shed); -1: the deadline passed, or the buffer budget is spent (t_buffers_full).
  int fill(size_t want) {
    if (!grow_for(buf_.size() + want)) {
      t_buffers_full = true;
      return -1;
    }
    if (!begin_wait()) return 0;
    const bool ready = poll_one(POLLIN, remaining_ms(deadline_));
    if (!end_wait()) return 0;
    if (!ready) {
      t_timed_out = true;
      return -1;
    }
    const size_t old = buf_.size();
    buf_.resize(old + want);
    ssize_t n;
    do {
      n = ::recv(sock_, buf_.data() + old, want, 0);
    } while (n < 0 && errno == EINTR);
    buf_.resize(old + size_t(std::max<ssize_t>(n, 0)));
    return int(n);
  }

 private:
  // Waits until the socket takes more bytes: false (t_abort says why) after write_timeout
  // without room, or when the reply has fallen under the minimum rate.
  bool wait_writable() {
    const auto give_up = Clock::now() + limits_.write_timeout;
    for (;;) {
      auto until = give_up;
      if (limits_.min_send_rate > 0) until = std::min(until, window_start_ + limits_.min_rate_window);
      if (poll_one(POLLOUT, std::max(remaining_ms(until), 1))) return true;
      const auto now = Clock::now();
      if (now >= give_up) {
        t_abort = "write_timeout";
        return false;
      }
      if (!rate_ok(now)) {
        t_abort = "slow_reader";
        return false;
      }
    }
  }
  // At the end of each window, the bytes sent in it must be the minimum rate's.
  bool rate_ok(Clock::time_point now) {
    if (limits_.min_send_rate == 0 || now < window_start_ + limits_.min_rate_window) return true;
    const double seconds = std::chrono::duration<double>(now - window_start_).count();
    if (double(window_bytes_) < double(limits_.min_send_rate) * seconds) return false;
    window_start_ = now;
    window_bytes_ = 0;
    return true;
  }
  // Counts the body bytes written (those after the reply head's empty line).
  void count_sent(const char* p, size_t n) {
    static constexpr char kEnd[] = "\r\n\r\n";
    size_t i = 0;
    while (head_match_ < 4 && i < n) {
      head_match_ = p[i] == kEnd[head_match_] ? head_match_ + 1 : (p[i] == '\r' ? 1 : 0);
      ++i;
    }
    t_body_sent += n - i;
  }

  // The owner marks the connection waiting on its client around each poll for input; a
  // shedding thread can take it only then. False: it was shed.
  bool begin_wait() {
    int busy = 0;
    return conn_.state.compare_exchange_strong(busy, 1);
  }
  bool end_wait() {
    int waiting = 1;
    return conn_.state.compare_exchange_strong(waiting, 0);
  }

  // Makes the reservation cover a buffer of `size` bytes (libstdc++ at least doubles a
  // string's capacity when it grows it). False when the budget cannot.
  bool grow_for(size_t size) {
    if (size <= buf_.capacity()) return true;
    if (!cover(std::max(size, 2 * buf_.capacity()))) return false;
    buf_.reserve(size);
    settle();
    return true;
  }
  bool cover(size_t capacity) {
    const size_t need = capacity > limits_.connection_allowance ? capacity - limits_.connection_allowance : 0;
    if (need <= reserved_) return true;
    if (!server_.take_buffer(need - reserved_)) return false;
    reserved_ = need;
    return true;
  }
  // Gives back what the buffer no longer needs (a large capacity left over is shrunk first).
  void settle() {
    if (buf_.capacity() > limits_.connection_allowance && buf_.capacity() > 2 * buf_.size()) buf_.shrink_to_fit();
    const size_t cap = buf_.capacity();
    const size_t need = cap > limits_.connection_allowance ? cap - limits_.connection_allowance : 0;
    if (need < reserved_) {
      server_.give_buffer(reserved_ - need);
      reserved_ = need;
    }
  }

  bool poll_one(short events, int timeout_ms) const {
    pollfd p{sock_, events, 0};
    for (;;) {
      const int n = ::poll(&p, 1, timeout_ms);
      if (n < 0 && errno == EINTR) continue;
      return n > 0 && (p.revents & (events | POLLHUP | POLLERR)) != 0;
    }
  }

  void address(bool peer, std::string& ip, int& port) const {
    sockaddr_storage addr{};
    socklen_t len = sizeof addr;
    const int rc = peer ? ::getpeername(sock_, reinterpret_cast<sockaddr*>(&addr), &len)
                        : ::getsockname(sock_, reinterpret_cast<sockaddr*>(&addr), &len);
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

  const int sock_;
  const FrontLimits& limits_;
  FrontServer& server_;
  FrontServer::Connection& conn_;
  std::string buf_;
  size_t reserved_ = 0;          // of the buffer budget, for buf_ beyond the allowance
  size_t request_reserved_ = 0;  // of the buffer budget, for httplib's copy of this request
  size_t base_ = 0;      // bytes of this request dropped from the buffer's front (body reads)
  size_t pos_ = 0;       // next byte httplib reads
  size_t head_len_ = 0;  // the current request's head, at the buffer's start
  size_t body_cap_ = 0;
  Clock::time_point deadline_ = Clock::now();
  bool writing_ = false;             // the current reply's first byte was written
  size_t head_match_ = 0;            // bytes of the reply head's final CRLF CRLF seen
  Clock::time_point window_start_;   // the rate's current window
  size_t window_bytes_ = 0;          // bytes sent in it
};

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

// Reads and drops what the client still sends (up to a bound) before closing, so the kernel
// does not answer unread bytes with a reset that can destroy the reply in flight.
void linger_close(int sock) {
  ::shutdown(sock, SHUT_WR);
  const auto until = Clock::now() + std::chrono::seconds(2);
  char sink[2048];  // small: a thousand refused connections linger at once, each on its own stack
  size_t dropped = 0;
  while (dropped < (8u << 20)) {
    pollfd p{sock, POLLIN, 0};
    const int left = remaining_ms(until);
    if (left == 0 || ::poll(&p, 1, std::min(left, 500)) <= 0) break;
    const ssize_t n = ::recv(sock, sink, sizeof sink, 0);
    if (n <= 0) break;
    dropped += size_t(n);
  }
}

}  // namespace

HeadVerdict check_request_head(std::string& head, const FrontLimits& limits) {
  // Split into lines (CRLF or LF).
  std::vector<std::string_view> lines;
  {
    std::string_view rest(head);
    while (!rest.empty()) {
      const size_t nl = rest.find('\n');
      std::string_view line = rest.substr(0, nl);
      rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (line.empty()) break;  // the empty line ending the head
      lines.push_back(line);
    }
  }
  if (lines.empty()) return refuse(400, "bad_request", "empty request", "");
  const std::string_view request_line = lines[0];
  if (request_line.size() > limits.max_request_line) {
    return refuse(414, "uri_too_long", "the request line is over " + std::to_string(limits.max_request_line) + " bytes", "path");
  }
  if (head.size() > limits.max_head_bytes) {
    return refuse(431, "header_fields_too_large", "the request head is over " + std::to_string(limits.max_head_bytes) + " bytes", "headers");
  }
  if (lines.size() - 1 > limits.max_header_count) {
    return refuse(431, "header_fields_too_large", "more than " + std::to_string(limits.max_header_count) + " header fields", "headers");
  }
  // METHOD SP target SP HTTP/x.y
  const size_t sp1 = request_line.find(' ');
  const size_t sp2 = sp1 == std::string_view::npos ? sp1 : request_line.find(' ', sp1 + 1);
  if (sp1 == std::string_view::npos || sp2 == std::string_view::npos || request_line.find(' ', sp2 + 1) != std::string_view::npos) {
    return refuse(400, "bad_request", "malformed request line", "");
  }
  const std::string_view method = request_line.substr(0, sp1);
  const std::string_view target = request_line.substr(sp1 + 1, sp2 - sp1 - 1);
  const std::string_view version = request_line.substr(sp2 + 1);
  if (version != "HTTP/1.1" && version != "HTTP/1.0") {
    return refuse(400, "bad_request", "unsupported HTTP version (HTTP/1.0 and HTTP/1.1 are served)", "");
  }
  for (const char c : target) {
    if (static_cast<unsigned char>(c) <= 0x20 || c == 0x7f) return refuse(400, "bad_request", "control character in the target", "path");
  }
  // An absolute-form target (RFC 9112 3.2.2): served as its path and query.
  std::string_view path_target = target;
  const bool absolute = absolute_form_path(target, path_target);
  const bool known_method = method == "GET" || method == "HEAD" || method == "POST" || method == "PUT" ||
                            method == "DELETE" || method == "OPTIONS" || method == "PATCH";
  if (method == "TRACE" || method == "CONNECT") {
    HeadVerdict v = refuse(405, "method_not_allowed", std::string(method) + " is not served here", "method");
    v.path = std::string(path_target.substr(0, path_target.find('?')));
    return v;
  }
  if (!known_method) {
    return refuse(501, "not_implemented", "the method " + std::string(method.substr(0, 16)) + " is not implemented", "method");
  }
  for (size_t i = 0; i + 2 < target.size(); ++i) {
    // A percent-encoded NUL would cut the path short where it meets the file system.
    if (target[i] == '%' && target[i + 1] == '0' && target[i + 2] == '0') {
      return refuse(400, "bad_request", "NUL (%00) in the target", "path");
    }
  }

  size_t host_count = 0, length_count = 0, te_count = 0;
  std::string_view content_length, transfer_encoding, content_encoding;
  size_t range_line = 0, range_count = 0;
  std::string accept_encoding, if_none_match, connection;
  size_t accept_count = 0, inm_count = 0, connection_count = 0;
  auto append_list = [](std::string& list, std::string_view value) {
    if (value.empty()) return;
    if (!list.empty()) list += ", ";
    list.append(value);
  };
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::string_view line = lines[i];
    if (line.size() > limits.max_header_line) {
      return refuse(431, "header_fields_too_large", "a header field is over " + std::to_string(limits.max_header_line) + " bytes", "headers");
    }
    if (line.front() == ' ' || line.front() == '\t') return refuse(400, "bad_request", "obsolete line folding in the headers", "headers");
    const size_t colon = line.find(':');
    if (colon == std::string_view::npos || colon == 0) return refuse(400, "bad_request", "malformed header field", "headers");
    const std::string_view name = line.substr(0, colon);
    for (const char c : name) {
      if (c == ' ' || c == '\t' || static_cast<unsigned char>(c) < 0x21 || c == 0x7f) {
        return refuse(400, "bad_request", "malformed header field name", "headers");
      }
    }
    const std::string_view value = trim(line.substr(colon + 1));
    for (const char c : value) {
      if ((static_cast<unsigned char>(c) < 0x20 && c != '\t') || c == 0x7f) {
        return refuse(400, "bad_request", "control character in a header value", std::string(name));
      }
    }
    if (iequals(name, "Host")) {
      ++host_count;
    } else if (iequals(name, "Content-Length")) {
      ++length_count;
      content_length = value;
    } else if (iequals(name, "Transfer-Encoding")) {
      ++te_count;
      transfer_encoding = value;
    } else if (iequals(name, "Content-Encoding")) {
      content_encoding = value;
    } else if (iequals(name, "Range")) {
      range_line = i;
      ++range_count;
    } else if (iequals(name, "Accept-Encoding")) {
      ++accept_count;
      append_list(accept_encoding, value);
    } else if (iequals(name, "If-None-Match")) {
      ++inm_count;
      append_list(if_none_match, value);
    } else if (iequals(name, "Connection")) {
      ++connection_count;
      append_list(connection, value);
    }
  }
  if (version == "HTTP/1.1" && host_count == 0) return refuse(400, "bad_request", "HTTP/1.1 request without Host", "Host");
  if (host_count > 1) return refuse(400, "bad_request", "more than one Host", "Host");
  if (length_count > 1) return refuse(400, "bad_request", "more than one Content-Length", "Content-Length");
  if (te_count > 1) return refuse(400, "bad_request", "more than one Transfer-Encoding", "Transfer-Encoding");
  if (te_count && length_count) {
    return refuse(400, "bad_request", "both Content-Length and Transfer-Encoding", "Transfer-Encoding");
  }
  HeadVerdict ok;
  if (te_count) {
    if (!iequals(transfer_encoding, "chunked")) {
      return refuse(501, "not_implemented", "only Transfer-Encoding: chunked is understood", "Transfer-Encoding");
    }
    if (version == "HTTP/1.0") return refuse(400, "bad_request", "Transfer-Encoding in an HTTP/1.0 request", "Transfer-Encoding");
    ok.chunked = true;
  }
  if (length_count) {
    if (content_length.empty() || content_length.size() > 19 ||
        content_length.find_first_not_of("0123456789") != std::string_view::npos) {
      return refuse(400, "bad_request", "Content-Length is not a decimal number", "Content-Length");
    }
    ok.content_length = std::stoull(std::string(content_length));
    if (ok.content_length > limits.max_body_bytes) {
      return refuse(413, "payload_too_large",
                    "the request body is over the limit of " + std::to_string(limits.max_body_bytes) + " bytes", "body");
    }
  }
  const bool has_body = ok.chunked || ok.content_length > 0;
  const bool body_method = method == "POST" || method == "PUT" || method == "PATCH";
  if (has_body && !body_method) {
    // httplib would read no body for these and parse it as the next request.
    return refuse(400, "bad_request", std::string(method.substr(0, 16)) + " requests carry no body here", "body");
  }
  if (!content_encoding.empty() && !iequals(content_encoding, "identity")) {
    // httplib would inflate gzip/deflate/br bodies without a bound.
    return refuse(415, "unsupported_media_type", "compressed request bodies (Content-Encoding) are not accepted",
                  "Content-Encoding");
  }
  if (range_count > 1) {
    range_line = 0;  // several Range fields: none is honoured
  }
  // Rewrite the head: drop a Range of several ranges (or several Range fields), and give a
  // body method without framing an explicit empty body.
  const bool drop_range =
      range_count > 1 || (range_count == 1 && lines[range_line].find(',') != std::string_view::npos);
  const bool add_length = body_method && !length_count && !te_count;
  // The codings the server would apply, in its order: httplib picks the first it finds.
  std::string codings;
  if (accept_count) {
    if (accepts_coding(accept_encoding, "br")) codings = "br";
    if (accepts_coding(accept_encoding, "gzip")) codings += codings.empty() ? "gzip" : ", gzip";
  }
  const bool fix_accept = accept_count > 1 || (accept_count == 1 && codings != accept_encoding);
  const bool fix_inm = inm_count > 1;
  // Connection: HTTP/1.0 closes unless the client asked to keep alive; httplib keeps a 1.0
  // connection only for exactly "Keep-Alive".
  const bool keep_alive_token = has_token(connection, "keep-alive");
  ok.close = has_token(connection, "close") || (version == "HTTP/1.0" && !keep_alive_token);
  const bool fix_connection = version == "HTTP/1.0" && keep_alive_token && !ok.close && connection != "Keep-Alive";
  // httplib ends a head only at CRLF CRLF (a bare LF line is skipped, and it would read on into
  // the body): bare LF line ends are rewritten as CRLF.
  bool bare_lf = false;
  for (size_t i = 0; i < head.size(); ++i) {
    if (head[i] == '\n' && (i == 0 || head[i - 1] != '\r')) bare_lf = true;
  }
  if (drop_range || add_length || bare_lf || absolute || fix_accept || fix_inm || fix_connection) {
    std::string out;
    out.reserve(head.size() + 24);
    for (size_t i = 0; i < lines.size(); ++i) {
      if (i == 0 && absolute) {
        out.append(method).append(" ").append(path_target).append(" ").append(version).append("\r\n");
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
    if (fix_inm) out.append("If-None-Match: ").append(if_none_match).append("\r\n");
    if (fix_connection) out.append("Connection: Keep-Alive\r\n");
    out.append("\r\n");
    head.swap(out);
  }
  return ok;
}

FrontServer::FrontServer() {
  if (::pipe(wake_) != 0) wake_[0] = wake_[1] = -1;
}

FrontServer::~FrontServer() {
  for (int fd : wake_) {
    if (fd >= 0) ::close(fd);
  }
}

bool FrontServer::body_over_limit() { return t_body_over; }
bool FrontServer::request_timed_out() { return t_timed_out; }
bool FrontServer::buffers_full() { return t_buffers_full; }
size_t FrontServer::reply_body_sent() { return t_body_sent; }
const char* FrontServer::reply_abort_reason() { return t_abort; }

bool FrontServer::take_buffer(size_t bytes) {
  size_t used = buffered_.load();
  do {
    if (used + bytes > limits_.buffer_budget_bytes) return false;
  } while (!buffered_.compare_exchange_weak(used, used + bytes));
  return true;
}

void FrontServer::give_buffer(size_t bytes) { buffered_.fetch_sub(bytes); }

size_t FrontServer::shed_waiting(size_t n) {
  std::lock_guard<std::mutex> lock(connections_mutex_);
  if (n <= shedding_) return 0;
  const size_t want = n - shedding_;
  std::vector<Connection*> waiting;
  for (Connection* c : connections_) {
    if (c->state.load() == 1) waiting.push_back(c);
  }
  // Idle keep-alive connections first (closing them is always allowed), then the requests
  // that have been arriving longest (a trickled head or body).
  std::sort(waiting.begin(), waiting.end(), [](const Connection* a, const Connection* b) {
    if (a->idle.load() != b->idle.load()) return a->idle.load();
    return a->since.load() < b->since.load();
  });
  size_t closed = 0;
  for (Connection* c : waiting) {
    if (closed == want) break;
    int expected = 1;
    if (!c->state.compare_exchange_strong(expected, 2)) continue;
    // Wakes the owner's poll(); it closes the socket after deregistering (under this mutex),
    // so the descriptor is still this connection's here.
    ::shutdown(c->sock, SHUT_RDWR);
    ++closed;
  }
  shedding_ += closed;
  shed_total_ += closed;
  return closed;
}

void FrontServer::drain() {
  if (draining_.exchange(true)) return;
  if (wake_[1] >= 0) {
    const char c = 1;
    [[maybe_unused]] ssize_t n = ::write(wake_[1], &c, 1);
  }
  // shutdown() wakes the accept() of httplib's loop with an error, which ends it; unlike
  // Server::stop() it leaves svr_sock_ set, which httplib's content providers check: a reply
  // in flight is written whole instead of cut after its headers. The socket listens from
  // bind on, so a loop that has not started yet ends at its first accept() the same way (no
  // caller has to wait for the loop to run before stopping it). The caller must not drain
  // after the loop ended and closed the socket (HttpServer::stop).
  if (svr_sock_ != INVALID_SOCKET) ::shutdown(svr_sock_, SHUT_RDWR);
}

bool FrontServer::process_and_close_socket(socket_t sock) {
  Connection conn;
  conn.sock = int(sock);
  conn.since = now_ns();
  std::list<Connection*>::iterator registered;
  {
    std::lock_guard<std::mutex> lock(connections_mutex_);
    registered = connections_.insert(connections_.end(), &conn);
    connection_count_ = connections_.size();
  }
  const bool ret = serve_connection(int(sock), conn);
  {
    std::lock_guard<std::mutex> lock(connections_mutex_);
    connections_.erase(registered);
    connection_count_ = connections_.size();
    if (conn.state.load() == 2) --shedding_;
  }
  ::shutdown(int(sock), SHUT_RDWR);
  ::close(int(sock));
  return ret;
}

bool FrontServer::serve_connection(int sock, Connection& conn) {
  bool ret = true;
  bool linger = false;
  FrontStream strm(sock, limits_, *this, conn);
  for (size_t count = 0; count < limits_.keep_alive_max_requests; ++count) {
    t_body_over = false;
    t_timed_out = false;
    t_buffers_full = false;
    // The first request of a connection is awaited as a request (the client just connected),
    // later ones as keep-alive idling, which drain() cuts short, and which gives way to
    // connections waiting for a thread.
    if (count == 0 ? !strm.wait_for_request(limits_.request_timeout, -1, false)
                   : (draining_ || (backlog_ && backlog_() > 0) ||
                      !strm.wait_for_request(limits_.keep_alive_timeout, wake_[0], true))) {
      break;
    }
    std::string head;
    const FrontStream::Head got = strm.read_head(head);
    if (got == FrontStream::Head::kClosed || got == FrontStream::Head::kError) break;
    const std::string original = head;
    HeadVerdict v;
    if (got == FrontStream::Head::kTimeout) {
      v = refuse(408, "request_timeout", "the request head did not arrive in time", "");
    } else if (got == FrontStream::Head::kLineTooLong) {
      v = refuse(414, "uri_too_long", "the request line is over " + std::to_string(limits_.max_request_line) + " bytes", "path");
    } else if (got == FrontStream::Head::kBusy) {
      v = refuse(503, "busy", "the server's request buffers are full; retry", "");
    } else if (got == FrontStream::Head::kTooLarge) {
      v = refuse(431, "header_fields_too_large", "the request head is over " + std::to_string(limits_.max_head_bytes) + " bytes", "headers");
    } else {
      v = check_request_head(head, limits_);
    }
    // A chunked body's framing adds bytes: httplib gets that much raw input; the handler
    // checks the decoded size (HttpServer) against max_body_bytes exactly.
    const size_t body_cap = v.chunked ? limits_.max_body_bytes + limits_.max_body_bytes / 2 + 4096 : v.content_length;
    if (v.status == 0 && !strm.begin_request(original, head, body_cap)) {
      v = refuse(503, "busy", "the server's request buffers are full; retry", "");
    }
    strm.begin_reply();
    if (v.status != 0) {
      if (v.status == 405) v.allow = allow_ ? allow_(v.path) : "GET, HEAD, OPTIONS";
      const std::string body = error_body(v.code, v.message, v.field);
      std::string reply = "HTTP/1.1 " + std::to_string(v.status) + " " + reason(v.status) +
                          "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
                          (v.status == 503 ? "\r\nRetry-After: 1" : "") + (v.allow.empty() ? "" : "\r\nAllow: " + v.allow) +
                          "\r\nConnection: close\r\n\r\n" + body;
      size_t off = 0;
      while (off < reply.size()) {
        const ssize_t n = strm.write(reply.data() + off, reply.size() - off);
        if (n <= 0) break;
        off += size_t(n);
      }
      if (refused_) {
        std::string ip;
        int port = 0;
        strm.get_remote_ip_and_port(ip, port);
        const size_t eol = original.find_first_of("\r\n");
        refused_(original.substr(0, std::min<size_t>(eol, 256)), ip, v.status, body.size());
      }
      linger = true;
      break;
    }
    // After a chunked body the connection closes: whether httplib read all of it is not known.
    const bool close_connection = count + 1 == limits_.keep_alive_max_requests || draining_ || v.chunked || v.close;
    bool connection_closed = false;
    ret = process_request(strm, close_connection, connection_closed, nullptr);
    release_send_bytes();  // the logger gave them back already, unless httplib skipped it
    strm.end_request();
    if (t_abort) {
      // A reply cut short: the connection cannot go on, and what the kernel still holds for
      // a client too slow to take it is dropped with a reset, not sent after the close.
      const struct ::linger reset{1, 0};
      ::setsockopt(sock, SOL_SOCKET, SO_LINGER, &reset, sizeof reset);
      break;
    }
    if (!ret || connection_closed || close_connection) {
      linger = t_body_over;
      break;
    }
    if (t_body_over || t_timed_out || strm.consumed() < strm.head_len() + v.content_length) {
      linger = true;  // a body left unread: what follows cannot be framed
      break;
    }
  }
  if (linger) linger_close(sock);
  return ret;
}

}  // namespace pdeface::server
