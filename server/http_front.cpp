#include "server/http_front.h"

#include <sys/socket.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <string>
#include <vector>

#include "server/connection_pool.h"
#include "server/http_errors.h"

namespace pdeface::server {

namespace {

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

// Connections above which an idle keep-alive connection's thread hands its unused stack
// pages back (a few microseconds a request; below it they cost little in all).
constexpr size_t kTrimStacksAbove = 16;

}  // namespace

FrontServer::FrontServer() {
  if (::pipe(wake_) != 0) wake_[0] = wake_[1] = -1;
}

FrontServer::~FrontServer() {
  for (int fd : wake_) {
    if (fd >= 0) ::close(fd);
  }
}

bool FrontServer::body_over_limit() { return stream_events().body_over; }
bool FrontServer::request_timed_out() { return stream_events().timed_out; }
bool FrontServer::buffers_full() { return stream_events().buffers_full; }
size_t FrontServer::reply_body_sent() { return stream_events().body_sent; }
const char* FrontServer::reply_abort_reason() { return stream_events().abort; }

bool FrontServer::take(size_t bytes) {
  size_t used = buffered_.load();
  do {
    if (used + bytes > limits_.buffer_budget_bytes) return false;
  } while (!buffered_.compare_exchange_weak(used, used + bytes));
  return true;
}

void FrontServer::give(size_t bytes) { buffered_.fetch_sub(bytes); }

size_t FrontServer::shed_waiting(size_t n) {
  std::lock_guard<std::mutex> lock(connections_mutex_);
  if (n <= shedding_) return 0;
  const size_t want = n - shedding_;
  std::vector<FrontConnection*> waiting;
  for (FrontConnection* c : connections_) {
    if (c->state.load() == 1) waiting.push_back(c);
  }
  // Idle keep-alive connections first (closing them is always allowed), then the requests
  // that have been arriving longest (a trickled head or body).
  std::sort(waiting.begin(), waiting.end(), [](const FrontConnection* a, const FrontConnection* b) {
    if (a->idle.load() != b->idle.load()) return a->idle.load();
    return a->since.load() < b->since.load();
  });
  size_t closed = 0;
  for (FrontConnection* c : waiting) {
    if (closed == want) break;
    int expected = 1;
    if (!c->state.compare_exchange_strong(expected, 2)) continue;
    // Wakes the owner's poll(); it closes the socket after deregistering (under this mutex),
    // so the descriptor is still this connection's here.
    ::shutdown(c->sock, SHUT_RDWR);
    ++closed;
  }
  shedding_ += closed;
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
  FrontConnection conn;
  conn.sock = int(sock);
  conn.since = steady_now_ns();
  std::list<FrontConnection*>::iterator registered;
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

bool FrontServer::serve_connection(int sock, FrontConnection& conn) {
  bool ret = true;
  bool linger = false;
  FrontStream strm(sock, limits_, *this, conn);
  StreamEvents& events = stream_events();
  for (size_t count = 0; count < limits_.keep_alive_max_requests; ++count) {
    events.body_over = false;
    events.timed_out = false;
    events.buffers_full = false;
    // The first request of a connection is awaited as a request (the client just connected),
    // later ones as keep-alive idling, which drain() cuts short, and which gives way to
    // connections waiting for a thread.
    if (count == 0 ? !strm.wait_for_request(limits_.request_timeout, -1, false, false)
                   : (draining_ || (backlog_ && backlog_() > 0) ||
                      !strm.wait_for_request(limits_.keep_alive_timeout, wake_[0], true,
                                                connection_count_.load(std::memory_order_relaxed) > kTrimStacksAbove))) {
      break;
    }
    std::string head;
    const FrontStream::Head got = strm.read_head(head);
    if (got == FrontStream::Head::kClosed || got == FrontStream::Head::kError) break;
    const std::string original = head;
    HeadVerdict v;
    if (got == FrontStream::Head::kTimeout) {
      v = head_refusal(408, "request_timeout", "the request head did not arrive in time", "");
    } else if (got == FrontStream::Head::kLineTooLong) {
      v = head_refusal(414, "uri_too_long", "the request line is over " + std::to_string(limits_.max_request_line) + " bytes", "path");
    } else if (got == FrontStream::Head::kBusy) {
      v = head_refusal(503, "busy", "the server's request buffers are full; retry", "");
    } else if (got == FrontStream::Head::kTooLarge) {
      v = head_refusal(431, "header_fields_too_large", "the request head is over " + std::to_string(limits_.max_head_bytes) + " bytes", "headers");
    } else {
      v = check_request_head(head, limits_);
    }
    // A chunked body's framing adds bytes: httplib gets that much raw input; the handler
    // checks the decoded size (HttpServer) against max_body_bytes exactly.
    const size_t body_cap = v.chunked ? limits_.max_body_bytes + limits_.max_body_bytes / 2 + 4096 : v.content_length;
    if (v.status == 0 && !strm.begin_request(original, head, body_cap)) {
      v = head_refusal(503, "busy", "the server's request buffers are full; retry", "");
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
    if (events.abort) {
      // A reply cut short: the connection cannot go on, and what the kernel still holds for
      // a client too slow to take it is dropped with a reset, not sent after the close.
      const struct ::linger reset{1, 0};
      ::setsockopt(sock, SOL_SOCKET, SO_LINGER, &reset, sizeof reset);
      break;
    }
    if (!ret || connection_closed || close_connection) {
      linger = events.body_over;
      break;
    }
    if (events.body_over || events.timed_out || strm.consumed() < strm.head_len() + v.content_length) {
      linger = true;  // a body left unread: what follows cannot be framed
      break;
    }
  }
  if (linger) linger_close(sock);
  return ret;
}

}  // namespace pdeface::server
