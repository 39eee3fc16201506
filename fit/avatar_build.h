// Builds a model's avatar companion (core/avatar/avatar.h) from the fit's source data: the scan's
// parts named by an avatar config (vertex ranges of the neutral mesh, a material each), their
// UVs and triangles, per descriptor the deltas the same shapes give them, the seam where the
// head meets the PDE face, and the eyeball centres. `pdeface avatar` writes it.
//
// Avatar config (JSON, e.g. models/ict.avatar.json):
//   {"parts": [{"name": "head", "vertices": [0, 11247], "material": "skin", "seam": true}, ...],
//    "seam_blend_mm": 25, "delta_threshold_mm": 0.05}
// The seam part's triangles on a face vertex inside the PDE sheet's outer boundary (seen in
// the fit's projection) are left out, and of the rest only what is connected to the part's
// vertices beyond the face (`beyond_face`, the first vertex of the head and neck) is kept.
// An eye part with "cap_deg": [from, to] is a cap of that eye (AvatarPartSpec). A part may
// also name "group", "box": {"min", "max"} and "cut": true (AvatarPartSpec; models/makehuman.avatar.json).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/avatar/avatar.h"
#include "core/model/face_model.h"
#include "core/base/status.h"
#include "fit/fit_config.h"
#include "fit/fit_model.h"

namespace pdeface::fit {

struct AvatarPartSpec {
  std::string name;
  int first = 0, last = 0;  // inclusive vertex range of the neutral mesh
  AvatarMaterial material = AvatarMaterial::kSkin;
  bool seam = false;         // the head: joined to the face
  int beyond_face = -1;      // seam part: first vertex not of the scan's face (keep what connects to it)
  bool eye = false;          // an eyeball part (sclera or iris): gets a centre
  std::string eye_group;     // parts of one eye share the sclera's centre ("left", "right")
  // An eye cap (iris or pupil; "cap_deg": [from, to], degrees): a mesh of its own, the band
  // (a disc when `from` is 0) between `from` and `to` degrees off the eye's axis (its centre
  // toward the cornea's apex, the sclera vertex farthest from the centre, or +z when the
  // sclera is a plain ball with no cornea standing out of it), laid on the sclera
  // (where the ray from the centre leaves the sclera's triangles) plus kCapLiftM, so it shows
  // in front of the opaque eyeball and stays under the closed lids (seated 0.3 mm off it,
  // core/avatar/avatar.h). ICT's own iris is an inner ball under a cornea its renderer makes clear;
  // drawn opaque it is hidden. Needs the eye's sclera part listed before it; its vertex range
  // names the scan vertices whose deltas it takes (each cap vertex the nearest one's).
  double cap_from_deg = -1, cap_to_deg = -1;
  // Closed meshes (MakeHuman's body holds the head, the mouth cavity and the eye sockets in one
  // group): `group` keeps only triangles of that OBJ `g` group; `box` (model frame, m, the
  // nose tip at 0, scaled by the fit config's layout) only triangles with every corner inside;
  // `cut` only the triangles the face selection holds but the openings' cuts removed (the
  // mouth cavity and the socket pits behind the lids); `uncut` all but those.
  std::string group;
  bool has_box = false;
  std::array<double, 3> box_min = {0, 0, 0}, box_max = {0, 0, 0};
  bool cut = false, uncut = false;
};
inline constexpr double kCapLiftM = 0.0001;

struct AvatarConfig {
  std::vector<AvatarPartSpec> parts;
  double seam_blend_mm = 25;
  double delta_threshold_mm = 0.05;
};

Expected<AvatarConfig> load_avatar_config(const std::string& path);

// The avatar of `model` (fitted from `source` with `config`).
Expected<AvatarModel> build_avatar(const FitConfig& config, const SourceData& source, const FaceModel& model,
                                   const AvatarConfig& avatar_config);

}  // namespace pdeface::fit
