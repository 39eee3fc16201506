#include "core/rig/avatar_profile.h"

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <map>
#include <numeric>

#include "core/model/arkit.h"
#include "core/model/gaze.h"

namespace pdeface {

namespace {

using ojson = nlohmann::ordered_json;

// A derived target: terms are names plan_name or gaze_of_name take (ARKit shapes, eyeLook*),
// each at its weight; "tongue" is the tongue's shift (kTongueOut) at that weight.
struct Recipe {
  const char* name;
  std::vector<std::pair<const char*, double>> terms;
  const char* source;
};

constexpr const char* kOculus =
    "Oculus Lipsync viseme reference (developer.oculus.com, audio-ovrlipsync-viseme-reference): the "
    "mouth shape of each viseme, written as ARKit shapes (ICT's table to FACS AUs)";
constexpr const char* kTalkingHeadExtras = "TalkingHead 1.7 modules/talkinghead.mjs mtExtras (the mix it builds when missing)";
constexpr const char* kArkitDoc =
    "Apple ARFaceAnchor.BlendShapeLocation description of the shape, approximated with ARKit shapes "
    "ICT's data has";

// The ARKit shapes ICT's data has no scan shape or gaze for.
const std::vector<Recipe>& arkit_recipes() {
  static const std::vector<Recipe> kRecipes = {
      {"mouthClose", {{"mouthPressLeft", 0.5}, {"mouthPressRight", 0.5}, {"mouthShrugLower", 0.3}}, kArkitDoc},
      {"mouthLeft", {{"jawLeft", 0.4}, {"mouthStretchLeft", 0.4}, {"mouthPressRight", 0.2}}, kArkitDoc},
      {"mouthRight", {{"jawRight", 0.4}, {"mouthStretchRight", 0.4}, {"mouthPressLeft", 0.2}}, kArkitDoc},
      {"tongueOut", {{"tongue", 1.0}, {"jawOpen", 0.2}}, "the tongue part moved out of the mouth (kTongueOut) with the jaw a fifth open"},
  };
  return kRecipes;
}

const std::vector<Recipe>& viseme_recipes() {
  static const std::vector<Recipe> kRecipes = {
      {"viseme_sil", {}, kOculus},
      {"viseme_PP", {{"mouthPressLeft", 0.5}, {"mouthPressRight", 0.5}, {"mouthRollLower", 0.3}, {"mouthRollUpper", 0.3}}, kOculus},
      {"viseme_FF", {{"mouthRollLower", 0.7}, {"mouthUpperUpLeft", 0.2}, {"mouthUpperUpRight", 0.2}, {"jawOpen", 0.08}}, kOculus},
      {"viseme_TH", {{"jawOpen", 0.15}, {"tongue", 0.35}}, kOculus},
      {"viseme_DD", {{"jawOpen", 0.2}, {"mouthStretchLeft", 0.15}, {"mouthStretchRight", 0.15}}, kOculus},
      {"viseme_kk", {{"jawOpen", 0.25}, {"mouthStretchLeft", 0.2}, {"mouthStretchRight", 0.2}}, kOculus},
      {"viseme_CH", {{"jawOpen", 0.1}, {"mouthFunnel", 0.5}, {"mouthPucker", 0.2}, {"mouthShrugUpper", 0.2}}, kOculus},
      {"viseme_SS", {{"jawOpen", 0.05}, {"mouthStretchLeft", 0.35}, {"mouthStretchRight", 0.35}, {"mouthSmileLeft", 0.1}, {"mouthSmileRight", 0.1}}, kOculus},
      {"viseme_nn", {{"jawOpen", 0.15}, {"mouthStretchLeft", 0.1}, {"mouthStretchRight", 0.1}}, kOculus},
      {"viseme_RR", {{"jawOpen", 0.12}, {"mouthFunnel", 0.35}, {"mouthPucker", 0.25}}, kOculus},
      {"viseme_aa", {{"jawOpen", 0.6}, {"mouthLowerDownLeft", 0.2}, {"mouthLowerDownRight", 0.2}}, kOculus},
      {"viseme_E", {{"jawOpen", 0.35}, {"mouthStretchLeft", 0.3}, {"mouthStretchRight", 0.3}, {"mouthSmileLeft", 0.1}, {"mouthSmileRight", 0.1}}, kOculus},
      {"viseme_I", {{"jawOpen", 0.2}, {"mouthStretchLeft", 0.35}, {"mouthStretchRight", 0.35}, {"mouthSmileLeft", 0.2}, {"mouthSmileRight", 0.2}}, kOculus},
      {"viseme_O", {{"jawOpen", 0.4}, {"mouthFunnel", 0.6}, {"mouthPucker", 0.2}}, kOculus},
      {"viseme_U", {{"jawOpen", 0.15}, {"mouthPucker", 0.8}, {"mouthFunnel", 0.3}}, kOculus},
  };
  return kRecipes;
}

const std::vector<Recipe>& talkinghead_recipes() {
  static const std::vector<Recipe> kRecipes = {
      {"mouthOpen", {{"jawOpen", 0.5}}, kTalkingHeadExtras},
      {"mouthSmile", {{"mouthSmileLeft", 0.8}, {"mouthSmileRight", 0.8}}, kTalkingHeadExtras},
      {"eyesClosed", {{"eyeBlinkLeft", 1.0}, {"eyeBlinkRight", 1.0}}, kTalkingHeadExtras},
      {"eyesLookUp", {{"eyeLookUpLeft", 1.0}, {"eyeLookUpRight", 1.0}}, kTalkingHeadExtras},
      {"eyesLookDown", {{"eyeLookDownLeft", 1.0}, {"eyeLookDownRight", 1.0}}, kTalkingHeadExtras},
  };
  return kRecipes;
}

std::string format_term(const char* name, double w) {
  char text[96];
  std::snprintf(text, sizeof text, "%g %s", w, name);
  return text;
}

// The recipe as a rig target and the tongue's weight; terms the model lacks go to `skipped`.
Status add_recipe(const FaceModel& model, const Recipe& r, AvatarProfilePlan& plan) {
  std::map<int, double> weights;
  RigTargetPlan t;
  t.name = r.name;
  double tongue = 0;
  std::string text;
  for (const auto& [term, w] : r.terms) {
    text += (text.empty() ? "" : " + ") + format_term(term, w);
    if (std::string_view(term) == "tongue") {
      tongue += w;
    } else if (auto g = gaze_of_name(term)) {
      t.gaze.add(*g, w);
    } else {
      PDEFACE_ASSIGN_OR_RETURN(const NamePlan one, plan_name(model, term, TargetNaming::kArkit));
      if (!one.skipped.empty()) plan.skipped.push_back(one.skipped);
      for (const RigTargetPlan& part : one.targets) {
        for (const auto& [i, wi] : part.recipe) weights[i] += w * wi;
      }
    }
  }
  for (const auto& [i, w] : weights) t.recipe.emplace_back(i, w);
  plan.rig.targets.push_back(std::move(t));
  plan.tongue.push_back(tongue);
  plan.derived.push_back({{"name", r.name}, {"recipe", text.empty() ? "nothing (the neutral)" : text}, {"source", r.source}});
  return Status::ok();
}

// The 52 ARKit shapes in Apple's order: the data's (plan_name), gaze, or a recipe.
Status add_arkit(const FaceModel& model, AvatarProfilePlan& plan) {
  for (const ArkitShape& s : arkit_shapes()) {
    if (auto g = gaze_of_name(s.name)) {
      RigTargetPlan t;
      t.name = s.name;
      t.gaze = *g;
      plan.rig.targets.push_back(std::move(t));
      plan.tongue.push_back(0);
      continue;
    }
    PDEFACE_ASSIGN_OR_RETURN(NamePlan one, plan_name(model, s.name, TargetNaming::kArkit));
    if (one.targets.size() == 1) {
      one.targets[0].name = s.name;
      plan.rig.targets.push_back(std::move(one.targets[0]));
      plan.tongue.push_back(0);
      continue;
    }
    const Recipe* r = nullptr;
    for (const Recipe& x : arkit_recipes()) {
      if (s.name == x.name) r = &x;
    }
    if (!r) {
      // A shape this model lacks and no recipe makes: kept, moving nothing, and listed.
      Recipe none{nullptr, {}, "none: the model has no descriptor for it"};
      none.name = s.name.c_str();
      PDEFACE_RETURN_IF_ERROR(add_recipe(model, none, plan));
      continue;
    }
    PDEFACE_RETURN_IF_ERROR(add_recipe(model, *r, plan));
  }
  return Status::ok();
}

}  // namespace

const char* avatar_profile_name(AvatarProfile p) {
  switch (p) {
    case AvatarProfile::kTalkingHead: return "talkinghead";
    case AvatarProfile::kVrm: return "vrm";
    case AvatarProfile::kArkit: return "arkit";
  }
  return "talkinghead";
}

Expected<AvatarProfile> parse_avatar_profile(std::string_view name, const std::string& field) {
  for (AvatarProfile p : {AvatarProfile::kTalkingHead, AvatarProfile::kVrm, AvatarProfile::kArkit}) {
    if (name == avatar_profile_name(p)) return p;
  }
  return invalid_argument("unknown profile '" + std::string(name.substr(0, 64)) + "' (expected talkinghead, vrm or arkit)",
                          field);
}

const std::vector<std::string>& oculus_visemes() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> v;
    for (const Recipe& r : viseme_recipes()) v.push_back(r.name);
    return v;
  }();
  return kNames;
}

Expected<AvatarProfilePlan> plan_avatar_profile(const FaceModel& model, AvatarProfile profile) {
  AvatarProfilePlan plan;
  plan.profile = profile;
  PDEFACE_RETURN_IF_ERROR(add_arkit(model, plan));
  if (profile != AvatarProfile::kArkit) {
    for (const Recipe& r : viseme_recipes()) PDEFACE_RETURN_IF_ERROR(add_recipe(model, r, plan));
    for (const Recipe& r : talkinghead_recipes()) PDEFACE_RETURN_IF_ERROR(add_recipe(model, r, plan));
  }
  std::sort(plan.skipped.begin(), plan.skipped.end());
  plan.skipped.erase(std::unique(plan.skipped.begin(), plan.skipped.end()), plan.skipped.end());
  if (plan.rig.targets.size() > kMaxAvatarRigTargets) return internal_error("a profile has too many targets");
  return plan;
}

TongueVertices find_tongue(const AvatarModel& avatar) {
  TongueVertices out;
  for (size_t p = 0; p < avatar.parts.size(); ++p) {
    if (avatar.parts[p].name.find("tongue") != std::string::npos) out.part = int(p);
  }
  if (out.part < 0) return out;
  const AvatarPart& part = avatar.parts[size_t(out.part)];
  const size_t n = part.vertex_count();
  std::vector<uint32_t> root(n);
  std::iota(root.begin(), root.end(), 0u);
  auto find = [&](uint32_t x) {
    while (root[x] != x) x = root[x] = root[root[x]];
    return x;
  };
  for (size_t t = 0; t + 2 < part.indices.size(); t += 3) {
    const uint32_t a = find(part.indices[t]);
    root[find(part.indices[t + 1])] = a;
    root[find(part.indices[t + 2])] = a;
  }
  float zmin = 1e9f, zmax = -1e9f;
  for (size_t v = 0; v < n; ++v) {
    zmin = std::min(zmin, part.positions[3 * v + 2]);
    zmax = std::max(zmax, part.positions[3 * v + 2]);
  }
  std::map<uint32_t, std::pair<float, float>> extent;  // component: max |x|, max z
  for (size_t v = 0; v < n; ++v) {
    auto [it, fresh] = extent.try_emplace(find(uint32_t(v)), 0.0f, -1e9f);
    it->second.first = std::max(it->second.first, std::fabs(part.positions[3 * v]));
    it->second.second = std::max(it->second.second, part.positions[3 * v + 2]);
  }
  const float mid = 0.5f * (zmin + zmax);
  for (size_t v = 0; v < n; ++v) {
    const auto& [x, z] = extent[find(uint32_t(v))];
    if (x <= 0.022f && z > mid) out.vertices.push_back(uint32_t(v));
  }
  return out;
}

namespace {

struct JointRow {
  const char* name;
  const char* vrm;
  const char* parent;
  float offset[3];  // from the parent (m); unused for the joints placed from the scan
};

// Mixamo's skeleton (the names TalkingHead asks for) with VRM's humanoid bones. The body and
// limbs: a T-pose at adult proportions (arms along +x for the subject's left).
std::vector<JointRow> joint_rows() {
  std::vector<JointRow> rows = {
      {"Hips", "hips", "", {0, -0.52f, 0}},  // from the neck
      {"Spine", "spine", "Hips", {0, 0.10f, 0}},
      {"Spine1", "chest", "Spine", {0, 0.13f, 0}},
      {"Spine2", "upperChest", "Spine1", {0, 0.14f, 0}},
      {"Neck", "neck", "Spine2", {0, 0, 0}},
      {"Head", "head", "Neck", {0, 0, 0}},
      {"HeadTop_End", "", "Head", {0, 0, 0}},
      {"LeftEye", "leftEye", "Head", {0, 0, 0}},
      {"RightEye", "rightEye", "Head", {0, 0, 0}},
  };
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> n;
    for (const char* side : {"Left", "Right"}) {
      for (const char* j : {"Shoulder", "Arm", "ForeArm", "Hand"}) n.push_back(std::string(side) + j);
      for (const char* f : {"Thumb", "Index", "Middle", "Ring", "Pinky"}) {
        for (int k = 1; k <= 3; ++k) n.push_back(std::string(side) + "Hand" + f + std::to_string(k));
      }
      for (const char* j : {"UpLeg", "Leg", "Foot", "ToeBase"}) n.push_back(std::string(side) + j);
    }
    return n;
  }();
  static const std::vector<std::string> kVrm = [] {
    std::vector<std::string> n;
    for (const char* side : {"left", "right"}) {
      const std::string s = side;
      for (const char* j : {"Shoulder", "UpperArm", "LowerArm", "Hand"}) n.push_back(s + j);
      for (const char* f : {"Thumb", "Index", "Middle", "Ring", "Little"}) {
        const bool thumb = std::string_view(f) == "Thumb";
        for (const char* k : thumb ? std::vector<const char*>{"Metacarpal", "Proximal", "Distal"}
                                   : std::vector<const char*>{"Proximal", "Intermediate", "Distal"}) {
          n.push_back(s + f + k);
        }
      }
      for (const char* j : {"UpperLeg", "LowerLeg", "Foot", "Toes"}) n.push_back(s + j);
    }
    return n;
  }();
  static const float kFinger[5][3] = {{0.03f, -0.01f, 0.03f}, {0.09f, 0, 0.025f}, {0.095f, 0, 0}, {0.09f, 0, -0.02f}, {0.08f, 0, -0.04f}};
  size_t i = 0;
  for (int side = 0; side < 2; ++side) {
    const float sx = side == 0 ? 1.0f : -1.0f;
    const std::string s = side == 0 ? "Left" : "Right";
    auto add = [&](const std::string* parent, float x, float y, float z) {
      rows.push_back({kNames[i].c_str(), kVrm[i].c_str(), parent ? parent->c_str() : "", {sx * x, y, z}});
      ++i;
    };
    const size_t first = i;
    add(nullptr, 0.06f, 0.10f, 0);  // the shoulder from Spine2: fixed below
    rows.back().parent = "Spine2";
    add(&kNames[first], 0.12f, 0, 0);
    add(&kNames[first + 1], 0.27f, 0, 0);
    add(&kNames[first + 2], 0.26f, 0, 0);
    for (int f = 0; f < 5; ++f) {
      const size_t base = i;
      add(&kNames[first + 3], kFinger[f][0], kFinger[f][1], kFinger[f][2]);
      add(&kNames[base], 0.035f, 0, 0);
      add(&kNames[base + 1], 0.03f, 0, 0);
    }
    const size_t leg = i;
    add(nullptr, 0.09f, -0.06f, 0);
    rows.back().parent = "Hips";
    add(&kNames[leg], 0, -0.43f, 0);
    add(&kNames[leg + 1], 0, -0.42f, 0);
    add(&kNames[leg + 2], 0, -0.06f, 0.12f);
  }
  return rows;
}

}  // namespace

std::vector<ProfileJoint> profile_skeleton(const AvatarModel& avatar) {
  const AvatarPart& head = avatar.parts[size_t(avatar.seam.part)];
  float ymin = 1e9f, ymax = -1e9f, teeth = 1e9f;
  for (size_t v = 0; v < head.vertex_count(); ++v) {
    ymin = std::min(ymin, head.positions[3 * v + 1]);
    ymax = std::max(ymax, head.positions[3 * v + 1]);
  }
  for (const AvatarPart& p : avatar.parts) {
    if (p.material != AvatarMaterial::kTeeth) continue;
    for (size_t v = 0; v < p.vertex_count(); ++v) teeth = std::min(teeth, p.positions[3 * v + 1]);
  }
  if (teeth > ymax) teeth = 0.5f * (ymin + ymax);
  // The centre of the head part's cross-section within 5 mm of height y.
  auto section = [&](float y, float out[3]) {
    double c[3] = {0, 0, 0};
    size_t k = 0;
    for (size_t v = 0; v < head.vertex_count(); ++v) {
      if (std::fabs(head.positions[3 * v + 1] - y) > 0.005f) continue;
      for (int d = 0; d < 3; ++d) c[d] += head.positions[3 * v + size_t(d)];
      ++k;
    }
    for (int d = 0; d < 3; ++d) out[d] = k ? float(c[d] / double(k)) : 0.0f;
    out[0] = 0;  // the midline
    out[1] = y;
  };
  std::vector<JointRow> rows = joint_rows();
  std::vector<ProfileJoint> joints;
  std::map<std::string, int> index;
  float neck[3], head_joint[3];
  section(ymin + 0.005f, neck);
  neck[1] = ymin;
  section(teeth, head_joint);
  for (const JointRow& r : rows) {
    ProfileJoint j;
    j.name = r.name;
    j.vrm = r.vrm;
    const std::string parent = r.parent;
    j.parent = parent.empty() ? -1 : index.at(parent);
    const float* base = j.parent >= 0 ? joints[size_t(j.parent)].position : neck;
    for (int d = 0; d < 3; ++d) j.position[d] = base[d] + r.offset[d];
    if (j.name == "Neck") std::copy(neck, neck + 3, j.position);
    if (j.name == "Head") std::copy(head_joint, head_joint + 3, j.position);
    if (j.name == "HeadTop_End") {
      std::copy(head_joint, head_joint + 3, j.position);
      j.position[1] = ymax;
    }
    for (const AvatarEye& e : avatar.eyes) {
      if ((j.name == "LeftEye" && e.centre[0] >= 0) || (j.name == "RightEye" && e.centre[0] < 0)) {
        std::copy(e.centre, e.centre + 3, j.position);
      }
    }
    index[j.name] = int(joints.size());
    joints.push_back(std::move(j));
  }
  return joints;
}

void profile_lift(const std::vector<ProfileJoint>& joints, float out[3]) {
  for (int d = 0; d < 3; ++d) out[d] = kProfileHips[d] - joints.at(0).position[d];
}

namespace {

ojson vec3(const float* a, const float* b = nullptr, float sign = 1.0f) {
  ojson v = ojson::array();
  for (int d = 0; d < 3; ++d) v.push_back(double(sign * (a[d] - (b ? b[d] : 0.0f))));
  return v;
}

// Binds of named targets at weights, on every mesh node that has them.
ojson target_binds(const ojson& doc, size_t mesh_nodes, const std::vector<std::pair<const char*, double>>& terms) {
  ojson binds = ojson::array();
  for (size_t n = 0; n < mesh_nodes; ++n) {
    const ojson& mesh = doc["meshes"][n];
    if (!mesh.contains("extras") || !mesh["extras"].contains("targetNames")) continue;
    const ojson& names = mesh["extras"]["targetNames"];
    for (const auto& [name, w] : terms) {
      for (size_t k = 0; k < names.size(); ++k) {
        if (names[k] == name) binds.push_back({{"node", n}, {"index", k}, {"weight", w}});
      }
    }
  }
  return binds;
}

ojson vrm_expressions(const ojson& doc, size_t mesh_nodes) {
  using Terms = std::vector<std::pair<const char*, double>>;
  const std::vector<std::pair<const char*, Terms>> presets = {
      {"happy", {{"mouthSmileLeft", 0.8}, {"mouthSmileRight", 0.8}, {"cheekSquintLeft", 0.5}, {"cheekSquintRight", 0.5},
                 {"eyeSquintLeft", 0.3}, {"eyeSquintRight", 0.3}}},
      {"angry", {{"browDownLeft", 1}, {"browDownRight", 1}, {"noseSneerLeft", 0.4}, {"noseSneerRight", 0.4},
                 {"mouthPressLeft", 0.5}, {"mouthPressRight", 0.5}}},
      {"sad", {{"browInnerUp", 1}, {"mouthFrownLeft", 0.8}, {"mouthFrownRight", 0.8}, {"mouthShrugLower", 0.3}}},
      {"relaxed", {{"mouthSmileLeft", 0.4}, {"mouthSmileRight", 0.4}, {"eyeBlinkLeft", 0.25}, {"eyeBlinkRight", 0.25}}},
      {"surprised", {{"eyeWideLeft", 1}, {"eyeWideRight", 1}, {"browInnerUp", 1}, {"browOuterUpLeft", 1},
                     {"browOuterUpRight", 1}, {"jawOpen", 0.3}}},
      {"aa", {{"viseme_aa", 1}}},
      {"ih", {{"viseme_I", 1}}},
      {"ou", {{"viseme_U", 1}}},
      {"ee", {{"viseme_E", 1}}},
      {"oh", {{"viseme_O", 1}}},
      {"blink", {{"eyeBlinkLeft", 1}, {"eyeBlinkRight", 1}}},
      {"blinkLeft", {{"eyeBlinkLeft", 1}}},
      {"blinkRight", {{"eyeBlinkRight", 1}}},
      {"lookUp", {{"eyeLookUpLeft", 1}, {"eyeLookUpRight", 1}}},
      {"lookDown", {{"eyeLookDownLeft", 1}, {"eyeLookDownRight", 1}}},
      {"lookLeft", {{"eyeLookOutLeft", 1}, {"eyeLookInRight", 1}}},
      {"lookRight", {{"eyeLookInLeft", 1}, {"eyeLookOutRight", 1}}},
      {"neutral", {}},
  };
  ojson preset = ojson::object();
  for (const auto& [name, terms] : presets) {
    preset[name] = {{"morphTargetBinds", target_binds(doc, mesh_nodes, terms)},
                    {"isBinary", false},
                    {"overrideBlink", "none"},
                    {"overrideLookAt", "none"},
                    {"overrideMouth", "none"}};
  }
  return {{"preset", preset}};
}

ojson vrm_extension(const FaceModel& model, const std::vector<ProfileJoint>& joints, size_t first_joint,
                    const ojson& doc, size_t mesh_nodes) {
  ojson bones = ojson::object();
  const float* head = nullptr;
  float eyes[3] = {0, 0, 0};
  for (size_t j = 0; j < joints.size(); ++j) {
    if (!joints[j].vrm.empty()) bones[joints[j].vrm] = {{"node", first_joint + j}};
    if (joints[j].name == "Head") head = joints[j].position;
    if (joints[j].name == "LeftEye" || joints[j].name == "RightEye") {
      for (int d = 0; d < 3; ++d) eyes[d] += 0.5f * joints[j].position[d];
    }
  }
  // Gaze targets turn the eyes kGazeYawDegrees, kGazeUpDegrees, kGazeDownDegrees at weight 1.
  auto range = [](double degrees) { return ojson{{"inputMaxValue", degrees}, {"outputScale", 1.0}}; };
  const bool mit = model.licence.rfind("MIT", 0) == 0;
  ojson meta = {{"name", model.name.substr(0, 256)},
                {"version", model.id},
                {"authors", ojson::array({model.source.substr(0, 256)})},
                {"copyrightInformation", model.licence.substr(0, 512)},
                {"licenseUrl", "https://vrm.dev/licenses/1.0/"},
                {"avatarPermission", "everyone"},
                {"allowExcessivelyViolentUsage", false},
                {"allowExcessivelySexualUsage", false},
                {"commercialUsage", "corporation"},
                {"allowPoliticalOrReligiousUsage", false},
                {"allowAntisocialOrHateUsage", false},
                {"creditNotation", "required"},
                {"allowRedistribution", true},
                {"modification", "allowModificationRedistribution"}};
  if (mit) meta["otherLicenseUrl"] = "https://opensource.org/license/mit";
  return {{"specVersion", "1.0"},
          {"meta", meta},
          {"humanoid", {{"humanBones", bones}}},
          {"lookAt",
           {{"offsetFromHeadBone", vec3(eyes, head)},
            {"type", "expression"},
            {"rangeMapHorizontalInner", range(kGazeYawDegrees)},
            {"rangeMapHorizontalOuter", range(kGazeYawDegrees)},
            {"rangeMapVerticalDown", range(kGazeDownDegrees)},
            {"rangeMapVerticalUp", range(kGazeUpDegrees)}}},
          {"expressions", vrm_expressions(doc, mesh_nodes)}};
}

// TalkingHead's poses (Ready Player Me's Mixamo rig) turn each UpLeg half a turn about z, its
// bones pointing down their +y: the legs' joints take that rest rotation and their children's
// offsets in its frame. TalkingHead also keeps the lowest point of the armature's meshes on the
// floor ("hip-feet balance", talkinghead.mjs 2661-2669), which would sink a head-only avatar to
// the ground: under each ToeBase hangs a marker mesh, the smallest part's triangles in a fully
// transparent material, centred on the toe.
void add_talkinghead_feet(ojson& doc, const std::vector<ProfileJoint>& joints, size_t first) {
  ojson& nodes = doc["nodes"];
  auto ends_with = [](const std::string& s, const char* t) {
    const std::string_view v(t);
    return s.size() >= v.size() && s.compare(s.size() - v.size(), v.size(), v) == 0;
  };
  // The part with the fewest targets (an eye socket): any part's triangles would do.
  size_t smallest = 0, best = SIZE_MAX;
  for (size_t m = 0; m < doc["meshes"].size(); ++m) {
    const auto& prim = doc["meshes"][m]["primitives"][0];
    const size_t count = prim.contains("targets") ? prim["targets"].size() : 0;
    if (count < best) {
      best = count;
      smallest = m;
    }
  }
  doc["materials"].push_back({{"name", "floor_marker"},
                              {"pbrMetallicRoughness", {{"baseColorFactor", {0.0, 0.0, 0.0, 0.0}}}},
                              {"alphaMode", "BLEND"}});
  const size_t material = doc["materials"].size() - 1;
  const auto& src = doc["meshes"][smallest]["primitives"][0];
  doc["meshes"].push_back({{"name", "floor_marker"},
                           {"primitives",
                            {{{"attributes", {{"POSITION", src["attributes"]["POSITION"]}}},
                              {"indices", src["indices"]},
                              {"material", material},
                              {"mode", 4}}}}});
  const size_t mesh = doc["meshes"].size() - 1;
  for (size_t j = 0; j < joints.size(); ++j) {
    ojson& n = nodes[first + j];
    const std::string& name = joints[j].name;
    if (ends_with(name, "UpLeg")) n["rotation"] = {0.0, 0.0, 1.0, 0.0};
    if ((ends_with(name, "Leg") && !ends_with(name, "UpLeg")) || ends_with(name, "Foot") || ends_with(name, "ToeBase")) {
      n["translation"][0] = -n["translation"][0].get<double>();
      n["translation"][1] = -n["translation"][1].get<double>();
    }
    if (ends_with(name, "ToeBase")) {
      ojson marker{{"name", name + "_floor_marker"}, {"mesh", mesh}};
      if (!n.contains("children")) n["children"] = ojson::array();
      n["children"].push_back(nodes.size());
      nodes.push_back(std::move(marker));
    }
  }
}

Status edit_profile_document(const FaceModel& model, const AvatarModel& avatar, const AvatarProfilePlan& plan,
                             ojson& doc) {
  ojson& nodes = doc["nodes"];
  const size_t parts = nodes.size();
  if (parts != avatar.parts.size() + 1) return internal_error("the profile's parts are not the avatar's");
  const std::vector<ProfileJoint> joints = profile_skeleton(avatar);
  const size_t armature = parts, first = parts + 1;
  std::vector<ojson> children(joints.size(), ojson::array());
  size_t head = 0, left_eye = 0, right_eye = 0;
  for (size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].parent >= 0) children[size_t(joints[j].parent)].push_back(first + j);
    if (joints[j].name == "Head") head = j;
    if (joints[j].name == "LeftEye") left_eye = j;
    if (joints[j].name == "RightEye") right_eye = j;
  }
  // Each part hangs from its joint, offset so that its vertices are the scan's lifted by `lift`.
  std::vector<size_t> owner(parts, head);
  for (const AvatarEye& e : avatar.eyes) owner[size_t(e.part) + 1] = e.centre[0] >= 0 ? left_eye : right_eye;
  for (size_t p = 0; p < parts; ++p) {
    nodes[p]["translation"] = vec3(joints[owner[p]].position, nullptr, -1.0f);
    children[owner[p]].push_back(p);
  }
  float lift[3];
  profile_lift(joints, lift);
  nodes.push_back({{"name", "Armature"}, {"children", ojson::array({first})}});
  for (size_t j = 0; j < joints.size(); ++j) {
    const ProfileJoint& jt = joints[j];
    // Hips at kProfileHips (its parent is the unmoved Armature), the rest relative to their parents.
    ojson n{{"name", jt.name},
            {"translation", jt.parent >= 0 ? vec3(jt.position, joints[size_t(jt.parent)].position)
                                           : vec3(kProfileHips)}};
    if (!children[j].empty()) n["children"] = children[j];
    nodes.push_back(std::move(n));
  }
  if (plan.profile == AvatarProfile::kTalkingHead) add_talkinghead_feet(doc, joints, first);
  doc["scenes"][0]["nodes"] = ojson::array({armature});
  doc["asset"]["extras"] = {{"pdeface",
                             {{"profile", avatar_profile_name(plan.profile)},
                              {"model", model.id},
                              {"lift_m", vec3(lift)},
                              {"licence", model.licence.substr(0, 512)},
                              {"derived", plan.derived},
                              {"skipped", plan.skipped}}}};
  if (plan.profile == AvatarProfile::kVrm) {
    if (!doc.contains("extensionsUsed")) doc["extensionsUsed"] = ojson::array();
    doc["extensionsUsed"].push_back("VRMC_vrm");
    doc["extensions"]["VRMC_vrm"] = vrm_extension(model, joints, first, doc, parts);
  }
  return Status::ok();
}

}  // namespace

void set_profile_hooks(const FaceModel& model, const AvatarModel& avatar, const AvatarProfilePlan& plan,
                       AvatarRigWriteOptions& options) {
  const TongueVertices tongue = find_tongue(avatar);
  const bool normals = options.normals;
  options.edit_target = [&avatar, &plan, tongue, normals](size_t t, std::vector<SparseMorphTarget>& out) {
    if (out.empty() || t >= plan.tongue.size()) return internal_error("the profile's targets are not the plan's");
    out[0].present = true;  // every profile target is on the face, the neutral ones too
    const double w = plan.tongue[t];
    if (w == 0 || tongue.part < 0) return Status::ok();
    SparseMorphTarget& s = out[size_t(tongue.part) + 1];
    const size_t n = avatar.parts[size_t(tongue.part)].vertex_count();
    std::vector<float> dp(3 * n, 0.0f), dn(normals ? 3 * n : 0, 0.0f);
    for (size_t k = 0; k < s.vertices.size(); ++k) {
      for (int d = 0; d < 3; ++d) {
        dp[3 * s.vertices[k] + size_t(d)] = s.positions[3 * k + size_t(d)];
        if (normals && !s.normals.empty()) dn[3 * s.vertices[k] + size_t(d)] = s.normals[3 * k + size_t(d)];
      }
    }
    for (uint32_t v : tongue.vertices) {
      for (int d = 0; d < 3; ++d) dp[3 * v + size_t(d)] += float(w * kTongueOut[d]);
    }
    s = sparse_morph_target(dp, dn);
    return Status::ok();
  };
  options.edit_document = [&model, &avatar, &plan](ojson& doc) { return edit_profile_document(model, avatar, plan, doc); };
}

}  // namespace pdeface
