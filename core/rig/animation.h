// Facial animation in action-unit space: keyframes of faces (an expression and/or AUs with
// weights) become one weight track per morph target of a rig. Interpolating AU weights, not
// meshes, is what lets one expression blend into another without passing through neutral and
// without the blendshape interference the thesis names (chapter 6): the face at every instant
// is the exact PDE face of the interpolated weights.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/model/face_model.h"
#include "core/request/face_request.h"
#include "core/export/gltf_writer.h"
#include "core/rig/rig.h"
#include "core/base/status.h"

namespace pdeface {

enum class Interpolation {
  kLinear,  // glTF LINEAR between keys
  // Piecewise cubic Hermite with monotone (Fritsch-Carlson / PCHIP) tangents, zero at the
  // first and last key: C1, and each weight stays between the values of the two keys it
  // joins (no overshoot into negative weights). Written as glTF CUBICSPLINE.
  kCubic,
};

struct Keyframe {
  double t = 0;      // seconds
  FaceRequest face;  // expression (or "neutral"/empty) and AUs, as users write them
};

struct AnimationRequest {
  std::vector<Keyframe> keyframes;
  Interpolation interpolation = Interpolation::kLinear;
  // 0: one glTF key per keyframe (LINEAR or CUBICSPLINE). > 0: the curve sampled at `fps`
  // (plus the last keyframe) and written as LINEAR, for players without CUBICSPLINE.
  double fps = 0;
};

// Caps (documented in proto/openapi.yaml).
inline constexpr size_t kMaxKeyframes = 256;
inline constexpr double kMaxAnimationSeconds = 60.0;  // last keyframe's t
inline constexpr double kMinKeyGapSeconds = 0.001;    // keys closer than this collapse in float32
inline constexpr double kMaxFps = 120.0;

// Checks counts, times (finite, first >= 0, each at least kMinKeyGapSeconds after the previous,
// last <= kMaxAnimationSeconds) and fps (0 or in [1, kMaxFps]); errors name the field
// ("keyframes[2].t", "fps"). AU names and weights are checked by resolve_animation.
Status validate_animation(const AnimationRequest& request);

// The JSON form (POST /v1/animate):
//   {"keyframes": [{"t": 0, "expression": "happy", "expression_weight": 1,
//                   "aus": {"AU9": 1, "mouthSmileLeft": 0.5, "AU4": "C"}}, ...],
//    "interpolation": "linear" | "cubic", "fps": 30}
// or {"preset": "thesis", ...} instead of "keyframes". Other top-level keys in `allowed_extra`
// (e.g. "model", "names") are left to the caller; any other key is an error naming it.
Expected<AnimationRequest> parse_animation_json(const nlohmann::json& body,
                                                const std::vector<std::string>& allowed_extra = {});

// Named keyframe sequences. "thesis": the thesis's four generated expressions in sequence,
// neutral (0 s) -> happy (1 s) -> sad (2 s) -> fear (3 s) -> disgust (4 s) -> neutral (5 s).
// "happy-disgust": neutral (0) -> happy (0.8) -> disgust (AU9 1, AU17 0.7; 1.6 s).
const std::vector<std::string>& animation_preset_names();
Expected<std::vector<Keyframe>> animation_preset(std::string_view name);

// Keyframes resolved against one model into the weights of rig targets.
struct ResolvedAnimation {
  // The rig's targets: one per name the keyframes give (plan_name under the naming asked
  // for: mouthRollLower and mouthRollUpper stay two) and per target of their expressions'
  // AUs (descriptor_targets), in order of first use; names giving the same target share it.
  std::vector<RigTargetPlan> targets;
  std::vector<double> times;     // seconds, one per keyframe
  Eigen::MatrixXd weights;       // keyframes x targets
  std::vector<std::string> skipped;  // names the model lacks (resolve_request's list, deduplicated)
};
// Errors name the keyframe ("keyframes[2].aus.AU99"); an animation with no target (every
// keyframe neutral, or every name skipped) is an invalid_argument (field "keyframes").
// Played at its weights, the rig is the face resolve_request gives for each keyframe, except
// that under kArkit a bilateral AU is played by its two one-sided descriptors.
// With `gaze` (avatar animations) gaze names (AU61, eyeLookOutLeft; core/model/gaze.h) become gaze
// targets (gaze_targets) instead of errors or skipped names.
Expected<ResolvedAnimation> resolve_animation(const FaceModel& model, const AnimationRequest& request,
                                              TargetNaming naming = TargetNaming::kFacs, bool gaze = false);

// The rig an animation drives: its targets, in order, and its skipped names.
RigPlan animation_rig_plan(const ResolvedAnimation& animation);

// Per-key tangents (weight/second, same shape as `weights`) of the kCubic curve.
Eigen::MatrixXd monotone_tangents(const std::vector<double>& times, const Eigen::MatrixXd& weights);

// The weights at time t (clamped to the keys' range), as a glTF player evaluates the track
// that weights_animation writes for `interpolation` (fps = 0).
Eigen::VectorXd sample_weights(const ResolvedAnimation& animation, Interpolation interpolation, double t);

// The glTF animation for the rig whose targets are `animation.targets` in that order.
WeightsAnimation weights_animation(const ResolvedAnimation& animation, Interpolation interpolation, double fps);

}  // namespace pdeface
