#include "server/synthesis_request.h"

#include <nlohmann/json.hpp>

#include "core/model/action_units.h"
#include "core/request/wire_values.h"

namespace pdeface::server {

namespace {

using json = nlohmann::ordered_json;  // keeps the user's order of "aus" for error messages

Expected<MeshFormat> parse_format(std::string_view s) { return parse_mesh_format(s, "format"); }

Expected<bool> parse_compression(std::string_view s) {
  if (s == "draco") return true;
  if (s == "none") return false;
  return invalid_argument("unknown compression '" + clip_name(s) + "' (expected draco or none)", "compression");
}

Status set_model(SynthesisRequest& r, std::string_view s) {
  if (s.size() > kMaxModelIdBytes) return invalid_argument("model id longer than 64 bytes", "model");
  r.model = std::string(s);
  return Status::ok();
}

// Checks after both forms: compression against format.
Status finish(SynthesisRequest& r, bool compression_given) {
  if (r.part == MeshPart::kAvatar && r.format == MeshFormat::kObj) {
    return invalid_argument("part avatar is glb or gltf only (format obj has the face alone)", "part");
  }
  if (r.format == MeshFormat::kObj) {
    if (compression_given && r.draco) {
      return invalid_argument("format obj has no Draco form (use compression none)", "compression");
    }
    r.draco = false;
  }
  return Status::ok();
}

}  // namespace

Expected<SynthesisRequest> parse_synthesis_json(std::string_view body) {
  json j = json::parse(body.begin(), body.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return invalid_argument("the body is not valid JSON", "body");
  if (!j.is_object()) return invalid_argument("the body must be a JSON object", "body");
  SynthesisRequest r;
  bool compression_given = false;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& key = it.key();
    const json& v = it.value();
    if (key == "model") {
      PDEFACE_ASSIGN_OR_RETURN(r.model, json_string(v, "model", kMaxModelIdBytes));
    } else if (key == "aus") {
      if (!v.is_object()) return invalid_argument("must be an object of AU name to weight", "aus");
      if (v.size() > kMaxRequestAus) return invalid_argument("more than 128 action units", "aus");
      for (auto a = v.begin(); a != v.end(); ++a) {
        PDEFACE_ASSIGN_OR_RETURN(const double w, json_weight(a.value(), "aus." + clip_name(a.key())));
        r.face.aus.emplace_back(a.key(), w);
      }
    } else if (key == "expression") {
      PDEFACE_ASSIGN_OR_RETURN(r.face.expression, json_string(v, "expression", 64));
    } else if (key == "expression_weight") {
      PDEFACE_ASSIGN_OR_RETURN(r.face.expression_weight, json_weight(v, "expression_weight"));
    } else if (key == "resolution") {
      if (!v.is_object()) return invalid_argument("must be an object {u_per_patch, v_samples}", "resolution");
      Resolution res;
      for (auto a = v.begin(); a != v.end(); ++a) {
        const std::string field = "resolution." + clip_name(a.key());
        int* dst = a.key() == "u_per_patch" ? &res.u_per_patch : a.key() == "v_samples" ? &res.v_samples : nullptr;
        if (!dst) return invalid_argument("unknown key (expected u_per_patch, v_samples)", field);
        PDEFACE_ASSIGN_OR_RETURN(*dst, json_int(a.value(), field));
      }
      r.resolution = res;
    } else if (key == "format") {
      PDEFACE_ASSIGN_OR_RETURN(const std::string s, json_string(v, "format", 64));
      PDEFACE_ASSIGN_OR_RETURN(r.format, parse_format(s));
    } else if (key == "part") {
      PDEFACE_ASSIGN_OR_RETURN(const std::string s, json_string(v, "part", 64));
      PDEFACE_ASSIGN_OR_RETURN(r.part, parse_mesh_part(s, "part"));
    } else if (key == "compression") {
      PDEFACE_ASSIGN_OR_RETURN(const std::string s, json_string(v, "compression", 64));
      PDEFACE_ASSIGN_OR_RETURN(r.draco, parse_compression(s));
      compression_given = true;
    } else if (key == "draco") {
      if (!v.is_object()) return invalid_argument("must be an object", "draco");
      for (auto a = v.begin(); a != v.end(); ++a) {
        const std::string field = "draco." + clip_name(a.key());
        DracoOptions& o = r.draco_options;
        if (a.key() == "normal_prediction") {
          PDEFACE_ASSIGN_OR_RETURN(const std::string s, json_string(a.value(), field, 64));
          auto np = parse_normal_prediction(s);
          if (!np) return invalid_argument("must be \"geometric\" or \"difference\"", field);
          o.normal_prediction = *np;
          continue;
        }
        int* dst = a.key() == "position_bits"   ? &o.position_bits
                   : a.key() == "normal_bits"   ? &o.normal_bits
                   : a.key() == "texcoord_bits" ? &o.texcoord_bits
                   : a.key() == "speed"         ? &o.speed
                                                : nullptr;
        if (!dst) {
          return invalid_argument("unknown key (expected position_bits, normal_bits, texcoord_bits, speed, normal_prediction)", field);
        }
        PDEFACE_ASSIGN_OR_RETURN(*dst, json_int(a.value(), field));
      }
    } else {
      return invalid_argument("unknown key '" + clip_name(key) +
                                  "' (expected model, aus, expression, expression_weight, resolution, format, "
                                  "compression, draco, part)",
                              clip_name(key));
    }
  }
  PDEFACE_RETURN_IF_ERROR(finish(r, compression_given));
  return r;
}

Expected<SynthesisRequest> parse_synthesis_query(const std::multimap<std::string, std::string>& params) {
  SynthesisRequest r;
  bool compression_given = false;
  Resolution res;
  bool res_given = false;
  for (auto it = params.begin(); it != params.end(); ++it) {
    const std::string& key = it->first;
    const std::string& v = it->second;
    if (params.count(key) > 1) return invalid_argument("given more than once", clip_name(key));
    if (key == "model") {
      PDEFACE_RETURN_IF_ERROR(set_model(r, v));
    } else if (key == "aus") {
      // AU12:0.8,L6:0.4,AU4:C ; an entry without ":w" has weight 1.
      PDEFACE_ASSIGN_OR_RETURN(const std::vector<std::string> items, split_entries(v, "AU12:0.8,L6:0.4", "aus"));
      if (items.size() > kMaxRequestAus) return invalid_argument("more than 128 action units", "aus");
      for (const std::string& item : items) {
        PDEFACE_ASSIGN_OR_RETURN(auto entry, parse_weighted_name(item, ':', "aus."));
        r.face.aus.push_back(std::move(entry));
      }
    } else if (key == "expression") {
      const size_t colon = v.find(':');
      if (v.size() > 64 + 65) return invalid_argument("too long", "expression");
      r.face.expression = v.substr(0, colon);
      if (colon != std::string::npos) {
        if (params.count("expression_weight")) {
          return invalid_argument("weight given twice (expression=name:w and expression_weight)", "expression_weight");
        }
        PDEFACE_ASSIGN_OR_RETURN(r.face.expression_weight,
                                 parse_weight(std::string_view(v).substr(colon + 1), "expression_weight"));
      }
    } else if (key == "expression_weight") {
      PDEFACE_ASSIGN_OR_RETURN(r.face.expression_weight, parse_weight(v, "expression_weight"));
    } else if (key == "format") {
      PDEFACE_ASSIGN_OR_RETURN(r.format, parse_format(v));
    } else if (key == "part") {
      PDEFACE_ASSIGN_OR_RETURN(r.part, parse_mesh_part(v, "part"));
    } else if (key == "compression") {
      PDEFACE_ASSIGN_OR_RETURN(r.draco, parse_compression(v));
      compression_given = true;
    } else if (key == "u_per_patch" || key == "v_samples") {
      PDEFACE_ASSIGN_OR_RETURN((key == "u_per_patch" ? res.u_per_patch : res.v_samples),
                               parse_int(v, "resolution." + key));
      res_given = true;
    } else if (key == "draco_normal_prediction") {
      auto np = parse_normal_prediction(v);
      if (!np) return invalid_argument("must be \"geometric\" or \"difference\"", "draco.normal_prediction");
      r.draco_options.normal_prediction = *np;
    } else if (key == "draco_position_bits" || key == "draco_normal_bits" || key == "draco_texcoord_bits" ||
               key == "draco_speed") {
      const std::string sub = key.substr(6);
      DracoOptions& o = r.draco_options;
      PDEFACE_ASSIGN_OR_RETURN((sub == "position_bits"   ? o.position_bits
                                : sub == "normal_bits"   ? o.normal_bits
                                : sub == "texcoord_bits" ? o.texcoord_bits
                                                         : o.speed),
                               parse_int(v, "draco." + sub));
    } else {
      return invalid_argument("unknown query parameter '" + clip_name(key) +
                                  "' (expected model, aus, expression, expression_weight, format, compression, part, "
                                  "u_per_patch, v_samples, draco_position_bits, draco_normal_bits, "
                                  "draco_texcoord_bits, draco_speed, draco_normal_prediction)",
                              clip_name(key));
    }
  }
  if (res_given) r.resolution = res;
  PDEFACE_RETURN_IF_ERROR(finish(r, compression_given));
  return r;
}

}  // namespace pdeface::server
