// Loading the served models as one unit, for start-up and for hot reload (SIGHUP or
// POST /admin/reload): a new FaceService is built whole from the files, off to the side, and
// swapped in with one pointer store; requests in flight finish on the models they started
// with. Any error (a missing, truncated or corrupt file, a duplicate id) keeps the models
// being served and is returned.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/status.h"
#include "server/face_service.h"
#include "server/routes.h"

namespace pdeface::server {

// A service for `files` (the first is the default model); with no files, the synthetic
// analytic head (core/synthetic_models.h).
Expected<std::shared_ptr<FaceService>> load_service(const std::vector<std::string>& files,
                                                    const ServiceOptions& options);

class ModelReloader {
 public:
  using Install = std::function<void(std::shared_ptr<FaceService>)>;
  ModelReloader(std::vector<std::string> files, ServiceOptions options)
      : files_(std::move(files)), options_(options) {}

  // Loads every file anew and hands the result to `install` (HttpServer::set_service of the
  // server asking); on error installs nothing. Calls are serialised, installs included.
  // Returns the ids now served.
  Expected<std::vector<std::string>> reload(const Install& install);
  const std::vector<std::string>& files() const { return files_; }

 private:
  const std::vector<std::string> files_;
  const ServiceOptions options_;
  std::mutex mutex_;
};

// POST /admin/reload, answered only with "Authorization: Bearer <token>" (401 otherwise,
// compared in constant time). With an empty token there are no admin routes at all, so
// /admin/... is a 404 like any unknown path. `reloader` must outlive the server.
std::vector<Route> admin_routes(const std::string& token, ModelReloader* reloader);

// True when `a` equals `b`, in time that depends only on their lengths.
bool constant_time_equal(const std::string& a, const std::string& b);

}  // namespace pdeface::server
