#include "server/routes.h"

#include "server/content_coding.h"

#include <cstdio>

#include "server/conditional_reply.h"
#include "server/http_errors.h"

namespace pdeface::server {

namespace {

using ojson = nlohmann::ordered_json;

// Mesh replies are a pure function of the request and the model checksum (the ETag), but a
// restarted server may serve another model under the same id: caches keep the bytes and
// revalidate each time, which costs the server a name resolution and a 304.
constexpr const char* kMeshCacheControl = "public, no-cache";

// The request that would need `bytes` of working memory does not fit the work budget at all.
Status over_work_budget(const RouteContext& ctx, size_t bytes, const std::string& what, const std::string& field,
                        const std::string& advice) {
  char text[320];
  std::snprintf(text, sizeof text,
                "%s needs about %.1f MiB to build and send, over the server's work budget of %.1f MiB (--work-mb); %s",
                what.c_str(), double(bytes) / double(1 << 20), double(ctx.replies->capacity()) / double(1 << 20),
                advice.c_str());
  return out_of_range(text, field);
}

// A JSON body's parse tree, at most (nlohmann::json: 16 bytes a value, map nodes for objects).
size_t json_parse_bound(size_t body_bytes) { return 65536 + 48 * body_bytes; }

}  // namespace

void add_vary(httplib::Response& res, const std::string& token) {
  std::string vary = res.get_header_value("Vary");
  if (vary.find(token) != std::string::npos) return;
  res.headers.erase("Vary");
  res.set_header("Vary", vary.empty() ? token : vary + ", " + token);
}

std::string mesh_disposition(const std::string& model_id, const std::string& kind, const std::string& extension) {
  std::string name;
  for (char c : model_id.substr(0, 64)) {
    const bool safe = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_' || c == '.';
    name += safe ? c : '_';
  }
  return "inline; filename=\"" + (name.empty() ? std::string("pdeface") : name) + "-" + kind + "." + extension + "\"";
}

size_t prepared_request_bytes(const PreparedRequest& p) {
  size_t bytes = sizeof(PreparedRequest) + p.canonical.size() + p.etag.size() +
                 p.resolved.weights.size() * sizeof(p.resolved.weights[0]);
  for (const auto& [name, w] : p.resolved.named) bytes += 64 + name.size();  // a map node
  for (const std::string& name : p.resolved.skipped) bytes += sizeof(std::string) + name.size();
  return bytes;
}

std::vector<Route> default_routes() {
  // httplib tries each route's regex in this order: the busy ones first (the patterns do
  // not overlap, so the order changes nothing else).
  return {
      {"GET", "/v1/face", "/v1/face", true, get_face, true},
      {"POST", "/v1/synthesize", "/v1/synthesize", true, post_synthesize, true},
      // The documents are kept as text (FaceService::document) and sent from it; /metrics is
      // built per request, under the compute slots so that connections cannot multiply it.
      {"GET", "/", "/", false, get_index},
      {"GET", "/openapi.yaml", "/openapi.yaml", false, get_openapi},
      {"GET", "/healthz", "/healthz", false, get_healthz},
      {"GET", "/readyz", "/readyz", false, get_readyz},
      {"GET", "/v1/models", "/v1/models", true, get_models},
      {"GET", R"(/v1/models/([^/]+))", "/v1/models/{id}", true, get_model},
      {"GET", R"(/v1/models/([^/]+)/file)", "/v1/models/{id}/file", true, get_model_file},
      {"GET", R"(/v1/models/([^/]+)/avatar)", "/v1/models/{id}/avatar", true, get_model_avatar, true},
      {"GET", "/v1/aus", "/v1/aus", true, get_aus},
      {"GET", "/v1/expressions", "/v1/expressions", true, get_expressions},
      {"GET", "/v1/storage", "/v1/storage", true, get_storage, true},
      {"GET", "/v1/rig", "/v1/rig", true, get_rig, true},
      {"GET", "/v1/avatar", "/v1/avatar", true, get_avatar, true},
      {"POST", "/v1/animate", "/v1/animate", true, post_animate, true},
      {"POST", "/v1/speak", "/v1/speak", true, post_speak, true},
      {"GET", "/metrics", "/metrics", false, get_metrics, true},
  };
}

void send_json(httplib::Response& res, const ojson& body, int status) {
  res.status = status;
  res.set_content(body.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n", "application/json");
}

void send_error(httplib::Response& res, int http_status, const std::string& code, const std::string& message,
                const std::string& field) {
  res.status = http_status;
  res.set_content(error_body(code, message, field), "application/json");
}

void send_error(httplib::Response& res, const Status& status) {
  res.status = http_status(status.code());
  res.set_content(error_body(status), "application/json");
}

bool etag_matches(const std::string& header, const std::string& etag) {
  size_t i = 0;
  while (i < header.size()) {
    while (i < header.size() && (header[i] == ' ' || header[i] == ',' || header[i] == '\t')) ++i;
    size_t j = i;
    if (header.compare(i, 1, "*") == 0) return true;
    if (header.compare(i, 2, "W/") == 0) j += 2;
    if (j >= header.size() || header[j] != '"') return false;
    const size_t close = header.find('"', j + 1);
    if (close == std::string::npos) return false;
    if (header.compare(j, close - j + 1, etag) == 0) return true;
    i = close + 1;
  }
  return false;
}

void send_mesh(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res,
               const Expected<SynthesisRequest>& request) {
  if (!request) return send_error(res, request.status());
  auto prepared = ctx.service->prepare(*request);
  if (!prepared) return send_error(res, prepared.status());
  send_prepared(ctx, req, res, *prepared);
}

void send_prepared(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res,
                   const PreparedRequest& prepared) {
  // httplib gzip/brotli-compresses text replies (OBJ) for clients that accept it: that is
  // another representation, so its validator is weak (as nginx does) and caches vary on it.
  const bool is_obj = prepared.format == MeshFormat::kObj;
  std::string accept;
  if (is_obj) accept = req.get_header_value("Accept-Encoding");
  const bool may_compress = is_obj && (accept.find("gzip") != std::string::npos ||
                                       accept.find("br") != std::string::npos ||
                                       accept.find("deflate") != std::string::npos);
  // The build and the reply (a compressible OBJ is copied, then compressed: three times its
  // size) must fit the work budget; a request that never could is refused before anything.
  const size_t reply_factor = may_compress ? 3 : 1;
  const size_t work = std::max(mesh_build_bound(prepared), mesh_reply_bound(prepared) * reply_factor);
  if (ctx.replies && work > ctx.replies->capacity()) {
    const size_t v = grid_size(prepared.model->model, prepared.resolution).vertices();
    return send_error(res, over_work_budget(ctx, work,
                                            "a " + std::string(mesh_format_name(prepared.format)) + " mesh of " +
                                                std::to_string(v) + " vertices",
                                            "resolution", "ask for a coarser grid or another format"));
  }
  if (answer_conditional_or_hold(ctx, req, res, prepared.etag, may_compress, kMeshCacheControl, work)) return;
  bool hit = false;
  auto reply = ctx.service->render(prepared, &hit);
  if (!reply) {
    release_reply_bytes();
    if (http_status((reply.status().code())) >= 500) ctx.log->error("{} {}: {}", req.method, req.path, reply.status().to_string());
    return send_error(res, reply.status());
  }
  // The build's memory is gone; the reply (and, for OBJ that httplib may compress, its copy
  // and the compressed text) stays held until written.
  resize_reply_bytes((*reply)->body.size() * reply_factor, ctx.work_wait);
  send_mesh_reply(req, res, *reply, hit, may_compress,
                  {{"Content-Disposition", mesh_disposition(prepared.model->model.id, "face", mesh_format_name(prepared.format))}});
}

void send_mesh_reply(const httplib::Request& req, httplib::Response& res, const std::shared_ptr<const MeshReply>& reply,
                     bool cache_hit, bool compressible, const std::vector<std::pair<std::string, std::string>>& extra) {
  const MeshReply& r = *reply;
  // One range (the front drops several): 206 with its slice, which httplib cuts (or 416).
  res.status = req.ranges.empty() ? 200 : 206;
  res.set_header("X-Vertex-Count", std::to_string(r.vertex_count));
  res.set_header("X-Triangle-Count", std::to_string(r.triangle_count));
  for (const auto& [name, value] : extra) res.set_header(name, value);
  res.set_header("X-Model", r.model_id);
  res.set_header("X-Cache", cache_hit ? "hit" : "miss");
  // W3C Server Timing: browsers' developer tools show it; pdeface-loadtest sets each uncached
  // reply's latency against the Draco encode of that very mesh with it.
  if (cache_hit) {
    res.set_header("Server-Timing", "cache;desc=\"hit\"");
  } else if (r.build_ms > 0) {
    char timing[160];
    if (r.encode_ms > 0) {
      std::snprintf(timing, sizeof timing, "solve;dur=%.3f, %s;dur=%.3f, build;dur=%.3f", r.solve_ms, r.encode_name,
                    r.encode_ms, r.build_ms);
    } else {
      std::snprintf(timing, sizeof timing, "solve;dur=%.3f, build;dur=%.3f", r.solve_ms, r.build_ms);
    }
    res.set_header("Server-Timing", timing);
  }
  if (!r.skipped.empty()) {
    std::string s;
    for (const std::string& a : r.skipped) s += (s.empty() ? "" : ",") + a;
    res.set_header("X-Skipped-Aus", s);
  }
  // A glb or glTF reply is sent from the cached bytes themselves (no copy per request), held
  // alive by the provider. httplib compresses only bodies in res.body (OBJ is text) and
  // answers Range requests out of range with 416 only for them, so those keep the copy.
  if (compressible || !req.ranges.empty() || r.body.empty()) {
    return res.set_content(r.body, r.content_type);
  }
  set_send_body(reply.get(), r.body.size(), 0);  // shared with every connection sending it
  res.set_content_provider(
      r.body.size(), r.content_type.c_str(),
      [held = reply](size_t offset, size_t length, httplib::DataSink& sink) {
        return sink.write(held->body.data() + offset, length);
      });
}

void get_index(const RouteContext&, const httplib::Request&, httplib::Response& res) {
  send_json(res, {{"service", "pdeface"},
                  {"api", "v1"},
                  {"openapi", "/openapi.yaml"},
                  {"routes",
                   {"/healthz", "/readyz", "/v1/models", "/v1/models/{id}", "/v1/models/{id}/file", "/v1/models/{id}/avatar", "/v1/aus", "/v1/expressions",
                    "/v1/synthesize", "/v1/face", "/v1/storage", "/v1/rig", "/v1/avatar", "/v1/animate", "/v1/speak", "/metrics"}}});
}

void get_openapi(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  if (!ctx.openapi_text || ctx.openapi_text->empty()) {
    return send_error(res, 404, "not_found", "the OpenAPI document was not found at start-up", "");
  }
  if (!req.ranges.empty()) return res.set_content(*ctx.openapi_text, "application/yaml");
  const std::string* text = ctx.openapi_text;  // HttpServer's, alive while it serves
  res.set_content_provider(text->size(), "application/yaml", [text](size_t offset, size_t length, httplib::DataSink& sink) {
    return sink.write(text->data() + offset, length);
  });
}

void get_healthz(const RouteContext&, const httplib::Request&, httplib::Response& res) {
  send_json(res, {{"status", "ok"}});
}

void get_readyz(const RouteContext& ctx, const httplib::Request&, httplib::Response& res) {
  if (!ctx.service) return send_error(res, 503, "not_ready", "models are still loading", "");
  ojson models = ojson::array();
  for (const auto& m : ctx.service->registry().models()) models.push_back(m->model.id);
  send_json(res, {{"status", "ready"}, {"models", std::move(models)}});
}

namespace {
// A kept document, sent from the shared text (no copy per request for identity replies).
void send_document(const httplib::Request& req, httplib::Response& res, std::shared_ptr<const std::string> text) {
  res.status = 200;
  // A Range gets the copy httplib cuts; a client that takes gzip gets the copy httplib
  // compresses (documents are a few KB, and compressed JSON is what clients expect).
  const std::string accept = req.get_header_value("Accept-Encoding");  // the front's list of codings
  if (!req.ranges.empty() || accepts_coding(accept, "gzip") || accepts_coding(accept, "br")) {
    return res.set_content(*text, "application/json");
  }
  const size_t size = text->size();
  res.set_content_provider(size, "application/json", [held = std::move(text)](size_t offset, size_t length, httplib::DataSink& sink) {
    return sink.write(held->data() + offset, length);
  });
}
}  // namespace

void get_models(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  FaceService* service = ctx.service.get();
  send_document(req, res, service->document("models", [service] { return service->models_json(); }));
}

void get_model(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  if (id.empty() || !ctx.service->registry().find(id, "id")) return send_error(res, ctx.service->model_json(id).status());
  FaceService* service = ctx.service.get();
  send_document(req, res, service->document("model:" + id, [service, &id] { return *service->model_json(id); }));
}

void get_model_file(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  auto found = ctx.service->registry().find(id, "id");
  if (id.empty() || !found) {
    return send_error(res, 404, "not_found", "unknown model '" + id.substr(0, 64) + "' (see /v1/models)", "id");
  }
  const LoadedModel* m = found->get();
  // The same revalidation as mesh replies: a restarted server may serve other numbers under
  // the same id, and the ETag (the bytes' SHA-256) says whether they changed.
  res.set_header("ETag", m->pdef_etag);
  res.set_header("Cache-Control", kMeshCacheControl);
  if (etag_matches(req.get_header_value("If-None-Match"), m->pdef_etag)) {
    res.status = 304;
    return;
  }
  res.set_header("X-Model", m->model.id);
  res.set_content(m->pdef, "application/octet-stream");
}

void get_model_avatar(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  auto found = ctx.service->registry().find(id, "id");
  if (id.empty() || !found) {
    return send_error(res, 404, "not_found", "unknown model '" + id.substr(0, 64) + "' (see /v1/models)", "id");
  }
  const std::shared_ptr<const LoadedModel>& m = *found;
  if (!m->avatar) {
    return send_error(res, 404, "not_found",
                      "model '" + m->model.id + "' has no avatar (no " + m->model.id +
                          ".avatar beside its file; /v1/models/{id} says avatar null)",
                      "id");
  }
  // The served bytes are the companion file's (FaceService::avatar_file), so its SHA-256 is
  // the ETag before anything is encoded; the reply's own hash is sent with the bytes.
  const std::string etag = "\"" + m->avatar_checksum + "\"";
  if (answer_conditional_or_hold(ctx, req, res, etag, false, kMeshCacheControl, FaceService::avatar_file_bound(*m))) return;
  bool hit = false;
  auto reply = ctx.service->avatar_file(*m, &hit);
  if (!reply) {
    release_reply_bytes();
    ctx.log->error("{} {}: {}", req.method, req.path, reply.status().to_string());
    return send_error(res, reply.status());
  }
  resize_reply_bytes((*reply)->body.size(), ctx.work_wait);
  res.headers.erase("ETag");
  res.set_header("ETag", (*reply)->etag);
  send_mesh_reply(req, res, *reply, hit, false,
                  {{"Content-Disposition", mesh_disposition(m->model.id, "avatar", "avatar")}});
}

void get_aus(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  FaceService* service = ctx.service.get();
  send_document(req, res, service->document("aus", [service] { return service->aus_json(); }));
}

void get_expressions(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  FaceService* service = ctx.service.get();
  send_document(req, res, service->document("expressions", [service] { return service->expressions_json(); }));
}

void post_synthesize(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  if (!hold_reply_bytes(ctx.replies, json_parse_bound(req.body.size()), ctx.work_wait)) {
    res.set_header("Retry-After", "1");
    return send_error(res, 503, "busy", "the work budget is taken by other requests; retry", "");
  }
  auto request = parse_synthesis_json(req.body);
  release_reply_bytes();
  send_mesh(ctx, req, res, request);
}

void get_face(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  // The query string alone determines the prepared request (for this service): a repeated
  // target skips parsing, name resolution and the ETag's hash.
  if (ctx.prepared) {
    if (auto p = ctx.prepared->get(req.target)) return send_prepared(ctx, req, res, *p);
  }
  auto request = parse_synthesis_query(req.params);
  if (!request) return send_error(res, request.status());
  auto prepared = ctx.service->prepare(*request);
  if (!prepared) return send_error(res, prepared.status());
  auto held = std::make_shared<const PreparedRequest>(std::move(prepared).value());
  if (ctx.prepared) ctx.prepared->put(req.target, held, prepared_request_bytes(*held));
  send_prepared(ctx, req, res, *held);
}

void get_storage(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  // Built once, one default-resolution face at a time (an OBJ of the largest model: 4.4 MiB).
  if (!hold_reply_bytes(ctx.replies, size_t(8) << 20, ctx.work_wait)) {
    res.set_header("Retry-After", "1");
    return send_error(res, 503, "busy", "the work budget is taken by other requests; retry", "");
  }
  FaceService* service = ctx.service.get();
  auto text = service->document("storage", [service] { return service->storage_json(); });
  release_reply_bytes();
  send_document(req, res, std::move(text));
}

void get_metrics(const RouteContext& ctx, const httplib::Request&, httplib::Response& res) {
  std::string text = ctx.metrics->prometheus_text();
  if (ctx.service) {
    const CacheStats s = ctx.service->cache_stats();
    const AllocatorFigures allocator = allocator_figures();
    char buf[3072];
    std::snprintf(buf, sizeof buf,
                  "# HELP pdeface_cache_hits_total Mesh replies served from the reply cache.\n"
                  "# TYPE pdeface_cache_hits_total counter\npdeface_cache_hits_total %llu\n"
                  "# HELP pdeface_cache_misses_total Mesh replies built because the cache lacked them.\n"
                  "# TYPE pdeface_cache_misses_total counter\npdeface_cache_misses_total %llu\n"
                  "# HELP pdeface_cache_evictions_total Replies evicted from the reply cache.\n"
                  "# TYPE pdeface_cache_evictions_total counter\npdeface_cache_evictions_total %zu\n"
                  "# HELP pdeface_cache_bytes Bytes held by the reply cache.\n"
                  "# TYPE pdeface_cache_bytes gauge\npdeface_cache_bytes %zu\n"
                  "# HELP pdeface_cache_capacity_bytes Budget of the reply cache (--cache-mb).\n"
                  "# TYPE pdeface_cache_capacity_bytes gauge\npdeface_cache_capacity_bytes %zu\n"
                  "# HELP pdeface_cache_entries Replies in the reply cache.\n"
                  "# TYPE pdeface_cache_entries gauge\npdeface_cache_entries %zu\n"
                  "# HELP pdeface_bases Fast-path bases in memory (one per model and resolution).\n"
                  "# TYPE pdeface_bases gauge\npdeface_bases %zu\n"
                  "# HELP pdeface_basis_bytes Bytes held by fast-path bases.\n"
                  "# TYPE pdeface_basis_bytes gauge\npdeface_basis_bytes %zu\n"
                  "# HELP pdeface_allocator_trims_total Times free heap pages were handed back to the system.\n"
                  "# TYPE pdeface_allocator_trims_total counter\npdeface_allocator_trims_total %llu\n"
                  "# HELP pdeface_allocator_in_use_bytes Bytes the allocator has handed out (heap and mmapped).\n"
                  "# TYPE pdeface_allocator_in_use_bytes gauge\npdeface_allocator_in_use_bytes %zu\n"
                  "# HELP pdeface_allocator_free_bytes Free bytes the allocator keeps in its heaps.\n"
                  "# TYPE pdeface_allocator_free_bytes gauge\npdeface_allocator_free_bytes %zu\n",
                  static_cast<unsigned long long>(s.hits), static_cast<unsigned long long>(s.misses), s.evictions,
                  s.bytes, s.capacity_bytes, s.entries, s.bases, s.basis_bytes,
                  static_cast<unsigned long long>(s.allocator_trims), allocator.in_use, allocator.free);
    text += buf;
  }
  res.set_content(text, "text/plain; version=0.0.4; charset=utf-8");
}

bool answer_conditional_or_hold(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res,
                                const std::string& etag, bool weak, const char* cache_control, size_t work) {
  res.set_header("ETag", weak ? "W/" + etag : etag);
  res.set_header("Cache-Control", cache_control);
  add_vary(res, "Accept-Encoding");
  if (etag_matches(req.get_header_value("If-None-Match"), etag)) {
    if (req.method != "GET" && req.method != "HEAD") {
      res.headers.erase("ETag");
      res.headers.erase("Cache-Control");
      send_error(res, 412, "precondition_failed", "If-None-Match matches the current representation", "If-None-Match");
      return true;
    }
    res.status = 304;
    return true;
  }
  if (!hold_reply_bytes(ctx.replies, work, ctx.work_wait)) {
    res.set_header("Retry-After", "1");
    send_error(res, 503, "busy", "the work budget is taken by other requests; retry", "");
    return true;
  }
  return false;
}

}  // namespace pdeface::server
