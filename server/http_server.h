// The HTTP adapter: an httplib::Server with the route table, the one error handler (every
// 4xx/5xx without a body gets the JSON error shape), the exception handler (500 in that
// shape, logged), CORS by allow-list, the static web root, access logs in the Combined Log
// Format, and metrics. Knows nothing of faces beyond calling the routes.
#pragma once

#include <atomic>
#include <ctime>
#include <memory>
#include <mutex>
#include <regex>
#include <string>
#include <utility>
#include <vector>

#include "server/http.h"
#include <spdlog/logger.h>

#include "core/base/status.h"
#include "server/connection_pool.h"
#include "server/face_service.h"
#include "server/http_front.h"
#include "server/metrics.h"
#include "server/routes.h"

namespace pdeface::server {

struct ServerOptions {
  std::string bind = "127.0.0.1";
  int port = 8080;                        // 0: any free port (bind() returns it)
  // Mesh replies (solve + encode) computed at once; more wait up to compute_wait_ms, then 503.
  int threads = 8;
  // Connections served at once, each on its own thread (server/connection_pool.h), idle
  // keep-alive ones included; more wait for a free thread in arrival order.
  int max_connections = 1024;
  int compute_wait_ms = 30000;
  size_t max_body_bytes = 64u << 10;      // POST bodies over this get 413
  std::vector<std::string> cors_origins;  // exact origins allowed; "*" allows any
  std::string web_root;                   // served at / when it is a directory; empty: none
  std::string openapi_text;               // served at /openapi.yaml
  time_t keep_alive_timeout_s = 5;        // idle keep-alive connections close after this
  size_t keep_alive_max_requests = 1000;  // requests per keep-alive connection (nginx's default)
  time_t read_timeout_s = 10;             // a request's head and body must arrive within this, or it is dropped
  time_t write_timeout_s = 10;
  // TCP_NODELAY on accepted sockets. httplib writes a reply's headers and body in separate
  // send() calls; with Nagle on, the body's last segment waits for the client's delayed ACK
  // (about 40 ms on Linux), so a cached reply took 44 ms instead of 0.2 ms
  // (docs/BENCHMARKS.md, bench/side_by_side.sh).
  bool tcp_nodelay = true;
  // Budget of GET /v1/face's prepared requests by target (RouteContext::prepared); 0: none.
  size_t prepared_cache_bytes = 1u << 20;
  // The work budget (--work-mb): bytes of builds (face_service.h's bounds) and of replies
  // being sent at once (server/connection_pool.h ByteBudget): mesh replies, rigs, JSON
  // bodies' parse trees, static files and every other reply over reply_allowance_bytes. A
  // request whose bound exceeds the whole budget is refused before it is built (400).
  size_t work_budget_bytes = 30u << 20;
  size_t reply_allowance_bytes = 1u << 10;  // smaller replies take no budget
  // The send budget (--send-mb, --send-connection-mb): the part of the work budget encoded
  // replies being written to clients may hold, from the moment a reply is encoded until its
  // last byte is written or the client is dropped (server/connection_pool.h SendBudget: one
  // shared body counts once), so readers cannot take the budget builds need. A reply waits
  // up to compute_wait_ms for room.
  size_t send_budget_bytes = 20u << 20;
  size_t send_connection_bytes = 20u << 20;
  // The minimum rate a reply must reach its client at, over each window (bytes a second,
  // seconds; 0: off). A slower client is dropped and its reply logged as aborted.
  size_t min_send_rate = 16u << 10;
  time_t min_rate_window_s = 10;
  // Bytes beyond a small allowance per connection that all connections may buffer for
  // request heads and bodies (server/http_front.h FrontLimits::buffer_budget_bytes): --buffer-mb.
  size_t request_buffer_bytes = 2u << 20;
  // The request head's limits (server/http_front.h): request line, each header line, the
  // number of headers, the whole head.
  size_t max_request_line = 8192;
  size_t max_header_line = 8192;
  size_t max_header_count = 100;
  size_t max_head_bytes = 32u << 10;
};

class HttpServer {
 public:
  // `access_log` gets one Combined Log Format line per request; `log` start-up, errors and
  // internal faults. `extra_routes` are added after default_routes().
  HttpServer(ServerOptions options, std::shared_ptr<spdlog::logger> access_log, std::shared_ptr<spdlog::logger> log,
             std::vector<Route> extra_routes = {});
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Makes the service available: /readyz turns 200 and the /v1 routes answer.
  void set_service(std::shared_ptr<FaceService> service);

  // Binds options.bind:options.port; returns the port (the chosen one when port is 0).
  Expected<int> bind();
  // Accepts connections until stop(); in-flight requests finish before it returns.
  bool listen();
  // Stops accepting and drains: every request in progress gets its whole reply, idle
  // keep-alive connections close, then listen() returns true. Safe from any thread (not
  // from a signal handler), and at any time after bind(): a listen() that has not begun its
  // accept loop yet returns true at once when it does.
  void stop();
  bool is_running() const { return http_.is_running(); }

  // The work budget (a reload reserves its new models' memory in it: server/model_reload.h).
  ByteBudget& work_budget() { return replies_; }
  const SendBudget& send_budget() const { return sends_; }

 private:
  // The constructor's steps, in this order.
  // Connection threads, httplib's timeouts and the front's limits (FrontLimits, Allow probe).
  void configure_connections();
  // The front's own refusals, counted and logged like the rest.
  void log_refusals();
  // The static web root, when options.web_root is a directory.
  void mount_web_root();
  // Before any route: long paths, NUL, the Content-Type of JSON posts, static files (their
  // symlinks, validators and reply budget) and CORS.
  void install_pre_routing();
  // The route table (default_routes(), then `extra_routes`) and the CORS preflight.
  void install_routes(std::vector<Route> extra_routes);
  // The JSON error shape of every 4xx/5xx without a body (and the front's 408/413/503).
  void install_error_handler();
  // After the route: the send budget, Vary, and the 304 and 416 heads.
  void install_post_routing();
  // The exception handler (500, logged), and each request's metrics and access log line.
  void install_logs();

  RouteContext context() const;
  // True when `path` is one of the routes' (any method).
  bool is_api_path(const std::string& path) const;
  // "GET, HEAD, OPTIONS": the methods `path` answers (a route's, or the web root's).
  std::string allowed_methods(const std::string& path) const;
  // A static file's ETag, Last-Modified and Cache-Control; true (and a 304) when the request's
  // If-None-Match or If-Modified-Since says the client has it.
  bool static_validators(const httplib::Request& req, httplib::Response& res, const std::string& file) const;

  ServerOptions options_;
  std::shared_ptr<spdlog::logger> access_log_, log_;
  // httplib::Server with its own connection loop (server/http_front.h) and its listening
  // socket exposed, to widen the listen backlog: httplib 0.11 listens with a backlog of 5, so
  // a burst of connections beyond that waits for SYN retransmits (1 s, then 3 s).
  FrontServer http_;
  std::string web_root_canonical_;  // for the symlink check of static files
  ComputeGate compute_;
  ByteBudget replies_;
  SendBudget sends_;
  Metrics metrics_;
  // Every route's pattern and method, for the 405 of a known path asked with another method.
  std::vector<std::pair<std::regex, std::string>> route_methods_;
  // The POST routes that take a JSON body (415 for any other Content-Type).
  std::vector<std::regex> json_posts_;
  mutable std::mutex service_mutex_;
  std::shared_ptr<FaceService> service_;
  std::shared_ptr<LruCache<PreparedRequest>> prepared_;  // for service_ only
  std::mutex stop_mutex_;
  bool listen_returned_ = false;  // the accept loop ended (its socket is closed): nothing to stop
};

}  // namespace pdeface::server
