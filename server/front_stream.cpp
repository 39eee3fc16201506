#include "server/front_stream.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "server/connection_pool.h"

namespace pdeface::server {

namespace {

using Clock = std::chrono::steady_clock;

int remaining_ms(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left <= 0 ? 0 : int(std::min<long long>(left, 1 << 30));
}

thread_local StreamEvents t_events;

}  // namespace

StreamEvents& stream_events() { return t_events; }

int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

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

FrontStream::~FrontStream() {
  end_request();
  if (reserved_) budget_.give(reserved_);
}

bool FrontStream::wait_for_request(std::chrono::milliseconds wait, int wake, bool idle, bool release_stack) {
  if (pos_ < buf_.size()) return true;
  // Nothing pending: the buffer goes back while the connection waits, and with many
  // connections so do the stack pages the last request touched.
  std::string().swap(buf_);
  pos_ = base_ = 0;
  settle();
  if (idle && release_stack) release_unused_stack();
  conn_.idle = idle;
  conn_.since = steady_now_ns();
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

FrontStream::Head FrontStream::read_head(std::string& head) {
  deadline_ = Clock::now() + limits_.request_timeout;
  conn_.since = steady_now_ns();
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
    if (got < 0) return t_events.buffers_full ? Head::kBusy : t_events.timed_out ? Head::kTimeout : Head::kError;
  }
}

bool FrontStream::begin_request(const std::string& original, const std::string& head, size_t body_cap) {
  const size_t copy = 2 * head.size() + 2 * body_cap;
  const size_t need = copy > limits_.connection_allowance ? copy - limits_.connection_allowance : 0;
  if (need && !budget_.take(need)) {
    t_events.buffers_full = true;
    return false;
  }
  request_reserved_ = need;
  buf_.replace(0, original.size(), head);
  pos_ = base_ = 0;
  head_len_ = head.size();
  body_cap_ = body_cap;
  return true;
}

void FrontStream::end_request() {
  if (request_reserved_) budget_.give(request_reserved_);
  request_reserved_ = 0;
}

bool FrontStream::is_readable() const { return pos_ < buf_.size() || poll_one(POLLIN, remaining_ms(deadline_)); }

bool FrontStream::is_writable() const { return poll_one(POLLOUT, int(limits_.write_timeout.count())); }

ssize_t FrontStream::read(char* ptr, size_t size) {
  const size_t limit = head_len_ + body_cap_;
  const size_t at = base_ + pos_;
  if (at >= limit) {
    if (at >= head_len_) t_events.body_over = true;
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

socket_t FrontStream::socket() const { return sock_ < FD_SETSIZE ? sock_ : 0; }

void FrontStream::begin_reply() {
  writing_ = false;
  head_match_ = 0;
  t_events.body_sent = 0;
  t_events.abort = nullptr;
}

ssize_t FrontStream::write(const char* ptr, size_t size) {
  if (t_events.abort) return -1;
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
    t_events.abort = "client_closed";
    return n;
  }
  count_sent(ptr, size_t(n));
  window_bytes_ += size_t(n);
  if (!rate_ok(Clock::now())) {
    t_events.abort = "slow_reader";
    return -1;
  }
  return n;
}

int FrontStream::fill(size_t want) {
  if (!grow_for(buf_.size() + want)) {
    t_events.buffers_full = true;
    return -1;
  }
  if (!begin_wait()) return 0;
  const bool ready = poll_one(POLLIN, remaining_ms(deadline_));
  if (!end_wait()) return 0;
  if (!ready) {
    t_events.timed_out = true;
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

bool FrontStream::wait_writable() {
  const auto give_up = Clock::now() + limits_.write_timeout;
  for (;;) {
    auto until = give_up;
    if (limits_.min_send_rate > 0) until = std::min(until, window_start_ + limits_.min_rate_window);
    if (poll_one(POLLOUT, std::max(remaining_ms(until), 1))) return true;
    const auto now = Clock::now();
    if (now >= give_up) {
      t_events.abort = "write_timeout";
      return false;
    }
    if (!rate_ok(now)) {
      t_events.abort = "slow_reader";
      return false;
    }
  }
}

bool FrontStream::rate_ok(Clock::time_point now) {
  if (limits_.min_send_rate == 0 || now < window_start_ + limits_.min_rate_window) return true;
  const double seconds = std::chrono::duration<double>(now - window_start_).count();
  if (double(window_bytes_) < double(limits_.min_send_rate) * seconds) return false;
  window_start_ = now;
  window_bytes_ = 0;
  return true;
}

void FrontStream::count_sent(const char* p, size_t n) {
  static constexpr char kEnd[] = "\r\n\r\n";
  size_t i = 0;
  while (head_match_ < 4 && i < n) {
    head_match_ = p[i] == kEnd[head_match_] ? head_match_ + 1 : (p[i] == '\r' ? 1 : 0);
    ++i;
  }
  t_events.body_sent += n - i;
}

bool FrontStream::begin_wait() {
  int busy = 0;
  return conn_.state.compare_exchange_strong(busy, 1);
}

bool FrontStream::end_wait() {
  int waiting = 1;
  return conn_.state.compare_exchange_strong(waiting, 0);
}

bool FrontStream::grow_for(size_t size) {
  if (size <= buf_.capacity()) return true;
  if (!cover(std::max(size, 2 * buf_.capacity()))) return false;
  buf_.reserve(size);
  return true;
}

bool FrontStream::cover(size_t capacity) {
  const size_t need = capacity > limits_.connection_allowance ? capacity - limits_.connection_allowance : 0;
  if (need <= reserved_) return true;
  if (!budget_.take(need - reserved_)) return false;
  reserved_ = need;
  return true;
}

void FrontStream::settle() {
  if (buf_.capacity() > limits_.connection_allowance && buf_.capacity() > 2 * buf_.size()) buf_.shrink_to_fit();
  const size_t cap = buf_.capacity();
  const size_t need = cap > limits_.connection_allowance ? cap - limits_.connection_allowance : 0;
  if (need < reserved_) {
    budget_.give(reserved_ - need);
    reserved_ = need;
  }
}

bool FrontStream::poll_one(short events, int timeout_ms) const {
  pollfd p{sock_, events, 0};
  for (;;) {
    const int n = ::poll(&p, 1, timeout_ms);
    if (n < 0 && errno == EINTR) continue;
    return n > 0 && (p.revents & (events | POLLHUP | POLLERR)) != 0;
  }
}

void FrontStream::address(bool peer, std::string& ip, int& port) const {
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

}  // namespace pdeface::server
