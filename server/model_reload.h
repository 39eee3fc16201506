// Loading the served models as one unit, for start-up and for hot reload (SIGHUP or
// POST /admin/reload): a new FaceService is built whole from the files, off to the side, and
// swapped in with one pointer store; requests in flight finish on the models they started
// with. Any error (a missing, truncated or corrupt file, a duplicate id) keeps the models
// being served and is returned.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/base/status.h"
#include "server/connection_pool.h"
#include "server/face_service.h"
#include "server/routes.h"

namespace pdeface::server {

// A service for `files` (the first is the default model); with no files, the synthetic
// analytic head (core/model/synthetic_models.h).
Expected<std::shared_ptr<FaceService>> load_service(const std::vector<std::string>& files,
                                                    const ServiceOptions& options);

// A reload holds two generations of models for a moment (requests in flight finish on the old
// one), so the new generation's memory is reserved before it is loaded (the old generation's
// own figure, FaceService::generation_bytes, and a quarter more for the load's temporaries)
// and given back when the old generation is freed: the stated memory bound holds however
// often models are reloaded. The reservation comes from the reply cache's budget (replies
// are evicted for it; no request waits on it, so requests of the old generation that wait
// for work budget cannot hold the reload up), else from the work budget; one that does not
// come within the wait refuses the reload (503 for POST /admin/reload) and keeps the models.
class ModelReloader {
 public:
  using Install = std::function<void(std::shared_ptr<FaceService>)>;
  ModelReloader(std::vector<std::string> files, ServiceOptions options)
      : files_(std::move(files)), options_(options) {}

  // The budget reloads reserve in, and how long they wait for it (none: no reservation).
  void set_budget(ByteBudget* budget, std::chrono::milliseconds wait) {
    budget_ = budget;
    wait_ = wait;
  }
  // Loads the first generation (start-up); later reloads replace it.
  Expected<std::shared_ptr<FaceService>> load_first();
  // Loads every file anew and hands the result to `install` (HttpServer::set_service of the
  // server asking); on error installs nothing. Calls are serialised, installs included.
  // Returns the ids now served. `busy` (may be null) is set when the reload was refused
  // because its reservation did not fit the budget in time.
  Expected<std::vector<std::string>> reload(const Install& install, bool* busy = nullptr);
  const std::vector<std::string>& files() const { return files_; }
  size_t generation_bytes() const { return generation_bytes_; }

 private:
  struct Ticket;
  std::shared_ptr<FaceService> wrap(std::shared_ptr<FaceService> service);

  const std::vector<std::string> files_;
  const ServiceOptions options_;
  std::mutex mutex_;
  ByteBudget* budget_ = nullptr;
  std::chrono::milliseconds wait_{0};
  std::shared_ptr<Ticket> current_;  // the installed generation's
  size_t generation_bytes_ = 0;
};

// POST /admin/reload, answered only with "Authorization: Bearer <token>" (401 otherwise,
// compared in constant time). With an empty token there are no admin routes at all, so
// /admin/... is a 404 like any unknown path. `reloader` must outlive the server.
std::vector<Route> admin_routes(const std::string& token, ModelReloader* reloader);

// True when `a` equals `b`, in time that depends only on their lengths.
bool constant_time_equal(const std::string& a, const std::string& b);

}  // namespace pdeface::server
