// Front-end profiles (core/rig/avatar_profile.h) of the bundled ict-hifi avatar, read back from the
// written glb, and the lip-sync (core/rig/lip_sync.h): the names each front-end asks for, the parts
// kept where the scan has them under their joints, the derived targets listed and moving what
// their recipes say (tongueOut the tongue), VRM's binds pointing at the targets they name;
// visemes that blend (weights summing to 1, no step between keys), blinks that close the eyes.
#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "core/model/arkit.h"
#include "core/formats/avatar_io.h"
#include "core/rig/avatar_profile.h"
#include "core/rig/lip_sync.h"
#include "core/formats/model_io.h"
#include "tests/support/bundled_avatar.h"
#include "tests/support/glb_reader.h"

namespace pdeface {
namespace {

const std::string kModel = std::string(PDEFACE_TEST_MODELS_DIR) + "/ict-hifi.pdef";

using Loaded = test::ModelWithAvatar;

const Loaded& bundled() { return test::bundled_model_with_avatar(kModel); }

// A profile at a coarse grid (the avatar's parts are the same at every grid), read back.
test::GltfFile written(AvatarProfile profile, const AvatarProfilePlan** plan_out = nullptr) {
  static std::map<AvatarProfile, std::pair<AvatarProfilePlan, test::GltfFile>> cache;
  auto it = cache.find(profile);
  if (it == cache.end()) {
    const Loaded& l = bundled();
    auto plan = plan_avatar_profile(l.model, profile);
    EXPECT_TRUE(plan.has_value()) << plan.status().to_string();
    AvatarRigWriteOptions o;
    o.normals = false;
    // The hooks hold the plan by reference: write from the copy that stays in the cache.
    it = cache.emplace(profile, std::make_pair(*plan, test::GltfFile{})).first;
    set_profile_hooks(l.model, l.avatar, it->second.first, o);
    auto bytes = write_avatar_rig(l.model, l.avatar, Resolution{3, 19}, it->second.first.rig, o);
    EXPECT_TRUE(bytes.has_value()) << bytes.status().to_string();
    auto f = test::read_gltf(*bytes);
    EXPECT_TRUE(f.has_value());
    it->second.second = *f;
  }
  if (plan_out) *plan_out = &it->second.first;
  return it->second.second;
}

std::vector<std::string> names_of(const nlohmann::json& mesh) {
  return mesh.at("extras").at("targetNames").get<std::vector<std::string>>();
}

TEST(AvatarProfile, TalkingHeadHasEveryArkitVisemeAndExtraName) {
  auto plan = plan_avatar_profile(bundled().model, AvatarProfile::kTalkingHead);
  ASSERT_TRUE(plan.has_value());
  std::vector<std::string> names;
  for (const RigTargetPlan& t : plan->rig.targets) names.push_back(t.name);
  ASSERT_EQ(names.size(), 72u);
  for (size_t i = 0; i < arkit_shapes().size(); ++i) EXPECT_EQ(names[i], arkit_shapes()[i].name);
  for (size_t i = 0; i < 15; ++i) EXPECT_EQ(names[52 + i], oculus_visemes()[i]);
  for (const char* extra : {"mouthOpen", "mouthSmile", "eyesClosed", "eyesLookUp", "eyesLookDown"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), extra), names.end()) << extra;
  }
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  // Derived: the four ARKit shapes ICT has no shape for, the visemes and the extras.
  EXPECT_EQ(plan->derived.size(), 4u + 15u + 5u);
  auto arkit = plan_avatar_profile(bundled().model, AvatarProfile::kArkit);
  ASSERT_TRUE(arkit.has_value());
  EXPECT_EQ(arkit->rig.targets.size(), 52u);
}

TEST(AvatarProfile, ArmatureHasTalkingHeadsNodesAndKeepsPartsInPlace) {
  const test::GltfFile f = written(AvatarProfile::kTalkingHead);
  const auto& nodes = f.json.at("nodes");
  ASSERT_EQ(f.json.at("scenes").at(0).at("nodes").size(), 1u);
  const size_t root = f.json["scenes"][0]["nodes"][0].get<size_t>();
  EXPECT_EQ(nodes.at(root).at("name"), "Armature");
  std::map<std::string, size_t> by_name;
  std::vector<int> parent(nodes.size(), -1);
  for (size_t i = 0; i < nodes.size(); ++i) {
    by_name[nodes[i].at("name").get<std::string>()] = i;
    if (nodes[i].contains("children")) {
      for (const auto& c : nodes[i]["children"]) parent[c.get<size_t>()] = int(i);
    }
  }
  // What TalkingHead 1.7's showAvatar looks up before anything else.
  std::vector<std::string> required = {"Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "LeftEye", "RightEye"};
  for (const char* side : {"Left", "Right"}) {
    for (const char* j : {"Shoulder", "Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot", "ToeBase"}) {
      required.push_back(std::string(side) + j);
    }
    for (const char* g : {"Thumb", "Index", "Middle", "Ring", "Pinky"}) {
      for (int k = 1; k <= 3; ++k) required.push_back(std::string(side) + "Hand" + g + std::to_string(k));
    }
  }
  for (const std::string& n : required) EXPECT_TRUE(by_name.count(n)) << n;
  // Every mesh node's world offset is the file's lift: the parts move together, as the scan has them.
  const auto& lift = f.json["asset"]["extras"]["pdeface"]["lift_m"];
  EXPECT_NEAR(nodes[by_name["Hips"]]["translation"][1].get<double>(), 1.0, 1e-9);
  EXPECT_GT(lift[1].get<double>(), 1.0);  // the scan's Hips are below its origin
  size_t markers = 0;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (!nodes[i].contains("mesh")) continue;
    if (nodes[i]["name"].get<std::string>().find("floor_marker") != std::string::npos) {
      // TalkingHead keeps the armature's lowest mesh on the floor: a marker under each foot.
      EXPECT_NE(nodes[size_t(parent[i])]["name"].get<std::string>().find("ToeBase"), std::string::npos);
      ++markers;
      continue;
    }
    double w[3] = {0, 0, 0};
    for (int n = int(i); n >= 0; n = parent[size_t(n)]) {
      if (nodes[size_t(n)].contains("translation")) {
        for (int d = 0; d < 3; ++d) w[d] += nodes[size_t(n)]["translation"][size_t(d)].get<double>();
      }
    }
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(w[d], lift[size_t(d)].get<double>(), 1e-6) << nodes[i]["name"];
    const std::string name = nodes[i]["name"].get<std::string>();
    const std::string joint = nodes[size_t(parent[i])]["name"].get<std::string>();
    if (name.find("eyeball_left") != std::string::npos || name.find("iris_left") != std::string::npos ||
        name.find("pupil_left") != std::string::npos) {
      EXPECT_EQ(joint, "LeftEye");
    } else if (name.find("_right") != std::string::npos && name.find("socket") == std::string::npos) {
      EXPECT_EQ(joint, "RightEye");
    } else {
      EXPECT_EQ(joint, "Head") << name;
    }
  }
  EXPECT_EQ(markers, 2u);
  EXPECT_EQ(f.json["asset"]["extras"]["pdeface"]["derived"].size(), 24u);
}

TEST(AvatarProfile, TongueOutMovesTheTongueOut) {
  const TongueVertices tongue = find_tongue(bundled().avatar);
  ASSERT_GE(tongue.part, 0);
  EXPECT_GT(tongue.vertices.size(), 100u);
  const test::GltfFile f = written(AvatarProfile::kTalkingHead);
  const auto& mesh = f.json.at("meshes").at(size_t(tongue.part) + 1);
  const std::vector<std::string> names = names_of(mesh);
  const auto at = std::find(names.begin(), names.end(), "tongueOut");
  ASSERT_NE(at, names.end());
  const auto& target = mesh["primitives"][0]["targets"][size_t(at - names.begin())];
  auto dp = f.accessor<float>(target.at("POSITION").get<int>());
  ASSERT_TRUE(dp.has_value());
  double z = 0;
  for (uint32_t v : tongue.vertices) z += (*dp)[3 * v + 2];
  // The tongue's shift plus what a fifth of jawOpen does to it.
  EXPECT_GT(z / double(tongue.vertices.size()), 0.025);
}

TEST(AvatarProfile, VrmBindsNameTheirTargets) {
  const test::GltfFile f = written(AvatarProfile::kVrm);
  const auto& vrm = f.json.at("extensions").at("VRMC_vrm");
  EXPECT_EQ(vrm.at("specVersion"), "1.0");
  EXPECT_NE(vrm["meta"]["otherLicenseUrl"].get<std::string>().find("mit"), std::string::npos);
  for (const char* bone : {"hips", "spine", "head", "leftUpperLeg", "leftLowerLeg", "leftFoot", "rightUpperLeg",
                           "rightLowerLeg", "rightFoot", "leftUpperArm", "leftLowerArm", "leftHand", "rightUpperArm",
                           "rightLowerArm", "rightHand", "leftEye", "rightEye"}) {
    EXPECT_TRUE(vrm["humanoid"]["humanBones"].contains(bone)) << bone;
  }
  const std::map<std::string, std::string> first = {{"aa", "viseme_aa"}, {"blink", "eyeBlinkLeft"}, {"happy", "mouthSmileLeft"}};
  for (const auto& [expression, target] : first) {
    const auto& binds = vrm["expressions"]["preset"][expression]["morphTargetBinds"];
    ASSERT_FALSE(binds.empty()) << expression;
    const auto& b = binds[0];
    const auto& mesh = f.json["meshes"][b["node"].get<size_t>()];
    EXPECT_EQ(names_of(mesh)[b["index"].get<size_t>()], target) << expression;
  }
  EXPECT_EQ(std::find(f.json["extensionsUsed"].begin(), f.json["extensionsUsed"].end(), "VRMC_vrm") ==
                f.json["extensionsUsed"].end(),
            false);
}

SpeechTrack sample_track() {
  // "map": m (PP), a (aa), p (PP), then a pause.
  SpeechTrack t;
  t.phonemes = {{0.0, "_"}, {0.1, "m"}, {0.2, "a"}, {0.4, "p"}, {0.5, "_:"}};
  t.words = {{0.1, 0.4, "map"}};
  t.duration_s = 4.0;
  return t;
}

TEST(LipSync, PhonemesMapToOculusVisemes) {
  EXPECT_STREQ(viseme_of_phoneme("p"), "PP");
  EXPECT_STREQ(viseme_of_phoneme("oU"), "O");
  EXPECT_STREQ(viseme_of_phoneme("tS"), "CH");
  EXPECT_STREQ(viseme_of_phoneme("_:"), "sil");
  EXPECT_STREQ(viseme_of_phoneme("i:"), "I");
  EXPECT_STREQ(viseme_of_phoneme("a2"), "aa");  // a variant: its listed prefix
  const VisemeTimes v = track_visemes(sample_track());
  ASSERT_EQ(v.visemes.size(), 5u);
  EXPECT_EQ(v.visemes[1], "PP");
  EXPECT_NEAR(v.times_ms[2], 200, 1e-9);
}

TEST(LipSync, VisemesBlendAndEyesBlink) {
  std::vector<std::string> targets = oculus_visemes();
  targets.push_back("eyeBlinkLeft");
  targets.push_back("eyeLookUpLeft");
  auto a = lip_sync_animation(sample_track(), targets);
  ASSERT_TRUE(a.has_value());
  const size_t n = targets.size(), keys = a->times.size();
  ASSERT_EQ(a->values.size(), keys * n);
  double blink = 0, largest_step = 0;
  for (size_t k = 0; k < keys; ++k) {
    double sum = 0;
    for (size_t c = 0; c < 15; ++c) sum += a->values[k * n + c];
    EXPECT_NEAR(sum, 1.0, 1e-4) << "key " << k;  // the visemes share one mouth
    blink = std::max(blink, double(a->values[k * n + 15]));
    if (k > 0) {
      for (size_t c = 0; c < 15; ++c) {
        largest_step = std::max(largest_step, std::fabs(double(a->values[k * n + c]) - a->values[(k - 1) * n + c]));
      }
    }
  }
  // At the open vowel's centre (0.3 s) aa leads; between m and a both show (a blend, no step).
  const size_t aa = 10, pp = 1;
  const size_t at = 9;  // 0.3 s at 30 keys a second
  EXPECT_GT(a->values[at * n + aa], 0.5);
  const size_t mid = 6;  // 0.2 s: where m ends and a begins
  EXPECT_GT(a->values[mid * n + aa], 0.1);
  EXPECT_GT(a->values[mid * n + pp], 0.1);
  EXPECT_LT(largest_step, 0.6);
  EXPECT_GT(blink, 0.9);  // at least one blink in 4 s
}

TEST(LipSync, WavHeader) {
  const std::string w = wav_bytes({0, 1000, -1000}, 22050);
  ASSERT_EQ(w.size(), 44u + 6u);
  EXPECT_EQ(w.substr(0, 4), "RIFF");
  EXPECT_EQ(w.substr(8, 8), "WAVEfmt ");
  EXPECT_EQ(w.substr(36, 4), "data");
}

}  // namespace
}  // namespace pdeface
