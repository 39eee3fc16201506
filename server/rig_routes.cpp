// GET /v1/rig and POST /v1/animate (declared in routes.h): parse, prepare, ETag / 304, render,
// reply with the mesh headers plus X-Morph-Targets.
#include <cstdio>

#include "server/conditional_reply.h"
#include "server/routes.h"

#include "server/content_coding.h"

namespace pdeface::server {

namespace {

// As for meshes (routes.cpp): replies are a function of the ETag; caches revalidate.
constexpr const char* kRigCacheControl = "public, no-cache";

void send_rig(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res,
              const Expected<PreparedRig>& prepared, const char* kind) {
  if (!prepared) return send_error(res, prepared.status());
  const size_t work = rig_build_bound(*prepared);
  if (ctx.replies && work > ctx.replies->capacity()) {
    char text[320];
    std::snprintf(text, sizeof text,
                  "a rig of %zu targets at %zu vertices needs about %.1f MiB to build and send, over the server's work "
                  "budget of %.1f MiB (--work-mb); ask for fewer targets, format=glb or a coarser grid",
                  prepared->plan.targets.size(), grid_vertex_count(prepared->model->model, prepared->resolution),
                  double(work) / double(1 << 20), double(ctx.replies->capacity()) / double(1 << 20));
    return send_error(res, 400, "out_of_range", text, "aus");
  }
  // Rigs are float arrays that gzip about halves; httplib compresses only text, so the
  // service does (whole replies only: a Range is served from the identity bytes). As for
  // OBJ, the gzipped form has a weak validator and caches vary on Accept-Encoding.
  const bool gzip = req.ranges.empty() && accepts_coding(req.get_header_value("Accept-Encoding"), "gzip");
  if (answer_conditional_or_hold(ctx, req, res, prepared->etag, gzip, kRigCacheControl, work)) return;
  bool hit = false;
  auto reply = gzip ? ctx.service->render_rig_gzip(*prepared, &hit) : ctx.service->render_rig(*prepared, &hit);
  if (!reply) {
    release_reply_bytes();
    if (reply.status().code() == StatusCode::kInternal) {
      ctx.log->error("{} {}: {}", req.method, req.path, reply.status().to_string());
    }
    return send_error(res, reply.status());
  }
  resize_reply_bytes((*reply)->body.size(), ctx.work_wait);
  std::vector<std::pair<std::string, std::string>> extra = {
      {"X-Morph-Targets", std::to_string(prepared->plan.targets.size())},
      {"Content-Disposition", mesh_disposition(prepared->model->model.id, kind, prepared->options.binary ? "glb" : "gltf")}};
  if (gzip) extra.emplace_back("Content-Encoding", "gzip");
  send_mesh_reply(req, res, *reply, hit, false, extra);
}

}  // namespace

void get_rig(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  auto request = parse_rig_query(req.params);
  if (!request) return send_error(res, request.status());
  send_rig(ctx, req, res, ctx.service->prepare_rig(*request), "rig");
}

void post_animate(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  // The body's parse tree (as for /v1/synthesize), held in the work budget while it lives.
  if (!hold_reply_bytes(ctx.replies, 65536 + 48 * req.body.size(), ctx.work_wait)) {
    res.set_header("Retry-After", "1");
    return send_error(res, 503, "busy", "the work budget is taken by other requests; retry", "");
  }
  auto request = parse_animate_json(req.body);
  release_reply_bytes();
  if (!request) return send_error(res, request.status());
  send_rig(ctx, req, res, ctx.service->prepare_animation(*request), "animation");
}

}  // namespace pdeface::server
