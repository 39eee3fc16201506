// The service layer: everything the HTTP routes do, without HTTP. Holds the models, one
// FaceBasis per (model, resolution) — the default resolution's built at start-up and kept,
// others built on demand in a bounded LRU — and a bounded LRU of finished replies. Every
// reply is a deterministic function of its canonical request (so cached, fresh and
// concurrent replies are byte-identical, and the ETag names the bytes). Thread-safe.
#pragma once

#include <atomic>
#include <functional>
#include <condition_variable>
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/rig/avatar_rig.h"
#include "core/base/status.h"
#include "core/surface/tessellate.h"
#include "server/lru_cache.h"
#include "server/memory_trimmer.h"
#include "server/model_registry.h"
#include "server/rig_request.h"
#include "server/synthesis_request.h"

namespace pdeface::server {

struct ServiceShared;

struct ServiceOptions {
  // --cache-mb (default 10 MiB: about 170 Draco faces at the default resolution; part of the
  // server's memory bound, main.cpp memory_bound_bytes); 0 disables
  size_t reply_cache_bytes = 10u << 20;
  // Budget of the on-demand bases (other resolutions than the default; each is the solver's
  // tables, the model's coefficients and the grid's texture coordinates: well under 1 MB at
  // the default resolution). A resolution whose basis would need more than half of it is
  // solved directly instead (same bytes: the choice only saves time).
  size_t basis_cache_bytes = 4u << 20;
  // The server's caches and trimmer; null: the service makes its own from the sizes above.
  std::shared_ptr<ServiceShared> shared;
};


// Gives back a string's spare capacity when it is more than an eighth of its size (a copy:
// not for the writers' small reserve, which would double the peak of a large reply).
inline void trim_slack(std::string& s) {
  if (s.capacity() - s.size() > s.size() / 8) s.shrink_to_fit();
}

// A finished reply: the encoded mesh and what the HTTP headers need.
struct MeshReply {
  std::string body;
  std::string content_type;  // model/gltf-binary, model/gltf+json, text/plain; charset=utf-8
  std::string etag;          // quoted strong ETag: "\"<32 hex>\""
  size_t vertex_count = 0;
  size_t triangle_count = 0;
  std::string model_id;
  std::vector<std::string> skipped;  // expression AUs the model lacks (not in the bytes)
  // How long building it took, milliseconds (sent as Server-Timing on the miss): the surface
  // (basis, solve, normals), the Draco encode alone (0 without Draco), the whole build.
  double solve_ms = 0, encode_ms = 0, build_ms = 0;
  const char* encode_name = "draco";  // Server-Timing's name of encode_ms ("gzip" for a gzipped rig)
  // What the reply holds in memory (allocated capacities, not sizes): the cache counts this.
  size_t held_bytes() const {
    size_t n = sizeof(MeshReply) + body.capacity() + content_type.capacity() + etag.capacity() + model_id.capacity();
    for (const std::string& s : skipped) n += sizeof(s) + s.capacity();
    return n;
  }
};

// What every generation of models shares, owned by the server and not by a FaceService: the
// reply cache, the on-demand bases (their keys name the model's checksum, so a reloaded model
// finds its own entries and a replaced one's age out), the builders' single-flight table, the
// hit counters and the allocator trimmer. A reload adds a generation's models and default
// bases, never a second cache.
struct ServiceShared {
  ServiceShared(size_t reply_cache_bytes, size_t basis_cache_bytes)
      : bases(basis_cache_bytes), replies(reply_cache_bytes) {}
  LruCache<FaceBasis> bases;
  std::mutex building_mutex;
  std::condition_variable building_done;
  std::map<std::string, bool> building;  // basis keys being built now (one builder per key)
  LruCache<MeshReply> replies;
  std::atomic<uint64_t> hits{0}, misses{0};
  // Replies being sent now that the cache does not hold (too large for it, or evicted),
  // by cache key: a request for the same bytes takes them instead of building a copy.
  std::mutex inflight_mutex;
  std::map<std::string, std::weak_ptr<const MeshReply>> inflight;
  MemoryTrimmer trimmer;
};

// A request resolved against its model: what the reply will be, before building it.
struct PreparedRequest {
  std::shared_ptr<const LoadedModel> model;
  ResolvedRequest resolved;
  Resolution resolution;
  MeshFormat format = MeshFormat::kGlb;
  bool draco = true;
  DracoOptions draco_options;
  MeshPart part = MeshPart::kFace;  // kAvatar: the model has an avatar (checked by prepare)
  Gaze gaze;                        // kAvatar: AU61-AU64 / eyeLook* of the request (core/model/gaze.h)
  // Canonical form: model id and checksum, resolution, format, compression (and Draco
  // options when compressed), resolved weights sorted by descriptor name. The cache key.
  std::string canonical;
  std::string etag;  // from `canonical`
};

// A rig or animation request resolved against its model (server/rig_service.cpp).
struct PreparedRig {
  std::shared_ptr<const LoadedModel> model;
  RigPlan plan;
  Resolution resolution;
  RigRequest options;                         // format, compression, normals, naming
  std::optional<WeightsAnimation> animation;  // POST /v1/animate only
  std::vector<std::string> skipped;           // keyframe AUs / ARKit shapes the model lacks
  std::string canonical;                      // the cache key; names every byte of the reply
  std::string etag;
  // options.part == kAvatar: at most the plain binary buffer's bytes (avatar_rig_buffer_bound),
  // exact lists (the default resolution, measured at start-up) or not.
  size_t avatar_buffer_bytes = 0;
  bool avatar_sizes_exact = false;
  // options.profile: the profile's targets (plan is its rig), shared with the writer's hooks.
  std::shared_ptr<const AvatarProfilePlan> profile;
};

// Upper bounds, in bytes, of the memory a request needs while it is built (samples, mesh,
// encoder buffers and the reply itself, with the basis of a new resolution) and of its reply,
// from its grid, format and targets. Calibrated against the resident-set growth of one
// request on a fresh server (bench/request_peaks.py, docs/BENCHMARKS.md (5)). The HTTP layer
// holds the larger of the two in its work budget before building and refuses a request
// whose bound exceeds the whole budget.
size_t mesh_build_bound(const PreparedRequest& p);
size_t mesh_reply_bound(const PreparedRequest& p);
size_t rig_build_bound(const PreparedRig& p);
// Avatar rigs: what building one target costs beside the body, per face vertex and per avatar
// vertex (calibrated in docs/BENCHMARKS.md (5)).
inline constexpr size_t kAvatarRigFaceBytesPerVertex = 300;
inline constexpr size_t kAvatarRigPartBytesPerVertex = 90;
// A rig's glb or glTF bytes at most (the base's positions, normals, UVs and indices, a
// position and a normal delta per target, the JSON; base64 for glTF).
size_t rig_body_bound(const PreparedRig& p);
// An avatar rig's JSON (accessors, views, names) at most.
size_t avatar_json_bound(const PreparedRig& p);
// A gzip-compressed rig kept in the reply cache holds its plain body beside the compressed
// copy (at most kRigGzipRatio of it: rigs compress to 0.39-0.51 at level 6; one that would
// not is streamed instead) and zlib's state: the larger of this and rig_build_bound. The
// HTTP layer streams the gzip (no copy) when this would not fit the whole budget.
inline constexpr double kRigGzipRatio = 0.7;
size_t rig_gzip_bound(const PreparedRig& p);

struct CacheStats {
  uint64_t hits = 0, misses = 0;
  size_t bytes = 0, capacity_bytes = 0, entries = 0, evictions = 0;
  size_t bases = 0, basis_bytes = 0;
  uint64_t allocator_trims = 0;  // times free heap pages went back to the system (MemoryTrimmer)
};

class FaceService {
 public:
  ~FaceService() = default;
  FaceService(const FaceService&) = delete;
  FaceService& operator=(const FaceService&) = delete;
  // Builds the default-resolution basis of every model. `registry` must not be empty.
  static Expected<std::unique_ptr<FaceService>> create(ModelRegistry registry, ServiceOptions options = {});

  // Resolves names and checks every value; errors name the field ("aus.AU99", "model",
  // "resolution.v_samples", "draco.speed", ...).
  Expected<PreparedRequest> prepare(const SynthesisRequest& request) const;
  // The mesh for a prepared request, from the reply cache or built now. `cache_hit` may be null.
  Expected<std::shared_ptr<const MeshReply>> render(const PreparedRequest& request, bool* cache_hit = nullptr);
  Expected<std::shared_ptr<const MeshReply>> synthesize(const SynthesisRequest& request, bool* cache_hit = nullptr);

  // Blendshape rigs and animations (GET /v1/rig, POST /v1/animate): resolved and checked
  // first (errors name the field), then built or taken from the reply cache.
  Expected<PreparedRig> prepare_rig(const RigRequest& request) const;
  Expected<PreparedRig> prepare_animation(const AnimateRequest& request) const;
  Expected<std::shared_ptr<const MeshReply>> render_rig(const PreparedRig& request, bool* cache_hit = nullptr);
  // The same reply gzip-compressed (body and nothing else changed), kept in the reply cache
  // beside the plain one: rigs are float arrays that gzip about halves (README).
  Expected<std::shared_ptr<const MeshReply>> render_rig_gzip(const PreparedRig& request, bool* cache_hit = nullptr);
  // The rig's reply when it exists already (in the cache, or being sent to another client),
  // without building anything: the route then reserves no build memory for it.
  std::shared_ptr<const MeshReply> ready_rig(const PreparedRig& request, bool gzip);

  // The model's avatar companion file (GET /v1/models/{id}/avatar, the page's local avatar):
  // core's save_avatar of the avatar the server poses, which is the file's own bytes for the
  // files `pdeface avatar` writes (tests/core_avatar_test.cpp), so it loads to exactly the
  // numbers served. Encoded on first use and kept in the reply cache (no second copy is held
  // beside the model: the memory bound counts the cache). etag: the bytes' quoted SHA-256.
  // not_found naming `id` when the model has no avatar.
  Expected<std::shared_ptr<const MeshReply>> avatar_file(const LoadedModel& model, bool* cache_hit = nullptr);
  // Working memory of avatar_file's encode, at most (the quantized payload, its deflated copy).
  static size_t avatar_file_bound(const LoadedModel& model);

  const ModelRegistry& registry() const { return registry_; }

  // JSON documents of the read-only routes (shapes in proto/openapi.yaml).
  nlohmann::ordered_json models_json() const;                    // {"default", "models": [...]}
  Expected<nlohmann::ordered_json> model_json(const std::string& id) const;
  nlohmann::ordered_json aus_json() const;
  nlohmann::ordered_json expressions_json() const;
  // Computed on first use (three encodings of one face per model), then kept.
  nlohmann::ordered_json storage_json();

  CacheStats cache_stats() const;

  // The text of a read-only JSON document of this service ("models", "aus", ...), made by
  // `make` on first use and kept: a service's documents never change, and replies share the
  // one copy instead of building a parse tree and a body per request. Keys must be few.
  std::shared_ptr<const std::string> document(const std::string& key, const std::function<nlohmann::ordered_json()>& make);
  // Wakes the allocator trimmer (after a large reply was written, not only after builds).
  void note_released() { trimmer_.note_released(); }
  // This generation's own memory: its models (coefficients, kept .pdef bytes, avatars) and
  // default bases; what a reload reserves for the next one (server/model_reload.h).
  size_t generation_bytes() const;
  const std::shared_ptr<ServiceShared>& shared() const { return shared_; }

 private:
  FaceService(ModelRegistry registry, ServiceOptions options);
  // nullptr: solve this resolution directly (its basis would be over budget).
  Expected<std::shared_ptr<const FaceBasis>> basis_for(const LoadedModel& model, const Resolution& resolution);
  Expected<std::shared_ptr<const MeshReply>> build(const PreparedRequest& request);
  Expected<std::shared_ptr<const MeshReply>> build_rig_reply(const PreparedRig& request) const;
  // Adds avatar.profiles (GET /v1/avatar's targets and byte bounds) to a storage report.
  void add_profile_sizes(nlohmann::ordered_json& report) const;
  // Sets p.avatar_buffer_bytes and p.avatar_sizes_exact for an avatar rig (nothing for a face's).
  void size_avatar_rig(PreparedRig& p) const;
  std::shared_ptr<const MeshReply> ready_reply(const std::string& key);
  void remember(const std::string& key, const std::shared_ptr<const MeshReply>& reply);
  // The one cache-or-build of every reply: the reply under `key` when the cache holds it
  // (with `inflight`, also one being sent now that the cache does not hold), else build()'s,
  // put in the cache (and, with `inflight`, remembered while it is sent). Counts the hit or
  // miss and tells *cache_hit.
  template <typename Build>
  Expected<std::shared_ptr<const MeshReply>> cached_or_built(const std::string& key, bool inflight, bool* cache_hit,
                                                             Build&& build);

  ModelRegistry registry_;
  ServiceOptions options_;
  std::map<std::string, std::shared_ptr<const FaceBasis>> default_bases_;  // by model id, immutable after create
  // Models with avatars: their rigs' lists at the default resolution (for bounds), by model id.
  std::map<std::string, AvatarRigSizes> avatar_rig_sizes_;
  // The server's (ServiceShared), named as the members they were.
  std::shared_ptr<ServiceShared> shared_;
  LruCache<FaceBasis>& bases_;
  std::mutex& building_mutex_;
  std::condition_variable& building_done_;
  std::map<std::string, bool>& building_;
  LruCache<MeshReply>& replies_;
  std::atomic<uint64_t>&hits_, &misses_;
  // After each build the trimmer looks at the resident set and hands the allocator's free
  // pages back once it has grown past a slack; no request waits for it.
  void after_build() { trimmer_.note_released(); }
  MemoryTrimmer& trimmer_;
  std::mutex documents_mutex_;
  std::map<std::string, std::shared_ptr<const std::string>> documents_;
  std::once_flag storage_once_;
  nlohmann::ordered_json storage_;
};

template <typename Build>
Expected<std::shared_ptr<const MeshReply>> FaceService::cached_or_built(const std::string& key, bool inflight,
                                                                        bool* cache_hit, Build&& build) {
  if (auto hit = inflight ? ready_reply(key) : replies_.get(key)) {
    ++hits_;
    if (cache_hit) *cache_hit = true;
    return hit;
  }
  ++misses_;
  if (cache_hit) *cache_hit = false;
  Expected<std::shared_ptr<const MeshReply>> built = build();
  after_build();
  PDEFACE_ASSIGN_OR_RETURN(std::shared_ptr<const MeshReply> reply, std::move(built));
  replies_.put(key, reply, reply->held_bytes() + key.capacity());
  if (inflight) remember(key, reply);
  return reply;
}

}  // namespace pdeface::server
