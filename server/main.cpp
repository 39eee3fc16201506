// pdeface-server: wires the models, the face service and the HTTP adapter together, and
// stops cleanly on SIGTERM / SIGINT (stop accepting, let in-flight requests finish, exit 0).
// SIGHUP reloads the models (all or nothing: on any error the old ones stay). A model that
// cannot be loaded at start-up is fatal (exit 2, naming the file and the fault).
// Everything else lives in pdeface_server_lib.
#include <malloc.h>
#include <pthread.h>
#include <sys/resource.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"
#include "server/access_log.h"
#include "server/face_service.h"
#include "server/http_server.h"
#include "server/model_registry.h"
#include "server/model_reload.h"

namespace fs = std::filesystem;
using namespace pdeface;
using namespace pdeface::server;

namespace {

// Where the executable's repository checkout would keep `relative` (build/server/pdeface-server
// -> <repo>/relative), then an installed layout (<prefix>/bin -> <prefix>/share/pdeface), then
// the source tree this binary was built from.
std::vector<std::string> candidate_paths(const std::string& relative, const char* source_path) {
  std::vector<std::string> out;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    out.push_back((exe.parent_path() / ".." / ".." / relative).lexically_normal().string());
    out.push_back((exe.parent_path() / ".." / "share" / "pdeface" / relative).lexically_normal().string());
  }
  out.push_back(source_path);
  return out;
}

std::string first_existing(const std::vector<std::string>& paths) {
  for (const std::string& p : paths) {
    std::error_code ec;
    if (fs::exists(p, ec)) return p;
  }
  return {};
}

}  // namespace

namespace {

// glibc malloc for a server whose builds allocate and free tens of MB on many threads
// (docs/BENCHMARKS.md section (5)): at most 2 arenas (the default, 8 per core, keeps each
// thread's freed build buffers in its own arena), and a fixed mmap threshold of 64 KiB
// (the default one rises after each large free up to 32 MiB, after which a build's large
// buffers come from the heap and stay resident; at 64 KiB a rig's per-target arrays, about
// 150 KB each, go back to the system as soon as they are written out). An environment
// setting (MALLOC_ARENA_MAX, MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_) wins, for
// measurements.
void tune_malloc() {
  if (!std::getenv("MALLOC_ARENA_MAX")) mallopt(M_ARENA_MAX, 2);
  if (!std::getenv("MALLOC_MMAP_THRESHOLD_")) mallopt(M_MMAP_THRESHOLD, 64 * 1024);
  if (!std::getenv("MALLOC_TRIM_THRESHOLD_")) mallopt(M_TRIM_THRESHOLD, 1024 * 1024);
}

// The resident-memory bound the budgets give (docs/BENCHMARKS.md (5), tested by
// tests/hardening/memory_bound_test.cpp): the code, both bundled models and their default
// bases (14 MiB measured at start-up), the prepared-request cache (1 MiB), the reply cache,
// the basis cache, the work budget, the request-buffer budget, 24 KiB per connection (its
// thread's resident stack, TLS and malloc cache, 20 KiB measured with 1,024 idle keep-alive
// connections, and the unbudgeted allowances of its head, body and reply)
// and the 4 MiB of free heap the trimmer lets grow before handing it back.
// Replies being sent hold their bytes inside the work budget (its send part), and a reload's
// second generation of models is reserved inside it too (server/model_reload.h): neither
// adds to the bound.
size_t memory_bound_bytes(size_t cache, size_t bases, size_t work, size_t buffers, size_t connections) {
  return (size_t(14) << 20) + (size_t(1) << 20) + cache + bases + work + buffers + connections * (24u << 10) +
         (size_t(4) << 20);
}

// The command line, parsed: the server's options and what main resolves from them.
struct Args {
  ServerOptions options;
  ServiceOptions service;
  std::vector<std::string> model_files;
  std::string admin_token;
  std::string web_root = "(default)";
  int cache_mb = int(ServiceOptions{}.reply_cache_bytes >> 20);
  int work_mb = int(ServerOptions{}.work_budget_bytes >> 20);
  int buffer_mb = int(ServerOptions{}.request_buffer_bytes >> 20);
  int send_mb = int(ServerOptions{}.send_budget_bytes >> 20);
  int send_connection_mb = int(ServerOptions{}.send_connection_bytes >> 20);
  int min_send_kib = int(ServerOptions{}.min_send_rate >> 10);
};

// An option with its default shown in --help and its value checked against [lo, hi].
template <typename T>
CLI::Option* add_ranged(CLI::App& app, const std::string& name, T& value, const std::string& help, int lo, int hi) {
  return app.add_option(name, value, help)->capture_default_str()->check(CLI::Range(lo, hi));
}

// Parses argv into `a`; a value when main must exit now with it (help, a bad option).
std::optional<int> parse_args(int argc, char** argv, Args& a) {
  CLI::App app{"pdeface-server: facial expressions as glTF/OBJ over HTTP (API v1, proto/openapi.yaml)"};
  ServerOptions& options = a.options;
  app.add_option("--bind", options.bind, "Address to listen on")->capture_default_str();
  add_ranged(app, "--port", options.port, "TCP port (0: any free port, printed at start-up)", 0, 65535);
  app.add_option("--model", a.model_files, "Model file (.pdef or JSON), repeatable; the first is the default. "
                                           "Default: the bundled models/ict-hifi.pdef and models/ict-thesis.pdef, "
                                           "or the synthetic analytic head when they are absent");
  add_ranged(app, "--threads", options.threads, "Mesh replies computed at once (more wait, then get 503)", 1, 256);
  add_ranged(app, "--max-connections", options.max_connections,
             "Connections served at once, idle keep-alive ones included (a thread each)", 16, 16384);
  app.add_option("--admin-token", a.admin_token,
                 "Bearer token that enables POST /admin/reload (prefer the environment variable: "
                 "arguments show in ps); without one, admin routes do not exist")
      ->envname("PDEFACE_ADMIN_TOKEN");
  add_ranged(app, "--cache-mb", a.cache_mb, "Reply cache budget in MiB (0 disables)", 0, 65536);
  add_ranged(app, "--work-mb", a.work_mb,
             "Work budget in MiB: builds and replies in flight (a request needing more is refused, 400)", 4, 65536);
  add_ranged(app, "--buffer-mb", a.buffer_mb, "Request heads and bodies buffered by all connections, MiB (more: 503)", 1, 65536);
  add_ranged(app, "--send-mb", a.send_mb,
             "Part of the work budget, MiB, that encoded replies being written to clients may hold (a body shared by several counts once)", 1, 65536);
  add_ranged(app, "--send-connection-mb", a.send_connection_mb,
             "Most of the send budget one connection's reply may hold, MiB (a larger reply: 503)", 1, 65536);
  add_ranged(app, "--min-send-kib", a.min_send_kib,
             "Minimum rate a reply must reach its client at, KiB/s over each --min-rate-window-s (slower: dropped; 0: off)",
             0, 1 << 20);
  add_ranged(app, "--min-rate-window-s", options.min_rate_window_s, "Window of the minimum send rate, seconds", 1, 3600);
  add_ranged(app, "--write-timeout-s", options.write_timeout_s,
             "A reply that makes no progress to its client for this long is dropped, seconds", 1, 3600);
  app.add_option("--cors-origin", options.cors_origins, "Origin allowed to call the API from a browser, repeatable ('*': any)");
  app.add_option("--web-root", a.web_root, "Directory served at / (default: clients/web of the source tree, if it exists; '' for none)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  options.work_budget_bytes = size_t(a.work_mb) << 20;
  options.request_buffer_bytes = size_t(a.buffer_mb) << 20;
  options.send_budget_bytes = size_t(a.send_mb) << 20;
  options.send_connection_bytes = size_t(std::min(a.send_connection_mb, a.send_mb)) << 20;
  options.min_send_rate = size_t(a.min_send_kib) << 10;
  a.service.reply_cache_bytes = size_t(a.cache_mb) << 20;
  return std::nullopt;
}

struct Loggers {
  std::shared_ptr<spdlog::logger> access, log;
};

// Access lines are buffered (one write() per 64 KiB, not per request: the cached path's
// largest syscall cost, docs/BENCHMARKS.md (1)), written at least every second and on exit.
Loggers make_loggers() {
  auto access = std::make_shared<spdlog::logger>("access", std::make_shared<BufferedLineSink>(STDOUT_FILENO));
  access->set_pattern("%v");
  spdlog::register_logger(access);
  auto log = spdlog::stderr_logger_mt("pdeface-server");
  log->set_pattern("[%Y-%m-%dT%H:%M:%S.%e%z] [%l] %v");
  log->flush_on(spdlog::level::info);
  return {access, log};
}

// SIGTERM, SIGINT and SIGHUP, blocked in this thread (and so in every thread started after):
// main takes them with sigwait.
sigset_t block_signals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

// A thread and a socket per connection: raises the descriptor limit for them, or serves
// fewer connections.
void fit_descriptor_limit(ServerOptions& options, spdlog::logger& log) {
  rlimit nofile{};
  if (getrlimit(RLIMIT_NOFILE, &nofile) != 0) return;
  const rlim_t want = rlim_t(options.max_connections) + 64;
  if (nofile.rlim_cur < want) {
    nofile.rlim_cur = std::min(want, nofile.rlim_max);
    setrlimit(RLIMIT_NOFILE, &nofile);
  }
  if (nofile.rlim_cur < want) {
    options.max_connections = int(std::max<rlim_t>(16, nofile.rlim_cur - 64));
    log.warn("file descriptor limit {}: serving at most {} connections", nofile.rlim_cur, options.max_connections);
  }
}

// The web root, the OpenAPI text and the model files when none were given: from the
// checkout or installed layout around the executable, else the source tree.
void find_files(Args& a, spdlog::logger& log) {
  if (a.web_root == "(default)") a.web_root = first_existing(candidate_paths("clients/web", PDEFACE_SOURCE_WEB_ROOT));
  a.options.web_root = a.web_root;
  const std::string openapi_path = first_existing(candidate_paths("proto/openapi.yaml", PDEFACE_SOURCE_OPENAPI));
  if (!openapi_path.empty()) {
    if (auto text = read_file(openapi_path, 1u << 20)) a.options.openapi_text = *text;
  }
  if (a.model_files.empty()) {
    a.model_files = find_bundled_models(candidate_paths("models", PDEFACE_SOURCE_MODELS_DIR));
    if (a.model_files.empty()) {
      log.warn("no bundled models (models/ict-hifi.pdef, models/ict-thesis.pdef) found; "
               "serving the synthetic analytic head model instead");
    }
  }
}

// The models served, the memory bound, and the "ready:" line (tests and scripts wait for it).
void log_service(const Args& a, const FaceService& service, spdlog::logger& log) {
  for (const auto& m : service.registry().models()) {
    log.info("serving model {} ({}){} from {}", m->model.id, m->model.name,
             m.get() == &service.registry().default_model() ? " [default]" : "", m->origin);
  }
  const ServerOptions& o = a.options;
  // Avatars are held with their models (their arrays, in bytes; /v1/storage's
  // avatar encodings are made at start-up, before any request, and kept).
  size_t avatar_bytes = 0;
  for (const auto& m : service.registry().models()) avatar_bytes += m->avatar ? m->avatar->held_bytes() : 0;
  const size_t bound = memory_bound_bytes(a.service.reply_cache_bytes, a.service.basis_cache_bytes,
                                          o.work_budget_bytes, o.request_buffer_bytes, size_t(o.max_connections)) +
                       avatar_bytes;
  log.info("memory bound {:.1f} MiB ({:.1f} MB): 15 + cache {} + bases {} + work {} (of which sends {}) + buffers {} "
           "MiB + {} connections x 24 KiB + 4 + avatars {:.1f}; a reload reserves {:.1f} MiB (of the reply cache's budget, else of the work budget)",
           double(bound) / double(1 << 20), double(bound) / 1e6, a.cache_mb, a.service.basis_cache_bytes >> 20,
           a.work_mb, std::min(a.send_mb, a.work_mb), a.buffer_mb, o.max_connections, double(avatar_bytes) / double(1 << 20),
           double(service.generation_bytes() * 5 / 4) / double(1 << 20));
  log.info("ready: {} threads, reply cache {} MiB, body limit {} bytes", o.threads, a.cache_mb, o.max_body_bytes);
}

// Waits for SIGTERM / SIGINT (returned) or a failed listener (0); SIGHUP reloads the models.
int serve_signals(const sigset_t& signals, ModelReloader& reloader, HttpServer& server,
                  const std::atomic<bool>& listen_failed, spdlog::logger& log) {
  int sig = 0;
  for (;;) {
    sigwait(&signals, &sig);
    if (listen_failed) return 0;
    if (sig != SIGHUP) return sig;
    bool busy = false;
    auto ids = reloader.reload([&server](std::shared_ptr<FaceService> s) { server.set_service(std::move(s)); }, &busy);
    if (!ids && busy) {
      log.warn("SIGHUP: {}", ids.status().message());
    } else if (!ids) {
      log.error("SIGHUP: reload failed, still serving the previous models: {}", ids.status().to_string());
    } else {
      std::string list;
      for (const std::string& id : *ids) list += (list.empty() ? "" : ", ") + id;
      log.info("SIGHUP: reloaded models: {}", list);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (!std::getenv("PDEFACE_MALLOC_DEFAULTS")) tune_malloc();
  Args args;
  if (auto code = parse_args(argc, argv, args)) return *code;
  const Loggers loggers = make_loggers();
  spdlog::logger& log = *loggers.log;
  // Signals are taken by sigwait on this thread only: block them before any thread starts.
  const sigset_t signals = block_signals();
  // After the mask: the flusher thread must not take the signals. The guard flushes every
  // logger on each way out of main, after the server (declared later) has stopped.
  spdlog::flush_every(std::chrono::seconds(1));
  struct FlushLogs {
    ~FlushLogs() { spdlog::shutdown(); }
  } flush_logs;
  fit_descriptor_limit(args.options, log);
  find_files(args, log);

  // One reply cache, basis cache and trimmer for every generation of models.
  args.service.shared = std::make_shared<ServiceShared>(args.service.reply_cache_bytes, args.service.basis_cache_bytes);
  ModelReloader reloader(args.model_files, args.service);
  HttpServer server(args.options, loggers.access, loggers.log, admin_routes(args.admin_token, &reloader));
  reloader.set_budget(&server.work_budget(), std::chrono::milliseconds(args.options.compute_wait_ms));
  auto port = server.bind();
  if (!port) {
    log.error("{}", port.status().to_string());
    return 2;
  }
  log.info("listening on http://{}:{}", args.options.bind, *port);
  if (!args.admin_token.empty()) log.info("admin routes enabled (POST /admin/reload with the admin token)");
  if (!args.options.web_root.empty()) log.info("serving {} at /", args.options.web_root);

  std::atomic<bool> listen_failed{false};
  std::thread listener([&] {
    if (!server.listen()) {
      listen_failed = true;
      kill(getpid(), SIGTERM);  // wake the sigwait below
    }
  });
  // stop() works whether or not the accept loop has started (HttpServer::stop).
  auto shutdown = [&](int code) {
    server.stop();
    listener.join();
    log.info("stopped");
    return code;
  };

  // Models load after the port is open: /healthz answers at once, /readyz once they are in.
  auto service = reloader.load_first();
  if (!service) {
    log.error("cannot load model: {}", service.status().to_string());
    return shutdown(2);
  }
  const std::shared_ptr<FaceService> served = std::move(service).value();
  server.set_service(served);
  log_service(args, *served, log);  // "ready:" only once the service answers

  const int sig = serve_signals(signals, reloader, server, listen_failed, log);
  if (listen_failed) {
    log.error("the listener failed");
    return shutdown(1);
  }
  server.stop();  // before the log line, which tells that no connection is accepted now
  log.info("signal {}: stopped accepting; finishing in-flight requests", sig);
  return shutdown(0);
}
