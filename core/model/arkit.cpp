#include "core/model/arkit.h"

#include <algorithm>
#include <cctype>

namespace pdeface {

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// `a` equals `lower_b` (already lower case) ignoring the case of `a`; no allocation, since
// every AU name of every request is looked up here against ~60 shapes.
bool equals_lower(std::string_view a, std::string_view lower_b) {
  if (a.size() != lower_b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != static_cast<unsigned char>(lower_b[i])) return false;
  }
  return true;
}

bool ends_with(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

}  // namespace

const std::vector<ArkitShape>& arkit_shapes() {
  // Apple's ARFaceAnchor.BlendShapeLocation list; AU terms from ICT-FaceKit's README table.
  static const std::vector<ArkitShape> kShapes = {
      {"eyeBlinkLeft", {{"L45", 1}}},
      {"eyeLookDownLeft", {}},
      {"eyeLookInLeft", {}},
      {"eyeLookOutLeft", {}},
      {"eyeLookUpLeft", {}},
      {"eyeSquintLeft", {{"L7", 1}}},
      {"eyeWideLeft", {{"L5", 1}}},
      {"eyeBlinkRight", {{"R45", 1}}},
      {"eyeLookDownRight", {}},
      {"eyeLookInRight", {}},
      {"eyeLookOutRight", {}},
      {"eyeLookUpRight", {}},
      {"eyeSquintRight", {{"R7", 1}}},
      {"eyeWideRight", {{"R5", 1}}},
      {"jawForward", {{"AU29", 1}}},
      {"jawLeft", {{"L30", 1}}},
      {"jawRight", {{"R30", 1}}},
      {"jawOpen", {{"AU27", 1}}},
      {"mouthClose", {}},
      {"mouthFunnel", {{"AU22", 1}}},
      {"mouthPucker", {{"AU18", 1}}},
      {"mouthLeft", {}},
      {"mouthRight", {}},
      {"mouthSmileLeft", {{"L12", 1}}},
      {"mouthSmileRight", {{"R12", 1}}},
      {"mouthFrownLeft", {{"L15", 1}}},
      {"mouthFrownRight", {{"R15", 1}}},
      {"mouthDimpleLeft", {{"L14", 1}}},
      {"mouthDimpleRight", {{"R14", 1}}},
      {"mouthStretchLeft", {{"L20", 1}}},
      {"mouthStretchRight", {{"R20", 1}}},
      {"mouthRollLower", {{"AU28", 0.5}}},
      {"mouthRollUpper", {{"AU28", 0.5}}},
      {"mouthShrugLower", {{"AU17", 1}}},
      {"mouthShrugUpper", {{"AU10", 1}}},
      {"mouthPressLeft", {{"L24", 1}}},
      {"mouthPressRight", {{"R24", 1}}},
      {"mouthLowerDownLeft", {{"L16", 1}}},
      {"mouthLowerDownRight", {{"R16", 1}}},
      {"mouthUpperUpLeft", {{"L11", 1}}},
      {"mouthUpperUpRight", {{"R11", 1}}},
      {"browDownLeft", {{"L4", 1}}},
      {"browDownRight", {{"R4", 1}}},
      {"browInnerUp", {{"AU1", 1}}},
      {"browOuterUpLeft", {{"L2", 1}}},
      {"browOuterUpRight", {{"R2", 1}}},
      {"cheekPuff", {{"AU33", 1}}},
      {"cheekSquintLeft", {{"L6", 1}}},
      {"cheekSquintRight", {{"R6", 1}}},
      {"noseSneerLeft", {{"L9", 1}}},
      {"noseSneerRight", {{"R9", 1}}},
      {"tongueOut", {}},
  };
  return kShapes;
}

const std::vector<ArkitShape>& ict_extra_shapes() {
  static const std::vector<ArkitShape> kExtra = {
      {"browInnerUp_L", {{"L1", 1}}}, {"browInnerUp_R", {{"R1", 1}}}, {"cheekPuff_L", {{"L33", 1}}},
      {"cheekPuff_R", {{"R33", 1}}},  {"cheekRaiser_L", {}},          {"cheekRaiser_R", {}},
  };
  return kExtra;
}

const std::vector<ArkitShape>& tracker_channels() {
  // Live Link Face's CSV and OSC channels after the 52 shapes.
  static const std::vector<ArkitShape> kChannels = {
      {"HeadYaw", {}},     {"HeadPitch", {}},     {"HeadRoll", {}},
      {"LeftEyeYaw", {}},  {"LeftEyePitch", {}},  {"LeftEyeRoll", {}},
      {"RightEyeYaw", {}}, {"RightEyePitch", {}}, {"RightEyeRoll", {}},
  };
  return kChannels;
}

bool is_tracker_channel(std::string_view name) {
  const std::string key = lower(name);
  for (const ArkitShape& s : tracker_channels()) {
    if (equals_lower(s.name, key)) return true;
  }
  return false;
}

const ArkitShape* find_arkit_shape(std::string_view name) {
  if (name.empty() || name.size() > 64) return nullptr;
  const std::string key = lower(name);
  for (const ArkitShape& s : tracker_channels()) {
    if (equals_lower(s.name, key)) return &s;
  }
  for (const ArkitShape& s : ict_extra_shapes()) {
    if (equals_lower(s.name, key)) return &s;
  }
  // ICT writes Left/Right as a _L/_R suffix: mouthSmile_L is ARKit's mouthSmileLeft.
  std::string arkit = key;
  if (ends_with(key, "_l")) arkit = key.substr(0, key.size() - 2) + "left";
  if (ends_with(key, "_r")) arkit = key.substr(0, key.size() - 2) + "right";
  for (const ArkitShape& s : arkit_shapes()) {
    if (equals_lower(s.name, arkit)) return &s;
  }
  return nullptr;
}

namespace {

// The one ARKit-52 shape of `table` that is exactly `au` at weight 1, or empty.
}  // namespace

std::string arkit_name_in_table(const std::vector<ArkitShape>& table, std::string_view au) {
  std::string found;
  for (const ArkitShape& s : table) {
    if (s.terms.size() == 1 && s.terms[0].au == au && s.terms[0].weight == 1.0 && is_arkit52_name(s.name)) {
      if (!found.empty()) return {};
      found = s.name;
    }
  }
  return found;
}

std::string arkit_name_for_au(std::string_view canonical_au) { return arkit_name_in_table(arkit_shapes(), canonical_au); }

bool is_arkit52_name(std::string_view name) {
  for (const ArkitShape& s : arkit_shapes()) {
    if (s.name == name) return true;
  }
  return false;
}

const std::vector<ArkitShape>& ict_name_table() {
  static const std::vector<ArkitShape> kTable = [] {
    std::vector<ArkitShape> t;
    for (const auto* list : {&arkit_shapes(), &ict_extra_shapes()}) {
      for (const ArkitShape& s : *list) {
        if (!s.terms.empty()) t.push_back(s);
      }
    }
    std::sort(t.begin(), t.end(), [](const ArkitShape& a, const ArkitShape& b) { return a.name < b.name; });
    return t;
  }();
  return kTable;
}

}  // namespace pdeface
