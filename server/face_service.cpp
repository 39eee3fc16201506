#include "server/face_service.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "core/model/action_units.h"
#include "core/formats/avatar_io.h"
#include "core/request/face_mesh.h"
#include "core/model/model_facts.h"
#include "core/request/wire_values.h"
#include "server/sha256.h"
#include "server/storage_report.h"
#include "server/stopwatch.h"

namespace pdeface::server {

namespace {

using ojson = nlohmann::ordered_json;

std::string basis_key(const LoadedModel& m, const Resolution& r) {
  return m.model.id + "@" + m.checksum + "/" + std::to_string(r.u_per_patch) + "x" + std::to_string(r.v_samples);
}

bool is_default(const Resolution& r) {
  const Resolution d;
  return r.u_per_patch == d.u_per_patch && r.v_samples == d.v_samples;
}

// Upper bound of FaceBasis::bytes(): the solver's tables, the model's coefficients and the
// neutral's texture coordinates on the grid.
size_t basis_bytes_bound(const FaceModel& m, const Resolution& r) {
  const size_t rows = grid_size(m, r).rows;
  const size_t k = size_t(m.coefficient_count());
  const size_t tables = (2 * (size_t(r.u_per_patch) + 1) * (size_t(m.modes) + 1) * 4 + 3 * size_t(r.v_samples) * k) *
                        sizeof(double);
  const size_t uv = m.uv.size() ? rows * size_t(r.v_samples) * 2 * sizeof(double) : 0;
  return tables + in_memory_bytes(m) + uv;
}

ojson resolution_json(const Resolution& r) { return {{"u_per_patch", r.u_per_patch}, {"v_samples", r.v_samples}}; }

}  // namespace

namespace {
std::shared_ptr<ServiceShared> shared_or_own(const ServiceOptions& o) {
  return o.shared ? o.shared : std::make_shared<ServiceShared>(o.reply_cache_bytes, o.basis_cache_bytes);
}
}  // namespace

FaceService::FaceService(ModelRegistry registry, ServiceOptions options)
    : registry_(std::move(registry)),
      options_(options),
      shared_(shared_or_own(options)),
      bases_(shared_->bases),
      building_mutex_(shared_->building_mutex),
      building_done_(shared_->building_done),
      building_(shared_->building),
      replies_(shared_->replies),
      hits_(shared_->hits),
      misses_(shared_->misses),
      trimmer_(shared_->trimmer) {
  options_.shared.reset();  // held once, in shared_
}

size_t FaceService::generation_bytes() const {
  size_t bytes = 0;
  for (const auto& m : registry_.models()) {
    bytes += in_memory_bytes(m->model) + m->pdef.capacity() + (m->avatar ? m->avatar->held_bytes() : 0);
  }
  for (const auto& [_, b] : default_bases_) bytes += b->bytes();
  return bytes;
}

Expected<std::unique_ptr<FaceService>> FaceService::create(ModelRegistry registry, ServiceOptions options) {
  if (registry.empty()) return invalid_argument("no models to serve", "--model");
  std::unique_ptr<FaceService> s(new FaceService(std::move(registry), options));
  for (const auto& m : s->registry_.models()) {
    auto basis = FaceBasis::create(m->model, Resolution{});
    if (!basis) {
      return Status(basis.status().code(), "model '" + m->model.id + "': " + basis.status().message(),
                    basis.status().field());
    }
    s->default_bases_[m->model.id] = std::make_shared<const FaceBasis>(std::move(basis).value());
  }
  // Avatar rigs' sizes at the default resolution, for their memory bounds (about 0.3 s a model).
  for (const auto& m : s->registry_.models()) {
    if (!m->avatar) continue;
    auto sizes = measure_avatar_rig(m->model, *m->avatar, Resolution{}, s->default_bases_.at(m->model.id).get());
    if (!sizes) {
      return Status(sizes.status().code(), "model '" + m->model.id + "' avatar: " + sizes.status().message(), "avatar");
    }
    s->avatar_rig_sizes_[m->model.id] = std::move(sizes).value();
  }
  // The storage figures of models with avatars are made now, before any request: their avatar
  // encodings are built outside the work budget, so not while requests are in flight.
  bool avatars = false;
  for (const auto& m : s->registry_.models()) avatars = avatars || m->avatar != nullptr;
  if (avatars) s->storage_json();
  return s;
}

Expected<PreparedRequest> FaceService::prepare(const SynthesisRequest& req) const {
  PreparedRequest p;
  PDEFACE_ASSIGN_OR_RETURN(p.model, registry_.find(req.model));
  const FaceModel& model = p.model->model;
  if (req.part == MeshPart::kAvatar && p.model->avatar) {
    // Gaze turns the avatar's eyes; a face-only request naming AU61 is refused (not a descriptor).
    PDEFACE_ASSIGN_OR_RETURN(const FaceRequest rest, take_gaze(req.face, &p.gaze));
    PDEFACE_ASSIGN_OR_RETURN(p.resolved, resolve_face(model, rest));
  } else {
    PDEFACE_ASSIGN_OR_RETURN(p.resolved, resolve_face(model, req.face));
  }
  p.resolution = req.resolution.value_or(Resolution{});
  PDEFACE_RETURN_IF_ERROR(validate_resolution(p.resolution, model));
  p.format = req.format;
  p.draco = req.draco && req.format != MeshFormat::kObj;
  p.draco_options = req.draco_options;
  if (p.draco) PDEFACE_RETURN_IF_ERROR(validate_draco_options(p.draco_options));
  p.part = req.part;
  if (p.part == MeshPart::kAvatar && !p.model->avatar) {
    return not_found("model '" + model.id + "' has no avatar (no " + model.id +
                         ".avatar beside its file): ask for part face", "part");
  }

  std::string c = "pdeface/v1 model=" + model.id + " sha256=" + p.model->checksum +
                  " resolution=" + std::to_string(p.resolution.u_per_patch) + "x" +
                  std::to_string(p.resolution.v_samples) + " format=" + mesh_format_name(p.format) +
                  " compression=" + (p.draco ? "draco" : "none");
  if (p.draco) {
    const DracoOptions& o = p.draco_options;
    c += " draco=" + std::to_string(o.position_bits) + "," + std::to_string(o.normal_bits) + "," +
         std::to_string(o.texcoord_bits) + "," + std::to_string(o.speed) + "," +
         normal_prediction_name(o.normal_prediction);
  }
  // Face replies keep the canonical form (and ETags) they had before parts existed.
  if (p.part == MeshPart::kAvatar) c += " part=avatar avatar_sha256=" + p.model->avatar_checksum;
  if (!p.gaze.zero()) c += " gaze=" + gaze_key(p.gaze);
  c += " weights=";
  c += weights_text(p.resolved.named, "", ':', ";");
  p.canonical = std::move(c);
  p.etag = "\"" + sha256_hex(p.canonical).substr(0, 32) + "\"";
  return p;
}

// Measured on the bundled ict-hifi (13,213 vertices at the default grid, 52,706 at 24 x 146):
// Draco glb 5.7 / 19.9 MiB, plain glb 3.1 / 11.8, OBJ 4.4 / 19.2 (bench/request_peaks.py).
// An avatar adds its parts (the face's boundary copies are under 4 x the grid's side).
size_t avatar_vertex_count(const PreparedRequest& p) {
  if (p.part != MeshPart::kAvatar || !p.model->avatar) return 0;
  const GridSize grid = grid_size(p.model->model, p.resolution);
  return p.model->avatar->vertex_count() + 2 * grid.cols + 2 * grid.rows;
}

size_t mesh_build_bound(const PreparedRequest& p) {
  const size_t v = grid_size(p.model->model, p.resolution).vertices() + avatar_vertex_count(p);
  return encode_work_bound(v, p.format, p.draco);
}

size_t mesh_reply_bound(const PreparedRequest& p) {
  const size_t v = grid_size(p.model->model, p.resolution).vertices() + avatar_vertex_count(p);
  return encoded_bytes_bound(v, p.format, p.draco);
}

Expected<std::shared_ptr<const MeshReply>> FaceService::render(const PreparedRequest& p, bool* cache_hit) {
  PDEFACE_ASSIGN_OR_RETURN(std::shared_ptr<const MeshReply> reply,
                           cached_or_built(p.canonical, false, cache_hit, [&] { return build(p); }));
  if (reply->skipped == p.resolved.skipped) return reply;
  // Same bytes, another note on skipped expression AUs.
  auto copy = std::make_shared<MeshReply>(*reply);
  copy->skipped = p.resolved.skipped;
  return std::shared_ptr<const MeshReply>(std::move(copy));
}

size_t FaceService::avatar_file_bound(const LoadedModel& m) {
  return m.avatar ? m.avatar->held_bytes() + 3 * m.avatar_file_bytes + 65536 : 0;
}

Expected<std::shared_ptr<const MeshReply>> FaceService::avatar_file(const LoadedModel& m, bool* cache_hit) {
  if (!m.avatar) {
    return not_found("model '" + m.model.id + "' has no avatar (no " + m.model.id + ".avatar beside its file)", "id");
  }
  const std::string key = "avatar-file " + m.model.id + " " + m.avatar_checksum;
  return cached_or_built(key, false, cache_hit, [&]() -> Expected<std::shared_ptr<const MeshReply>> {
    // No Server-Timing (build_ms 0): the encode is once per model, not a solve.
    auto bytes = save_avatar(*m.avatar);
    if (!bytes) return Status(StatusCode::kInternal, "avatar file encoding failed: " + bytes.status().message());
    auto reply = std::make_shared<MeshReply>();
    reply->body = std::move(bytes).value();
    reply->content_type = "application/octet-stream";
    reply->etag = "\"" + sha256_hex(reply->body) + "\"";
    reply->vertex_count = m.avatar->vertex_count();
    reply->triangle_count = m.avatar->triangle_count();
    reply->model_id = m.model.id;
    trim_slack(reply->body);
    return std::shared_ptr<const MeshReply>(std::move(reply));
  });
}

Expected<std::shared_ptr<const MeshReply>> FaceService::synthesize(const SynthesisRequest& request, bool* cache_hit) {
  PDEFACE_ASSIGN_OR_RETURN(const PreparedRequest p, prepare(request));
  return render(p, cache_hit);
}

Expected<std::shared_ptr<const FaceBasis>> FaceService::basis_for(const LoadedModel& m, const Resolution& r) {
  if (is_default(r)) return default_bases_.at(m.model.id);
  if (basis_bytes_bound(m.model, r) > options_.basis_cache_bytes / 2) return std::shared_ptr<const FaceBasis>();
  const std::string key = basis_key(m, r);
  {
    std::unique_lock<std::mutex> lock(building_mutex_);
    for (;;) {
      if (auto b = bases_.get(key)) return b;
      if (!building_.count(key)) break;
      building_done_.wait(lock);
    }
    building_[key] = true;
  }
  auto basis = FaceBasis::create(m.model, r);
  std::shared_ptr<const FaceBasis> out;
  if (basis) {
    out = std::make_shared<const FaceBasis>(std::move(basis).value());
    bases_.put(key, out, out->bytes());
  }
  {
    std::lock_guard<std::mutex> lock(building_mutex_);
    building_.erase(key);
  }
  building_done_.notify_all();
  if (!basis) return basis.status();
  return out;
}

Expected<std::shared_ptr<const MeshReply>> FaceService::build(const PreparedRequest& p) {
  const auto started = SteadyClock::now();
  const FaceModel& model = p.model->model;
  PDEFACE_ASSIGN_OR_RETURN(const std::shared_ptr<const FaceBasis> basis, basis_for(*p.model, p.resolution));
  PDEFACE_ASSIGN_OR_RETURN(const SurfaceSamples samples, solve_face(model, p.resolved.weights, p.resolution, basis.get()));
  const Mesh mesh = build_mesh(samples, model.metres_per_unit(), p.resolution.u_per_patch);

  auto reply = std::make_shared<MeshReply>();
  reply->solve_ms = ms_since(started);
  reply->vertex_count = mesh.vertex_count();
  reply->triangle_count = mesh.triangle_count();
  reply->etag = p.etag;
  reply->model_id = model.id;
  reply->skipped = p.resolved.skipped;
  FaceEncoding encoding;
  encoding.format = p.format;
  encoding.draco = p.draco;
  encoding.draco_options = p.draco_options;
  if (p.part == MeshPart::kAvatar) {
    size_t nv = 0, nt = 0;
    auto bytes = encode_avatar(model, *p.model->avatar, mesh, p.resolved.weights, p.resolved.named,
                               p.resolution, encoding, &nv, &nt, &p.gaze);
    if (!bytes) return Status(StatusCode::kInternal, "avatar encoding failed: " + bytes.status().message());
    reply->vertex_count = nv;
    reply->triangle_count = nt;
    reply->body = std::move(bytes).value();
    reply->content_type = mesh_content_type(p.format);
    trim_slack(reply->body);
    reply->build_ms = ms_since(started);
    return std::shared_ptr<const MeshReply>(std::move(reply));
  }
  encoding.draco_ms = &reply->encode_ms;
  auto bytes = encode_face(model, mesh, p.resolved.named, p.resolution, encoding);
  if (!bytes) return Status(StatusCode::kInternal, "glTF encoding failed: " + bytes.status().message());
  reply->body = std::move(bytes).value();
  reply->content_type = mesh_content_type(p.format);
  trim_slack(reply->body);  // encoders grow their output: keep little slack in the cache
  reply->build_ms = ms_since(started);
  return std::shared_ptr<const MeshReply>(std::move(reply));
}

ojson FaceService::models_json() const {
  ojson list = ojson::array();
  for (const auto& m : registry_.models()) list.push_back(*model_json(m->model.id));
  return {{"default", registry_.default_model().model.id}, {"models", std::move(list)}};
}

Expected<ojson> FaceService::model_json(const std::string& id) const {
  if (id.empty()) return not_found("unknown model '' (see /v1/models)", "id");
  PDEFACE_ASSIGN_OR_RETURN(const std::shared_ptr<const LoadedModel> m, registry_.find(id, "id"));
  ojson facts = model_facts(m->model, m->file_bytes);
  facts["default"] = m.get() == &registry_.default_model();
  facts["synthetic"] = m->synthetic;
  facts["file"] = m->synthetic ? ojson(nullptr) : ojson(std::filesystem::path(m->origin).filename().string());
  facts["checksum_sha256"] = m->checksum;
  facts["default_resolution"] = resolution_json(Resolution{});
  // The avatar (part=avatar on the mesh routes) and its companion file for local solves.
  ojson avatar = nullptr;
  if (m->avatar) {
    ojson parts = ojson::array();
    for (const AvatarPart& p : m->avatar->parts) parts.push_back(p.name);
    avatar = {{"file_bytes", m->avatar_file_bytes},
              {"file_sha256", m->avatar_checksum},
              {"file", "/v1/models/" + m->model.id + "/avatar"},
              {"parts", std::move(parts)}};
  }
  facts["avatar"] = std::move(avatar);
  return facts;
}

ojson FaceService::aus_json() const {
  // FACS catalogue order, then any AU numbers models carry that the catalogue lacks.
  std::map<int, std::map<std::string, std::vector<std::string>>> by_number;  // number -> model -> names
  for (const auto& m : registry_.models()) {
    for (const Descriptor& d : m->model.descriptors) {
      auto canonical = canonical_au_name(d.name, "");
      if (!canonical) continue;
      by_number[au_number(*canonical)][m->model.id].push_back(*canonical);
    }
  }
  auto entry = [&](int number, const FacsAu* facs) {
    ojson models = ojson::object();
    if (auto it = by_number.find(number); it != by_number.end()) {
      for (const auto& [id, names] : it->second) models[id] = names;
    }
    return ojson{{"au", "AU" + std::to_string(number)},
                 {"number", number},
                 {"facs_name", facs ? facs->name : ""},
                 {"region", facs ? (facs->upper_face ? "upper" : "lower") : ""},
                 {"models", std::move(models)}};
  };
  ojson aus = ojson::array();
  for (const FacsAu& a : facs_catalogue()) aus.push_back(entry(a.number, &a));
  for (const auto& [number, _] : by_number) {
    if (!find_facs(number)) aus.push_back(entry(number, nullptr));
  }
  ojson letters = ojson::object();
  for (const char* l : {"A", "B", "C", "D", "E"}) {
    double w = 0;
    intensity_letter_weight(l, &w);
    letters[l] = w;
  }
  return {{"aus", std::move(aus)},
          {"intensity_letters", std::move(letters)},
          {"weight_range", {kMinWeight, kMaxWeight}},
          {"naming",
           "AU12 or 12: both sides; L12 / R12 (or AU12L / AU12R): one side; ARKit-52 and ICT names "
           "(mouthSmileLeft, mouthSmile_L, browInnerUp, jawOpen) map through ICT's table, Left = the subject's left"}};
}

ojson FaceService::expressions_json() const {
  ojson list = ojson::array();
  for (const Expression& e : expressions()) {
    ojson aus = ojson::array();
    for (const ExpressionAu& a : e.aus) aus.push_back({{"au", a.au}, {"weight", a.weight}, {"main", a.main}});
    ojson models = ojson::object();
    for (const auto& m : registry_.models()) {
      ojson have = ojson::array(), missing = ojson::array();
      for (const ExpressionAu& a : e.aus) (m->model.find_descriptor(a.au) ? have : missing).push_back(a.au);
      models[m->model.id] = {{"available", std::move(have)}, {"missing", std::move(missing)}};
    }
    list.push_back({{"name", e.name}, {"source", e.source}, {"aus", std::move(aus)}, {"models", std::move(models)}});
  }
  return {{"expressions", std::move(list)}};
}

ojson FaceService::storage_json() {
  std::call_once(storage_once_, [this] {
    auto basis_bytes = [this](const std::string& id) { return default_bases_.at(id)->bytes(); };
    auto encode = [this](const std::string& id, MeshFormat format, bool draco, MeshPart part) -> Expected<EncodedFaceSize> {
      SynthesisRequest req;
      req.part = part;
      req.model = id;
      req.face.expression = "happy";
      req.format = format;
      req.draco = draco;
      PDEFACE_ASSIGN_OR_RETURN(const PreparedRequest p, prepare(req));
      // Not through the cache: storage figures must not evict replies.
      PDEFACE_ASSIGN_OR_RETURN(const std::shared_ptr<const MeshReply> r, build(p));
      return EncodedFaceSize{r->body.size(), r->vertex_count, r->triangle_count};
    };
    storage_ = storage_report(registry_, basis_bytes, encode);
    add_profile_sizes(storage_);
  });
  return storage_;
}

void FaceService::add_profile_sizes(ojson& report) const {
  // What GET /v1/avatar?profile= needs, from the bounds its route holds (not built here: each
  // is seconds of solving and about 11 MB); README gives the bytes measured.
  for (ojson& m : report["models"]) {
    if (m["avatar"].is_null()) continue;
    ojson profiles = ojson::object();
    for (AvatarProfile kind : {AvatarProfile::kTalkingHead, AvatarProfile::kVrm, AvatarProfile::kArkit}) {
      auto request = parse_avatar_query({{"profile", avatar_profile_name(kind)}, {"model", m["model"].get<std::string>()}});
      if (!request) continue;
      auto p = prepare_rig(*request);
      if (!p) continue;
      profiles[avatar_profile_name(kind)] = {{"targets", p->plan.targets.size()},
                                             {"glb_bytes_at_most", rig_body_bound(*p)},
                                             {"build_bytes_at_most", rig_build_bound(*p)}};
    }
    m["avatar"]["profiles"] = std::move(profiles);
  }
}

std::shared_ptr<const std::string> FaceService::document(const std::string& key,
                                                        const std::function<ojson()>& make) {
  {
    std::lock_guard<std::mutex> lock(documents_mutex_);
    if (auto it = documents_.find(key); it != documents_.end()) return it->second;
  }
  auto text = std::make_shared<const std::string>(make().dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
  std::lock_guard<std::mutex> lock(documents_mutex_);
  return documents_.emplace(key, std::move(text)).first->second;
}

CacheStats FaceService::cache_stats() const {
  CacheStats s;
  s.hits = hits_;
  s.misses = misses_;
  s.bytes = replies_.used_bytes();
  s.capacity_bytes = replies_.capacity_bytes();
  s.entries = replies_.size();
  s.evictions = replies_.evictions();
  s.bases = bases_.size() + default_bases_.size();
  s.basis_bytes = bases_.used_bytes();
  for (const auto& [_, b] : default_bases_) s.basis_bytes += b->bytes();
  s.allocator_trims = trimmer_.trims();
  return s;
}

}  // namespace pdeface::server
