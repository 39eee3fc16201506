#include "server/rig_request.h"

#include <nlohmann/json.hpp>

#include "core/request/wire_values.h"
#include "server/synthesis_request.h"

namespace pdeface::server {

namespace {

using json = nlohmann::json;

Status set_names(RigRequest& r, std::string_view s) {
  if (s == "facs") {
    r.naming = TargetNaming::kFacs;
  } else if (s == "arkit") {
    r.naming = TargetNaming::kArkit;
  } else {
    return invalid_argument("unknown names '" + clip_name(s) + "' (expected facs or arkit)", "names");
  }
  return Status::ok();
}

Status set_format(RigRequest& r, std::string_view s) {
  if (s != "glb" && s != "gltf") {
    return invalid_argument("unknown format '" + clip_name(s) + "' (rigs are glb or gltf)", "format");
  }
  r.binary = s == "glb";
  return Status::ok();
}

Status set_compression(RigRequest& r, std::string_view s) {
  if (s == "draco") {
    return invalid_argument("KHR_draco_mesh_compression cannot carry morph targets (use none or meshopt)",
                            "compression");
  }
  if (s != "none" && s != "meshopt") {
    return invalid_argument("unknown compression '" + clip_name(s) + "' (expected none or meshopt)", "compression");
  }
  r.meshopt = s == "meshopt";
  return Status::ok();
}

Status set_normals(RigRequest& r, std::string_view s) {
  if (s != "true" && s != "false") return invalid_argument("must be true or false", "normals");
  r.normals = s == "true";
  return Status::ok();
}

}  // namespace

Expected<RigRequest> parse_rig_query(const std::multimap<std::string, std::string>& params) {
  RigRequest r;
  Resolution res;
  bool res_given = false;
  for (const auto& [key, v] : params) {
    if (params.count(key) > 1) return invalid_argument("given more than once", clip_name(key));
    if (key == "model") {
      if (v.size() > kMaxModelIdBytes) return invalid_argument("model id longer than 64 bytes", "model");
      r.model = v;
    } else if (key == "aus") {
      PDEFACE_ASSIGN_OR_RETURN(const std::vector<std::string> items,
                               split_entries(v, "AU1,L12,mouthSmileLeft", "aus"));
      for (const std::string& item : items) {
        if (item.find(':') != std::string::npos) {
          return invalid_argument("a rig lists targets, not weights ('" + clip_name(item) + "')", "aus." + clip_name(item));
        }
        if (r.aus.size() >= kMaxRigTargets) {
          return out_of_range("at most " + std::to_string(kMaxRigTargets) + " targets per rig", "aus");
        }
        r.aus.push_back(item);
      }
    } else if (key == "names") {
      PDEFACE_RETURN_IF_ERROR(set_names(r, v));
    } else if (key == "format") {
      PDEFACE_RETURN_IF_ERROR(set_format(r, v));
    } else if (key == "compression") {
      PDEFACE_RETURN_IF_ERROR(set_compression(r, v));
    } else if (key == "normals") {
      PDEFACE_RETURN_IF_ERROR(set_normals(r, v));
    } else if (key == "part") {
      PDEFACE_ASSIGN_OR_RETURN(r.part, parse_mesh_part(v, "part"));
    } else if (key == "u_per_patch" || key == "v_samples") {
      PDEFACE_ASSIGN_OR_RETURN((key == "u_per_patch" ? res.u_per_patch : res.v_samples),
                               parse_int(v, "resolution." + key));
      res_given = true;
    } else {
      return invalid_argument("unknown query parameter '" + clip_name(key) +
                                  "' (expected model, aus, names, format, compression, normals, part, "
                                  "u_per_patch, v_samples)",
                              clip_name(key));
    }
  }
  if (res_given) r.resolution = res;
  return r;
}

Expected<RigRequest> parse_avatar_query(const std::multimap<std::string, std::string>& params) {
  std::multimap<std::string, std::string> rest;
  std::optional<AvatarProfile> profile = AvatarProfile::kTalkingHead;
  for (const auto& [key, v] : params) {
    if (params.count(key) > 1) return invalid_argument("given more than once", clip_name(key));
    if (key == "profile") {
      PDEFACE_ASSIGN_OR_RETURN(profile, parse_avatar_profile(v, "profile"));
    } else if (key == "model" || key == "format" || key == "compression" || key == "normals" || key == "u_per_patch" ||
               key == "v_samples") {
      rest.emplace(key, v);
    } else {
      return invalid_argument("unknown query parameter '" + clip_name(key) +
                                  "' (expected profile, model, format, compression, normals, u_per_patch, v_samples)",
                              clip_name(key));
    }
  }
  // Without NORMAL morphs by default: with them the talkinghead profile is 20.3 MB and needs
  // about 30.5 MiB to build, over the default work budget (README, "Front-end profiles").
  if (!rest.count("normals")) rest.emplace("normals", "false");
  PDEFACE_ASSIGN_OR_RETURN(RigRequest r, parse_rig_query(rest));
  r.profile = profile;
  r.part = MeshPart::kAvatar;
  r.naming = TargetNaming::kArkit;
  return r;
}

Expected<AnimateRequest> parse_animate_json(std::string_view body) {
  const json j = json::parse(body.begin(), body.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return invalid_argument("the body is not valid JSON", "body");
  if (!j.is_object()) return invalid_argument("the body must be a JSON object", "body");
  AnimateRequest r;
  for (const auto& item : j.items()) {
    // Named references, not structured bindings: clang 14 (the fuzz build) cannot capture those.
    const std::string& key = item.key();
    const json& v = item.value();
    auto text = [&]() -> Expected<std::string> {
      if (!v.is_string()) return invalid_argument("must be a string", key);
      return clip_name(v.get<std::string>());
    };
    if (key == "model" || key == "names" || key == "format" || key == "compression" || key == "part") {
      PDEFACE_ASSIGN_OR_RETURN(const std::string s, text());
      if (key == "model") {
        if (v.get<std::string>().size() > kMaxModelIdBytes) {
          return invalid_argument("model id longer than 64 bytes", "model");
        }
        r.rig.model = s;
      }
      if (key == "names") PDEFACE_RETURN_IF_ERROR(set_names(r.rig, s));
      if (key == "format") PDEFACE_RETURN_IF_ERROR(set_format(r.rig, s));
      if (key == "compression") PDEFACE_RETURN_IF_ERROR(set_compression(r.rig, s));
      if (key == "part") {
        PDEFACE_ASSIGN_OR_RETURN(r.rig.part, parse_mesh_part(s, "part"));
      }
    } else if (key == "normals") {
      if (!v.is_boolean()) return invalid_argument("must be true or false", "normals");
      r.rig.normals = v.get<bool>();
    } else if (key == "resolution") {
      if (!v.is_object()) return invalid_argument("must be an object {u_per_patch, v_samples}", "resolution");
      Resolution res;
      for (const auto& [k, n] : v.items()) {
        const std::string field = "resolution." + clip_name(k);
        int* dst = k == "u_per_patch" ? &res.u_per_patch : k == "v_samples" ? &res.v_samples : nullptr;
        if (!dst) return invalid_argument("unknown key (expected u_per_patch, v_samples)", field);
        if (!n.is_number_integer() || n.get<int64_t>() < -(1 << 30) || n.get<int64_t>() > (1 << 30)) {
          return invalid_argument("must be an integer", field);
        }
        *dst = int(n.get<int64_t>());
      }
      r.rig.resolution = res;
    }
  }
  PDEFACE_ASSIGN_OR_RETURN(
      r.animation, parse_animation_json(j, {"model", "names", "format", "compression", "normals", "part", "resolution"}));
  return r;
}

}  // namespace pdeface::server
