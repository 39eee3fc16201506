#include "server/http_server.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <exception>
#include <filesystem>

#include <sys/socket.h>
#include <sys/stat.h>

#include "server/access_log.h"
#include "server/http_errors.h"

namespace pdeface::server {

namespace {

// httplib runs pre-routing, the handler and the logger of one request on one thread, in
// that order: the route's name and the start time travel between them here.
thread_local const char* t_route = nullptr;
thread_local std::chrono::steady_clock::time_point t_start;
thread_local bool t_started = false;

constexpr const char* kUnmatched = "unmatched";

bool is_json_media_type(const std::string& content_type) {
  std::string type = content_type.substr(0, content_type.find(';'));
  while (!type.empty() && (type.back() == ' ' || type.back() == '\t')) type.pop_back();
  for (char& c : type) c = char(std::tolower(static_cast<unsigned char>(c)));
  return type == "application/json";
}

// The reply says Connection: close (httplib closes after it when the request says so): for
// replies sent before or instead of reading the whole body.
void close_after(const httplib::Request& req) {
  auto& r = const_cast<httplib::Request&>(req);  // httplib's own Request, not a const object
  r.headers.erase("Connection");
  r.set_header("Connection", "close");
}

// "bytes 10-20/51234" -> "51234"; empty when not of that form.
std::string range_total(const std::string& content_range) {
  const size_t slash = content_range.rfind('/');
  if (slash == std::string::npos) return "";
  return content_range.substr(slash + 1);
}

// The headers the web page (clients/web/js) and other cross-origin clients read.
constexpr const char* kExposedHeaders =
    "ETag, Content-Disposition, X-Vertex-Count, X-Triangle-Count, X-Model, X-Cache, X-Skipped-Aus, X-Morph-Targets, "
    "Server-Timing, Retry-After";

// httplib 0.11's detail::can_compress_content_type: what it gzips or brotli-compresses in res.body.
bool compressible_by_httplib(const std::string& content_type) {
  return (content_type.rfind("text/", 0) == 0 && content_type != "text/event-stream") || content_type == "image/svg+xml" ||
         content_type == "application/javascript" || content_type == "application/json" ||
         content_type == "application/xml" || content_type == "application/xhtml+xml";
}

// RFC 9110 5.6.7 IMF-fixdate: "Sun, 06 Nov 1994 08:49:37 GMT".
std::string http_date(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::strftime(buf, sizeof buf, "%a, %d %b %Y %H:%M:%S GMT", &tm);
  return buf;
}

}  // namespace

bool HttpServer::is_api_path(const std::string& path) const {
  for (const auto& [pattern, method] : route_methods_) {
    if (std::regex_match(path, pattern)) return true;
  }
  return false;
}

std::string HttpServer::allowed_methods(const std::string& path) const {
  std::vector<std::string> allowed;
  for (const auto& [pattern, method] : route_methods_) {
    if (!std::regex_match(path, pattern)) continue;
    if (std::find(allowed.begin(), allowed.end(), method) == allowed.end()) allowed.push_back(method);
    if (method == "GET" && std::find(allowed.begin(), allowed.end(), "HEAD") == allowed.end()) allowed.push_back("HEAD");
  }
  if (allowed.empty()) allowed = {"GET", "HEAD"};  // the web root's files (a 404 when there is none)
  allowed.push_back("OPTIONS");
  std::string list;
  for (const std::string& m : allowed) list += (list.empty() ? "" : ", ") + m;
  return list;
}

bool HttpServer::static_validators(const httplib::Request& req, httplib::Response& res, const std::string& file) const {
  struct stat st{};
  if (::stat(file.c_str(), &st) != 0) return false;
  // Weak: httplib may send the file gzip- or brotli-compressed, another representation.
  char etag[64];
  std::snprintf(etag, sizeof etag, "W/\"%llx-%llx\"", static_cast<unsigned long long>(st.st_size),
                static_cast<unsigned long long>(st.st_mtim.tv_sec) * 1000000000ull + static_cast<unsigned long long>(st.st_mtim.tv_nsec));
  res.set_header("ETag", etag);
  res.set_header("Last-Modified", http_date(st.st_mtim.tv_sec));
  // The page's modules change with each deployment: caches keep them and revalidate.
  res.set_header("Cache-Control", "public, no-cache");
  bool not_modified = false;
  if (req.has_header("If-None-Match")) {
    not_modified = etag_matches(req.get_header_value("If-None-Match"), etag + 2);
  } else if (req.has_header("If-Modified-Since")) {
    // RFC 9110 13.1.3: not modified when the file is no newer than the date given (an
    // IMF-fixdate; a date that is not one is ignored).
    std::tm tm{};
    const std::string since = req.get_header_value("If-Modified-Since");
    const char* end = strptime(since.c_str(), "%a, %d %b %Y %H:%M:%S GMT", &tm);
    not_modified = end && *end == '\0' && st.st_mtim.tv_sec <= timegm(&tm);
  }
  if (!not_modified) return false;
  res.status = 304;
  return true;
}

HttpServer::HttpServer(ServerOptions options, std::shared_ptr<spdlog::logger> access_log,
                       std::shared_ptr<spdlog::logger> log, std::vector<Route> extra_routes)
    : options_(std::move(options)), access_log_(std::move(access_log)), log_(std::move(log)),
      compute_(std::max(1, options_.threads)), replies_(options_.work_budget_bytes),
      sends_(replies_, std::min(options_.send_budget_bytes, options_.work_budget_bytes), options_.send_connection_bytes) {
  configure_connections();
  log_refusals();
  mount_web_root();
  install_pre_routing();
  install_routes(std::move(extra_routes));
  install_error_handler();
  install_post_routing();
  install_logs();
}

void HttpServer::configure_connections() {
  // A thread per connection (idle keep-alive ones must not starve new clients), a few kept
  // warm; the CPU-heavy routes are bounded by compute_ instead.
  const size_t max_connections = size_t(std::max(1, options_.max_connections));
  const size_t warm = std::min(max_connections, size_t(std::max(1, options_.threads)));
  http_.new_task_queue = [this, warm, max_connections] {
    auto* pool = new ConnectionPool(warm, max_connections);
    // Every thread taken: connections that are only waiting on their clients make room.
    pool->set_overload_handler([this](size_t missing) { http_.shed_waiting(missing); });
    http_.set_backlog_probe([pool] { return pool->backlog(); });
    return pool;
  };
  http_.set_payload_max_length(options_.max_body_bytes);
  http_.set_keep_alive_timeout(options_.keep_alive_timeout_s);
  http_.set_keep_alive_max_count(options_.keep_alive_max_requests);
  http_.set_read_timeout(options_.read_timeout_s);
  http_.set_write_timeout(options_.write_timeout_s);
  http_.set_tcp_nodelay(options_.tcp_nodelay);
  FrontLimits limits;
  limits.max_request_line = options_.max_request_line;
  limits.max_header_line = options_.max_header_line;
  limits.max_header_count = options_.max_header_count;
  limits.max_head_bytes = options_.max_head_bytes;
  limits.max_body_bytes = options_.max_body_bytes;
  limits.request_timeout = std::chrono::seconds(std::max<time_t>(1, options_.read_timeout_s));
  limits.keep_alive_timeout = std::chrono::seconds(std::max<time_t>(1, options_.keep_alive_timeout_s));
  limits.write_timeout = std::chrono::seconds(std::max<time_t>(1, options_.write_timeout_s));
  limits.keep_alive_max_requests = std::max<size_t>(1, options_.keep_alive_max_requests);
  limits.buffer_budget_bytes = options_.request_buffer_bytes;
  limits.min_send_rate = options_.min_send_rate;
  limits.min_rate_window = std::chrono::seconds(std::max<time_t>(1, options_.min_rate_window_s));
  http_.set_front_limits(limits);
  http_.set_allow_probe([this](const std::string& path) { return allowed_methods(path); });
}

void HttpServer::log_refusals() {
  // A request the front refused before httplib parsed it: counted and logged like the rest.
  http_.set_refusal_hook([this](const std::string& request_line, const std::string& remote, int status, size_t bytes) {
    metrics_.record("refused", status, 0, bytes);
    httplib::Request req;
    const size_t sp1 = request_line.find(' ');
    const size_t sp2 = sp1 == std::string::npos ? sp1 : request_line.find(' ', sp1 + 1);
    req.method = request_line.substr(0, std::min<size_t>(sp1, 16));
    if (sp1 != std::string::npos) req.target = request_line.substr(sp1 + 1, sp2 == std::string::npos ? std::string::npos : sp2 - sp1 - 1);
    req.path = req.target.substr(0, req.target.find('?'));
    if (sp2 != std::string::npos) req.version = request_line.substr(sp2 + 1);
    req.remote_addr = remote;
    httplib::Response res;
    res.status = status;
    res.body.assign(bytes, ' ');  // only its size is logged
    access_log_->info(combined_log_line(req, res, std::chrono::system_clock::now()));
  });
}

void HttpServer::mount_web_root() {
  if (!options_.web_root.empty()) {
    std::error_code ec;
    if (std::filesystem::is_directory(options_.web_root, ec)) {
      // httplib refuses paths with ".." components (is_valid_path) before touching the disk.
      http_.set_mount_point("/", options_.web_root);
      web_root_canonical_ = std::filesystem::canonical(options_.web_root, ec).string();
    } else {
      log_->warn("web root {} is not a directory; not serving static files", options_.web_root);
    }
  }
}

void HttpServer::install_pre_routing() {
  http_.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    t_route = kUnmatched;
    clear_send_body();
    t_start = std::chrono::steady_clock::now();
    t_started = true;
    // No route has a long path, and httplib matches each route's std::regex against it
    // recursively (libstdc++: about 0.6 KB of stack a character, 4.5 MiB for an 8 KB path
    // under /v1/models/): long paths are answered before any regex runs.
    const bool regex_tail = req.method == "OPTIONS" || req.path.rfind("/v1/models/", 0) == 0;
    if (req.path.size() > (regex_tail ? 128u : 1024u)) {
      send_error(res, 404, "route_not_found", "no route has a path this long", "path");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.path.find('\0') != std::string::npos) {
      send_error(res, 400, "bad_request", "NUL in the path", "path");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.method == "POST" && !is_json_media_type(req.get_header_value("Content-Type"))) {
      for (const std::regex& pattern : json_posts_) {
        if (!std::regex_match(req.path, pattern)) continue;
        // Refused before the body is read (httplib would parse a form or multipart body
        // first). Not a CORS "simple" type: a cross-site form cannot post here unpreflighted.
        close_after(req);
        send_error(res, 415, "unsupported_media_type", "the body must be sent as Content-Type: application/json",
                   "Content-Type");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    // A Range of several ranges never reaches here (the front drops it: the whole reply is
    // sent, never a multiplied one); a single range is answered with 206 (mesh routes) or 416.
    if ((req.method == "GET" || req.method == "HEAD") && !web_root_canonical_.empty()) {
      // A static file (httplib serves the web root's files before the routes: "/" is the
      // page's index.html when there is one): httplib refuses ".." but follows symlinks; one
      // that leads outside the web root is not served.
      std::error_code ec;
      std::filesystem::path file = std::filesystem::path(web_root_canonical_) / std::filesystem::path(req.path).relative_path();
      if (!req.path.empty() && req.path.back() == '/') file /= "index.html";
      if (std::filesystem::exists(file, ec)) {
        const std::string real = std::filesystem::canonical(file, ec).string();
        if (ec || real.compare(0, web_root_canonical_.size(), web_root_canonical_) != 0 ||
            (real.size() > web_root_canonical_.size() && real[web_root_canonical_.size()] != '/')) {
          send_error(res, 404, "route_not_found", "no such route", "");
          return httplib::Server::HandlerResponse::Handled;
        }
        if (std::filesystem::is_regular_file(real, ec) && static_validators(req, res, real)) {
          return httplib::Server::HandlerResponse::Handled;  // 304
        }
        // httplib reads the whole file into the reply: its bytes come from the reply budget
        // before it is read.
        const auto size = std::filesystem::file_size(real, ec);
        if (!ec && size > options_.reply_allowance_bytes &&
            !hold_reply_bytes(&replies_, size_t(size), std::chrono::milliseconds(options_.compute_wait_ms))) {
          res.set_header("Retry-After", "1");
          send_error(res, 503, "busy", "too many large replies are being sent; retry", "");
          return httplib::Server::HandlerResponse::Handled;
        }
      }
    }
    const std::string origin = req.get_header_value("Origin");
    if (!origin.empty()) {
      const auto& allowed = options_.cors_origins;
      if (std::find(allowed.begin(), allowed.end(), origin) != allowed.end() ||
          std::find(allowed.begin(), allowed.end(), "*") != allowed.end()) {
        res.set_header("Access-Control-Allow-Origin", origin);
        res.set_header("Access-Control-Expose-Headers", kExposedHeaders);
        // Server-Timing and the resource timing of replies, readable by the page's origin.
        res.set_header("Timing-Allow-Origin", origin);
      }
      add_vary(res, "Origin");
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
}

void HttpServer::install_routes(std::vector<Route> extra_routes) {
  std::vector<Route> routes = default_routes();
  for (Route& r : extra_routes) routes.push_back(std::move(r));
  for (const Route& route : routes) {
    auto handler = [this, route](const httplib::Request& req, httplib::Response& res) {
      t_route = route.name.c_str();
      const RouteContext ctx = context();
      if (req.body.size() > options_.max_body_bytes) {
        // A chunked body: the front capped its raw bytes, this its decoded size.
        close_after(req);
        return send_error(res, 413, "payload_too_large",
                          "the request body is over the limit of " + std::to_string(options_.max_body_bytes) + " bytes",
                          "body");
      }
      if (route.needs_service && !ctx.service) {
        return send_error(res, 503, "not_ready", "models are still loading", "");
      }
      if (!route.compute) return route.handler(ctx, req, res);
      if (!compute_.acquire(std::chrono::milliseconds(options_.compute_wait_ms))) {
        res.set_header("Retry-After", "1");
        return send_error(res, 503, "busy", "every compute slot is busy; retry", "");
      }
      struct Release {
        ComputeGate& gate;
        ~Release() { gate.release(); }
      } release{compute_};
      route.handler(ctx, req, res);
      // A reply built in the slot is held in the work budget before the slot goes (mesh
      // replies hold theirs already): bodies waiting to be written stay within the budget.
      if (res.body.size() > options_.reply_allowance_bytes && held_reply_bytes() == 0 &&
          !hold_reply_bytes(&replies_, res.body.size(), std::chrono::milliseconds(options_.compute_wait_ms))) {
        res.headers.clear();
        res.set_header("Retry-After", "1");
        send_error(res, 503, "busy", "the work budget is taken by other requests; retry", "");
      }
    };
    route_methods_.emplace_back(std::regex(route.pattern), route.method);
    if (route.method == "POST" && route.compute) json_posts_.emplace_back(route.pattern);
    if (route.method == "GET") {
      http_.Get(route.pattern, handler);
    } else if (route.method == "POST") {
      http_.Post(route.pattern, handler);
    } else if (route.method == "PUT") {
      http_.Put(route.pattern, handler);
    } else if (route.method == "DELETE") {
      http_.Delete(route.pattern, handler);
    }
  }
  // CORS preflight for every path; Allow (and Access-Control-Allow-Methods) list what the
  // path answers, as a 405 there does.
  http_.Options(".*", [this](const httplib::Request& req, httplib::Response& res) {
    t_route = "OPTIONS";
    const std::string allowed = allowed_methods(req.path);
    res.set_header("Allow", allowed);
    if (!req.has_header("Origin")) {
      res.status = 204;
      return;
    }
    if (!res.has_header("Access-Control-Allow-Origin")) {
      return send_error(res, 403, "cors_origin_not_allowed", "this origin is not in the server's --cors-origin list",
                        "Origin");
    }
    res.status = 204;
    res.set_header("Access-Control-Allow-Methods", allowed);
    res.set_header("Access-Control-Allow-Headers", "Content-Type, If-None-Match");
    res.set_header("Access-Control-Max-Age", "600");
  });
}

void HttpServer::install_error_handler() {
  // Every 4xx/5xx that no handler gave a body (unknown route, body over the limit, a request
  // httplib could not parse) gets the same JSON shape.
  http_.set_error_handler(httplib::Server::HandlerWithResponse([this](const httplib::Request& req, httplib::Response& res) {
    if (FrontServer::buffers_full()) {
      close_after(req);
      res.status = 503;
      res.set_header("Retry-After", "1");
      res.set_content(error_body("busy", "the server's request buffers are full; retry", ""), "application/json");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (FrontServer::body_over_limit() || FrontServer::request_timed_out()) {
      // The front cut the body (over the cap, or past the request's deadline): httplib saw a
      // failed read (400). The rest of the body is unread: the connection closes.
      close_after(req);
      if (FrontServer::body_over_limit()) {
        res.status = 413;
        res.set_content(error_body("payload_too_large",
                                   "the request body is over the limit of " + std::to_string(options_.max_body_bytes) + " bytes",
                                   "body"),
                        "application/json");
      } else {
        res.status = 408;
        res.set_content(error_body("request_timeout", "the request did not arrive in time", "body"), "application/json");
      }
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    if (res.status == 404) {
      // A path the API knows, asked with a method it does not take: 405 with an Allow header.
      if (is_api_path(req.path)) {
        const std::string list = allowed_methods(req.path);
        res.status = 405;
        res.set_header("Allow", list);
        res.set_content(error_body("method_not_allowed", req.method.substr(0, 16) + " is not allowed here; use " + list, "method"),
                        "application/json");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    std::string field;
    if (res.status == 413) field = "body";
    res.set_content(error_body(default_error_code(res.status), default_error_message(res.status), field),
                    "application/json");
    return httplib::Server::HandlerResponse::Handled;
  }));
}

void HttpServer::install_post_routing() {
  // After httplib applied ranges and its defaults, before the head is written.
  http_.set_post_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    // The reply is encoded (httplib compressed what it compresses): its bytes move from the
    // work budget to the send budget, where they stay until written. A body the route sends
    // from shared bytes named them (set_send_body); a body of its own counts its capacity.
    const size_t bytes = res.body.size();
    const size_t own = bytes > options_.reply_allowance_bytes ? res.body.capacity() : 0;
    if (req.method == "HEAD") clear_send_body();
    const size_t wanted = own + pending_send_bytes();
    if (wanted > 0 && !hold_send_bytes(&sends_, own, std::chrono::milliseconds(options_.compute_wait_ms))) {
      res.status = 503;
      res.headers.clear();
      res.content_provider_ = nullptr;
      res.content_length_ = 0;
      res.is_chunked_content_provider_ = false;
      res.set_header("Retry-After", "1");
      res.body = wanted > sends_.per_connection()
                     ? error_body("busy", "the reply is over the per-connection send budget (--send-connection-mb)", "")
                     : error_body("busy", "the send budget is taken by replies other clients are reading; retry", "");
      res.set_header("Content-Type", "application/json");
      res.set_header("Content-Length", std::to_string(res.body.size()));
      return;
    }
    if (wanted == 0) release_reply_bytes();  // a small reply: its work bytes go back now
    // HTTP/1.0 keeps a connection only when both sides say so (httplib says only Keep-Alive).
    if (req.version == "HTTP/1.0" && !res.has_header("Connection")) res.set_header("Connection", "keep-alive");
    // httplib compresses these types for clients that accept it (its can_compress_content_type):
    // whether this client did or not, caches must key on Accept-Encoding.
    if (compressible_by_httplib(res.get_header_value("Content-Type")) || res.has_header("Content-Encoding")) {
      add_vary(res, "Accept-Encoding");
    }
    if (res.status == 304) {
      // A 304 has no body, and no Content-Length (httplib adds "0", which a cache could take
      // for the representation's length).
      res.headers.erase("Content-Length");
    } else if (res.status == 416 && res.body.empty()) {
      // httplib's 416 for a static file's range past its end: no body, a bogus Content-Range.
      const std::string total = range_total(res.get_header_value("Content-Range"));
      res.headers.erase("Content-Range");
      res.headers.erase("Content-Length");
      res.headers.erase("Content-Type");
      if (!total.empty()) res.set_header("Content-Range", "bytes */" + total);
      res.body = error_body("range_not_satisfiable", "the range is past the end of the file", "Range");
      res.set_header("Content-Type", "application/json");
      res.set_header("Content-Length", std::to_string(res.body.size()));
    }
  });
}

void HttpServer::install_logs() {
  http_.set_exception_handler([this](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "unknown exception";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    log_->error("internal fault in {} {}: {}", req.method, req.path, what);
    res.headers.erase("ETag");
    send_error(res, 500, "internal", "internal error (logged)", "");
  });

  http_.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    double seconds = 0;
    if (t_started) seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    std::string route = t_route ? t_route : kUnmatched;
    if (route == kUnmatched && res.status < 400 && req.method == "GET") route = "static";
    const char* aborted = FrontServer::reply_abort_reason();
    metrics_.record(route, res.status, seconds, aborted ? FrontServer::reply_body_sent() : reply_body_bytes(res));
    t_route = nullptr;
    t_started = false;
    const bool held = held_reply_bytes() > 0 || held_send_bytes() > 0;
    release_reply_bytes();
    release_send_bytes();  // the reply has been written (or cut short)
    if (held) {
      if (auto service = context().service) service->note_released();
    }
    if (aborted) metrics_.record_abort(aborted);
    access_log_->info(combined_log_line(req, res, std::chrono::system_clock::now(), aborted, FrontServer::reply_body_sent()));
  });
}

HttpServer::~HttpServer() { stop(); }

void HttpServer::set_service(std::shared_ptr<FaceService> service) {
  auto prepared = service && options_.prepared_cache_bytes > 0
                      ? std::make_shared<LruCache<PreparedRequest>>(options_.prepared_cache_bytes)
                      : nullptr;
  std::lock_guard<std::mutex> lock(service_mutex_);
  service_ = std::move(service);
  prepared_ = std::move(prepared);
}

RouteContext HttpServer::context() const {
  RouteContext ctx;
  {
    std::lock_guard<std::mutex> lock(service_mutex_);
    ctx.service = service_;
    ctx.prepared = prepared_;
    ctx.replies = const_cast<ByteBudget*>(&replies_);
    ctx.work_wait = std::chrono::milliseconds(options_.compute_wait_ms);
  }
  ctx.metrics = const_cast<Metrics*>(&metrics_);
  ctx.log = log_.get();
  ctx.openapi_text = &options_.openapi_text;
  HttpServer* self = const_cast<HttpServer*>(this);
  ctx.install_service = [self](std::shared_ptr<FaceService> s) { self->set_service(std::move(s)); };
  return ctx;
}

Expected<int> HttpServer::bind() {
  if (options_.port < 0 || options_.port > 65535) return invalid_argument("port must be in 0..65535", "--port");
  int port = options_.port;
  if (port == 0) {
    port = http_.bind_to_any_port(options_.bind);
    if (port <= 0) return io_error("cannot bind " + options_.bind + " to any port", "--bind");
  } else if (!http_.bind_to_port(options_.bind, port)) {
    return io_error("cannot bind " + options_.bind + ":" + std::to_string(port), "--port");
  }
  // listen() again on a listening socket only changes its backlog (the kernel caps it at
  // net.core.somaxconn): room for a burst of new connections as large as the thread cap.
  ::listen(http_.listening_socket(), std::max(64, options_.max_connections));
  return port;
}

bool HttpServer::listen() {
  const bool ok = http_.listen_after_bind();
  {
    std::lock_guard<std::mutex> lock(stop_mutex_);
    listen_returned_ = true;
  }
  // After drain() httplib's accept loop ends on an accept() error: that is the normal end.
  return ok || http_.draining();
}

void HttpServer::stop() {
  std::lock_guard<std::mutex> lock(stop_mutex_);
  if (!listen_returned_) http_.drain();
}

}  // namespace pdeface::server
