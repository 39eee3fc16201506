// GET /v1/rig and POST /v1/animate (declared in routes.h): parse, prepare, ETag / 304, render,
// reply with the mesh headers plus X-Morph-Targets.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string_view>

#include "server/conditional_reply.h"
#include "server/routes.h"

#include "server/content_coding.h"

namespace pdeface::server {

namespace {

// As for meshes (routes.cpp): replies are a function of the ETag; caches revalidate.
constexpr const char* kRigCacheControl = "public, no-cache";

// Replaces the reply's content with the gzip of `reply`'s body, compressed 256 KiB at a time as
// httplib asks for it (chunked transfer coding).
void send_gzip_streamed(httplib::Response& res, const std::shared_ptr<const MeshReply>& reply) {
  struct Stream {
    std::shared_ptr<const MeshReply> reply;
    GzipWriter gzip;
    size_t at = 0;
    std::string out;
  };
  auto stream = std::make_shared<Stream>();
  stream->reply = reply;
  // The plain body is shared; zlib's state and one piece's output are this reply's own.
  set_send_body(reply.get(), reply->body.size(), kGzipStateBytes + (size_t(256) << 10));
  const std::string content_type = reply->content_type;
  res.headers.erase("Content-Type");
  res.set_chunked_content_provider(content_type, [stream](size_t, httplib::DataSink& sink) {
    constexpr size_t kPiece = size_t(256) << 10;
    const std::string& body = stream->reply->body;
    const size_t n = std::min(kPiece, body.size() - stream->at);
    const std::string_view piece(body.data() + stream->at, n);
    stream->at += n;
    const bool last = stream->at == body.size();
    if (!stream->gzip.write(piece, last, &stream->out).is_ok()) return false;
    if (!stream->out.empty() && !sink.write(stream->out.data(), stream->out.size())) return false;
    if (last) sink.done();
    return true;
  });
}

void send_rig(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res,
              const Expected<PreparedRig>& prepared, const char* kind) {
  if (!prepared) return send_error(res, prepared.status());
  // Rigs are float arrays that gzip to about 0.39; httplib compresses only text, so the
  // service does (whole replies only: a Range is served from the identity bytes). When the
  // plain body and its compressed copy fit the work budget together, the copy is made once and
  // kept in the reply cache beside the plain one; otherwise (the default 58-target rig at the
  // default --work-mb) the plain body is compressed as it is sent, a piece at a time, with
  // chunked transfer coding and no Content-Length, in zlib's 320 KiB beside the body. As for
  // OBJ, the gzipped form has a weak validator and caches vary on Accept-Encoding.
  // HTTP/1.0 has no chunked transfer coding (RFC 9112 6.1): a 1.0 client gets the gzip copy
  // when it fits the budget (sent with its Content-Length), else the identity bytes.
  const bool http10 = req.version == "HTTP/1.0";
  const bool gzip_fits = !ctx.replies || rig_gzip_bound(*prepared) <= ctx.replies->capacity();
  const bool gzip = req.ranges.empty() && accepts_coding(req.get_header_value("Accept-Encoding"), "gzip") &&
                    (gzip_fits || !http10);
  const bool gzip_kept = gzip && gzip_fits;
  const size_t work = gzip_kept ? rig_gzip_bound(*prepared) : rig_build_bound(*prepared) + (gzip ? kGzipStateBytes : 0);
  if (ctx.replies && work > ctx.replies->capacity()) {
    char text[320];
    std::snprintf(text, sizeof text,
                  "a rig of %zu targets at %zu vertices needs about %.1f MiB to build and send, over the server's work "
                  "budget of %.1f MiB (--work-mb); ask for fewer targets, format=glb or a coarser grid",
                  prepared->plan.targets.size(),
                  grid_size(prepared->model->model, prepared->resolution).vertices() +
                      (prepared->options.part == MeshPart::kAvatar && prepared->model->avatar
                           ? prepared->model->avatar->vertex_count()
                           : 0),
                  double(work) / double(1 << 20), double(ctx.replies->capacity()) / double(1 << 20));
    return send_error(res, 400, "out_of_range", text, "aus");
  }
  // A reply that exists already (cached, or being sent to another client) is sent from those
  // bytes: nothing is reserved for a build, and the send budget counts the body once.
  std::shared_ptr<const MeshReply> ready = ctx.service->ready_rig(*prepared, gzip_kept);
  if (answer_conditional_or_hold(ctx, req, res, prepared->etag, gzip, kRigCacheControl, ready ? 0 : work)) return;
  bool hit = ready != nullptr;
  auto reply = ready ? Expected<std::shared_ptr<const MeshReply>>(ready)
                     : gzip_kept ? ctx.service->render_rig_gzip(*prepared, &hit) : ctx.service->render_rig(*prepared, &hit);
  if (!reply) {
    release_reply_bytes();
    if (reply.status().code() == StatusCode::kInternal) {
      ctx.log->error("{} {}: {}", req.method, req.path, reply.status().to_string());
    }
    return send_error(res, reply.status());
  }
  // A rig that did not compress within kRigGzipRatio comes back plain: it is streamed too.
  const bool gzip_plain = gzip && std::string_view((*reply)->encode_name) != "gzip";
  const bool gzip_streamed = gzip_plain && !http10;
  if (!ready) resize_reply_bytes((*reply)->body.size() + (gzip_streamed ? kGzipStateBytes : 0), ctx.work_wait);
  std::vector<std::pair<std::string, std::string>> extra = {
      {"X-Morph-Targets", std::to_string(prepared->plan.targets.size())},
      {"Content-Disposition", mesh_disposition(prepared->model->model.id, kind, prepared->options.binary ? "glb" : "gltf")}};
  if (gzip && !(gzip_plain && http10)) extra.emplace_back("Content-Encoding", "gzip");
  send_mesh_reply(req, res, *reply, hit, false, extra);
  if (gzip_streamed) send_gzip_streamed(res, *reply);
}

}  // namespace

void get_rig(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  auto request = parse_rig_query(req.params);
  if (!request) return send_error(res, request.status());
  send_rig(ctx, req, res, ctx.service->prepare_rig(*request), "rig");
}

void get_avatar(const RouteContext& ctx, const httplib::Request& req, httplib::Response& res) {
  auto request = parse_avatar_query(req.params);
  if (!request) return send_error(res, request.status());
  // Named for the profile: ict-hifi-talkinghead.glb.
  send_rig(ctx, req, res, ctx.service->prepare_rig(*request), avatar_profile_name(*request->profile));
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
