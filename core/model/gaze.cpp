#include "core/model/gaze.h"

#include <cctype>
#include <cmath>
#include <cstdio>

namespace pdeface {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Field `k` of an eye: 0 left (AU61), 1 right (AU62), 2 up (AU63), 3 down (AU64).
double& field(EyeGaze& e, int k) { return k == 0 ? e.left : k == 1 ? e.right : k == 2 ? e.up : e.down; }
double field(const EyeGaze& e, int k) { return k == 0 ? e.left : k == 1 ? e.right : k == 2 ? e.up : e.down; }

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

struct ArkitGaze {
  const char* name;
  int eye;    // 0 left, 1 right
  int field;  // as field()
};
// Apple's order. Out of the left eye is towards +x (the subject's left): AU61 of that eye; out
// of the right eye is towards -x: AU62.
constexpr ArkitGaze kArkitGaze[] = {
    {"eyeLookDownLeft", 0, 3}, {"eyeLookInLeft", 0, 1},  {"eyeLookOutLeft", 0, 0},  {"eyeLookUpLeft", 0, 2},
    {"eyeLookDownRight", 1, 3}, {"eyeLookInRight", 1, 0}, {"eyeLookOutRight", 1, 1}, {"eyeLookUpRight", 1, 2},
};

// "AU61" / "61" / "L61" / "AU61L" ... -> (sides mask: 1 left eye, 2 right eye, field), or false.
bool parse_facs_gaze(std::string_view s, int* sides, int* k) {
  int mask = 3;
  if (s.size() >= 2 && (s[0] == 'a' || s[0] == 'A') && (s[1] == 'u' || s[1] == 'U')) {
    s.remove_prefix(2);
    if (!s.empty() && (s.back() == 'L' || s.back() == 'l')) mask = 1, s.remove_suffix(1);
    else if (!s.empty() && (s.back() == 'R' || s.back() == 'r')) mask = 2, s.remove_suffix(1);
  } else if (!s.empty() && (s[0] == 'L' || s[0] == 'l')) {
    mask = 1, s.remove_prefix(1);
  } else if (!s.empty() && (s[0] == 'R' || s[0] == 'r')) {
    mask = 2, s.remove_prefix(1);
  }
  if (s != "61" && s != "62" && s != "63" && s != "64") return false;
  *sides = mask;
  *k = s[1] - '1';
  return true;
}

}  // namespace

void Gaze::add(const Gaze& g, double w) {
  for (int e = 0; e < 2; ++e) {
    for (int k = 0; k < 4; ++k) field(eyes[e], k) += w * field(g.eyes[e], k);
  }
}

bool Gaze::operator==(const Gaze& o) const {
  for (int e = 0; e < 2; ++e) {
    const EyeGaze &a = eyes[e], &b = o.eyes[e];
    if (a.left != b.left || a.right != b.right || a.up != b.up || a.down != b.down) return false;
  }
  return true;
}

std::optional<Gaze> gaze_of_name(std::string_view name) {
  Gaze g;
  int sides = 0, k = 0;
  if (parse_facs_gaze(name, &sides, &k)) {
    for (int e = 0; e < 2; ++e) {
      if (sides & (1 << e)) field(g.eyes[e], k) = 1;
    }
    return g;
  }
  for (const ArkitGaze& a : kArkitGaze) {
    if (iequals(name, a.name)) {
      field(g.eyes[a.eye], a.field) = 1;
      return g;
    }
  }
  return std::nullopt;
}

std::vector<std::pair<std::string, Gaze>> gaze_targets(std::string_view name, bool arkit) {
  std::vector<std::pair<std::string, Gaze>> out;
  const std::optional<Gaze> g = gaze_of_name(name);
  if (!g) return out;
  if (!arkit) {
    int sides = 0, k = 0;
    if (parse_facs_gaze(name, &sides, &k)) {
      const std::string number = std::to_string(61 + k);
      out.push_back({sides == 3 ? "AU" + number : (sides == 1 ? "L" : "R") + number, *g});
    } else {  // an ARKit name under FACS naming: one eye's AU, as FACS's side letters write it
      for (const ArkitGaze& a : kArkitGaze) {
        if (iequals(name, a.name)) out.push_back({(a.eye == 0 ? "L" : "R") + std::to_string(61 + a.field), *g});
      }
    }
    return out;
  }
  for (const ArkitGaze& a : kArkitGaze) {
    Gaze one;
    field(one.eyes[a.eye], a.field) = field(g->eyes[a.eye], a.field);
    if (!one.zero()) out.push_back({a.name, one});
  }
  return out;
}

std::vector<std::pair<std::string, Gaze>> all_gaze_targets(bool arkit) {
  std::vector<std::pair<std::string, Gaze>> out;
  if (arkit) {
    for (const ArkitGaze& a : kArkitGaze) out.push_back(gaze_targets(a.name, true).front());
  } else {
    for (const char* n : {"AU61", "AU62", "AU63", "AU64"}) out.push_back(gaze_targets(n, false).front());
  }
  return out;
}

void eye_rotation(const EyeGaze& g, double r[9]) {
  const double yaw = kGazeYawDegrees * (g.left - g.right) * kPi / 180.0;
  const double pitch = (kGazeUpDegrees * g.up - kGazeDownDegrees * g.down) * kPi / 180.0;
  // Ry(yaw) * Rx(-pitch): Rx(-pitch) lifts +z towards +y by `pitch`; Ry(yaw) turns +z towards +x.
  const double cy = std::cos(yaw), sy = std::sin(yaw), cp = std::cos(pitch), sp = std::sin(pitch);
  const double ry[9] = {cy, 0, sy, 0, 1, 0, -sy, 0, cy};
  // Rx(a) = [1 0 0; 0 cos a -sin a; 0 sin a cos a] maps +z to (0, -sin a, cos a); with
  // a = -pitch that is (0, sin pitch, cos pitch): up for pitch > 0.
  const double rxp[9] = {1, 0, 0, 0, cp, sp, 0, -sp, cp};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double s = 0;
      for (int k = 0; k < 3; ++k) s += ry[3 * i + k] * rxp[3 * k + j];
      r[3 * i + j] = s;
    }
  }
}

std::string gaze_key(const Gaze& g) {
  if (g.zero()) return "";
  std::string s;
  for (int e = 0; e < 2; ++e) {
    for (int k = 0; k < 4; ++k) {
      char text[32];
      std::snprintf(text, sizeof text, "%.17g", field(g.eyes[e], k));
      s += (s.empty() ? "" : ",") + std::string(text);
    }
  }
  return s;
}

}  // namespace pdeface
