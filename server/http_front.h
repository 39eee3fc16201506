// The connection loop in front of httplib's request parser (issue 13). Debian's cpp-httplib
// 0.11.4 is a compiled library: its limits (8 KiB request line, no limit on the number or
// total size of headers, chunked bodies buffered whole, gzip bodies inflated whole, a new
// read buffer per request so pipelined bytes are lost, a 10 ms polling loop per idle
// keep-alive connection, select() on every socket) are fixed in the .so. But its per-
// connection loop, Server::process_and_close_socket, is virtual and Server::process_request
// is protected, so this server runs its own loop and its own Stream:
//   - the whole request head is read first, under one deadline (read_timeout for head and
//     body together, so a trickled request is dropped, not served after 25 s) and within
//     limits on the request line, each header line, the header count and the head's size;
//   - the head is checked (framing, Host, Content-Length vs Transfer-Encoding, body on
//     GET, Content-Encoding, NUL in the path, a Content-Length over the body cap) and a
//     refusal is answered at once in the JSON error shape with Connection: close;
//   - a request body is capped at max_body_bytes however it is framed (chunked included);
//   - one read buffer per connection, so pipelined requests are all answered in order;
//   - idle keep-alive connections sleep in poll() (no CPU) and wake on stop();
//   - stop() drains: no new connection or request, every reply in flight is written whole;
//   - the bytes all connections buffer (heads, bodies, httplib's copy of them) beyond a small
//     allowance each come from one budget (buffer_budget_bytes): when it is spent a request
//     gets 503 at once, so the connection cap cannot multiply the head and body caps;
//   - when every connection thread is taken (--max-connections), shed_waiting() closes the
//     connections that are waiting on their client (idle keep-alive first, then the slowest
//     heads and bodies), so a new client is served however many slow ones there are.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <list>
#include <mutex>
#include <string>
#include <string_view>

#include "server/http.h"

namespace pdeface::server {

struct FrontLimits {
  size_t max_request_line = 8192;      // longer: 414
  size_t max_header_line = 8192;       // one header field line; longer: 431
  size_t max_header_count = 100;       // more: 431
  size_t max_head_bytes = 32u << 10;   // request line + headers; more: 431
  size_t max_body_bytes = 64u << 10;   // Content-Length over it: 413 at once; chunked: 413 when passed
  std::chrono::milliseconds request_timeout{10000};  // whole head + body
  std::chrono::milliseconds keep_alive_timeout{5000};
  std::chrono::milliseconds write_timeout{10000};
  // A reply being written must reach its client at min_send_rate bytes a second or more,
  // measured over each min_rate_window: a slower reader is dropped (its reply cut, logged as
  // aborted "slow_reader"), so slow readers cannot hold replies' bytes indefinitely. 0: off.
  size_t min_send_rate = 16u << 10;
  std::chrono::milliseconds min_rate_window{10000};
  size_t keep_alive_max_requests = 1000;
  // Bytes every connection may buffer without asking the budget (a request of a few KiB).
  size_t connection_allowance = 2u << 10;
  // Bytes beyond the allowances, all connections together: heads, bodies and httplib's copy
  // of them (reserved as twice the head and twice the body: its strings grow by doubling).
  size_t buffer_budget_bytes = 2u << 20;
};

// What the head check decided. status 0: accepted (possibly with `head` rewritten).
struct HeadVerdict {
  int status = 0;
  std::string code, message, field;
  bool chunked = false;         // body framed by Transfer-Encoding: chunked
  size_t content_length = 0;    // body bytes (when not chunked)
  bool close = false;           // the client asked to close (or HTTP/1.0 without keep-alive)
  std::string path;             // the target's path (for the Allow of a 405)
  std::string allow;            // a 405's Allow header
};

// Checks a complete request head (request line + headers + the empty line, CRLF or LF line
// ends) against `limits`. May rewrite `head`: a POST/PUT/PATCH with neither Content-Length
// nor Transfer-Encoding gets "Content-Length: 0" (RFC 9112 6.3: its body is empty; httplib
// would read until the client closes); a Range of more than one range is dropped (the whole
// representation is sent: one reply, never a multiplied one); an absolute-form target
// ("GET http://host/healthz") becomes its path (RFC 9112 3.2.2); several If-None-Match lines
// become one list (RFC 9110 5.3); Accept-Encoding becomes the codings the server may apply,
// in its order of preference ("br, gzip", "gzip", ...: a coding with q=0 is dropped, so
// httplib's choice by substring is the server's one choice); an HTTP/1.0 keep-alive request
// says "Connection: Keep-Alive" as httplib expects. TRACE and CONNECT get 405 (the caller
// adds Allow), a method the server does not know 501. Pure: tested and fuzzed alone.
HeadVerdict check_request_head(std::string& head, const FrontLimits& limits);

// A refusal the front answered itself (no httplib Request exists): for the access log and metrics.
using RefusalHook = std::function<void(const std::string& request_line, const std::string& remote_addr, int status,
                                       size_t body_bytes)>;

class FrontServer : public httplib::Server {
 public:
  FrontServer();
  ~FrontServer() override;
  void set_front_limits(const FrontLimits& limits) { limits_ = limits; }
  void set_refusal_hook(RefusalHook hook) { refused_ = std::move(hook); }
  socket_t listening_socket() const { return svr_sock_; }
  // Stops accepting and lets every connection finish the request it is in (its reply
  // written whole); idle keep-alive connections close at once. listen_after_bind() returns
  // once all have. Safe from any thread, idempotent.
  void drain();
  bool draining() const { return draining_; }
  // The current connection's body reads hit the cap / the request deadline (this thread).
  static bool body_over_limit();
  static bool request_timed_out();
  static bool buffers_full();  // a body read stopped: the buffer budget was spent
  // The reply this thread wrote last: its body bytes that reached the socket, and why it was
  // cut short ("slow_reader", "write_timeout", "client_closed"), nullptr when it was not.
  static size_t reply_body_sent();
  static const char* reply_abort_reason();

  // Closes up to `n` connections waiting on their client (idle keep-alive ones first, then
  // those whose head or body has been arriving longest), less those closed already and not
  // yet gone. The connection pool calls it when a new connection finds no free thread.
  // Returns how many it closed now.
  size_t shed_waiting(size_t n);
  // Connections waiting for a thread (the pool's queue): an idle keep-alive connection
  // closes instead of idling while there are any.
  void set_backlog_probe(std::function<size_t()> probe) { backlog_ = std::move(probe); }
  // The Allow header of a path (for the 405 the front answers to TRACE and CONNECT).
  void set_allow_probe(std::function<std::string(const std::string&)> probe) { allow_ = std::move(probe); }
  size_t buffered_bytes() const { return buffered_.load(); }
  size_t connection_count() const { return connection_count_.load(std::memory_order_relaxed); }
  size_t shed_total() const { return shed_total_.load(); }

  // One connection as shed_waiting() sees it (http_front.cpp).
  struct Connection;
  bool take_buffer(size_t bytes);
  void give_buffer(size_t bytes);

 private:
  bool process_and_close_socket(socket_t sock) override;
  bool serve_connection(int sock, Connection& conn);

  FrontLimits limits_;
  RefusalHook refused_;
  std::atomic<bool> draining_{false};
  int wake_[2] = {-1, -1};  // a pipe: readable once drain() ran, wakes idle connections
  std::function<size_t()> backlog_;
  std::function<std::string(const std::string&)> allow_;
  std::atomic<size_t> buffered_{0};  // of limits_.buffer_budget_bytes
  std::mutex connections_mutex_;
  std::list<Connection*> connections_;
  size_t shedding_ = 0;  // closed by shed_waiting(), their threads not yet done (under the mutex)
  std::atomic<size_t> shed_total_{0};
  std::atomic<size_t> connection_count_{0};
};

}  // namespace pdeface::server
