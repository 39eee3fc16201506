// FaceService's rigs and animations (declared in face_service.h): the same resolve, canonical
// key, ETag and reply cache as meshes, around core/rig/rig.h and core/rig/animation.h.
#include <algorithm>
#include <chrono>
#include <cstdio>

#include "core/request/wire_values.h"
#include "server/content_coding.h"
#include "server/face_service.h"
#include "server/sha256.h"
#include "server/stopwatch.h"

namespace pdeface::server {

namespace {

using ojson = nlohmann::ordered_json;

const char* naming_name(TargetNaming n) { return n == TargetNaming::kArkit ? "arkit" : "facs"; }

// Everything of the rig that reaches the bytes, in a fixed order.
std::string rig_canonical(const PreparedRig& p) {
  const FaceModel& m = p.model->model;
  std::string c = "model=" + m.id + " sha256=" + p.model->checksum + " resolution=" +
                  std::to_string(p.resolution.u_per_patch) + "x" + std::to_string(p.resolution.v_samples) +
                  " format=" + (p.options.binary ? "glb" : "gltf") +
                  // meshopt is quantized (KHR_mesh_quantization) but for avatar profiles.
                  " compression=" + (p.options.meshopt ? (p.profile ? "meshopt" : "meshopt-quantized") : "none") +
                  " normals=" + (p.options.normals ? "1" : "0") + " names=" + naming_name(p.options.naming) +
                  " targets=";
  for (const RigTargetPlan& t : p.plan.targets) {
    c += t.name + "=";
    for (const auto& [i, w] : t.recipe) c += m.descriptors[size_t(i)].name + "*" + format_weight(w) + "+";
    c += ";";
  }
  for (const RigTargetPlan& t : p.plan.targets) {
    if (!t.gaze.zero()) c += " gaze." + t.name + "=" + gaze_key(t.gaze);
  }
  // Face rigs keep the canonical form (and ETags) they had before parts existed.
  if (p.options.part == MeshPart::kAvatar) c += " part=avatar avatar_sha256=" + p.model->avatar_checksum;
  if (p.profile) {
    // The skeleton, tongue and VRM document follow from the profile and the avatar's bytes.
    c += std::string(" profile=") + avatar_profile_name(p.profile->profile) + " tongue=";
    for (double w : p.profile->tongue) c += format_weight(w) + ",";
  }
  // Skipped names reach the bytes (extras.pdeface.skipped).
  c += " unavailable=" + std::to_string(p.plan.unavailable.size()) + " skipped=";
  for (const std::string& s : p.plan.skipped) c += s + ",";
  return c;
}

Status check_avatar(const LoadedModel& m, MeshPart part) {
  if (part == MeshPart::kAvatar && !m.avatar) {
    return not_found("model '" + m.model.id + "' has no avatar (no " + m.model.id +
                         ".avatar beside its file): ask for part face", "part");
  }
  return Status::ok();
}

// The avatar's counterpart of check_rig_size's byte cap (the work budget bounds it further).
Status check_avatar_rig_size(const PreparedRig& p) {
  if (p.avatar_buffer_bytes > kMaxRigDeltaBytes) {
    return out_of_range("the avatar rig would exceed " + std::to_string(kMaxRigDeltaBytes >> 20) +
                            " MiB; ask for fewer targets or a coarser resolution",
                        "aus");
  }
  return Status::ok();
}

}  // namespace

void FaceService::size_avatar_rig(PreparedRig& p) const {
  if (p.options.part != MeshPart::kAvatar) return;
  const AvatarRigSizes& sizes = avatar_rig_sizes_.at(p.model->model.id);
  p.avatar_buffer_bytes = avatar_rig_buffer_bound(p.model->model, *p.model->avatar, sizes, p.resolution, p.plan,
                                                  p.options.normals, &p.avatar_sizes_exact);
  if (p.animation) p.avatar_buffer_bytes += 4 * (p.animation->times.size() + 2 * p.animation->values.size());
  if (p.profile) {
    // A target that moves the tongue lists at most its whole part (indices and deltas).
    const TongueVertices tongue = find_tongue(*p.model->avatar);
    if (tongue.part >= 0) {
      const size_t n = p.model->avatar->parts[size_t(tongue.part)].vertex_count();
      for (double w : p.profile->tongue) p.avatar_buffer_bytes += w != 0 ? n * 28 : 0;
    }
  }
}

Expected<PreparedRig> FaceService::prepare_rig(const RigRequest& req) const {
  PreparedRig p;
  PDEFACE_ASSIGN_OR_RETURN(p.model, registry_.find(req.model));
  p.options = req;
  p.resolution = req.resolution.value_or(Resolution{});
  PDEFACE_RETURN_IF_ERROR(validate_resolution(p.resolution, p.model->model));
  PDEFACE_RETURN_IF_ERROR(check_avatar(*p.model, req.part));
  if (req.profile) {
    PDEFACE_ASSIGN_OR_RETURN(AvatarProfilePlan profile, plan_avatar_profile(p.model->model, *req.profile));
    p.plan = profile.rig;
    p.plan.skipped = profile.skipped;
    p.profile = std::make_shared<const AvatarProfilePlan>(std::move(profile));
  } else if (req.part == MeshPart::kAvatar) {
    PDEFACE_ASSIGN_OR_RETURN(p.plan, plan_avatar_rig(p.model->model, req.aus, req.naming));
  } else {
    PDEFACE_ASSIGN_OR_RETURN(p.plan, plan_rig(p.model->model, req.aus, req.naming));
  }
  p.skipped = p.plan.skipped;
  if (req.part == MeshPart::kAvatar) {
    size_avatar_rig(p);
    PDEFACE_RETURN_IF_ERROR(check_avatar_rig_size(p));
  } else {
    PDEFACE_RETURN_IF_ERROR(check_rig_size(p.model->model, p.resolution, p.plan.targets.size(), req.normals));
  }
  p.canonical = "pdeface/v1 rig " + rig_canonical(p);
  p.etag = "\"" + sha256_hex(p.canonical).substr(0, 32) + "\"";
  return p;
}

Expected<PreparedRig> FaceService::prepare_animation(const AnimateRequest& req) const {
  PreparedRig p;
  PDEFACE_ASSIGN_OR_RETURN(p.model, registry_.find(req.rig.model));
  p.options = req.rig;
  p.resolution = req.rig.resolution.value_or(Resolution{});
  PDEFACE_RETURN_IF_ERROR(validate_resolution(p.resolution, p.model->model));
  PDEFACE_RETURN_IF_ERROR(check_avatar(*p.model, req.rig.part));
  PDEFACE_ASSIGN_OR_RETURN(const ResolvedAnimation resolved,
                           resolve_animation(p.model->model, req.animation, req.rig.naming,
                                             req.rig.part == MeshPart::kAvatar));
  p.skipped = resolved.skipped;
  p.plan = animation_rig_plan(resolved);
  const bool avatar = req.rig.part == MeshPart::kAvatar;
  const size_t cap = avatar ? kMaxAvatarRigTargets : kMaxRigTargets;
  if (p.plan.targets.size() > cap) {
    return out_of_range("the keyframes use more than " + std::to_string(cap) + " action units", "keyframes");
  }
  if (!avatar) PDEFACE_RETURN_IF_ERROR(check_rig_size(p.model->model, p.resolution, p.plan.targets.size(), req.rig.normals));
  p.animation = weights_animation(resolved, req.animation.interpolation, req.animation.fps);
  // The track's numbers are part of the bytes: hash them into the key.
  std::string track = p.animation->cubic_spline ? "CUBICSPLINE" : "LINEAR";
  for (float t : p.animation->times) track += " " + format_weight(t);
  track += " |";
  for (float v : p.animation->values) track += " " + format_weight(v);
  size_avatar_rig(p);
  if (avatar) PDEFACE_RETURN_IF_ERROR(check_avatar_rig_size(p));
  p.canonical = "pdeface/v1 animate " + rig_canonical(p) + " track=" + sha256_hex(track);
  p.etag = "\"" + sha256_hex(p.canonical).substr(0, 32) + "\"";
  return p;
}

Expected<std::shared_ptr<const MeshReply>> FaceService::build_rig_reply(const PreparedRig& p) const {
  const FaceModel& model = p.model->model;
  // The default resolution's basis is always in memory; other resolutions solve only the
  // rig's descriptors (no basis of every descriptor is built for one rig).
  const bool default_resolution =
      p.resolution.u_per_patch == Resolution{}.u_per_patch && p.resolution.v_samples == Resolution{}.v_samples;
  const FaceBasis* basis = default_resolution ? default_bases_.at(model.id).get() : nullptr;
  const auto started = SteadyClock::now();
  ojson info = {{"model", model.id}};
  if (p.options.part == MeshPart::kAvatar) info["part"] = "avatar";
  if (p.profile) info["profile"] = avatar_profile_name(p.profile->profile);
  info["names"] = naming_name(p.options.naming);
  info["resolution"] = {{"u_per_patch", p.resolution.u_per_patch}, {"v_samples", p.resolution.v_samples}};
  if (p.animation) {
    info["interpolation"] = p.animation->cubic_spline ? "CUBICSPLINE" : "LINEAR";
  } else if (!p.profile) {
    info["unavailable"] = p.plan.unavailable;
  }
  info["skipped"] = p.skipped;
  if (p.options.part == MeshPart::kAvatar) {
    AvatarRigWriteOptions ao;
    ao.binary = p.options.binary;
    ao.meshopt = p.options.meshopt;
    // Quantized but for the profiles, whose skeletons hold the parts' nodes.
    ao.quantize = p.options.meshopt && !p.profile;
    ao.normals = p.options.normals;
    ao.extras = {{"pdeface", std::move(info)}};
    // One allocation: the buffer, the JSON in front of it (a .glb is put together in place).
    ao.reserve_bytes = p.avatar_buffer_bytes + avatar_json_bound(p);
    if (p.profile) set_profile_hooks(model, *p.model->avatar, *p.profile, ao);
    AvatarRigCounts counts;
    auto bytes = write_avatar_rig(model, *p.model->avatar, p.resolution, p.plan, ao, p.animation ? &*p.animation : nullptr,
                                  basis, &counts);
    if (!bytes) return Status(StatusCode::kInternal, "glTF encoding failed: " + bytes.status().message());
    auto reply = std::make_shared<MeshReply>();
    reply->body = std::move(bytes).value();
    reply->content_type = ao.binary ? "model/gltf-binary" : "model/gltf+json";
    reply->etag = p.etag;
    reply->vertex_count = counts.vertices;
    reply->triangle_count = counts.triangles;
    reply->model_id = model.id;
    reply->skipped = p.skipped;
    // Not trimmed: the reservation is an upper bound whose pages past the body were never
    // touched (an mmap'd block), and shrinking it would copy the body. The cache counts it whole.
    reply->solve_ms = ms_since(started);
    reply->build_ms = reply->solve_ms;
    return std::shared_ptr<const MeshReply>(std::move(reply));
  }
  PDEFACE_ASSIGN_OR_RETURN(Rig rig, build_rig(model, p.resolution, p.plan, p.options.normals, basis));
  const double solve_ms = ms_since(started);
  RigWriteOptions o;
  o.binary = p.options.binary;
  o.meshopt = p.options.meshopt;
  o.quantize = p.options.meshopt;
  o.extras = {{"pdeface", std::move(info)}};
  const size_t vertex_count = rig.neutral.vertex_count(), triangle_count = rig.neutral.triangle_count();
  auto bytes = write_rig_gltf(std::move(rig), o, p.animation ? &*p.animation : nullptr);
  if (!bytes) return Status(StatusCode::kInternal, "glTF encoding failed: " + bytes.status().message());
  auto reply = std::make_shared<MeshReply>();
  reply->body = std::move(bytes).value();
  reply->content_type = o.binary ? "model/gltf-binary" : "model/gltf+json";
  reply->etag = p.etag;
  reply->vertex_count = vertex_count;
  reply->triangle_count = triangle_count;
  reply->model_id = model.id;
  reply->skipped = p.skipped;
  trim_slack(reply->body);  // encoders grow their output: keep little slack in the cache
  reply->solve_ms = solve_ms;
  reply->build_ms = ms_since(started);
  return std::shared_ptr<const MeshReply>(std::move(reply));
}

// An avatar rig's JSON: per mesh and target its accessors (sparse ones name three views), views
// and name; measured 0.2 MB for the default 62-target rig of ict-hifi.
size_t avatar_json_bound(const PreparedRig& p) {
  const size_t parts = p.model->avatar ? p.model->avatar->parts.size() + 1 : 1;
  // A profile's skeleton and VRM document: 96 KiB more at most.
  return 65536 + (p.profile ? 98304 : 0) + parts * p.plan.targets.size() * 832;
}

// Every target's morph data exists whole once (the writer frees each as it copies it into
// the buffer): measured 22.3 MiB for ict-hifi's 58 targets with normals at the default grid
// (a 19.1 MB glb), plain or meshopt. glTF JSON adds the base64 text and its dump.
size_t rig_build_bound(const PreparedRig& p) {
  const size_t v = grid_size(p.model->model, p.resolution).vertices();
  if (p.options.part == MeshPart::kAvatar) {
    // The body (written into one reservation of at most this, never copied), and while each
    // target is made: the face's solve, its delta and mesh at weight 1, the posed avatar and one
    // part's dense deltas. glTF JSON holds the buffer beside its base64 text and the dump.
    const size_t body = rig_body_bound(p);
    const size_t work = v * kAvatarRigFaceBytesPerVertex + p.model->avatar->vertex_count() * kAvatarRigPartBytesPerVertex;
    const size_t out = p.options.binary ? body : p.avatar_buffer_bytes + 2 * body;
    return (size_t(2) << 20) + work + out;
  }
  const size_t per_target = p.options.normals ? 26 : 13;
  const size_t bytes = v * (150 + p.plan.targets.size() * per_target);
  return (size_t(2) << 20) + (p.options.binary ? bytes : bytes * 3);
}

// 19.1 MB measured for the default rig (ict-hifi, 58 targets with normals, 13,252 vertices):
// 1,441 B a vertex, against 64 + 58 x 24 = 1,456 here, plus 1 MiB for the JSON and animations.
size_t rig_body_bound(const PreparedRig& p) {
  const size_t v = grid_size(p.model->model, p.resolution).vertices();
  if (p.options.part == MeshPart::kAvatar) {
    const size_t json = avatar_json_bound(p);
    return p.options.binary ? p.avatar_buffer_bytes + json : p.avatar_buffer_bytes / 3 * 4 + 4 + json;
  }
  const size_t per_target = p.options.normals ? 24 : 12;
  const size_t glb = v * (64 + p.plan.targets.size() * per_target) + (size_t(1) << 20);
  return p.options.binary ? glb : glb / 3 * 4 + 4;
}

size_t rig_gzip_bound(const PreparedRig& p) {
  const size_t body = rig_body_bound(p);
  return std::max(rig_build_bound(p), body + size_t(double(body) * kRigGzipRatio) + kGzipStateBytes);
}

Expected<std::shared_ptr<const MeshReply>> FaceService::render_rig(const PreparedRig& p, bool* cache_hit) {
  return cached_or_built(p.canonical, true, cache_hit, [&] { return build_rig_reply(p); });
}

std::shared_ptr<const MeshReply> FaceService::ready_reply(const std::string& key) {
  if (auto hit = replies_.get(key)) return hit;
  std::lock_guard<std::mutex> lock(shared_->inflight_mutex);
  auto it = shared_->inflight.find(key);
  if (it == shared_->inflight.end()) return nullptr;
  return it->second.lock();
}

void FaceService::remember(const std::string& key, const std::shared_ptr<const MeshReply>& reply) {
  std::lock_guard<std::mutex> lock(shared_->inflight_mutex);
  auto& map = shared_->inflight;
  if (map.size() >= 64) {
    for (auto it = map.begin(); it != map.end();) it = it->second.expired() ? map.erase(it) : std::next(it);
  }
  map[key] = reply;
}

std::shared_ptr<const MeshReply> FaceService::ready_rig(const PreparedRig& p, bool gzip) {
  auto ready = ready_reply(gzip ? p.canonical + " content-encoding=gzip" : p.canonical);
  if (ready) ++hits_;
  return ready;
}

Expected<std::shared_ptr<const MeshReply>> FaceService::render_rig_gzip(const PreparedRig& p, bool* cache_hit) {
  const std::string key = p.canonical + " content-encoding=gzip";
  if (auto hit = ready_reply(key)) {
    ++hits_;
    if (cache_hit) *cache_hit = true;
    return hit;
  }
  PDEFACE_ASSIGN_OR_RETURN(const std::shared_ptr<const MeshReply> plain, render_rig(p, cache_hit));
  const MeshReply& r = *plain;
  auto reply = std::make_shared<MeshReply>();
  {
    // zlib's state and the output (at most kRigGzipRatio x the body) come on top of the plain
    // body, inside the route's work reservation (rig_gzip_bound). A body that would not
    // compress that far comes back plain (no encode_name "gzip"): the route streams its gzip.
    const auto started = SteadyClock::now();
    auto z = gzip_bytes(r.body, 6, size_t(double(r.body.size()) * kRigGzipRatio));
    if (!z && z.status().code() == StatusCode::kOutOfRange) return plain;
    if (!z) return z.status();
    reply->body = std::move(z).value();
    reply->encode_ms = ms_since(started);
    reply->encode_name = "gzip";
  }
  after_build();
  reply->content_type = r.content_type;
  reply->etag = r.etag;
  reply->vertex_count = r.vertex_count;
  reply->triangle_count = r.triangle_count;
  reply->model_id = r.model_id;
  reply->skipped = r.skipped;
  reply->solve_ms = r.solve_ms;
  reply->build_ms = r.build_ms + reply->encode_ms;
  std::shared_ptr<const MeshReply> held = std::move(reply);
  replies_.put(key, held, held->held_bytes() + key.capacity());
  remember(key, held);
  return held;
}

}  // namespace pdeface::server
