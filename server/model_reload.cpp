#include "server/model_reload.h"

#include <algorithm>
#include <cstdio>

#include "core/model/synthetic_models.h"
#include "server/model_registry.h"

namespace pdeface::server {

Expected<std::shared_ptr<FaceService>> load_service(const std::vector<std::string>& files,
                                                    const ServiceOptions& options) {
  ModelRegistry registry;
  for (const std::string& f : files) PDEFACE_RETURN_IF_ERROR(registry.add_file(f));
  if (registry.empty()) PDEFACE_RETURN_IF_ERROR(registry.add_model(make_analytic_head_model()));
  PDEFACE_ASSIGN_OR_RETURN(std::unique_ptr<FaceService> service, FaceService::create(std::move(registry), options));
  return std::shared_ptr<FaceService>(std::move(service));
}

// A generation's ticket: what was reserved for its successor, given back when it is freed.
struct ModelReloader::Ticket {
  ByteBudget* budget = nullptr;
  std::atomic<size_t> held{0};        // of the work budget
  std::atomic<size_t> held_cache{0};  // of the reply cache's budget
};

namespace {
// The installed service: the FaceService and its ticket, freed together.
struct Generation {
  std::shared_ptr<FaceService> service;
  std::shared_ptr<void> ticket_owner;
  std::atomic<size_t>* held = nullptr;
  std::atomic<size_t>* held_cache = nullptr;
  ByteBudget* budget = nullptr;
  ~Generation() {
    std::shared_ptr<ServiceShared> shared = service->shared();
    service.reset();
    const size_t n = held ? held->exchange(0) : 0;
    if (n && budget) budget->release(n);
    const size_t c = held_cache ? held_cache->exchange(0) : 0;
    if (c) shared->replies.unreserve(c);
    shared->trimmer.note_released();  // the old models' pages are free now
  }
};
}  // namespace

std::shared_ptr<FaceService> ModelReloader::wrap(std::shared_ptr<FaceService> service) {
  auto ticket = std::make_shared<Ticket>();
  ticket->budget = budget_;
  auto gen = std::make_shared<Generation>();
  gen->service = std::move(service);
  gen->held = &ticket->held;
  gen->held_cache = &ticket->held_cache;
  gen->budget = budget_;
  gen->ticket_owner = ticket;
  current_ = ticket;
  generation_bytes_ = gen->service->generation_bytes();
  FaceService* raw = gen->service.get();
  return std::shared_ptr<FaceService>(std::move(gen), raw);
}

Expected<std::shared_ptr<FaceService>> ModelReloader::load_first() {
  std::lock_guard<std::mutex> lock(mutex_);
  PDEFACE_ASSIGN_OR_RETURN(std::shared_ptr<FaceService> service, load_service(files_, options_));
  return wrap(std::move(service));
}

Expected<std::vector<std::string>> ModelReloader::reload(const Install& install, bool* busy) {
  std::lock_guard<std::mutex> lock(mutex_);
  size_t reserve = 0, reserve_cache = 0;
  // From the reply cache's budget first (evicting replies, which only costs rebuilds: no
  // request waits on it), else from the work budget (requests in flight may hold it).
  const size_t want = generation_bytes_ + generation_bytes_ / 4;
  if (current_ && options_.shared && options_.shared->replies.reserve(want)) reserve_cache = want;
  if (budget_ && current_ && !reserve_cache) {
    reserve = std::min(want, budget_->capacity());
    if (!budget_->acquire(reserve, wait_)) {
      if (busy) *busy = true;
      char text[256];
      std::snprintf(text, sizeof text,
                    "reload refused: the new models' %.1f MiB did not fit the work budget within %lld ms (the previous "
                    "models are still in use, or requests hold the budget); still serving the previous models, retry",
                    double(reserve) / double(1 << 20), static_cast<long long>(wait_.count()));
      return Status(StatusCode::kOutOfRange, text, "model");
    }
  }
  auto loaded = load_service(files_, options_);
  if (!loaded) {
    if (reserve) budget_->release(reserve);
    if (reserve_cache) options_.shared->replies.unreserve(reserve_cache);
    return loaded.status();
  }
  std::vector<std::string> ids;
  for (const auto& m : (*loaded)->registry().models()) ids.push_back(m->model.id);
  // The reservation goes back when the generation being replaced is freed.
  std::shared_ptr<Ticket> previous = current_;
  if (previous) {
    previous->held += reserve;
    previous->held_cache += reserve_cache;
  }
  install(wrap(std::move(loaded).value()));
  return ids;
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::vector<Route> admin_routes(const std::string& token, ModelReloader* reloader) {
  if (token.empty() || reloader == nullptr) return {};
  // The route installs the new service in the server it runs in (ctx.install_service).
  auto reload = [token, reloader](const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
    const std::string auth = req.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    if (auth.compare(0, prefix.size(), prefix) != 0 || !constant_time_equal(auth.substr(prefix.size()), token)) {
      res.set_header("WWW-Authenticate", "Bearer");
      return send_error(res, 401, "unauthorized", "admin routes need Authorization: Bearer <admin token>",
                        "Authorization");
    }
    bool busy = false;
    auto ids = reloader->reload(ctx.install_service, &busy);
    if (!ids && busy) {
      if (ctx.log) ctx.log->warn("{}", ids.status().message());
      res.set_header("Retry-After", "1");
      return send_error(res, 503, "reload_busy", ids.status().message(), "");
    }
    if (!ids) {
      if (ctx.log) ctx.log->error("reload failed, still serving the previous models: {}", ids.status().to_string());
      return send_error(res, 500, "reload_failed",
                        "reload failed; still serving the previous models: " + ids.status().to_string(), "model");
    }
    if (ctx.log) ctx.log->info("reloaded models via POST /admin/reload");
    send_json(res, {{"reloaded", true}, {"models", *ids}});
  };
  return {{"POST", "/admin/reload", "/admin/reload", false, reload}};
}

}  // namespace pdeface::server
