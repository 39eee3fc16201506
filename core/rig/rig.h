// Blendshape rigs of a PDE face: the neutral mesh plus one morph target per action unit.
// The surface is linear in its boundary-curve coefficients, so a descriptor's target (its
// FaceBasis::position_delta) is exact at any resolution: neutral + sum_i w_i target_i is the
// face the direct solve gives for weights w, to float rounding.
#pragma once

#include <set>
#include <string>
#include <vector>

#include "core/model/face_model.h"
#include "core/model/gaze.h"
#include "core/export/gltf_writer.h"
#include "core/base/status.h"
#include "core/surface/tessellate.h"

namespace pdeface {

// How targets are named in mesh.extras.targetNames: a name going in is the name coming out
// in the set asked for.
//   kFacs:  the canonical AU ("AU12", "L12", "R12"); a target asked for by an ARKit name that is
//           exactly one AU takes that AU's name (mouthSmileLeft -> "L12"), others keep the
//           ARKit name (mouthRollLower, half of AU28, stays mouthRollLower).
//   kArkit: the ARKit-52 name (core/model/arkit.h): an AU that is one ARKit shape takes its name
//           (L12 -> mouthSmileLeft, AU1 -> browInnerUp); a bilateral AU that ARKit has as two
//           one-sided shapes becomes those two, made of the model's L and R descriptors
//           (AU12 -> mouthSmileLeft + mouthSmileRight); AU28 becomes mouthRollLower +
//           mouthRollUpper (half of it each); an AU with no ARKit shape keeps its FACS name
//           (AU26, or AU12 in a model without L12 and R12).
enum class TargetNaming { kFacs, kArkit };

// Caps of one rig (documented in proto/openapi.yaml): targets, and bytes of all morph-target
// data (positions and normals as float32) so that a rig never exceeds about 64 MiB.
inline constexpr size_t kMaxRigTargets = 64;
inline constexpr size_t kMaxRigDeltaBytes = size_t(64) << 20;

struct RigTargetPlan {
  RigTargetPlan() = default;
  RigTargetPlan(std::string n, DescriptorWeights r) : name(std::move(n)), recipe(std::move(r)) {}
  std::string name;           // as it will appear in targetNames
  DescriptorWeights recipe;   // the target = sum of weight * descriptor delta (one term, or 0.5 AU28)
  // Avatar rigs only (core/rig/avatar_rig.h): the eyes' turn at weight 1 (AU61-AU64, eyeLook*);
  // such a target has no recipe and moves the eye parts alone.
  Gaze gaze;
};

struct RigPlan {
  std::vector<RigTargetPlan> targets;
  // With the default ARKit list: the ARKit shapes this model cannot make, in Apple's order.
  std::vector<std::string> unavailable;
  // Names asked for (or, with the default ARKit list, shapes) that the model lacks, once each,
  // as resolve_request lists them: X-Skipped-Aus and extras.pdeface.skipped.
  std::vector<std::string> skipped;
};

// The targets descriptor `index` of `model` is played by under `naming` (see TargetNaming):
// one, or two for a bilateral AU under kArkit; each at the descriptor's weight.
std::vector<RigTargetPlan> descriptor_targets(const FaceModel& model, int index, TargetNaming naming);

// One name as users write it, as rig targets: `targets` (each driven at the name's weight), or
// `skipped` (the name as reported: "AU23", "eyeLookUpLeft", "HeadYaw") when it names something
// the model lacks, by resolve_request's policy (core/request/face_request.h).
struct NamePlan {
  std::vector<RigTargetPlan> targets;
  std::string skipped;
};
// Errors name the field "aus.<name>": not a name (invalid_argument), an AU number FACS does not
// have (not_found).
Expected<NamePlan> plan_name(const FaceModel& model, const std::string& raw, TargetNaming naming);

// Resolves target names as users write them (FACS: "AU12", "12", "L12"; ARKit / ICT:
// "mouthSmileLeft", "mouthSmile_L") against `model` with plan_name. Empty `requested`: every
// descriptor of the model in its order (kFacs), or every ARKit shape the model can make, in
// Apple's order (kArkit; the rest are `unavailable` and `skipped`). Names the model lacks are
// skipped and listed, not errors. Errors name the field "aus.<name>": plan_name's, a duplicate
// target name (invalid_argument), more than kMaxRigTargets (out_of_range, field "aus").
Expected<RigPlan> plan_rig(const FaceModel& model, const std::vector<std::string>& requested, TargetNaming naming);

// Appends the targets one requested name `raw` plans to `plan`: a name already in `seen` is an
// invalid_argument naming "aus.<raw>", more than `cap` targets an out_of_range naming "aus".
// plan_rig's step, shared with the avatar rig's plan (its cap is larger).
Status append_targets(RigPlan& plan, std::vector<RigTargetPlan>& targets, std::set<std::string>& seen,
                      const std::string& raw, size_t cap);

struct Rig {
  Mesh neutral;                      // build_mesh of the basis's neutral samples (metres)
  std::vector<MorphTarget> targets;  // one per plan entry, same order
};

// out_of_range (field "aus") when `targets` targets at `resolution` would exceed the caps.
Status check_rig_size(const FaceModel& model, const Resolution& resolution, size_t targets, bool normals);

// Builds the rig at `resolution`. Position deltas are exact (metres, float32 of the
// double-precision delta: the descriptor's FaceBasis::position_delta). With `normals`, each
// target also carries normal(neutral + target at weight 1) - normal(neutral): exact at weights
// 0 and 1 of a single target; in between a renderer's renormalised linear blend approximates
// the true normal (within 0.6 degrees at weight 0.5 on the analytic head).
// `basis` (optional, of `model` at `resolution`) is reused when given; without it only the
// plan's descriptors are solved, one at a time, so memory stays near one surface's samples
// plus the output. Fails with out_of_range (field "aus") when the morph data would exceed
// kMaxRigDeltaBytes, before solving anything.
Expected<Rig> build_rig(const FaceModel& model, const Resolution& resolution, const RigPlan& plan, bool normals,
                        const FaceBasis* basis = nullptr);

// One target at a time, for writers that stream them (core/rig/avatar_rig.h): the neutral mesh
// once, then each target as build_rig makes it (the same floats). `basis` as for build_rig;
// it must outlive the solver.
class RigTargetSolver {
 public:
  static Expected<RigTargetSolver> create(const FaceModel& model, const Resolution& resolution, bool normals,
                                          const FaceBasis* basis = nullptr);
  const Mesh& neutral() const { return neutral_mesh_; }
  // The target of `recipe` (descriptor indices of the model, checked by the caller): the
  // linear delta plus what meeting margins (build_mesh) move at weight 1 less at the neutral,
  // so a target at weight 1 is the served mesh (a blink closes); between 0 and 1 that part is
  // a chord.
  Expected<MorphTarget> solve(const std::string& name, const DescriptorWeights& recipe) const;

 private:
  RigTargetSolver() = default;
  const FaceModel* model_ = nullptr;
  FaceModel delta_model_;
  Resolution resolution_;
  bool normals_ = true;
  const FaceBasis* basis_ = nullptr;
  SurfaceSamples neutral_;
  Mesh neutral_mesh_;
  std::vector<float> neutral_closure_;  // what meeting margins moved in the neutral (build_mesh)
};

// How a rig is written. Draco cannot carry morph targets, so the choice is plain float32
// buffers or EXT_meshopt_compression (a required extension), lossless or quantized.
struct RigWriteOptions {
  bool binary = true;    // .glb; false: .gltf with an embedded buffer
  bool meshopt = false;  // EXT_meshopt_compression
  // With meshopt: KHR_mesh_quantization (GltfOptions::quantize: positions and deltas within
  // 0.01 mm each); without it meshopt is lossless.
  bool quantize = false;
  std::string mesh_name = "pdeface";
  nlohmann::ordered_json extras;  // mesh.extras (an object or null); targetNames is added
};

// glTF bytes of the rig, with `animation` (targets in the rig's order) when non-null.
Expected<std::string> write_rig_gltf(const Rig& rig, const RigWriteOptions& options,
                                     const WeightsAnimation* animation = nullptr);
// The same bytes, taking the rig's targets (each freed once written: the server's path,
// where the morph data would otherwise be held twice, then three times).
Expected<std::string> write_rig_gltf(Rig&& rig, const RigWriteOptions& options,
                                     const WeightsAnimation* animation = nullptr);

}  // namespace pdeface
