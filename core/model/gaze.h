// Gaze, FACS AU61-AU64 (eyes turn left, right, up, down), as a rotation of each eye's parts
// (eyeball and iris) about the eye's centre (AvatarModel::eyes). No scan shape of ICT's data
// moves the eyes and no model has such descriptors, so gaze is an avatar control, not a PDE
// descriptor: a face-only request naming AU61 is refused (AU61 is not in the
// model), an avatar request turns the eyes.
//
// Frame: the model's, the face looking down +z with y up, +x the subject's left (core/model/arkit.h).
// "Left" is the subject's left: AU61 turns both eyes' gaze towards +x.
// At weight 1: kGazeYawDegrees to the side, kGazeUpDegrees up, kGazeDownDegrees down. Per eye,
// yaw = kGazeYawDegrees * (left - right) (positive towards +x) and pitch = kGazeUpDegrees * up
// - kGazeDownDegrees * down (positive up); the eye is turned by pitch about its horizontal
// axis, then by yaw about the vertical (Fick's gimbal: the eye's horizon stays level).
// ARKit's per-eye shapes name one eye each: eyeLookOutLeft is the left eye turning out (to the
// subject's left, AU61 of that eye), eyeLookInLeft the left eye turning in (AU62), and for the
// right eye eyeLookInRight is AU61, eyeLookOutRight AU62; eyeLookUp*/Down* are AU63/AU64.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pdeface {

inline constexpr double kGazeYawDegrees = 30.0;
inline constexpr double kGazeUpDegrees = 25.0;
inline constexpr double kGazeDownDegrees = 30.0;

// One eye's gaze weights, each in [0, 1] as requests give them (sums of several names may
// exceed 1; the angles scale linearly).
struct EyeGaze {
  double left = 0, right = 0, up = 0, down = 0;  // AU61, AU62, AU63, AU64
  bool zero() const { return left == 0 && right == 0 && up == 0 && down == 0; }
};

// Both eyes: eyes[0] the subject's left eye (+x), eyes[1] the right.
struct Gaze {
  EyeGaze eyes[2];
  bool zero() const { return eyes[0].zero() && eyes[1].zero(); }
  void add(const Gaze& g, double w);  // this += w * g, per field
  bool operator==(const Gaze& o) const;
};

// The gaze a name stands for at weight 1, or nullopt when it is not a gaze name: "AU61".."AU64"
// (also "61", "au61"; both eyes), "L61".."R64" (one eye, FACS's side letters) and ARKit's eight
// eyeLook{In,Out,Up,Down}{Left,Right} (any case).
std::optional<Gaze> gaze_of_name(std::string_view name);

// The rig targets a gaze name becomes: facs, the canonical AU name once ("AU61", "L61");
// arkit, one ARKit shape per eye it turns ("AU61" -> eyeLookOutLeft + eyeLookInRight). Each
// with its gaze at weight 1. Empty when `name` is not a gaze name.
std::vector<std::pair<std::string, Gaze>> gaze_targets(std::string_view name, bool arkit);

// Every gaze target of a rig with the default list: facs AU61..AU64; arkit the eight eyeLook
// shapes in Apple's order.
std::vector<std::pair<std::string, Gaze>> all_gaze_targets(bool arkit);

// The rotation of one eye (row-major 3 x 3) for its gaze weights (see above).
void eye_rotation(const EyeGaze& gaze, double r[9]);

// A canonical text of the gaze for cache keys ("" when zero): the eight weights.
std::string gaze_key(const Gaze& gaze);

}  // namespace pdeface
