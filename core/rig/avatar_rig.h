// Blendshape rigs of the avatar: one glb, one node and mesh per part as the avatar's
// glb has them (core/request/face_mesh.h encode_avatar, the same materials), each mesh with the morph
// targets that move that part and only those (glTF asks the primitives of one mesh to share
// targets, not the meshes of a scene: three.js's morphTargetDictionary is per mesh, as in Ready
// Player Me's avatars), named in each mesh's extras.targetNames as the face rig names them.
//
// The face has every descriptor target, its exact PDE deltas (RigTargetSolver, as build_rig).
// Every other part's delta for a target is assemble(neutral + target at weight 1) -
// assemble(neutral) (core/avatar/avatar.h): the scan shapes' deltas plus the seam's motion (the ring
// put on the face's boundary, the blended vertices after it, the strip's copies of the face's
// boundary vertices). The join is linear in the face's boundary positions and the posed head,
// so neutral + sum_i w_i target_i is assemble_avatar at weights w on every part, to float
// rounding (tested); the strip's copies carry the face's own deltas bit for bit, so the strip
// closes at any weights. Gaze targets (AU61-AU64, eyeLook*) move the eye parts: a morph of the
// rotation at weight 1, exact at 0 and 1, a chord of the arc in between (README measures it).
// Deltas are written as sparse accessors where few vertices move (gltf_writer.h).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/export/avatar_scene.h"
#include "core/rig/animation.h"
#include "core/avatar/avatar.h"
#include "core/export/gltf_writer.h"
#include "core/rig/rig.h"
#include "core/base/status.h"

namespace pdeface {

// An avatar rig may hold the face's 64 and the eight per-eye gaze shapes (ARKit's default list
// of ICT's models is 59 + 8); its bytes are bounded by the server's work budget.
inline constexpr size_t kMaxAvatarRigTargets = kMaxRigTargets + 8;

// plan_rig for an avatar: the same targets, plus gaze. Empty `requested`: plan_rig's default
// list followed by every gaze target (facs: AU61..AU64; arkit: the eight eyeLook shapes, then no
// longer unavailable or skipped). Names: as plan_rig, and gaze names (gaze_targets). Errors as
// plan_rig's (out_of_range naming "aus" past kMaxAvatarRigTargets).
Expected<RigPlan> plan_avatar_rig(const FaceModel& model, const std::vector<std::string>& requested,
                                  TargetNaming naming);

// The neutral avatar and, per target, its deltas on every part.
class AvatarRigBuilder {
 public:
  // `basis` (optional, of `model` at `resolution`) and `avatar` must outlive the builder.
  static Expected<AvatarRigBuilder> create(const FaceModel& model, const AvatarModel& avatar,
                                           const Resolution& resolution, bool normals,
                                           const FaceBasis* basis = nullptr);
  // assemble_avatar of the neutral face: parts[0] the face.
  const std::vector<AvatarMeshPart>& neutral() const { return neutral_; }
  // Target `t`'s deltas: out[p] present for the parts it moves (the face for every target with
  // a recipe), listing the vertices whose position or normal changes (out has one entry per part).
  Status target(const RigTargetPlan& t, std::vector<SparseMorphTarget>& out) const;

 private:
  AvatarRigBuilder() = default;
  const FaceModel* model_ = nullptr;
  const AvatarModel* avatar_ = nullptr;
  std::optional<RigTargetSolver> solver_;
  bool normals_ = true;
  std::vector<AvatarMeshPart> neutral_;
  FaceBoundary boundary_;
};

// How many vertices each descriptor's target lists on each part at one resolution (what
// AvatarRigBuilder::target gives, measured once per model), for the server's memory bounds and
// the writer's one allocation.
struct AvatarRigSizes {
  Resolution resolution;
  std::vector<std::vector<uint32_t>> listed;  // [descriptor][part], parts as neutral() (the face first)
  // The gaze targets a plan can hold (AU61..AU64 both eyes, and each eye's), each with its lists:
  // turned eyes move their parts and, where the lids are seated on them, the face.
  std::vector<std::pair<Gaze, std::vector<uint32_t>>> gaze_listed;
  std::vector<uint32_t> part_vertices;        // per part at `resolution`, the head with the strip's copies
  size_t boundary_vertices = 0;               // the strip's copies at `resolution`
};
Expected<AvatarRigSizes> measure_avatar_rig(const FaceModel& model, const AvatarModel& avatar,
                                            const Resolution& resolution, const FaceBasis* basis = nullptr);

// At most the bytes of a plain avatar rig's binary buffer for `plan` at `resolution`: exact
// lists when `sizes` is at that resolution, otherwise the face dense and the other parts as
// `sizes` lists them plus the strip's copies at `resolution` (all at most the part).
// `sizes_exact` (may be null) says which.
size_t avatar_rig_buffer_bound(const FaceModel& model, const AvatarModel& avatar, const AvatarRigSizes& sizes,
                               const Resolution& resolution, const RigPlan& plan, bool normals,
                               bool* sizes_exact = nullptr);

struct AvatarRigWriteOptions {
  bool binary = true;
  bool meshopt = false;
  bool quantize = false;  // with meshopt: KHR_mesh_quantization (SceneOptions::quantize)
  bool normals = true;
  nlohmann::ordered_json extras;  // the face mesh's extras (an object or null); targetNames is added
  size_t reserve_bytes = 0;       // a hint: the plain buffer's expected size
  // Optional: changes target t's deltas (out as AvatarRigBuilder::target made them, the plan's
  // order) before they are written; and the scene writer's last edit of the document
  // (SceneOptions::edit_document). Both null for a plain avatar rig.
  std::function<Status(size_t t, std::vector<SparseMorphTarget>& out)> edit_target;
  std::function<Status(nlohmann::ordered_json& document)> edit_document;
};

struct AvatarRigCounts {
  size_t vertices = 0, triangles = 0;
  std::vector<size_t> targets_per_part;  // parts in order, the face first
};

// The avatar rig's glTF bytes (with `animation`, over the plan's targets in order, one channel
// per mesh with targets), built one target at a time: only the buffer and one target's deltas
// are held while writing. Errors: the plan's descriptor indices, the writer's.
Expected<std::string> write_avatar_rig(const FaceModel& model, const AvatarModel& avatar, const Resolution& resolution,
                                       const RigPlan& plan, const AvatarRigWriteOptions& options,
                                       const WeightsAnimation* animation = nullptr, const FaceBasis* basis = nullptr,
                                       AvatarRigCounts* counts = nullptr);

}  // namespace pdeface
