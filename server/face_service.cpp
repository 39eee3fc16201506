#include "server/face_service.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include <fcntl.h>
#include <unistd.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "core/action_units.h"
#include "core/model_facts.h"
#include "core/obj_writer.h"
#include "server/sha256.h"
#include "server/stopwatch.h"

namespace pdeface::server {

namespace {

// Returns the allocator's free pages to the system (glibc: every arena, pages in the middle
// of the heap included); a no-op elsewhere.
void release_free_memory() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
}

// This process's resident set in bytes (/proc/self/statm), 0 where that cannot be read.
size_t resident_bytes() {
  const int fd = ::open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  char buf[128];
  const ssize_t n = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (n <= 0) return 0;
  buf[n] = '\0';
  unsigned long size = 0, resident = 0;
  if (std::sscanf(buf, "%lu %lu", &size, &resident) != 2) return 0;
  return size_t(resident) * size_t(::sysconf(_SC_PAGESIZE));
}

using ojson = nlohmann::ordered_json;

std::string format_weight(double w) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", w);
  return buf;
}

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
  const size_t rows = size_t(m.patch_count()) * size_t(r.u_per_patch) + 1 + m.splits.size();
  const size_t k = size_t(m.coefficient_count());
  const size_t tables = (2 * (size_t(r.u_per_patch) + 1) * (size_t(m.modes) + 1) * 4 + 3 * size_t(r.v_samples) * k) *
                        sizeof(double);
  const size_t uv = m.uv.size() ? rows * size_t(r.v_samples) * 2 * sizeof(double) : 0;
  return tables + in_memory_bytes(m) + uv;
}

ojson openings_json(const std::vector<MeshOpening>& openings) {
  ojson out = ojson::array();
  for (const MeshOpening& o : openings) {
    out.push_back({{"name", o.name}, {"curve", o.curve}, {"upper_row", o.upper_row},
                   {"columns", {o.first_column, o.last_column}}});
  }
  return out;
}

ojson resolution_json(const Resolution& r) { return {{"u_per_patch", r.u_per_patch}, {"v_samples", r.v_samples}}; }

ojson named_json(const std::map<std::string, double>& named) {
  ojson o = ojson::object();
  for (const auto& [k, v] : named) o[k] = v;
  return o;
}

}  // namespace

FaceService::FaceService(ModelRegistry registry, ServiceOptions options)
    : registry_(std::move(registry)),
      options_(options),
      bases_(options.basis_cache_bytes),
      replies_(options.reply_cache_bytes),
      trim_thread_([this] { trimmer(); }) {}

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
  return s;
}

Expected<PreparedRequest> FaceService::prepare(const SynthesisRequest& req) const {
  PreparedRequest p;
  if (req.model.empty()) {
    p.model = registry_.models().front();
  } else {
    for (const auto& m : registry_.models()) {
      if (m->model.id == req.model) p.model = m;
    }
    if (!p.model) return not_found("unknown model '" + req.model.substr(0, 64) + "' (see /v1/models)", "model");
  }
  const FaceModel& model = p.model->model;
  auto resolved = resolve_request(model, req.face);
  if (!resolved) return resolved.status();
  if (req.face.aus.size() > 1) {
    // Explicit AUs naming one descriptor more than once ("AU12:1,AU12:1", "AU12,12", "AU12,L12")
    // add up: each weight is in [0, 1], so must their sum be (a sum of 128 made a face 1.9 m
    // wide). An expression's AUs may still add to them, as documented.
    FaceRequest explicit_only;
    explicit_only.aus = req.face.aus;
    auto sums = resolve_request(model, explicit_only);
    if (!sums) return sums.status();
    for (const auto& [name, w] : sums->named) {
      if (w > kMaxWeight + 1e-9 || w < kMinWeight - 1e-9) {
        char total[32];
        std::snprintf(total, sizeof total, "%g", w);
        return out_of_range("the AUs given for " + name + " add up to " + total + "; the sum must be in [0, 1]",
                            "aus." + name);
      }
    }
  }
  p.resolved = std::move(resolved).value();
  p.resolution = req.resolution.value_or(Resolution{});
  PDEFACE_RETURN_IF_ERROR(validate_resolution(p.resolution, model.patch_count()));
  p.format = req.format;
  p.draco = req.draco && req.format != MeshFormat::kObj;
  p.draco_options = req.draco_options;
  if (p.draco) PDEFACE_RETURN_IF_ERROR(validate_draco_options(p.draco_options));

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
  c += " weights=";
  for (const auto& [name, w] : p.resolved.named) c += name + ":" + format_weight(w) + ";";
  p.canonical = std::move(c);
  p.etag = "\"" + sha256_hex(p.canonical).substr(0, 32) + "\"";
  return p;
}

void FaceService::after_build() {
  {
    std::lock_guard<std::mutex> lock(trim_mutex_);
    trim_due_ = true;
  }
  trim_wake_.notify_one();
}

void FaceService::trimmer() {
  // A build's temporaries (samples, mesh, Draco's buffers: a few MB) are freed around the
  // replies the cache keeps, so the heap cannot shrink from its top and fragments: without
  // trimming, 90 sequential uncached faces left ~35 MB of free but resident memory. Trimming
  // after every few builds kept that down but made the next build fault its working set back
  // in (0.6 ms of a 9 ms uncached request, measured with pdeface_server_bench). So the free
  // pages go back only when the resident set has grown kTrimSlack past the lowest it has been
  // since the last trim: the working set stays warm and the free-but-resident part stays under the slack.
  constexpr size_t kTrimSlack = size_t(4) << 20;
  size_t floor = resident_bytes();
  std::unique_lock<std::mutex> lock(trim_mutex_);
  for (;;) {
    trim_wake_.wait(lock, [&] { return trim_due_ || trim_stop_; });
    if (trim_stop_) return;
    trim_due_ = false;
    lock.unlock();
    const size_t now = resident_bytes();
    if (now == 0 || now > floor + kTrimSlack) {  // 0: no /proc, trim every time
      release_free_memory();
      floor = resident_bytes();
      trims_.fetch_add(1, std::memory_order_relaxed);
    } else {
      floor = std::min(floor, now);  // memory given back meanwhile (evictions, a reload) lowers it
    }
    lock.lock();
  }
}

FaceService::~FaceService() {
  {
    std::lock_guard<std::mutex> lock(trim_mutex_);
    trim_stop_ = true;
  }
  trim_wake_.notify_one();
  if (trim_thread_.joinable()) trim_thread_.join();
}

size_t grid_vertex_count(const FaceModel& model, const Resolution& r) {
  return size_t(std::max(1, model.patch_count() * r.u_per_patch + 1 + int(model.splits.size()))) *
         size_t(std::max(1, r.v_samples));
}

// Measured on the bundled ict-hifi (13,213 vertices at the default grid, 52,706 at 24 x 146):
// Draco glb 5.7 / 19.9 MiB, plain glb 3.1 / 11.8, OBJ 4.4 / 19.2 (bench/request_peaks.py).
size_t mesh_build_bound(const PreparedRequest& p) {
  const size_t v = grid_vertex_count(p.model->model, p.resolution);
  size_t per_vertex = 400;                                       // Draco: the encoder's buffers
  if (p.format == MeshFormat::kObj) per_vertex = 380;           // text, reserved once
  else if (p.format == MeshFormat::kGltf) per_vertex = p.draco ? 420 : 320;  // base64 as well
  else if (!p.draco) per_vertex = 230;
  return (size_t(2) << 20) + v * per_vertex;
}

size_t mesh_reply_bound(const PreparedRequest& p) {
  const size_t v = grid_vertex_count(p.model->model, p.resolution);
  if (p.format == MeshFormat::kObj) return 4096 + v * 230;
  if (p.draco) return 65536 + v * 16;
  return 65536 + v * (p.format == MeshFormat::kGltf ? 66 : 48);
}

Expected<std::shared_ptr<const MeshReply>> FaceService::render(const PreparedRequest& p, bool* cache_hit) {
  if (auto hit = replies_.get(p.canonical)) {
    ++hits_;
    if (cache_hit) *cache_hit = true;
    if (hit->skipped == p.resolved.skipped) return hit;
    // Same bytes, another note on skipped expression AUs.
    auto copy = std::make_shared<MeshReply>(*hit);
    copy->skipped = p.resolved.skipped;
    return std::shared_ptr<const MeshReply>(std::move(copy));
  }
  ++misses_;
  if (cache_hit) *cache_hit = false;
  Expected<std::shared_ptr<const MeshReply>> reply = build(p);
  after_build();
  if (!reply) return reply.status();
  replies_.put(p.canonical, *reply, (*reply)->held_bytes() + p.canonical.capacity());
  return reply;
}

Expected<std::shared_ptr<const MeshReply>> FaceService::synthesize(const SynthesisRequest& request, bool* cache_hit) {
  auto p = prepare(request);
  if (!p) return p.status();
  return render(*p, cache_hit);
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
  auto basis = basis_for(*p.model, p.resolution);
  if (!basis) return basis.status();
  SurfaceSamples samples;
  if (*basis) {
    samples = (*basis)->evaluate(p.resolved.weights);
  } else {
    auto solved = solve_surface(model, compose(model, p.resolved.weights), p.resolution);
    if (!solved) return solved.status();
    samples = std::move(solved).value();
  }
  const Mesh mesh = build_mesh(samples, model.metres_per_unit(), p.resolution.u_per_patch);

  auto reply = std::make_shared<MeshReply>();
  reply->solve_ms = ms_since(started);
  reply->vertex_count = mesh.vertex_count();
  reply->triangle_count = mesh.triangle_count();
  reply->etag = p.etag;
  reply->model_id = model.id;
  reply->skipped = p.resolved.skipped;
  if (p.format == MeshFormat::kObj) {
    std::string header = "pdeface: model " + model.id + ", resolution " + std::to_string(p.resolution.u_per_patch) +
                         "x" + std::to_string(p.resolution.v_samples) + ", weights";
    for (const auto& [name, w] : p.resolved.named) header += " " + name + "=" + format_weight(w);
    if (p.resolved.named.empty()) header += " none (neutral)";
    reply->body = write_obj(mesh, header);
    reply->content_type = "text/plain; charset=utf-8";
  } else {
    GltfOptions o;
    o.binary = p.format == MeshFormat::kGlb;
    o.draco = p.draco;
    o.draco_options = p.draco_options;
    // Only what the canonical request determines goes in the bytes (ETags name them).
    o.extras = {{"pdeface",
                 {{"model", model.id}, {"aus", named_json(p.resolved.named)}, {"resolution", resolution_json(p.resolution)}}}};
    if (!model.splits.empty()) o.extras["pdeface"]["openings"] = openings_json(mesh_openings(model, samples));
    std::string bitstream;
    if (o.draco) {
      // Encoded here rather than inside write_gltf, to time the Draco encode on its own.
      const auto encode_started = SteadyClock::now();
      auto encoded = encode_draco(mesh, o.draco_options);
      if (!encoded) return Status(StatusCode::kInternal, "Draco encoding failed: " + encoded.status().message());
      reply->encode_ms = ms_since(encode_started);
      bitstream = std::move(encoded).value();
      o.draco_bitstream = &bitstream;
    }
    auto bytes = write_gltf(mesh, o);
    if (!bytes) return Status(StatusCode::kInternal, "glTF encoding failed: " + bytes.status().message());
    reply->body = std::move(bytes).value();
    reply->content_type = o.binary ? "model/gltf-binary" : "model/gltf+json";
  }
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
  const LoadedModel* m = registry_.find(id);
  if (!m) return not_found("unknown model '" + id.substr(0, 64) + "' (see /v1/models)", "id");
  ojson facts = model_facts(m->model, m->file_bytes);
  facts["default"] = m == &registry_.default_model();
  facts["synthetic"] = m->synthetic;
  facts["file"] = m->synthetic ? ojson(nullptr) : ojson(std::filesystem::path(m->origin).filename().string());
  facts["checksum_sha256"] = m->checksum;
  facts["default_resolution"] = resolution_json(Resolution{});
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
    ojson models = ojson::array();
    for (const auto& lm : registry_.models()) {
      const FaceModel& m = lm->model;
      ojson descriptors = ojson::array();
      size_t descriptor_bytes = 0;
      for (const Descriptor& d : m.descriptors) {
        const size_t b = size_t(d.delta.size()) * sizeof(double) + d.rows.size() * sizeof(int);
        descriptor_bytes += b;
        descriptors.push_back({{"name", d.name}, {"curves", d.rows.size()}, {"bytes", b}});
      }
      const size_t neutral_bytes = size_t(m.neutral.size()) * sizeof(double);
      ojson face = {{"expression", "happy"}, {"expression_weight", 1.0}, {"resolution", resolution_json(Resolution{})}};
      SynthesisRequest req;
      req.model = m.id;
      req.face.expression = "happy";
      size_t sizes[3] = {0, 0, 0};
      const MeshFormat formats[3] = {MeshFormat::kObj, MeshFormat::kGlb, MeshFormat::kGlb};
      const bool draco[3] = {false, false, true};
      for (int i = 0; i < 3; ++i) {
        req.format = formats[i];
        req.draco = draco[i];
        auto p = prepare(req);
        if (!p) continue;
        auto r = build(*p);  // not through the cache: storage figures must not evict replies
        if (!r) continue;
        sizes[i] = (*r)->body.size();
        face["vertices"] = (*r)->vertex_count;
        face["triangles"] = (*r)->triangle_count;
      }
      face["obj_bytes"] = sizes[0];
      face["glb_bytes"] = sizes[1];
      face["draco_glb_bytes"] = sizes[2];
      auto ratio = [](size_t a, size_t b) { return b ? double(a) / double(b) : 0.0; };
      const size_t total = in_memory_bytes(m);
      models.push_back(
          {{"model", m.id},
           {"synthetic", lm->synthetic},
           {"in_memory",
            {{"neutral_bytes", neutral_bytes},
             {"uv_bytes", size_t(m.uv.size()) * sizeof(double)},
             {"descriptors_bytes", descriptor_bytes},
             {"total_bytes", total},
             {"descriptors", std::move(descriptors)}}},
           {"pdef_file_bytes", lm->file_bytes},
           {"basis_bytes_default_resolution", default_bases_.at(m.id)->bytes()},
           {"face", std::move(face)},
           {"ratios",
            {{"obj_per_pdef_file", ratio(sizes[0], lm->file_bytes)},
             {"glb_per_pdef_file", ratio(sizes[1], lm->file_bytes)},
             {"draco_glb_per_pdef_file", ratio(sizes[2], lm->file_bytes)},
             {"obj_per_draco_glb", ratio(sizes[0], sizes[2])},
             {"glb_per_draco_glb", ratio(sizes[1], sizes[2])},
             {"obj_per_neutral_in_memory", ratio(sizes[0], neutral_bytes)}}}});
    }
    storage_ = {{"units", "bytes"},
                {"models", std::move(models)},
                {"thesis",
                 {{"neutral_bytes", 93000},
                  {"mesh_bytes_min", 3000000},
                  {"mesh_bytes_max", 5000000},
                  {"note", "the thesis stores a neutral PDE face in about 93 KB against 3-5 MB per scanned mesh"}}}};
  });
  return storage_;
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
  s.allocator_trims = trims_.load(std::memory_order_relaxed);
  return s;
}

}  // namespace pdeface::server
