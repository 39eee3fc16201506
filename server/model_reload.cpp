#include "server/model_reload.h"

#include "core/synthetic_models.h"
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

Expected<std::vector<std::string>> ModelReloader::reload(const Install& install) {
  std::lock_guard<std::mutex> lock(mutex_);
  PDEFACE_ASSIGN_OR_RETURN(std::shared_ptr<FaceService> service, load_service(files_, options_));
  std::vector<std::string> ids;
  for (const auto& m : service->registry().models()) ids.push_back(m->model.id);
  install(std::move(service));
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
    auto ids = reloader->reload(ctx.install_service);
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
