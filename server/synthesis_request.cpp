#include "server/synthesis_request.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <limits>

#include <nlohmann/json.hpp>

#include "core/action_units.h"

namespace pdeface::server {

namespace {

using json = nlohmann::ordered_json;  // keeps the user's order of "aus" for error messages

std::string clip(std::string_view s) { return std::string(s.substr(0, 64)); }

Expected<MeshFormat> parse_format(std::string_view s) {
  if (s == "glb") return MeshFormat::kGlb;
  if (s == "gltf") return MeshFormat::kGltf;
  if (s == "obj") return MeshFormat::kObj;
  return invalid_argument("unknown format '" + clip(s) + "' (expected glb, gltf or obj)", "format");
}

Expected<bool> parse_compression(std::string_view s) {
  if (s == "draco") return true;
  if (s == "none") return false;
  return invalid_argument("unknown compression '" + clip(s) + "' (expected draco or none)", "compression");
}

// Whole string, decimal integer, within int.
Expected<int> parse_int(std::string_view s, const std::string& field) {
  int v = 0;
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, v);
  if (s.empty() || ec != std::errc() || p != end) return invalid_argument("must be an integer", field);
  return v;
}

Expected<int> json_int(const json& j, const std::string& field) {
  if (j.is_number_integer()) {
    if (j.is_number_unsigned() ? j.get<uint64_t>() > uint64_t(std::numeric_limits<int>::max())
                               : (j.get<int64_t>() > std::numeric_limits<int>::max() ||
                                  j.get<int64_t>() < std::numeric_limits<int>::min())) {
      return out_of_range("integer out of range", field);
    }
    return int(j.get<int64_t>());
  }
  if (j.is_number_float()) {
    const double d = j.get<double>();
    if (std::isfinite(d) && d == std::floor(d) && std::abs(d) < 2e9) return int(d);
  }
  return invalid_argument("must be an integer", field);
}

Expected<double> json_weight(const json& j, const std::string& field) {
  if (j.is_number()) {
    const double d = j.get<double>();
    if (!std::isfinite(d)) return invalid_argument("weight must be a finite number", field);
    return d;
  }
  if (j.is_string()) {
    double w = 0;
    if (intensity_letter_weight(j.get_ref<const std::string&>(), &w)) return w;
  }
  return invalid_argument("weight must be a number or a FACS intensity letter A..E", field);
}

Expected<std::string> json_string(const json& j, const std::string& field, size_t max_bytes) {
  if (!j.is_string()) return invalid_argument("must be a string", field);
  const std::string& s = j.get_ref<const std::string&>();
  if (s.size() > max_bytes) return invalid_argument("longer than " + std::to_string(max_bytes) + " bytes", field);
  return s;
}

Status set_model(SynthesisRequest& r, std::string_view s) {
  if (s.size() > kMaxModelIdBytes) return invalid_argument("model id longer than 64 bytes", "model");
  r.model = std::string(s);
  return Status::ok();
}

// Checks after both forms: compression against format.
Status finish(SynthesisRequest& r, bool compression_given) {
  if (r.format == MeshFormat::kObj) {
    if (compression_given && r.draco) {
      return invalid_argument("format obj has no Draco form (use compression none)", "compression");
    }
    r.draco = false;
  }
  return Status::ok();
}

}  // namespace

const char* mesh_format_name(MeshFormat f) {
  switch (f) {
    case MeshFormat::kGlb: return "glb";
    case MeshFormat::kGltf: return "gltf";
    case MeshFormat::kObj: return "obj";
  }
  return "glb";
}

Expected<double> parse_weight(std::string_view text, const std::string& field) {
  double w = 0;
  if (intensity_letter_weight(text, &w)) return w;
  if (text.empty() || text.size() > 64) {
    return invalid_argument("weight must be a number or a FACS intensity letter A..E", field);
  }
  // Decimal only (strtod alone would take "0x1", "nan" and leading spaces).
  if (text.find_first_not_of("0123456789+-.eE") != std::string_view::npos) {
    return invalid_argument("weight must be a decimal number or a FACS intensity letter A..E", field);
  }
  const std::string s(text);
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) {
    return invalid_argument("weight must be a number or a FACS intensity letter A..E", field);
  }
  if (!std::isfinite(v)) return invalid_argument("weight must be a finite number", field);
  return v;
}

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
      auto s = json_string(v, "model", kMaxModelIdBytes);
      if (!s) return s.status();
      r.model = *s;
    } else if (key == "aus") {
      if (!v.is_object()) return invalid_argument("must be an object of AU name to weight", "aus");
      if (v.size() > kMaxRequestAus) return invalid_argument("more than 128 action units", "aus");
      for (auto a = v.begin(); a != v.end(); ++a) {
        auto w = json_weight(a.value(), "aus." + clip(a.key()));
        if (!w) return w.status();
        r.face.aus.emplace_back(a.key(), *w);
      }
    } else if (key == "expression") {
      auto s = json_string(v, "expression", 64);
      if (!s) return s.status();
      r.face.expression = *s;
    } else if (key == "expression_weight") {
      auto w = json_weight(v, "expression_weight");
      if (!w) return w.status();
      r.face.expression_weight = *w;
    } else if (key == "resolution") {
      if (!v.is_object()) return invalid_argument("must be an object {u_per_patch, v_samples}", "resolution");
      Resolution res;
      for (auto a = v.begin(); a != v.end(); ++a) {
        const std::string field = "resolution." + clip(a.key());
        int* dst = a.key() == "u_per_patch" ? &res.u_per_patch : a.key() == "v_samples" ? &res.v_samples : nullptr;
        if (!dst) return invalid_argument("unknown key (expected u_per_patch, v_samples)", field);
        auto n = json_int(a.value(), field);
        if (!n) return n.status();
        *dst = *n;
      }
      r.resolution = res;
    } else if (key == "format") {
      auto s = json_string(v, "format", 64);
      if (!s) return s.status();
      auto f = parse_format(*s);
      if (!f) return f.status();
      r.format = *f;
    } else if (key == "compression") {
      auto s = json_string(v, "compression", 64);
      if (!s) return s.status();
      auto c = parse_compression(*s);
      if (!c) return c.status();
      r.draco = *c;
      compression_given = true;
    } else if (key == "draco") {
      if (!v.is_object()) return invalid_argument("must be an object", "draco");
      for (auto a = v.begin(); a != v.end(); ++a) {
        const std::string field = "draco." + clip(a.key());
        DracoOptions& o = r.draco_options;
        if (a.key() == "normal_prediction") {
          auto s = json_string(a.value(), field, 64);
          if (!s) return s.status();
          auto np = parse_normal_prediction(*s);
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
        auto n = json_int(a.value(), field);
        if (!n) return n.status();
        *dst = *n;
      }
    } else {
      return invalid_argument("unknown key '" + clip(key) +
                                  "' (expected model, aus, expression, expression_weight, resolution, format, "
                                  "compression, draco)",
                              clip(key));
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
    if (params.count(key) > 1) return invalid_argument("given more than once", clip(key));
    if (key == "model") {
      PDEFACE_RETURN_IF_ERROR(set_model(r, v));
    } else if (key == "aus") {
      // AU12:0.8,L6:0.4,AU4:C ; an entry without ":w" has weight 1.
      size_t start = 0;
      while (start <= v.size() && !v.empty()) {
        const size_t comma = v.find(',', start);
        const std::string item = v.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        start = comma == std::string::npos ? v.size() + 1 : comma + 1;
        if (item.empty()) return invalid_argument("empty entry (expected AU12:0.8,L6:0.4)", "aus");
        if (r.face.aus.size() >= kMaxRequestAus) return invalid_argument("more than 128 action units", "aus");
        const size_t colon = item.find(':');
        const std::string name = item.substr(0, colon);
        double w = 1.0;
        if (colon != std::string::npos) {
          auto parsed = parse_weight(std::string_view(item).substr(colon + 1), "aus." + clip(name));
          if (!parsed) return parsed.status();
          w = *parsed;
        }
        r.face.aus.emplace_back(name, w);
      }
    } else if (key == "expression") {
      const size_t colon = v.find(':');
      if (v.size() > 64 + 65) return invalid_argument("too long", "expression");
      r.face.expression = v.substr(0, colon);
      if (colon != std::string::npos) {
        if (params.count("expression_weight")) {
          return invalid_argument("weight given twice (expression=name:w and expression_weight)", "expression_weight");
        }
        auto w = parse_weight(std::string_view(v).substr(colon + 1), "expression_weight");
        if (!w) return w.status();
        r.face.expression_weight = *w;
      }
    } else if (key == "expression_weight") {
      auto w = parse_weight(v, "expression_weight");
      if (!w) return w.status();
      r.face.expression_weight = *w;
    } else if (key == "format") {
      auto f = parse_format(v);
      if (!f) return f.status();
      r.format = *f;
    } else if (key == "compression") {
      auto c = parse_compression(v);
      if (!c) return c.status();
      r.draco = *c;
      compression_given = true;
    } else if (key == "u_per_patch" || key == "v_samples") {
      auto n = parse_int(v, "resolution." + key);
      if (!n) return n.status();
      (key == "u_per_patch" ? res.u_per_patch : res.v_samples) = *n;
      res_given = true;
    } else if (key == "draco_normal_prediction") {
      auto np = parse_normal_prediction(v);
      if (!np) return invalid_argument("must be \"geometric\" or \"difference\"", "draco.normal_prediction");
      r.draco_options.normal_prediction = *np;
    } else if (key == "draco_position_bits" || key == "draco_normal_bits" || key == "draco_texcoord_bits" ||
               key == "draco_speed") {
      const std::string sub = key.substr(6);
      auto n = parse_int(v, "draco." + sub);
      if (!n) return n.status();
      DracoOptions& o = r.draco_options;
      (sub == "position_bits" ? o.position_bits
       : sub == "normal_bits" ? o.normal_bits
       : sub == "texcoord_bits" ? o.texcoord_bits
                                : o.speed) = *n;
    } else {
      return invalid_argument("unknown query parameter '" + clip(key) +
                                  "' (expected model, aus, expression, expression_weight, format, compression, "
                                  "u_per_patch, v_samples, draco_position_bits, draco_normal_bits, "
                                  "draco_texcoord_bits, draco_speed, draco_normal_prediction)",
                              clip(key));
    }
  }
  if (res_given) r.resolution = res;
  PDEFACE_RETURN_IF_ERROR(finish(r, compression_given));
  return r;
}

}  // namespace pdeface::server
