// The connection loop in front of httplib's request parser. Debian's cpp-httplib 0.11.4 is a
// compiled library: its limits (8 KiB request line, no limit on the number or total size of
// headers, chunked bodies buffered whole, gzip bodies inflated whole, a new read buffer per
// request so pipelined bytes are lost, a 10 ms polling loop per idle keep-alive connection,
// select() on every socket) are fixed in the .so. But its per-connection loop,
// Server::process_and_close_socket, is virtual and Server::process_request is protected, so
// this server runs its own loop over its own Stream (server/front_stream.h):
//   - each request head is checked before httplib sees it (server/request_head.h), and a
//     refusal is answered at once in the JSON error shape with Connection: close;
//   - stop() drains: no new connection or request, every reply in flight is written whole;
//   - the bytes all connections buffer (heads, bodies, httplib's copy of them) beyond a small
//     allowance each come from one budget (buffer_budget_bytes): when it is spent a request
//     gets 503 at once, so the connection cap cannot multiply the head and body caps;
//   - when every connection thread is taken (--max-connections), shed_waiting() closes the
//     connections that are waiting on their client (idle keep-alive first, then the slowest
//     heads and bodies), so a new client is served however many slow ones there are.
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>
#include <list>
#include <mutex>
#include <string>

#include "server/front_limits.h"
#include "server/front_stream.h"
#include "server/http.h"
#include "server/request_head.h"

namespace pdeface::server {

// A refusal the front answered itself (no httplib Request exists): for the access log and metrics.
using RefusalHook = std::function<void(const std::string& request_line, const std::string& remote_addr, int status,
                                       size_t body_bytes)>;

class FrontServer : public httplib::Server, private BufferBudget {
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

 private:
  // The buffer budget of every connection's stream: buffered_ of limits_.buffer_budget_bytes.
  bool take(size_t bytes) override;
  void give(size_t bytes) override;
  bool process_and_close_socket(socket_t sock) override;
  bool serve_connection(int sock, FrontConnection& conn);

  FrontLimits limits_;
  RefusalHook refused_;
  std::atomic<bool> draining_{false};
  int wake_[2] = {-1, -1};  // a pipe: readable once drain() ran, wakes idle connections
  std::function<size_t()> backlog_;
  std::function<std::string(const std::string&)> allow_;
  std::atomic<size_t> buffered_{0};  // of limits_.buffer_budget_bytes
  std::mutex connections_mutex_;
  std::list<FrontConnection*> connections_;
  size_t shedding_ = 0;  // closed by shed_waiting(), their threads not yet done (under the mutex)
  std::atomic<size_t> connection_count_{0};
};

}  // namespace pdeface::server
