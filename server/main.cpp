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
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include "core/model_io.h"
#include "core/synthetic_models.h"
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
size_t memory_bound_bytes(size_t cache, size_t bases, size_t work, size_t buffers, size_t connections) {
  return (size_t(14) << 20) + (size_t(1) << 20) + cache + bases + work + buffers + connections * (24u << 10) +
         (size_t(4) << 20);
}

}  // namespace

int main(int argc, char** argv) {
  if (!std::getenv("PDEFACE_MALLOC_DEFAULTS")) tune_malloc();
  ServerOptions options;
  std::vector<std::string> model_files;
  int cache_mb = int(ServiceOptions{}.reply_cache_bytes >> 20);
  std::string web_root = "(default)";

  CLI::App app{"pdeface-server: facial expressions as glTF/OBJ over HTTP (API v1, proto/openapi.yaml)"};
  app.add_option("--bind", options.bind, "Address to listen on")->capture_default_str();
  app.add_option("--port", options.port, "TCP port (0: any free port, printed at start-up)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  app.add_option("--model", model_files, "Model file (.pdef or JSON), repeatable; the first is the default. "
                                         "Default: the bundled models/ict-hifi.pdef and models/ict-thesis.pdef, "
                                         "or the synthetic analytic head when they are absent");
  app.add_option("--threads", options.threads, "Mesh replies computed at once (more wait, then get 503)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("--max-connections", options.max_connections,
                 "Connections served at once, idle keep-alive ones included (a thread each)")
      ->capture_default_str()
      ->check(CLI::Range(16, 16384));
  std::string admin_token;
  app.add_option("--admin-token", admin_token,
                 "Bearer token that enables POST /admin/reload (prefer the environment variable: "
                 "arguments show in ps); without one, admin routes do not exist")
      ->envname("PDEFACE_ADMIN_TOKEN");
  app.add_option("--cache-mb", cache_mb, "Reply cache budget in MiB (0 disables)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65536));
  int work_mb = int(options.work_budget_bytes >> 20);
  app.add_option("--work-mb", work_mb,
                 "Work budget in MiB: builds and replies in flight (a request needing more is refused, 400)")
      ->capture_default_str()
      ->check(CLI::Range(4, 65536));
  int buffer_mb = int(options.request_buffer_bytes >> 20);
  app.add_option("--buffer-mb", buffer_mb, "Request heads and bodies buffered by all connections, MiB (more: 503)")
      ->capture_default_str()
      ->check(CLI::Range(1, 65536));
  app.add_option("--cors-origin", options.cors_origins, "Origin allowed to call the API from a browser, repeatable ('*': any)");
  app.add_option("--web-root", web_root, "Directory served at / (default: clients/web of the source tree, if it exists; '' for none)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  // Access lines are buffered (one write() per 64 KiB, not per request: the cached path's
  // largest syscall cost, docs/BENCHMARKS.md (1)), written at least every second and on exit.
  auto access = std::make_shared<spdlog::logger>("access", std::make_shared<BufferedLineSink>(STDOUT_FILENO));
  access->set_pattern("%v");
  spdlog::register_logger(access);
  auto log = spdlog::stderr_logger_mt("pdeface-server");
  log->set_pattern("[%Y-%m-%dT%H:%M:%S.%e%z] [%l] %v");
  log->flush_on(spdlog::level::info);

  // Signals are taken by sigwait on this thread only: block them before any thread starts.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  // After the mask: the flusher thread must not take the signals. The guard flushes every
  // logger on each way out of main, after the server (declared later) has stopped.
  spdlog::flush_every(std::chrono::seconds(1));
  struct FlushLogs {
    ~FlushLogs() { spdlog::shutdown(); }
  } flush_logs;

  // A thread and a socket per connection: make sure the descriptor limit allows them.
  if (rlimit nofile{}; getrlimit(RLIMIT_NOFILE, &nofile) == 0) {
    const rlim_t want = rlim_t(options.max_connections) + 64;
    if (nofile.rlim_cur < want) {
      nofile.rlim_cur = std::min(want, nofile.rlim_max);
      setrlimit(RLIMIT_NOFILE, &nofile);
    }
    if (nofile.rlim_cur < want) {
      options.max_connections = int(std::max<rlim_t>(16, nofile.rlim_cur - 64));
      log->warn("file descriptor limit {}: serving at most {} connections", nofile.rlim_cur, options.max_connections);
    }
  }

  options.work_budget_bytes = size_t(work_mb) << 20;
  options.request_buffer_bytes = size_t(buffer_mb) << 20;
  if (web_root == "(default)") web_root = first_existing(candidate_paths("clients/web", PDEFACE_SOURCE_WEB_ROOT));
  options.web_root = web_root;
  const std::string openapi_path = first_existing(candidate_paths("proto/openapi.yaml", PDEFACE_SOURCE_OPENAPI));
  if (!openapi_path.empty()) {
    if (auto text = read_file(openapi_path, 1u << 20)) options.openapi_text = *text;
  }

  if (model_files.empty()) {
    model_files = find_bundled_models(candidate_paths("models", PDEFACE_SOURCE_MODELS_DIR));
    if (model_files.empty()) {
      log->warn("no bundled models (models/ict-hifi.pdef, models/ict-thesis.pdef) found; "
                "serving the synthetic analytic head model instead");
    }
  }
  ServiceOptions service_options;
  service_options.reply_cache_bytes = size_t(cache_mb) << 20;
  HttpServer* serving = nullptr;
  ModelReloader reloader(model_files, service_options,
                         [&serving](std::shared_ptr<FaceService> s) { serving->set_service(std::move(s)); });

  HttpServer server(options, access, log, admin_routes(admin_token, &reloader));
  serving = &server;
  auto port = server.bind();
  if (!port) {
    log->error("{}", port.status().to_string());
    return 2;
  }
  log->info("listening on http://{}:{}", options.bind, *port);
  if (!admin_token.empty()) log->info("admin routes enabled (POST /admin/reload with the admin token)");
  if (!options.web_root.empty()) log->info("serving {} at /", options.web_root);

  std::atomic<bool> listen_failed{false};
  std::atomic<bool> listener_done{false};
  std::thread listener([&] {
    if (!server.listen()) {
      listen_failed = true;
      kill(getpid(), SIGTERM);  // wake the sigwait below
    }
    listener_done = true;
  });
  auto shutdown = [&](int code) {
    // stop() only acts once the accept loop runs: a fault found before then (a corrupt model)
    // must wait for it, or the listener would start afterwards and never be stopped. The wait
    // ends too when the listener has already returned (a stop() that came first, or a listen
    // error): waiting on is_running() alone would then never end.
    while (!server.is_running() && !listener_done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    server.stop();
    listener.join();
    log->info("stopped");
    return code;
  };

  // Models load after the port is open: /healthz answers at once, /readyz once they are in.
  auto service = load_service(model_files, service_options);
  if (!service) {
    log->error("cannot load model: {}", service.status().to_string());
    return shutdown(2);
  }
  for (const auto& m : (*service)->registry().models()) {
    log->info("serving model {} ({}){} from {}", m->model.id, m->model.name,
              m.get() == &(*service)->registry().default_model() ? " [default]" : "", m->origin);
  }
  server.set_service(std::move(service).value());
  const size_t bound = memory_bound_bytes(service_options.reply_cache_bytes, service_options.basis_cache_bytes,
                                          options.work_budget_bytes, options.request_buffer_bytes,
                                          size_t(options.max_connections));
  log->info("memory bound {:.1f} MiB ({:.1f} MB): 15 + cache {} + bases {} + work {} + buffers {} MiB + {} connections "
            "x 24 KiB + 4",
            double(bound) / double(1 << 20), double(bound) / 1e6, cache_mb, service_options.basis_cache_bytes >> 20,
            work_mb, buffer_mb, options.max_connections);
  log->info("ready: {} threads, reply cache {} MiB, body limit {} bytes", options.threads, cache_mb,
            options.max_body_bytes);

  int sig = 0;
  for (;;) {
    sigwait(&signals, &sig);
    if (sig != SIGHUP || listen_failed) break;
    auto ids = reloader.reload();
    if (!ids) {
      log->error("SIGHUP: reload failed, still serving the previous models: {}", ids.status().to_string());
    } else {
      std::string list;
      for (const std::string& id : *ids) list += (list.empty() ? "" : ", ") + id;
      log->info("SIGHUP: reloaded models: {}", list);
    }
  }
  if (listen_failed) {
    log->error("the listener failed");
    return shutdown(1);
  }
  server.stop();  // before the log line, which tells that no connection is accepted now
  log->info("signal {}: stopped accepting; finishing in-flight requests", sig);
  return shutdown(0);
}
