// The HTTP routes of API v1: one function per route, and the table that lists them. A
// handler only translates HTTP: it parses the request, calls FaceService, and encodes the
// reply or the one JSON error shape. To add a route, write a function and add a row to
// default_routes() (or pass extra routes to HttpServer).
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "server/http.h"
#include <nlohmann/json.hpp>
#include <spdlog/logger.h>

#include "core/base/status.h"
#include "server/connection_pool.h"
#include "server/face_service.h"
#include "server/lru_cache.h"
#include "server/metrics.h"

namespace pdeface::server {

// What every handler may use. `service` is null until the models are loaded (routes that
// need it answer 503 before then; HttpServer checks that, handlers need not).
struct RouteContext {
  std::shared_ptr<FaceService> service;
  Metrics* metrics = nullptr;
  spdlog::logger* log = nullptr;
  const std::string* openapi_text = nullptr;  // proto/openapi.yaml, empty when not found
  // GET /v1/face's prepared requests by request target, valid for `service` only (HttpServer
  // makes a new one with each service). Null: prepare every request.
  std::shared_ptr<LruCache<PreparedRequest>> prepared;
  // The work budget (--work-mb): bytes of builds and of replies in flight; null: unbounded.
  ByteBudget* replies = nullptr;
  std::chrono::milliseconds work_wait{30000};  // longest wait for it (then 503)
  // Serves a new service from now on (HttpServer::set_service of this server): admin reload.
  std::function<void(std::shared_ptr<FaceService>)> install_service;
};

using RouteHandler = std::function<void(const RouteContext&, const httplib::Request&, httplib::Response&)>;

struct Route {
  std::string method;    // "GET", "POST"
  std::string pattern;   // httplib regex, e.g. R"(/v1/models/([^/]+))"
  std::string name;      // metrics label, e.g. "/v1/models/{id}"
  bool needs_service;    // answer 503 until the models are loaded
  RouteHandler handler;
  bool compute = false;  // builds meshes or documents: runs under HttpServer's bounded compute slots
};

std::vector<Route> default_routes();

// Reply helpers shared by the handlers.
void send_json(httplib::Response& res, const nlohmann::ordered_json& body, int status = 200);
void send_error(httplib::Response& res, const Status& status);
void send_error(httplib::Response& res, int http_status, const std::string& code, const std::string& message,
                const std::string& field);
// Mesh reply: ETag, If-None-Match -> 304, Cache-Control, X-Vertex-Count, X-Triangle-Count.
void send_mesh(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res,
               const Expected<SynthesisRequest>& request);
// The same for a request already prepared (by this context's service).
// 200 with a built mesh reply: its X- headers (`extra` ones after the counts), and its bytes,
// sent from the cached reply itself unless httplib may compress (`compressible`) or cut them.
void send_mesh_reply(const httplib::Request& req, httplib::Response& res, const std::shared_ptr<const MeshReply>& reply,
                     bool cache_hit, bool compressible,
                     const std::vector<std::pair<std::string, std::string>>& extra = {});
void send_prepared(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res,
                   const PreparedRequest& prepared);
// Adds `token` ("Accept-Encoding", "Origin") to the reply's one Vary header.
void add_vary(httplib::Response& res, const std::string& token);
// Content-Disposition of a mesh download: inline (browsers still show or hand it to the
// loader), with a file name from the model id and the kind: "ict-hifi-face.glb".
std::string mesh_disposition(const std::string& model_id, const std::string& kind, const std::string& extension);
// What a PreparedRequest costs in memory, roughly (its LruCache charge).
size_t prepared_request_bytes(const PreparedRequest& p);
// True when an If-None-Match header value names `etag` (a list, W/ prefixes, or *).
bool etag_matches(const std::string& if_none_match, const std::string& etag);

// The routes, one function each.
void get_index(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_openapi(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_healthz(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_readyz(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_models(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_model(const RouteContext&, const httplib::Request&, httplib::Response&);
// The model as a .pdef (LoadedModel::pdef), with ETag and Cache-Control: the page's local solve.
void get_model_file(const RouteContext&, const httplib::Request&, httplib::Response&);
// The model's avatar companion file (FaceService::avatar_file), ETag and Cache-Control as the
// model file's; 404 naming id when the model has none: the page's local avatar.
void get_model_avatar(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_aus(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_expressions(const RouteContext&, const httplib::Request&, httplib::Response&);
void post_synthesize(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_face(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_storage(const RouteContext&, const httplib::Request&, httplib::Response&);
// Blendshape rigs and their animations (server/rig_routes.cpp).
void get_rig(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_avatar(const RouteContext&, const httplib::Request&, httplib::Response&);
// Text to speech and its lip-sync (server/speak_routes.cpp).
void post_speak(const RouteContext&, const httplib::Request&, httplib::Response&);
void post_animate(const RouteContext&, const httplib::Request&, httplib::Response&);
void get_metrics(const RouteContext&, const httplib::Request&, httplib::Response&);

}  // namespace pdeface::server
