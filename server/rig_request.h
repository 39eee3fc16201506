// Rig and animation requests in service terms (no HTTP), and their parsing from the wire:
// the GET /v1/rig query string and the POST /v1/animate JSON body. Strict like
// synthesis_request.h: an unknown key, a wrong type or an unknown value is an error naming
// the field; AU names, keyframes and resolutions are checked by core.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/rig/animation.h"
#include "core/rig/avatar_profile.h"
#include "core/request/face_mesh.h"
#include "core/rig/rig.h"
#include "core/base/status.h"
#include "core/surface/tessellate.h"

namespace pdeface::server {

struct RigRequest {
  std::string model;               // empty: the server's default model
  std::vector<std::string> aus;    // targets as written (FACS or ARKit names); empty: the default list
  TargetNaming naming = TargetNaming::kFacs;
  std::optional<Resolution> resolution;  // absent: the default (12 x 73)
  bool binary = true;    // glb; false: gltf
  // Default uncompressed: every glTF viewer reads it; EXT_meshopt_compression (about 2-3.5x
  // smaller, measured in the README) needs a loader with a meshopt decoder.
  bool meshopt = false;
  bool normals = true;   // NORMAL morph targets
  // face (default): the PDE face's rig; avatar: one mesh per part, each with the targets that
  // move it (core/rig/avatar_rig.h), gaze targets on the eyes.
  MeshPart part = MeshPart::kFace;
  // GET /v1/avatar: the avatar as a front-end loads it (core/rig/avatar_profile.h); then part is
  // avatar, names arkit and aus empty.
  std::optional<AvatarProfile> profile;
};

struct AnimateRequest {
  RigRequest rig;  // rig.aus unused: the targets are the AUs the keyframes use
  AnimationRequest animation;
};

// GET /v1/rig: model= aus=AU1,L12,mouthSmileLeft names=facs|arkit u_per_patch= v_samples=
// format=glb|gltf compression=none|meshopt normals=true|false part=face|avatar. Each at most once.
Expected<RigRequest> parse_rig_query(const std::multimap<std::string, std::string>& params);

// GET /v1/avatar: profile=talkinghead (default)|vrm|arkit model= format= compression= normals=
// u_per_patch= v_samples= (as GET /v1/rig; normals defaults to false here). Each at most once.
Expected<RigRequest> parse_avatar_query(const std::multimap<std::string, std::string>& params);

// POST /v1/animate: the body of core/rig/animation.h parse_animation_json plus "model", "names",
// "format", "compression", "normals", "part" and "resolution": {"u_per_patch", "v_samples"}.
Expected<AnimateRequest> parse_animate_json(std::string_view body);

}  // namespace pdeface::server
