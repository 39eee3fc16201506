// ARKit-52 blendshape names (mouthSmileLeft, browInnerUp, jawOpen, ...) and ICT-FaceKit's
// spelling of them (mouthSmile_L), mapped onto FACS action units through ICT's table
// (docs/method.md section 7). Shared by the CLI and the server so both accept the same names.
//
// Side convention: "Left"/"_L" is the SUBJECT's left, as in ARKit (a face anchor's own frame)
// and as in FACS's L12; for a face that looks down +z with y up that is the +x half.
// mouthSmileLeft, mouthSmile_L and L12 therefore name the same thing.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/base/status.h"

namespace pdeface {

// One term of a shape's mapping: `weight` times the canonical AU `au` ("AU1", "L12", ...).
struct AuTerm {
  std::string au;
  double weight;
};

struct ArkitShape {
  std::string name;           // ARKit spelling, "mouthSmileLeft"
  std::vector<AuTerm> terms;  // empty: no FACS counterpart in ICT's table (eyeLookUpLeft, tongueOut, ...)
};

// The 52 ARKit shapes in Apple's order, each with its AU terms:
//   x_L / xLeft -> the one-sided AU ("L12"); shapes ARKit keeps bilateral map to the
//   bilateral AU (browInnerUp -> AU1, cheekPuff -> AU33, jawOpen -> AU27, mouthShrugLower ->
//   AU17); mouthRollLower and mouthRollUpper are each half of AU28 (ICT: AU28 = their sum);
//   jawLeft / jawRight -> L30 / R30. eyeLook*, mouthClose, mouthLeft/Right and tongueOut have
//   no AU in ICT's table and map to nothing.
const std::vector<ArkitShape>& arkit_shapes();

// ICT-FaceKit shapes that ARKit does not have: ICT splits browInnerUp and cheekPuff into
// halves (browInnerUp_L -> L1, cheekPuff_L -> L33) and adds cheekRaiser_L/_R (no AU: ICT's
// table gives AU6 to cheekSquint).
const std::vector<ArkitShape>& ict_extra_shapes();

// The channels face trackers send beside the 52 shapes that are no blendshape at all: Live
// Link Face's head and eye rotations (HeadYaw, HeadPitch, HeadRoll, LeftEyeYaw, ...,
// RightEyeRoll), in radians. Each maps to nothing (terms empty), so it is skipped and
// reported like eyeLookUpLeft; its value is not a weight and is not range-checked.
const std::vector<ArkitShape>& tracker_channels();

// The shape named `name` in ARKit spelling ("mouthSmileLeft"), ICT spelling
// ("mouthSmile_L", "browInnerUp_L") or a tracker channel ("HeadYaw"), compared without regard
// to case; nullptr when it is none of them. The pointer is into one of the static tables above.
const ArkitShape* find_arkit_shape(std::string_view name);

// True when `name` is one of tracker_channels().
bool is_tracker_channel(std::string_view name);

// The ARKit name of a canonical AU when exactly one ARKit shape is that AU at weight 1
// ("L12" -> "mouthSmileLeft", "AU1" -> "browInnerUp", "AU27" -> "jawOpen"); empty otherwise
// ("AU12" is mouthSmileLeft + mouthSmileRight, two shapes).
std::string arkit_name_for_au(std::string_view canonical_au);

// ICT's table as a model's name table (FaceModel::arkit_names): every shape of arkit_shapes()
// and ict_extra_shapes() that has terms, ascending by name.
const std::vector<ArkitShape>& ict_name_table();

// The ARKit-52 shape of `table` that is exactly `au` at weight 1, when exactly one is; empty
// otherwise (arkit_name_for_au over ICT's table, model_arkit_name_for_au over a model's).
std::string arkit_name_in_table(const std::vector<ArkitShape>& table, std::string_view au);

// True when `name` is one of the 52 ARKit shapes, spelled exactly as Apple does.
bool is_arkit52_name(std::string_view name);

}  // namespace pdeface
