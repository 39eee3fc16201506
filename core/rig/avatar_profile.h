// Front-end profiles of the avatar: the avatar rig (core/rig/avatar_rig.h) as a web avatar
// front-end loads it unmodified.
//   talkinghead: TalkingHead (@met4citizen/talkinghead 1.7): a root node `Armature` holding a
//     Mixamo-named skeleton (Hips ... Head, LeftEye, RightEye, the arms, hands and legs, which a
//     head-only avatar has as empty joints), the head's parts under `Head` and each eye's parts
//     under `LeftEye` / `RightEye` (so gaze can turn them as bones), and morph targets named
//     Apple's 52 ARKit shapes, the 15 Oculus visemes and TalkingHead's five extras.
//   vrm: the same skeleton and targets with the VRMC_vrm 1.0 extension (humanoid bones,
//     expressions bound to the targets, lookAt, meta with the data's licence).
//   arkit: the same skeleton with the 52 ARKit targets alone.
// Targets the data has no shape for (the visemes, mouthClose, mouthLeft, mouthRight, tongueOut
// and the extras) are built from recipes over the model's descriptors, gaze and the tongue
// (proto/avatar-profiles.md lists each with its source); the file's asset.extras.pdeface.derived
// names them. Plain float morphs (or meshopt): Draco cannot carry morph targets and TalkingHead's
// loader has no meshopt decoder.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/avatar/avatar.h"
#include "core/rig/avatar_rig.h"
#include "core/model/face_model.h"
#include "core/rig/rig.h"
#include "core/base/status.h"

namespace pdeface {

enum class AvatarProfile { kTalkingHead, kVrm, kArkit };
const char* avatar_profile_name(AvatarProfile p);  // "talkinghead", "vrm", "arkit"
// Errors name `field`: not one of the three (invalid_argument).
Expected<AvatarProfile> parse_avatar_profile(std::string_view name, const std::string& field);

// The 15 Oculus visemes in Oculus's order, and their names as TalkingHead's lip-sync and
// speakAudio write them (without the "viseme_" prefix).
const std::vector<std::string>& oculus_visemes();  // viseme_sil, viseme_PP, ... viseme_U

// One target of a profile: a rig target (recipe and gaze) and the tongue's shift.
struct AvatarProfilePlan {
  AvatarProfile profile = AvatarProfile::kTalkingHead;
  RigPlan rig;                 // the targets in the profile's order (at most kMaxAvatarRigTargets)
  std::vector<double> tongue;  // per target: weight of the tongue's shift (kTongueOut) at weight 1
  // Per derived target: {"name", "recipe" (text), "source"}; the rest come from the data.
  nlohmann::ordered_json derived = nlohmann::ordered_json::array();
  std::vector<std::string> skipped;  // recipe terms the model lacks (those terms move nothing)
};

// The tongue's move at tongueOut = 1 (m, model frame: +z out of the face, y up).
inline constexpr float kTongueOut[3] = {0.0f, -0.004f, 0.03f};

// The profile's targets for `model` (names resolved with plan_name, gaze with gaze_of_name).
// Errors: none for a model with descriptors; internal when a recipe names nothing at all.
Expected<AvatarProfilePlan> plan_avatar_profile(const FaceModel& model, AvatarProfile profile);

// The tongue: part index (into AvatarModel::parts) and its vertices, ascending: the connected
// components of the part whose name has "tongue" that lie within 22 mm of the midline
// (|x| <= 0.022 m) with their front in the front half of the part's depth (ICT's gums_tongue:
// the tongue's two shells, not the gums, throat or uvula). part -1 when there is none.
struct TongueVertices {
  int part = -1;
  std::vector<uint32_t> vertices;
};
TongueVertices find_tongue(const AvatarModel& avatar);

// A joint of the profile's skeleton: Mixamo name, VRM humanoid bone ("" for none), parent
// (index into the list, -1 for the root's child), world position (m).
struct ProfileJoint {
  std::string name, vrm;
  int parent = -1;
  float position[3] = {0, 0, 0};
};
// The skeleton for `avatar`: Neck at the centre of the head part's lowest cross-section (the
// scan's neck cut), Head at the height of the teeth's lowest vertex above it (the jaw line, the
// skull's base), LeftEye / RightEye at the eyes' centres (AvatarModel::eyes), HeadTop_End at the
// head's top; the body below the neck and the limbs are empty joints at a Mixamo T-pose's
// proportions (not measured: no scan of a body). Hips first, in parent-before-child order.
// Positions are the scan's (the model's frame, m).
std::vector<ProfileJoint> profile_skeleton(const AvatarModel& avatar);

// Where the written file puts Hips (m): TalkingHead's poses set Hips' translation to (0, 1, 0)
// (as Ready Player Me's avatars stand), so the file lifts the whole avatar, parts and joints, by
// kProfileHips - the skeleton's Hips (profile_lift; asset.extras.pdeface.lift_m): it stands with
// its toes near y = 0 and its eyes about 1.7 m up.
inline constexpr float kProfileHips[3] = {0.0f, 1.0f, 0.0f};
void profile_lift(const std::vector<ProfileJoint>& joints, float out[3]);

// Fills `options`' edit_target (the tongue's shift; every target present on the face) and
// edit_document (the skeleton, the parts under Head and the eyes, VRMC_vrm, asset extras) for
// write_avatar_rig of plan.rig. `plan`, `model` and `avatar` must outlive the write.
void set_profile_hooks(const FaceModel& model, const AvatarModel& avatar, const AvatarProfilePlan& plan,
                       AvatarRigWriteOptions& options);

}  // namespace pdeface
