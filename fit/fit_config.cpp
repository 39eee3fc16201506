#include "fit/fit_config.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "core/formats/model_io.h"
#include "fit/obj_reader.h"

namespace pdeface::fit {
namespace {

using nlohmann::json;

constexpr int kMaxAus = 512;
constexpr int kMaxSamples = 4096;
constexpr int kMaxVertexIndex = 100'000'000;

// Small typed readers: each names the field on failure.
Status get_number(const json& j, const char* key, const std::string& field, double& out, double lo, double hi) {
  if (!j.contains(key)) return Status::ok();
  const json& v = j.at(key);
  if (!v.is_number()) return invalid_argument("must be a number", field + key);
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) {
    return out_of_range("must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", field + key);
  }
  out = x;
  return Status::ok();
}

Status get_int(const json& j, const char* key, const std::string& field, int& out, int lo, int hi) {
  if (!j.contains(key)) return Status::ok();
  const json& v = j.at(key);
  if (!v.is_number_integer()) return invalid_argument("must be an integer", field + key);
  const long long x = v.get<long long>();
  if (x < lo || x > hi) {
    return out_of_range("must be in " + std::to_string(lo) + ".." + std::to_string(hi), field + key);
  }
  out = int(x);
  return Status::ok();
}

Status get_string(const json& j, const char* key, const std::string& field, std::string& out, size_t max_len = 4096) {
  if (!j.contains(key)) return Status::ok();
  const json& v = j.at(key);
  if (!v.is_string()) return invalid_argument("must be a string", field + key);
  out = v.get<std::string>();
  if (out.size() > max_len) return out_of_range("longer than " + std::to_string(max_len) + " bytes", field + key);
  return Status::ok();
}

Status get_index_list(const json& j, const char* key, const std::string& field, std::vector<int>& out) {
  if (!j.contains(key)) return Status::ok();
  const json& v = j.at(key);
  if (!v.is_array() || v.size() > 100000) return invalid_argument("must be an array of vertex indices", field + key);
  out.clear();
  for (const json& e : v) {
    if (!e.is_number_integer() || e.get<long long>() < 0 || e.get<long long>() > kMaxVertexIndex) {
      return invalid_argument("must hold non-negative vertex indices", field + key);
    }
    out.push_back(e.get<int>());
  }
  return Status::ok();
}

// A length: a number (metres from the nose tip) or {"vertex": V, "offset": metres}, a landmark
// length recorded in `layout` (out is set by resolve_layout). `field` is the full key.
Status get_length(const json& j, const char* key, const std::string& field, int axis, double& out, double lo, double hi,
                  Layout& layout) {
  if (!j.contains(key)) return Status::ok();
  const json& v = j.at(key);
  if (!v.is_object()) return get_number(j, key, field.substr(0, field.size() - std::string(key).size()), out, lo, hi);
  LandmarkLength l;
  l.field = field;
  l.axis = axis;
  if (!v.contains("vertex")) return invalid_argument("needs \"vertex\": a vertex index of the neutral", field);
  PDEFACE_RETURN_IF_ERROR(get_int(v, "vertex", field + ".", l.vertex, 0, kMaxVertexIndex));
  PDEFACE_RETURN_IF_ERROR(get_number(v, "offset", field + ".", l.offset, -10, 10));
  for (const auto& [k, e] : v.items()) {
    if (k != "vertex" && k != "offset") return invalid_argument("unknown key " + k + " (vertex, offset)", field);
  }
  layout.lengths.push_back(l);
  out = 0;
  return Status::ok();
}

bool is_landmark_length(const Layout& layout, const std::string& field) {
  for (const LandmarkLength& l : layout.lengths) {
    if (l.field == field) return true;
  }
  return false;
}

Status parse_layout(const json& j, FitConfig& c) {
  if (!j.contains("layout")) return Status::ok();
  const json& l = j.at("layout");
  if (!l.is_object()) return invalid_argument("must be an object", "layout");
  Layout& layout = c.layout;
  for (const auto& [k, e] : l.items()) {
    if (k != "width" && k != "height" && k != "reference") {
      return invalid_argument("unknown key " + k + " (width, height, reference)", "layout");
    }
  }
  for (const char* key : {"width", "height"}) {
    const std::string field = std::string("layout.") + key;
    if (!l.contains(key)) return invalid_argument("needs two vertex indices", field);
    std::vector<int> ids;
    PDEFACE_RETURN_IF_ERROR(get_index_list(l, key, "layout.", ids));
    if (ids.size() != 2 || ids[0] == ids[1]) return invalid_argument("needs two different vertex indices", field);
    (key[0] == 'w' ? layout.width : layout.height) = {ids[0], ids[1]};
  }
  const json* r = l.contains("reference") ? &l.at("reference") : nullptr;
  if (!r || !r->is_array() || r->size() != 2 || !(*r)[0].is_number() || !(*r)[1].is_number()) {
    return invalid_argument("needs [width, height] in metres: the two distances on the face the config was written for",
                            "layout.reference");
  }
  layout.reference_width = (*r)[0].get<double>();
  layout.reference_height = (*r)[1].get<double>();
  for (double x : {layout.reference_width, layout.reference_height}) {
    if (!std::isfinite(x) || x < 1e-4 || x > 100) return out_of_range("must be in [0.0001, 100] m", "layout.reference");
  }
  layout.scaled = true;
  return Status::ok();
}

Status parse_axis(const std::string& s, const std::string& field, int& axis, double& sign) {
  if (s.size() != 2 || (s[0] != '+' && s[0] != '-') || s[1] < 'x' || s[1] > 'z') {
    return invalid_argument("axis must be one of +x -x +y -y +z -z", field);
  }
  sign = s[0] == '+' ? 1.0 : -1.0;
  axis = s[1] - 'x';
  return Status::ok();
}

template <typename E>
Status get_enum(const json& j, const char* key, const std::string& field, E& out,
                std::initializer_list<std::pair<const char*, E>> names) {
  if (!j.contains(key)) return Status::ok();
  if (!j.at(key).is_string()) return invalid_argument("must be a string", field + key);
  const std::string s = j.at(key).get<std::string>();
  std::string allowed;
  for (const auto& [name, value] : names) {
    if (s == name) {
      out = value;
      return Status::ok();
    }
    allowed += std::string(allowed.empty() ? "" : ", ") + name;
  }
  return invalid_argument("unknown value '" + s.substr(0, 64) + "' (expected " + allowed + ")", field + key);
}

// One term of a list of shapes: a name, or {shape (at most `max_len` bytes), weight in
// [-10, 10]}; `what` is the error for any other entry (field `field`).
Expected<ShapeTerm> parse_shape_term(const json& e, const std::string& field, size_t max_len, const char* what) {
  ShapeTerm term;
  if (e.is_string()) {
    term.shape = e.get<std::string>();
  } else if (e.is_object()) {
    PDEFACE_RETURN_IF_ERROR(get_string(e, "shape", field + ".", term.shape, max_len));
    PDEFACE_RETURN_IF_ERROR(get_number(e, "weight", field + ".", term.weight, -10, 10));
  } else {
    return invalid_argument(what, field);
  }
  return term;
}

}  // namespace

std::string shape_path(const FitConfig& config, const std::string& shape) {
  std::string file = config.shape_file;
  const size_t at = file.find("{name}");
  if (at != std::string::npos) file.replace(at, 6, shape);
  const std::filesystem::path base(config.data_dir);
  for (const std::string& dir : config.shape_dirs) {
    const std::filesystem::path p = base / dir / file;
    std::error_code ec;
    if (std::filesystem::exists(p, ec)) return p.string();
  }
  return (config.shape_dirs.empty() ? base / file : base / config.shape_dirs.front() / file).string();
}

namespace {

// Where the data is (data_dir, relative to the config's folder unless overridden), what the
// model is called, and the neutral mesh.
Status parse_files(const json& j, const std::string& config_path, const std::string& data_dir_override, FitConfig& c) {
  c.config_path = config_path;
  const std::filesystem::path base =
      config_path.empty() ? std::filesystem::path(".") : std::filesystem::path(config_path).parent_path();
  std::string data_dir = ".";
  PDEFACE_RETURN_IF_ERROR(get_string(j, "data_dir", "", data_dir));
  if (!data_dir_override.empty()) {
    c.data_dir = data_dir_override;
  } else {
    const std::filesystem::path d(data_dir);
    c.data_dir = (d.is_absolute() ? d : base / d).lexically_normal().string();
  }

  PDEFACE_RETURN_IF_ERROR(get_string(j, "id", "", c.id, 64));
  PDEFACE_RETURN_IF_ERROR(get_string(j, "name", "", c.name));
  PDEFACE_RETURN_IF_ERROR(get_string(j, "source", "", c.source));
  PDEFACE_RETURN_IF_ERROR(get_string(j, "licence", "", c.licence));
  std::string neutral;
  PDEFACE_RETURN_IF_ERROR(get_string(j, "neutral", "", neutral));
  if (neutral.empty()) return invalid_argument("the neutral mesh is required", "neutral");
  c.neutral = (std::filesystem::path(c.data_dir) / neutral).string();
  PDEFACE_RETURN_IF_ERROR(get_string(j, "shape_file", "", c.shape_file));
  return Status::ok();
}

// Units, axes and landmarks: how the source's frame maps to the model's.
Status parse_frame(const json& j, FitConfig& c) {
  if (j.contains("units")) {
    const json& u = j.at("units");
    if (u.is_string()) {
      const std::string s = u.get<std::string>();
      if (s == "m") c.metres_per_unit = 1;
      else if (s == "cm") c.metres_per_unit = 0.01;
      else if (s == "mm") c.metres_per_unit = 0.001;
      else return invalid_argument("units must be m, cm, mm or metres per unit", "units");
    } else {
      PDEFACE_RETURN_IF_ERROR(get_number(j, "units", "", c.metres_per_unit, 1e-9, 1e6));
    }
  }
  if (j.contains("axes")) {
    const json& a = j.at("axes");
    if (!a.is_object()) return invalid_argument("must be an object {right, up, front}", "axes");
    const char* keys[3] = {"right", "up", "front"};
    bool used[3] = {false, false, false};
    for (int k = 0; k < 3; ++k) {
      std::string s = k == 0 ? "+x" : k == 1 ? "+y" : "+z";
      PDEFACE_RETURN_IF_ERROR(get_string(a, keys[k], "axes.", s));
      PDEFACE_RETURN_IF_ERROR(parse_axis(s, std::string("axes.") + keys[k], c.axis_source[size_t(k)],
                                         c.axis_sign[size_t(k)]));
      if (used[c.axis_source[size_t(k)]]) return invalid_argument("axes must name three different axes", "axes");
      used[c.axis_source[size_t(k)]] = true;
    }
  }
  if (j.contains("landmarks")) {
    const json& l = j.at("landmarks");
    if (!l.is_object()) return invalid_argument("must be an object", "landmarks");
    PDEFACE_RETURN_IF_ERROR(get_int(l, "nose_tip", "landmarks.", c.nose_tip, 0, kMaxVertexIndex));
    PDEFACE_RETURN_IF_ERROR(get_index_list(l, "level", "landmarks.", c.level_vertices));
    PDEFACE_RETURN_IF_ERROR(get_index_list(l, "inner_face", "landmarks.", c.inner_face));
    if (!c.level_vertices.empty() && c.level_vertices.size() != 4) {
      return invalid_argument("needs 4 vertices: right, left, bottom, top", "landmarks.level");
    }
  }
  if (c.nose_tip < 0) return invalid_argument("the nose tip vertex is required", "landmarks.nose_tip");
  return Status::ok();
}

// The face surface: vertex ranges ([first, last] or a list of them), groups, exclusions, box.
Expected<SurfaceSelection> parse_surface(const json& j, Layout& layout) {
  SurfaceSelection sel;
  auto ranges = [&j](const char* key, std::vector<std::array<int, 2>>& out) -> Status {
    if (!j.contains(key)) return Status::ok();
    const json& v = j.at(key);
    auto one = [&](const json& r) -> Status {
      if (!r.is_array() || r.size() != 2 || !r[0].is_number_integer() || !r[1].is_number_integer() ||
          r[0].get<long long>() < 0 || r[1].get<long long>() > kMaxVertexIndex || r[0].get<long long>() > r[1].get<long long>()) {
        return invalid_argument("must be [first, last] (inclusive, non-negative) or a list of such ranges", key);
      }
      out.push_back({r[0].get<int>(), r[1].get<int>()});
      return Status::ok();
    };
    if (v.is_array() && !v.empty() && v[0].is_array()) {
      if (v.size() > 4096) return invalid_argument("at most 4096 ranges", key);
      for (const json& r : v) PDEFACE_RETURN_IF_ERROR(one(r));
      return Status::ok();
    }
    return one(v);
  };
  PDEFACE_RETURN_IF_ERROR(ranges("surface_vertices", sel.ranges));
  PDEFACE_RETURN_IF_ERROR(ranges("surface_exclude", sel.exclude));
  if (j.contains("surface_groups")) {
    const json& g = j.at("surface_groups");
    if (!g.is_array() || g.empty() || g.size() > 4096) return invalid_argument("must be a list of OBJ group names", "surface_groups");
    for (const json& e : g) {
      if (!e.is_string() || e.get<std::string>().empty() || e.get<std::string>().size() > 256) {
        return invalid_argument("must hold group names (1..256 bytes)", "surface_groups");
      }
      sel.groups.push_back(e.get<std::string>());
    }
  }
  if (j.contains("surface_box")) {
    const json& b = j.at("surface_box");
    if (!b.is_object() || !b.contains("min") || !b.contains("max")) {
      return invalid_argument("must be {\"min\": [x, y, z], \"max\": [x, y, z]} in metres (model frame)", "surface_box");
    }
    for (const char* key : {"min", "max"}) {
      const json& p = b.at(key);
      if (!p.is_array() || p.size() != 3) return invalid_argument("must be [x, y, z]", std::string("surface_box.") + key);
      for (int k = 0; k < 3; ++k) {
        const std::string field = std::string("surface_box.") + key + "[" + std::to_string(k) + "]";
        double& out = (key[1] == 'i' ? sel.box_min : sel.box_max)[size_t(k)];
        if (p[size_t(k)].is_object()) {
          const json wrap = {{"v", p[size_t(k)]}};
          PDEFACE_RETURN_IF_ERROR(get_length(wrap, "v", field, k, out, -100, 100, layout));
          continue;
        }
        if (!p[size_t(k)].is_number() || !std::isfinite(p[size_t(k)].get<double>())) {
          return invalid_argument("must hold finite numbers or {\"vertex\", \"offset\"}", std::string("surface_box.") + key);
        }
        out = p[size_t(k)].get<double>();
      }
    }
    for (int k = 0; k < 3; ++k) {
      const std::string suffix = "[" + std::to_string(k) + "]";
      if (is_landmark_length(layout, "surface_box.min" + suffix) || is_landmark_length(layout, "surface_box.max" + suffix)) {
        continue;  // checked by resolve_layout
      }
      if (!(sel.box_min[size_t(k)] < sel.box_max[size_t(k)])) {
        return invalid_argument("min must be below max on every axis", "surface_box");
      }
    }
    sel.has_box = true;
  }
  return sel;
}

// Where the AU shapes are and how their vertices correspond to the neutral's.
Status parse_shape_sources(const json& j, FitConfig& c) {
  if (j.contains("shape_dirs")) {
    const json& d = j.at("shape_dirs");
    if (!d.is_array() || d.size() > 64) return invalid_argument("must be a list of at most 64 folders", "shape_dirs");
    for (const json& e : d) {
      if (!e.is_string() || e.get<std::string>().size() > 1024) return invalid_argument("must hold folder names", "shape_dirs");
      c.shape_dirs.push_back(e.get<std::string>());
    }
  }
  PDEFACE_RETURN_IF_ERROR(get_enum(j, "correspondence", "", c.correspondence,
                                   {{"barycentric", Correspondence::kBarycentric},
                                    {"closest-point", Correspondence::kClosestPoint}}));
  return Status::ok();
}

// "aus": each AU's shapes and their weights.
Expected<std::vector<AuSpec>> parse_aus(const json& j) {
  std::vector<AuSpec> out;
  if (!j.contains("aus")) return out;
  const json& aus = j.at("aus");
  if (!aus.is_object() || aus.size() > size_t(kMaxAus)) return invalid_argument("must be an object of AU -> shapes", "aus");
  for (auto it = aus.begin(); it != aus.end(); ++it) {
    const std::string field = "aus." + it.key();
    if (it.key().empty() || it.key().size() > 64) return invalid_argument("AU name must be 1..64 bytes", field);
    AuSpec spec;
    spec.name = it.key();
    const json& list = it.value();
    if (!list.is_array() || list.empty() || list.size() > 16) {
      return invalid_argument("must be a list of 1..16 shapes", field);
    }
    for (const json& e : list) {
      PDEFACE_ASSIGN_OR_RETURN(const ShapeTerm term,
                               parse_shape_term(e, field, 256, "entries must be shape names or {shape, weight}"));
      if (term.shape.empty() || term.shape.size() > 256 || term.shape.find('/') != std::string::npos) {
        return invalid_argument("bad shape name", field);
      }
      spec.terms.push_back(term);
    }
    out.push_back(std::move(spec));
  }
  return out;
}

// "arkit_names": the model's name table; every descriptor it names is one of "aus".
Status parse_arkit_names(const json& j, FitConfig& c) {
  if (!j.contains("arkit_names")) return Status::ok();
  PDEFACE_ASSIGN_OR_RETURN(c.arkit_names, parse_name_table(j.at("arkit_names"), "arkit_names"));
  for (const ArkitShape& shape : c.arkit_names) {
    for (const AuTerm& t : shape.terms) {
      const bool known = std::any_of(c.aus.begin(), c.aus.end(), [&](const AuSpec& a) { return a.name == t.au; });
      if (!known) return not_found("names no AU of \"aus\"", "arkit_names." + shape.name + "." + t.au.substr(0, 64));
    }
  }
  return Status::ok();
}

// "curves.openings": the openings on shared curves of a layout of `curve_count` curves.
Expected<std::vector<OpeningSpec>> parse_openings(const json& cv, int curve_count) {
  std::vector<OpeningSpec> out;
  if (!cv.contains("openings")) return out;
  const json& oj = cv.at("openings");
  if (!oj.is_array() || oj.size() > 32) return invalid_argument("must be an array of at most 32 openings", "curves.openings");
  for (size_t i = 0; i < oj.size(); ++i) {
    const std::string of = "curves.openings[" + std::to_string(i) + "].";
    if (!oj[i].is_object()) return invalid_argument("must be an object", of.substr(0, of.size() - 1));
    OpeningSpec o;
    PDEFACE_RETURN_IF_ERROR(get_string(oj[i], "name", of, o.name, 64));
    PDEFACE_RETURN_IF_ERROR(get_int(oj[i], "curve", of, o.curve, 3, 300));
    PDEFACE_RETURN_IF_ERROR(get_int(oj[i], "vertex", of, o.vertex, 0, kMaxVertexIndex));
    if (o.name.empty()) return invalid_argument("needs a name", of + "name");
    if (o.curve % 3 != 0 || o.curve >= curve_count - 1) {
      return invalid_argument("must be a shared curve: a multiple of 3 below the last curve", of + "curve");
    }
    PDEFACE_RETURN_IF_ERROR(get_index_list(oj[i], "rim", of, o.rim));
    if (!o.rim.empty() && (o.rim.size() < 3 || o.rim.size() > 256)) {
      return invalid_argument("needs 3..256 vertices in order around the opening", of + "rim");
    }
    if (o.vertex < 0 && !o.rim.empty()) o.vertex = o.rim.front();
    if (o.vertex < 0) return invalid_argument("needs a vertex on or near the opening's boundary (or a rim)", of + "vertex");
    out.push_back(std::move(o));
  }
  return out;
}

// "curves": the layout of the boundary curves and how they are cast onto the mesh.
Status parse_curves(const json& j, FitConfig& c) {
  if (!j.contains("curves")) return Status::ok();
  const json& cv = j.at("curves");
  if (!cv.is_object()) return invalid_argument("must be an object", "curves");
  const std::string f = "curves.";
  PDEFACE_RETURN_IF_ERROR(get_int(cv, "count", f, c.curves, 4, 301));
  if ((c.curves - 1) % 3 != 0) return invalid_argument("must be 3 * patches + 1", "curves.count");
  PDEFACE_RETURN_IF_ERROR(get_length(cv, "top", f + "top", 1, c.top, -10, 10, c.layout));
  PDEFACE_RETURN_IF_ERROR(get_length(cv, "bottom", f + "bottom", 1, c.bottom, -10, 10, c.layout));
  const bool landmark_levels = is_landmark_length(c.layout, "curves.top") || is_landmark_length(c.layout, "curves.bottom");
  if (!landmark_levels && !(c.top > c.bottom)) return invalid_argument("top must be above bottom", "curves.top");
  PDEFACE_RETURN_IF_ERROR(get_enum(cv, "vertical_spacing", f, c.vertical_spacing,
                                   {{"uniform", VerticalSpacing::kUniform}, {"arclength", VerticalSpacing::kArclength}}));
  PDEFACE_RETURN_IF_ERROR(get_enum(cv, "projection", f, c.projection,
                                   {{"planar", Projection::kPlanar}, {"cylindrical", Projection::kCylindrical}}));
  PDEFACE_RETURN_IF_ERROR(get_number(cv, "axis_depth", f, c.axis_depth, 1e-3, 100));
  PDEFACE_RETURN_IF_ERROR(get_number(cv, "half_width_max", f, c.half_width_max, 1e-6, 1e9));
  PDEFACE_RETURN_IF_ERROR(get_number(cv, "width_margin", f, c.width_margin, 0, 10));
  PDEFACE_RETURN_IF_ERROR(get_int(cv, "width_smoothing", f, c.width_smoothing, 0, 50));
  PDEFACE_RETURN_IF_ERROR(get_int(cv, "samples", f, c.samples, 3, kMaxSamples));
  PDEFACE_RETURN_IF_ERROR(get_enum(cv, "spacing", f, c.spacing,
                                   {{"uniform", SampleSpacing::kUniform},
                                    {"chebyshev", SampleSpacing::kChebyshev},
                                    {"arclength", SampleSpacing::kArclength},
                                    {"arclength-chebyshev", SampleSpacing::kArclengthChebyshev}}));
  PDEFACE_RETURN_IF_ERROR(get_number(cv, "spacing_smoothing", f, c.spacing_smoothing, 0, 1000));
  PDEFACE_RETURN_IF_ERROR(get_enum(cv, "ray_faces", f, c.ray_faces, {{"both", RayFaces::kBoth}, {"front", RayFaces::kFront}}));
  PDEFACE_ASSIGN_OR_RETURN(c.openings, parse_openings(cv, c.curves));
  return Status::ok();
}

// The fit itself: modes, closure, smoothing, the surface refinement and the size options.
Status parse_fit_options(const json& j, FitConfig& c) {
  PDEFACE_RETURN_IF_ERROR(get_int(j, "modes", "", c.modes, 0, kMaxModes));
  if (j.contains("closure")) {
    std::string s;
    PDEFACE_RETURN_IF_ERROR(get_string(j, "closure", "", s));
    Expected<Closure> cl = parse_closure(s);
    if (!cl) return cl.status();
    c.closure = *cl;
  }
  if (j.contains("smoothing")) {
    const json& s = j.at("smoothing");
    if (s.is_string() && s.get<std::string>() == "auto") {
      c.smoothing.reset();
    } else {
      double a = 1;
      PDEFACE_RETURN_IF_ERROR(get_number(j, "smoothing", "", a, 0.05, 8.0));
      c.smoothing = a;
    }
  }
  if (j.contains("smoothing_candidates")) {
    const json& s = j.at("smoothing_candidates");
    if (!s.is_array() || s.empty() || s.size() > 64) return invalid_argument("must be a list of 1..64 numbers", "smoothing_candidates");
    c.smoothing_candidates.clear();
    for (const json& e : s) {
      if (!e.is_number() || !(e.get<double>() >= 0.05 && e.get<double>() <= 8.0)) {
        return out_of_range("values must be in [0.05, 8]", "smoothing_candidates");
      }
      c.smoothing_candidates.push_back(e.get<double>());
    }
  }
  PDEFACE_RETURN_IF_ERROR(get_number(j, "descriptor_threshold_mm", "", c.descriptor_threshold_mm, 0, 1000));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "coefficient_floor_mm", "", c.coefficient_floor_mm, 0, 1000));
  PDEFACE_RETURN_IF_ERROR(get_enum(j, "surface_form", "", c.surface_form,
                                   {{"patches", SurfaceForm::kPatches}, {"spline", SurfaceForm::kSpline}}));
  PDEFACE_RETURN_IF_ERROR(get_enum(j, "fit", "", c.method, {{"curves", FitMethod::kCurves}, {"surface", FitMethod::kSurface}}));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_regularization", "", c.surface_regularization, 0, 1e6));
  PDEFACE_RETURN_IF_ERROR(get_int(j, "surface_iterations", "", c.surface_iterations, 0, 10));
  PDEFACE_RETURN_IF_ERROR(get_int(j, "surface_au_iterations", "", c.surface_au_iterations, 0, 10));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_curve_weight", "", c.surface_curve_weight, 0, 1e6));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_seam_weight", "", c.surface_seam_weight, 0, 1e9));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_weld_weight", "", c.surface_weld_weight, 0, 1e9));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_fairness_weight", "", c.surface_fairness_weight, 0, 1e9));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_across_fairness_weight", "", c.surface_across_fairness_weight, 0, 1e9));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_robust_mm", "", c.surface_robust_mm, 0, 1000));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_smooth_fairness_weight", "", c.surface_smooth_fairness_weight, 0, 1e9));
  PDEFACE_RETURN_IF_ERROR(get_int(j, "surface_normal_rounds", "", c.surface_normal_rounds, 0, 20));
  if (j.contains("surface_au_motion")) {
    if (!j.at("surface_au_motion").is_boolean()) return invalid_argument("must be true or false", "surface_au_motion");
    c.surface_au_motion = j.at("surface_au_motion").get<bool>();
  }
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_tangential_weight", "", c.surface_tangential_weight, 0, 1));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "surface_descriptor_fairness_weight", "", c.surface_descriptor_fairness_weight, 0, 1e9));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "quantum_mm", "", c.quantum_mm, 0, 10));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "descriptor_quantum_mm", "", c.descriptor_quantum_mm, 0, 10));
  PDEFACE_RETURN_IF_ERROR(get_int(j, "descriptor_modes", "", c.descriptor_modes, -1, kMaxModes));
  if (j.contains("descriptor_rounding")) {
    const json& r = j.at("descriptor_rounding");
    if (!r.is_string() || (r != "nearest" && r != "smooth")) {
      return invalid_argument("must be \"nearest\" or \"smooth\"", "descriptor_rounding");
    }
    c.descriptor_smooth_rounding = r == "smooth";
  }
  PDEFACE_RETURN_IF_ERROR(get_int(j, "uv_modes", "", c.uv_modes, -1, kMaxModes));
  PDEFACE_RETURN_IF_ERROR(get_number(j, "uv_quantum", "", c.uv_quantum, 0, 1));
  if (j.contains("uv")) {
    if (!j.at("uv").is_boolean()) return invalid_argument("must be true or false", "uv");
    c.fit_uv = j.at("uv").get<bool>();
  }
  return Status::ok();
}

// "report": the evaluation resolution, cut planes, goals and expressions of `pdeface report`.
Status parse_report_options(const json& j, FitConfig& c) {
  if (!j.contains("report")) return Status::ok();
  const json& r = j.at("report");
  if (!r.is_object()) return invalid_argument("must be an object", "report");
  PDEFACE_RETURN_IF_ERROR(get_int(r, "u_per_patch", "report.", c.eval_u_per_patch, 1, 64));
  PDEFACE_RETURN_IF_ERROR(get_int(r, "v_samples", "report.", c.eval_v_samples, 3, 512));
  PDEFACE_RETURN_IF_ERROR(get_number(r, "coverage_mm", "report.", c.coverage_mm, 0, 1000));
  PDEFACE_RETURN_IF_ERROR(get_number(r, "motion_min_mm", "report.", c.motion_min_mm, 0, 1000));
  if (r.contains("cut_planes")) {
    const json& cps = r.at("cut_planes");
    if (!cps.is_array() || cps.size() > 16) return invalid_argument("must be a list", "report.cut_planes");
    for (const json& e : cps) {
      CutPlane cp;
      if (!e.is_object()) return invalid_argument("entries must be objects", "report.cut_planes");
      PDEFACE_RETURN_IF_ERROR(get_string(e, "name", "report.cut_planes.", cp.name, 64));
      if (!e.contains("from") || !e.contains("to") || !e.at("from").is_array() || !e.at("to").is_array() ||
          e.at("from").size() != 2 || e.at("to").size() != 2 || !e.at("from")[0].is_number() ||
          !e.at("from")[1].is_number() || !e.at("to")[0].is_number() || !e.at("to")[1].is_number()) {
        return invalid_argument("needs from: [x, y] and to: [x, y] in metres", "report.cut_planes." + cp.name);
      }
      cp.x0 = e.at("from")[0].get<double>();
      cp.y0 = e.at("from")[1].get<double>();
      cp.x1 = e.at("to")[0].get<double>();
      cp.y1 = e.at("to")[1].get<double>();
      c.cut_planes.push_back(cp);
    }
  }
  if (r.contains("cut_plane_subjects")) {
    const json& cs = r.at("cut_plane_subjects");
    if (!cs.is_array() || cs.size() > 16) return invalid_argument("must be a list of names", "report.cut_plane_subjects");
    c.cut_plane_subjects.clear();
    for (const json& e : cs) {
      if (!e.is_string()) return invalid_argument("must be a list of names", "report.cut_plane_subjects");
      c.cut_plane_subjects.push_back(e.get<std::string>());
    }
  }
  if (r.contains("goals")) {
    const json& g = r.at("goals");
    if (!g.is_object()) return invalid_argument("must be an object", "report.goals");
    for (auto it = g.begin(); it != g.end(); ++it) {
      if (!it.value().is_number()) return invalid_argument("must be a number", "report.goals." + it.key());
      c.goals[it.key()] = it.value().get<double>();
    }
  }
  if (r.contains("miss_notes")) {
    const json& m = r.at("miss_notes");
    if (!m.is_object()) return invalid_argument("must be an object goal -> text", "report.miss_notes");
    for (auto it = m.begin(); it != m.end(); ++it) {
      if (!it.value().is_string() || it.value().get<std::string>().size() > 2000) {
        return invalid_argument("must be a text of at most 2000 characters", "report.miss_notes." + it.key());
      }
      if (!c.goals.count(it.key())) return invalid_argument("names no goal in report.goals", "report.miss_notes." + it.key());
      c.miss_notes[it.key()] = it.value().get<std::string>();
    }
  }
  if (r.contains("expressions")) {
    const json& ex = r.at("expressions");
    if (!ex.is_object()) return invalid_argument("must be an object name -> descriptors", "report.expressions");
    for (auto it = ex.begin(); it != ex.end(); ++it) {
      if (!it.value().is_array()) return invalid_argument("must be a list", "report.expressions." + it.key());
      std::vector<ShapeTerm> names;
      const std::string ef = "report.expressions." + it.key();
      for (const json& e : it.value()) {
        PDEFACE_ASSIGN_OR_RETURN(const ShapeTerm term,
                                 parse_shape_term(e, ef, 64, "must list descriptor names or {shape, weight}"));
        if (e.is_object() && term.shape.empty()) return invalid_argument("needs a descriptor name", ef + ".shape");
        names.push_back(term);
      }
      c.report_expressions[it.key()] = names;
    }
  }
  if (r.contains("expression_truth")) {
    const json& et = r.at("expression_truth");
    if (!et.is_object() || et.size() > 64) return invalid_argument("must be an object expression -> shape", "report.expression_truth");
    for (auto it = et.begin(); it != et.end(); ++it) {
      const std::string ef = "report.expression_truth." + it.key();
      if (!c.report_expressions.count(it.key())) return invalid_argument("names no report expression", ef);
      if (!it.value().is_string() || it.value().get<std::string>().empty() ||
          it.value().get<std::string>().size() > 256 || it.value().get<std::string>().find('/') != std::string::npos) {
        return invalid_argument("must be a shape name", ef);
      }
      c.expression_truth[it.key()] = it.value().get<std::string>();
    }
  }
  return Status::ok();
}

}  // namespace

Expected<FitConfig> parse_fit_config(const std::string& text, const std::string& config_path,
                                     const std::string& data_dir_override) {
  const std::string where = config_path.empty() ? std::string("config") : config_path;
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return invalid_argument("config is not valid JSON", where);
  if (!j.is_object()) return invalid_argument("config must be a JSON object", where);

  // The sections in the order their errors are reported.
  FitConfig c;
  PDEFACE_RETURN_IF_ERROR(parse_files(j, config_path, data_dir_override, c));
  PDEFACE_RETURN_IF_ERROR(parse_frame(j, c));
  PDEFACE_RETURN_IF_ERROR(parse_layout(j, c));
  PDEFACE_ASSIGN_OR_RETURN(c.surface, parse_surface(j, c.layout));
  PDEFACE_RETURN_IF_ERROR(parse_shape_sources(j, c));
  PDEFACE_ASSIGN_OR_RETURN(c.aus, parse_aus(j));
  PDEFACE_RETURN_IF_ERROR(parse_arkit_names(j, c));
  PDEFACE_RETURN_IF_ERROR(parse_curves(j, c));
  PDEFACE_RETURN_IF_ERROR(parse_fit_options(j, c));
  PDEFACE_RETURN_IF_ERROR(parse_report_options(j, c));
  return c;
}

Expected<FitConfig> load_fit_config(const std::string& path, const std::string& data_dir_override) {
  Expected<std::string> text = read_maybe_gzip(path, size_t(4) << 20);
  if (!text) return text.status();
  Expected<FitConfig> config = parse_fit_config(*text, path, data_dir_override);
  if (!config) return config.status();
  PDEFACE_RETURN_IF_ERROR(resolve_layout(*config));
  return config;
}

}  // namespace pdeface::fit
