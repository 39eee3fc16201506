#include "fit/report.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numbers>
#include <set>

#include <nlohmann/json.hpp>

#include "core/model/action_units.h"
#include "core/request/face_request.h"
#include "core/formats/model_io.h"
#include "core/surface/tessellate.h"
#include "fit/bands.h"
#include "fit/face_metrics.h"
#include "fit/obj_reader.h"
#include "fit/render.h"
#include "fit/surface_distance.h"
#include "fit/svg_plot.h"

namespace pdeface::fit {
namespace {

using nlohmann::ordered_json;

double round_to(double x, int digits) {
  const double f = std::pow(10.0, digits);
  return std::round(x * f) / f;
}

std::string fixed(double x, int digits = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, x);
  return b;
}

ordered_json stats_json(const DistanceStats& s) {
  return {{"count", s.count}, {"rms_mm", round_to(s.rms_mm, 4)}, {"p95_mm", round_to(s.p95_mm, 4)},
          {"max_mm", round_to(s.max_mm, 4)}, {"mean_mm", round_to(s.mean_mm, 4)}};
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// 1-based curve numbers as "1-7, 9".
std::string ranges(const std::vector<int>& one_based) {
  std::string out;
  for (size_t i = 0; i < one_based.size();) {
    size_t j = i;
    while (j + 1 < one_based.size() && one_based[j + 1] == one_based[j] + 1) ++j;
    if (!out.empty()) out += ", ";
    out += std::to_string(one_based[i]);
    if (j > i) out += "-" + std::to_string(one_based[j]);
    i = j + 1;
  }
  return out.empty() ? "none" : out;
}

// Thesis Table 5-5 (docs/method.md section 5): the AUs expected on each of the 31 curves.
const std::vector<std::pair<std::pair<int, int>, std::vector<int>>>& table_5_5() {
  static const std::vector<std::pair<std::pair<int, int>, std::vector<int>>> t = {
      {{1, 3}, {1, 2}},          {{4, 6}, {1, 2, 4, 5}},        {{7, 7}, {4, 5}},
      {{8, 8}, {4, 5, 6, 7, 9}}, {{9, 11}, {6, 7, 9}},          {{12, 12}, {6, 7, 9, 10}},
      {{13, 14}, {9, 10}},       {{15, 18}, {9, 10, 12}},       {{19, 19}, {10, 12}},
      {{20, 21}, {10, 12, 15}},  {{22, 24}, {10, 12, 15, 25, 26}}, {{25, 25}, {12, 15, 16, 17, 25, 26}},
      {{26, 28}, {15, 16, 17, 25, 26}}, {{29, 29}, {16, 17}},   {{30, 30}, {17}},
  };
  return t;
}

// Thesis curves (1..31) of an AU number; empty when Table 5-5 does not list it.
std::vector<int> thesis_curves(int au) {
  std::vector<int> out;
  for (const auto& [range, aus] : table_5_5()) {
    if (std::find(aus.begin(), aus.end(), au) == aus.end()) continue;
    for (int c = range.first; c <= range.second; ++c) out.push_back(c);
  }
  return out;
}

// Thesis curve numbers mapped onto a model with `curves` curves (same relative height).
std::vector<int> mapped_thesis_curves(int au, int curves) {
  const std::vector<int> t = thesis_curves(au);
  std::vector<int> out;
  for (int m = 1; m <= curves; ++m) {
    const int c = int(std::lround(double(m - 1) / (curves - 1) * 30.0)) + 1;
    if (std::find(t.begin(), t.end(), c) != t.end()) out.push_back(m);
  }
  return out;
}

// Removes `descriptor` from the model's name table (and the shapes left with no term), so a
// model without that descriptor is valid.
void drop_names_of(FaceModel& m, const std::string& descriptor) {
  for (ArkitShape& shape : m.arkit_names) {
    std::erase_if(shape.terms, [&](const AuTerm& t) { return t.au == descriptor; });
  }
  std::erase_if(m.arkit_names, [](const ArkitShape& shape) { return shape.terms.empty(); });
}

Expected<size_t> saved_size(const FaceModel& m) {
  Expected<std::string> b = save_pdef(m);
  if (!b) return b.status();
  return b->size();
}

// 2-D convex hull (monotone chain), counter-clockwise.
std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

bool inside_hull(const std::vector<Eigen::Vector2d>& h, const Eigen::Vector2d& q) {
  if (h.size() < 3) return false;
  for (size_t i = 0; i < h.size(); ++i) {
    const Eigen::Vector2d& a = h[i];
    const Eigen::Vector2d& b = h[(i + 1) % h.size()];
    if ((b.x() - a.x()) * (q.y() - a.y()) - (b.y() - a.y()) * (q.x() - a.x()) < 0) return false;
  }
  return true;
}

// Per-vertex texture coordinate: the first corner that references the vertex.
Eigen::MatrixX2d vertex_uvs(const TriangleMesh& m, std::vector<char>& has) {
  Eigen::MatrixX2d uv = Eigen::MatrixX2d::Zero(m.vertex_count(), 2);
  has.assign(size_t(m.vertex_count()), 0);
  if (!m.has_texcoords()) return uv;
  for (int t = 0; t < m.triangle_count(); ++t) {
    for (int c = 0; c < 3; ++c) {
      const int v = m.triangles(t, c), w = m.tex_triangles(t, c);
      if (w >= 0 && !has[size_t(v)]) {
        uv.row(v) = m.texcoords.row(w);
        has[size_t(v)] = 1;
      }
    }
  }
  return uv;
}

// A scan pose for the pictures and the viewer-side measures: vertices (m, model frame) and
// the face triangles over them.
struct ScanPose {
  Eigen::MatrixX3d vertices;
  Eigen::MatrixX3i triangles;
};

Eigen::MatrixX3i rows_of(const Eigen::MatrixX3i& triangles, const std::vector<int>& ids) {
  Eigen::MatrixX3i out(Eigen::Index(ids.size()), 3);
  for (size_t k = 0; k < ids.size(); ++k) out.row(Eigen::Index(k)) = triangles.row(ids[k]);
  return out;
}

// A rounded number, or null for NaN (nothing measured).
ordered_json number_or_null(double x, int digits) {
  return std::isfinite(x) ? ordered_json(round_to(x, digits)) : ordered_json();
}

// A model-frame point (m) as [x, y, z] in mm, rounded to 0.1 mm.
ordered_json point_mm(const Eigen::Vector3d& p) {
  return {round_to(1e3 * p.x(), 1), round_to(1e3 * p.y(), 1), round_to(1e3 * p.z(), 1)};
}

// The pictures' light: the renderer's default with a highlight like the web page's skin
// material, so bands and ripples catch the light as a viewer sees them.
Light report_light() {
  Light l;
  l.specular = 0.18;
  l.shininess = 24;
  return l;
}
const Light kReportLight = report_light();

// Renders the scan (left) and the PDE face (right) in each of `views` (one row per view, top
// to bottom) with one light, and writes the PNG into out_dir.
Status write_pair_png(const std::string& out_dir, const std::string& file, const ScanPose& scan, const Mesh& pde,
                      const std::vector<View>& views) {
  RenderMesh left;
  left.positions = scan.vertices;
  left.triangles = scan.triangles;
  left.normals = area_weighted_normals(scan.vertices, scan.triangles);
  const RenderMesh right = render_mesh(pde);
  Image all;
  for (size_t i = 0; i < views.size(); ++i) {
    Expected<Image> a = render(left, views[i], kReportLight);
    if (!a) return a.status();
    Expected<Image> b = render(right, views[i], kReportLight);
    if (!b) return b.status();
    Expected<Image> row = side_by_side(*a, *b);
    if (!row) return row.status();
    if (i == 0) {
      all = std::move(*row);
    } else {
      Expected<Image> joined = above_below(all, *row);
      if (!joined) return joined.status();
      all = std::move(*joined);
    }
  }
  Expected<std::string> png = encode_png(all);
  if (!png) return png.status();
  return write_file_atomic((std::filesystem::path(out_dir) / file).string(), *png);
}

std::string file_safe(std::string name) {
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '-';
  }
  return name;
}

struct Subject {
  std::string name;
  Eigen::MatrixXd coefficients;   // PDE coefficients
  Eigen::MatrixX3d source;        // source vertices (model frame), neutral topology
  const TriangleMesh* mesh = nullptr;  // for other-topology AUs
  bool same_topology = true;
};

// A subject's source against its PDE face (source -> PDE): the covered vertices, or for an AU
// mesh of another topology its own vertices inside the curves' extent.
DistanceStats subject_to_pde(const Subject& s, const SourceData& src, const PdeSurface& pde) {
  if (s.same_topology) return distance_stats(distances_to(pde.bvh, s.source, src.covered));
  std::vector<int> ids = surface_triangles(*s.mesh, 0, s.mesh->vertex_count() - 1);
  Eigen::MatrixX3i tris(Eigen::Index(ids.size()), 3);
  for (size_t k = 0; k < ids.size(); ++k) tris.row(Eigen::Index(k)) = s.mesh->triangles.row(ids[k]);
  MeshBvh bvh(s.mesh->vertices, tris);
  const std::vector<int> own = covered_vertices(src.curves, bvh, ids, s.mesh->triangles, s.mesh->vertex_count());
  return distance_stats(distances_to(pde.bvh, s.mesh->vertices, own));
}

// The scan of a subject's pose: its source over the face triangles, or an AU mesh of another
// topology over its own.
ScanPose subject_pose(const Subject& s, const Eigen::MatrixX3i& face_tris) {
  if (s.same_topology) return {s.source, face_tris};
  return {s.mesh->vertices, rows_of(s.mesh->triangles, surface_triangles(*s.mesh, 0, s.mesh->vertex_count() - 1))};
}

// report.json's "pde_to_source_all": PDE -> scan over every PDE vertex.
ordered_json pde_to_source_json(const PdeToScan& back) {
  return {{"count", back.count}, {"rms_mm", round_to(back.rms_mm, 4)}, {"p99_mm", round_to(back.p99_mm, 4)},
          {"max_mm", round_to(back.max_mm, 4)}, {"max_at_mm", point_mm(back.max_at)}};
}

// Motion error of a subject of the neutral's topology: over the covered vertices the source
// moves more than report.motion_min_mm, |PDE displacement - source displacement| / |source
// displacement|, the PDE displacement read at each vertex's closest neutral PDE point.
struct Motion {
  std::vector<double> relative_errors;
  double median = 0;
  ordered_json json;
};

Motion subject_motion(const FitConfig& config, const Subject& s, const SourceData& src, const PdeSurface& neutral_pde,
                      const std::vector<SurfaceHit>& neutral_hits, const PdeSurface& pde) {
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  const std::vector<int>& covered = src.covered;
  Motion m;
  std::vector<double>& rel = m.relative_errors;
  double true_sum = 0;
  for (size_t i = 0; i < covered.size(); ++i) {
    const Eigen::Vector3d dt = (s.source.row(covered[i]) - nv.row(covered[i])).transpose();
    if (dt.norm() <= config.motion_min_mm * 1e-3) continue;
    Eigen::Vector3d dp = Eigen::Vector3d::Zero();
    for (int c = 0; c < 3; ++c) {
      const int g = neutral_pde.triangles(neutral_hits[i].triangle, c);
      dp += neutral_hits[i].barycentric[c] * (pde.vertices.row(g) - neutral_pde.vertices.row(g)).transpose();
    }
    rel.push_back((dp - dt).norm() / dt.norm());
    true_sum += dt.norm();
  }
  m.median = median(rel);
  m.json = {{"moved_vertices", rel.size()},
            {"median_relative_error", rel.empty() ? ordered_json() : ordered_json(round_to(m.median, 4))},
            {"mean_true_displacement_mm", rel.empty() ? 0.0 : round_to(1e3 * true_sum / double(rel.size()), 3)}};
  return m;
}

// A descriptor's own fields in report.json: its curves (1-based), Table 5-5's curves for the
// thesis's 31-curve layout, and the bytes it adds to the model file (`full_size`).
Status add_descriptor_fields(const FaceModel& model, const std::string& name, size_t full_size, ordered_json& e) {
  const Descriptor& d = *model.find_descriptor(name);
  std::vector<int> rows1;
  for (int r : d.rows) rows1.push_back(r + 1);
  e["curves"] = ranges(rows1);
  e["curve_count"] = rows1.size();
  Expected<std::string> canon = canonical_au_name(name, "name");
  if (canon) {
    const int number = au_number(*canon);
    const std::vector<int> t = mapped_thesis_curves(number, model.curve_count());
    if (model.curve_count() - int(model.splits.size()) == 31) {
      e["thesis_table_5_5"] = thesis_curves(number).empty() ? std::string("not listed") : ranges(t);
    }
  } else if (model.curve_count() - int(model.splits.size()) == 31) {
    e["thesis_table_5_5"] = "not listed";
  }
  FaceModel without = model;
  without.descriptors.erase(without.descriptors.begin() + model.descriptor_index(name));
  drop_names_of(without, name);
  PDEFACE_ASSIGN_OR_RETURN(const size_t ws, saved_size(without));
  e["bytes"] = full_size - ws;
  return Status::ok();
}

// report.md's sections on the face as a viewer sees it, from report.json's fields.
std::string viewer_markdown(const ordered_json& j) {
  auto num = [](const ordered_json& v, int digits) { return v.is_null() ? std::string("-") : fixed(v.get<double>(), digits); };
  std::string md = "## As a viewer sees it\n\n";
  const auto& ne = j["normal_error"];
  md += "Normal error: the angle between the scan's vertex normal (area-weighted) and the PDE surface normal "
        "(vertex normals interpolated barycentrically) at the closest PDE point, over the " +
        std::to_string(ne["count"].get<size_t>()) + " front-facing (normal z > 0) inner-face vertices: median " +
        num(ne["median"], 2) + " deg, p95 " + num(ne["p95"], 2) + " deg, max " + num(ne["max"], 2) + " deg (over the " +
        std::to_string(ne["visible_count"].get<size_t>()) + " visible ones only: median " + num(ne["visible_median"], 2) +
        ", p95 " + num(ne["visible_p95"], 2) + ").";
  if (ne.contains("away_from_rims")) {
    const auto& a = ne["away_from_rims"];
    md += " Visible and farther than " + fixed(a["rim_mm"].get<double>(), 0) +
          " mm from the scan's open boundaries (here the lid margins and the lips' contact line, where the scan's normals "
          "turn into the openings), " + std::to_string(a["count"].get<size_t>()) + " vertices: median " +
          num(a["median"], 2) + ", p95 " + num(a["p95"], 2) + " deg.";
  }
  md += "\n\n";
  md += "![normal error heat map, front and three-quarter: blue 0 deg to red 30 deg or more, grey not measured]"
        "(normal-error.png)\n\n";
  const auto& in = j["inner_face"];
  md += "Distances over the whole inner face (" + in["from"].get<std::string>() + ": " +
        std::to_string(in["vertices"].get<size_t>()) + " vertices, " +
        std::to_string(in["visible"].get<size_t>()) + " visible from the front, " +
        std::to_string(in["occluded"].get<size_t>()) +
        " occluded, i.e. the front ray meets the scan first; none left out), mm:\n\n"
        "| direction | vertices | count | RMS | p95 | p99 | max |\n|---|---|---|---|---|---|---|\n";
  for (const auto& [key, label] : {std::pair{"source_to_pde_all", "all"}, std::pair{"source_to_pde_visible", "visible"},
                                   std::pair{"source_to_pde_occluded", "occluded"}}) {
    const auto& s = in[key];
    md += std::string("| source -> PDE | ") + label + " | " + std::to_string(s["count"].get<int>()) + " | " +
          fixed(s["rms_mm"].get<double>()) + " | " + fixed(s["p95_mm"].get<double>()) + " | - | " +
          fixed(s["max_mm"].get<double>()) + " |\n";
  }
  const auto& back = in["pde_to_source_all"];
  md += "| PDE -> source | every PDE vertex | " + std::to_string(back["count"].get<int>()) + " | " +
        fixed(back["rms_mm"].get<double>()) + " | - | " + fixed(back["p99_mm"].get<double>()) + " | " +
        fixed(back["max_mm"].get<double>()) + " |\n\n";
  const auto& at = back["max_at_mm"];
  md += "The PDE vertex farthest from the scan is at x " + fixed(at[0].get<double>(), 1) + ", y " +
        fixed(at[1].get<double>(), 1) + ", z " + fixed(at[2].get<double>(), 1) +
        " mm (model frame: nose tip at 0, +x the face's left, +y up). ";
  md += "PDE -> source keeps every PDE vertex (the earlier table leaves out those whose projection ray misses the "
        "scan), so a sheet spanning an eye or the mouth shows here.\n\n";
  const auto& f = j["folded_triangles"];
  auto mesh_desc = [&](const char* key) {
    const auto& m = f["meshes"][key];
    return std::to_string(m["triangles"].get<size_t>()) + " triangles (" + std::to_string(m["u_per_patch"].get<int>()) +
           " x " + std::to_string(m["v_samples"].get<int>()) + ")";
  };
  md += "### Folded triangles\n\nTriangles of a pose's PDE mesh whose normal points against the same triangle's "
        "normal in the neutral mesh (dot < 0), on the report's mesh, " + mesh_desc("report") +
        ", and on the service's default mesh, " + mesh_desc("served") + ". Worst: " +
        std::to_string(f["worst"].get<int>()) + " (" + f["worst_subject"].get<std::string>() + ").\n\n";
  std::string nonzero, zero;
  int zero_count = 0;
  auto cell = [](const ordered_json& row) {
    if (!row.contains("w0.25")) return std::to_string(row["w1"].get<int>());
    return std::to_string(row["w0.25"].get<int>()) + " / " + std::to_string(row["w0.5"].get<int>()) + " / " +
           std::to_string(row["w1"].get<int>());
  };
  for (const auto& e : f["subjects"]) {
    int worst = 0;
    for (const char* m : {"report", "served"}) {
      for (const auto& [k, v] : e[m].items()) worst = std::max(worst, v.get<int>());
    }
    if (worst == 0) {
      zero += (zero.empty() ? "" : ", ") + e["name"].get<std::string>();
      ++zero_count;
      continue;
    }
    nonzero += "| " + e["name"].get<std::string>() + " | " + cell(e["report"]) + " | " + cell(e["served"]) + " |\n";
  }
  if (!nonzero.empty()) {
    md += "| pose | report mesh, w 0.25 / 0.5 / 1 | served mesh, w 0.25 / 0.5 / 1 |\n|---|---|---|\n" + nonzero + "\n";
  }
  md += std::to_string(zero_count) + " poses fold none" + (zero.empty() ? std::string(".") : ": " + zero + ".") +
        " Presets and expressions are at weight 1 (one figure).\n\n";
  if (!j["presets"].empty()) {
    md += "### Presets\n\nEach preset of the service (main AUs at 1, supplementary at 0.5) against the scan made of "
          "the same AU shapes at the same weights (mm):\n\n"
          "| preset | inner-face RMS | PDE -> source p99 | PDE -> source max |\n|---|---|---|---|\n";
    for (const auto& p : j["presets"]) {
      md += "| " + p["name"].get<std::string>() + " | " + fixed(p["source_to_pde_inner_face"]["rms_mm"].get<double>()) +
            " | " + fixed(p["pde_to_source_all"]["p99_mm"].get<double>(), 2) + " | " +
            fixed(p["pde_to_source_all"]["max_mm"].get<double>(), 2) + " |\n";
    }
    md += "\n";
  }
  md += "### Renders\n\nScan (left) and PDE face (right), one orthographic camera and one light (diffuse with a specular highlight) for every "
        "picture; front view above, three-quarter (32 deg yaw) below.\n\n";
  for (const auto& r : j["renders"]) {
    md += "- " + r["subject"].get<std::string>() + ": ![" + r["subject"].get<std::string>() + "](" +
          r["png"].get<std::string>() + ")\n";
  }
  md += "\n";
  return md;
}

// The figures of the report that report.json holds rounded, and the markdown and the goals
// print exactly: measured by write_report, then rendered.
struct ReportFigures {
  size_t file_bytes = 0;
  bool reproduces = false;
  size_t covered = 0;
  Resolution res;
  DistanceStats neutral;                 // source -> PDE over the covered vertices
  double coverage = 0, coverage_all = 0;  // shares of the visible / all inner-face vertices
  int inner_visible = 0;
  size_t inner = 0, measured = 0;        // inner-face vertices (hull), measured ones
  double motion_median = 0;              // median of the AU medians (none: au_medians_empty)
  bool au_medians_empty = true;
  double all_motion_median = 0;
  bool all_motion_empty = true;
  double worst_ratio = 0, worst_back_max = 0;
  std::string worst_name, worst_back_name;
  double normal_median = 0, normal_p95 = 0, pde_to_source_max = 0, inner_rms = 0;
  double crease_p95 = 0, crease_max = 0;
  int folded_worst = 0;
  std::string folded_worst_name;
  double normal_away_median = 0, normal_away_p95 = 0, weld_p95 = 0;  // NaN when not measured
  double one_ring_worst = 0, smooth_skin_worst = 0;                  // fit/bands.h
  std::string one_ring_worst_name, smooth_skin_worst_name;
  double blink_gap = -1, lip_gap = -1;  // mm on the served mesh (face_metrics.h); -1: no such opening
};

// report.json's goals: each of config.goals against its figure.
ordered_json goals_json(const FitConfig& config, const ReportFigures& f) {
  ordered_json goals = ordered_json::array();
  auto goal = [&](const char* key, const std::string& what, double value, bool at_most, const std::string& note = {}) {
    auto it = config.goals.find(key);
    if (it == config.goals.end()) return;
    const bool met = std::isfinite(value) && (at_most ? value <= it->second : value >= it->second);
    ordered_json g = {{"key", key}, {"goal", what}, {"target", it->second}, {"value", number_or_null(value, 4)}, {"met", met}};
    // How far from the target a missed goal is, in the goal's unit.
    if (!met && std::isfinite(value)) g["missed_by"] = round_to(at_most ? value - it->second : it->second - value, 4);
    if (!note.empty()) g["note"] = note;
    if (!met) {
      auto why = config.miss_notes.find(key);
      if (why != config.miss_notes.end()) g["why"] = why->second;
    }
    goals.push_back(g);
  };
  goal("neutral_rms_mm", "neutral RMS (mm) <=", f.neutral.rms_mm, true);
  goal("neutral_p95_mm", "neutral 95th percentile (mm) <=", f.neutral.p95_mm, true);
  goal("coverage", "coverage (share of inner face within 4 mm) >=", f.coverage, false);
  goal("au_rms_ratio", "worst AU RMS / neutral RMS <=", f.worst_ratio, true);
  goal("motion_median", "median AU motion error (median of per-AU medians) <=", f.motion_median, true);
  goal("file_bytes", "model file bytes <=", double(f.file_bytes), true);
  // Issue 12: as a viewer sees it.
  goal("normal_error_median_deg", "normal error median (deg) <=", f.normal_median, true);
  goal("normal_error_p95_deg", "normal error p95 (deg) <=", f.normal_p95, true);
  goal("pde_to_source_max_mm", "neutral PDE -> source max, every PDE vertex (mm) <=", f.pde_to_source_max, true);
  goal("au_pde_to_source_max_mm", "worst AU at weight 1: PDE -> source max (mm) <=", f.worst_back_max, true, f.worst_back_name);
  goal("inner_rms_mm", "neutral source -> PDE RMS, all inner-face vertices (mm) <=", f.inner_rms, true);
  goal("crease_p95_deg", "crease p95 (deg) <=", f.crease_p95, true);
  goal("crease_max_deg", "crease max (deg) <=", f.crease_max, true);
  goal("folded_triangles", "folded triangles, worst AU at 0.25 / 0.5 / 1, expression or preset <=", double(f.folded_worst), true,
       f.folded_worst_name);
  // Issue 25: features away from the rims, the welds, and the bands.
  goal("normal_error_away_median_deg", "normal error median, visible, > 3 mm from the rims (deg) <=", f.normal_away_median,
       true);
  goal("normal_error_away_p95_deg", "normal error p95, visible, > 3 mm from the rims (deg) <=", f.normal_away_p95, true);
  goal("weld_crease_p95_deg", "weld crease p95 (deg) <=", f.weld_p95, true);
  goal("one_ring_ratio", "one-ring roughness ratio, worst descriptor at 0.5 / 1 or preset <=", f.one_ring_worst, true,
       f.one_ring_worst_name);
  goal("smooth_skin_ratio", "smooth-skin roughness PDE / scan, neutral, worst descriptor at 1 or preset <=",
       f.smooth_skin_worst, true, f.smooth_skin_worst_name);
  // The openings on the served mesh: the widest 3D gap across the margins.
  if (f.blink_gap >= 0) {
    goal("blink_gap_mm", "blink gap at AU45 (widest 3D gap across an eye, AU45, L45, R45, L45 + R45 at 1; mm) <=",
         f.blink_gap, true);
  }
  if (f.lip_gap >= 0) goal("lip_gap_mm", "lip gap at rest (widest 3D gap across the mouth; mm) <=", f.lip_gap, true);
  return goals;
}

// report.md, from report.json's fields and the exact figures.
std::string report_markdown(const ordered_json& j, const ReportFigures& f, const FaceModel& model, const FitConfig& config,
                            const FitDiagnostics& diag) {
  const ordered_json& goals = j["goals"];
  const ordered_json& aus = j["action_units"];
  const ordered_json& exprs = j["expressions"];
  const ordered_json& cuts = j["cut_planes"];
  const Resolution& res = f.res;
  std::string md;
  md += "# Report: " + model.id + "\n\n";
  md += "Model `" + j["model"]["file"].get<std::string>() + "`: " + std::to_string(f.file_bytes) + " bytes, " +
        std::to_string(model.curve_count()) + " curves (" + std::to_string(model.patch_count()) + " patches), N = " +
        std::to_string(model.modes) + ", closure " + closure_name(model.closure) + ", smoothing a = " +
        fixed(model.smoothing, 3) + ", " + std::to_string(config.samples) + " samples per curve, " +
        std::to_string(model.descriptors.size()) + " descriptors" + (model.uv.rows() ? ", UV curves" : "") + ".\n";
  md += std::string("Refitting from the config reproduces the model byte for byte: ") + (f.reproduces ? "yes" : "NO") + ".\n\n";
  md += "Distances are point-to-surface, in mm, from the " + std::to_string(f.covered) +
        " source vertices the curves cover (inside the curves' extent and visible along the projection ray) to the PDE "
        "surface tessellated at " + std::to_string(res.u_per_patch) + " rows per patch x " + std::to_string(res.v_samples) +
        " columns.\n\n";
  if (!goals.empty()) {
    md += "## Goals\n\n| goal | target | reached | met |\n|---|---|---|---|\n";
    for (const auto& g : goals) {
      // Counts (bytes, triangles) print as integers.
      const double target = g["target"].get<double>();
      const bool whole = target == std::round(target) && (g["value"].is_null() ||
                                                          g["value"].get<double>() == std::round(g["value"].get<double>()));
      const int digits = whole ? 0 : 3;
      std::string met = g["met"].get<bool>() ? "yes" : "**no**";
      if (g.contains("missed_by")) met += ", by " + fixed(g["missed_by"].get<double>(), digits);
      std::string value = g["value"].is_null() ? "-" : fixed(g["value"].get<double>(), digits);
      if (g.contains("note")) value += " (" + g["note"].get<std::string>() + ")";
      md += "| " + g["goal"].get<std::string>() + " | " + fixed(target, digits) + " | " + value + " | " + met + " |\n";
    }
    md += "\n";
    std::string whys;
    for (const auto& g : goals) {
      if (g.contains("why")) whys += "- **" + g["goal"].get<std::string>() + "** " + g["why"].get<std::string>() + "\n";
    }
    if (!whys.empty()) md += "Why the misses (the config's `report.miss_notes`, printed only for a goal missed):\n\n" + whys + "\n";
  }
  md += "## Smoothing parameter\n\n| a | neutral RMS source -> PDE | PDE -> source | score |\n|---|---|---|---|\n";
  for (const auto& t : diag.smoothing_trials) {
    md += "| " + fixed(t.a, 3) + " | " + fixed(t.source_to_pde_rms_mm) + " | " + fixed(t.pde_to_source_rms_mm) + " | " +
          fixed(t.score_mm) + " |\n";
  }
  md += "\nChosen: a = " + fixed(model.smoothing, 3) + ", the smallest score sqrt((s2p^2 + p2s^2) / 2): one direction "
        "alone would reward a surface that folds between the curves.\n\n";
  md += "## Neutral face\n\n| direction | count | RMS | p95 | max | mean |\n|---|---|---|---|---|---|\n";
  for (const char* k : {"source_to_pde", "pde_to_source"}) {
    const auto& s = j["neutral"][k];
    md += std::string("| ") + (std::string(k) == "source_to_pde" ? "source -> PDE" : "PDE -> source") + " | " +
          std::to_string(s["count"].get<int>()) + " | " + fixed(s["rms_mm"].get<double>()) + " | " +
          fixed(s["p95_mm"].get<double>()) + " | " + fixed(s["max_mm"].get<double>()) + " | " +
          fixed(s["mean_mm"].get<double>()) + " |\n";
  }
  md += "\nCoverage (inner face = front-view hull of the landmarks, brows to chin, cheek to cheek): " +
        fixed(f.coverage, 4) + " of " + std::to_string(f.inner_visible) + " visible inner-face vertices within " +
        fixed(config.coverage_mm, 1) + " mm (" + fixed(f.coverage_all, 4) + " of all " + std::to_string(f.inner) +
        " inner-face vertices, occluded folds such as nostrils included).\n\n";
  if (j.contains("creases")) {
    const auto& c = j["creases"];
    md += "Creases: angle between the two patches' normals along every shared curve (" +
          std::to_string(c["count"].get<int>()) + " points, 3 side columns left out), mean " +
          fixed(c["mean"].get<double>(), 2) + " deg, median " + fixed(c["median"].get<double>(), 2) + ", p95 " +
          fixed(c["p95"].get<double>(), 2) + ", max " + fixed(c["max"].get<double>(), 2) + " deg.\n\n";
  }
  if (j.contains("weld_creases")) {
    const auto& c = j["weld_creases"];
    md += "Weld creases: the same angle across the welded columns of the split curves beside the openings (" +
          std::to_string(c["count"].get<int>()) + " points): median " + fixed(c["median"].get<double>(), 2) + ", p95 " +
          fixed(c["p95"].get<double>(), 2) + ", max " + fixed(c["max"].get<double>(), 2) +
          " deg; the largest sit at the openings' corners (canthi, mouth corners), where lids and lips meet at an angle.\n\n";
  }
  if (j.contains("texture")) {
    md += "Texture: UV error at the covered vertices, median " + fixed(j["texture"]["median_uv"].get<double>(), 5) +
          " (" + fixed(j["texture"]["median_px_at_4096"].get<double>(), 2) + " px of a 4096 texture), p95 " +
          fixed(j["texture"]["p95_uv"].get<double>(), 5) + ", max " + fixed(j["texture"]["max_uv"].get<double>(), 5) +
          " (UV units).\n\n";
  }
  md += viewer_markdown(j);
  if (j.contains("bands")) md += bands_markdown(j["bands"]);
  std::string au_rows_viewer;
  md += "## Action units at weight 1\n\n";
  md += "RMS / p95 / max against each AU's own source mesh; ratio = RMS / neutral RMS; motion = median relative error "
        "of the displacement over vertices moved more than " + fixed(config.motion_min_mm, 1) + " mm.\n\n";
  // Table 5-5 lists the thesis's 31 curves: the column is printed for that layout only (31
  // patch curves, with or without the openings' margin rows).
  const bool thesis_layout = model.curve_count() - int(model.splits.size()) == 31;
  md += thesis_layout ? "| AU | RMS | p95 | max | ratio | moved | motion err | curves (fit) | Table 5-5 | bytes |\n|---|---|---|---|---|---|---|---|---|---|\n"
                      : "| AU | RMS | p95 | max | ratio | moved | motion err | curves (fit) | bytes |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& e : aus) {
    const auto& s = e["source_to_pde"];
    std::string motion = "-", moved = "-";
    if (e.contains("motion")) {
      moved = std::to_string(e["motion"]["moved_vertices"].get<int>());
      if (!e["motion"]["median_relative_error"].is_null()) motion = fixed(e["motion"]["median_relative_error"].get<double>(), 3);
    }
    md += "| " + e["name"].get<std::string>() + " | " + fixed(s["rms_mm"].get<double>()) + " | " +
          fixed(s["p95_mm"].get<double>()) + " | " + fixed(s["max_mm"].get<double>()) + " | " +
          fixed(e["rms_ratio_to_neutral"].get<double>(), 2) + " | " + moved + " | " + motion + " | " +
          e["curves"].get<std::string>() + " | " +
          (thesis_layout ? e["thesis_table_5_5"].get<std::string>() + " | " : std::string()) +
          std::to_string(e["bytes"].get<size_t>()) + " |\n";
    au_rows_viewer += "| " + e["name"].get<std::string>() + " | " +
                      (e.contains("source_to_pde_inner_face") ? fixed(e["source_to_pde_inner_face"]["rms_mm"].get<double>())
                                                              : std::string("-")) +
                      " | " + fixed(e["pde_to_source_all"]["p99_mm"].get<double>(), 2) + " | " +
                      fixed(e["pde_to_source_all"]["max_mm"].get<double>(), 2) + " |\n";
  }
  if (!au_rows_viewer.empty()) {
    md += "\nThe same poses over the whole inner face (source -> PDE RMS, all " + std::to_string(f.measured) +
          " inner-face vertices of the AU's own mesh) and PDE -> source over every PDE vertex (mm):\n\n"
          "| AU | inner-face RMS | PDE -> source p99 | PDE -> source max |\n|---|---|---|---|\n" + au_rows_viewer;
  }
  md += "\nMotion error summary: median of per-AU medians " +
        (f.au_medians_empty ? std::string("-") : fixed(f.motion_median, 3)) + ", median over all moved vertices " +
        (f.all_motion_empty ? std::string("-") : fixed(f.all_motion_median, 3)) + "; worst AU RMS ratio " +
        fixed(f.worst_ratio, 2) + " (" + f.worst_name + ").\n\n";
  if (!exprs.empty()) {
    md += "## Expressions\n\n| expression | RMS | p95 | max | ratio | motion err |\n|---|---|---|---|---|---|\n";
    for (const auto& e : exprs) {
      const auto& s = e["source_to_pde"];
      std::string motion = "-";
      if (e.contains("motion") && !e["motion"]["median_relative_error"].is_null()) {
        motion = fixed(e["motion"]["median_relative_error"].get<double>(), 3);
      }
      md += "| " + e["name"].get<std::string>() + " | " + fixed(s["rms_mm"].get<double>()) + " | " +
            fixed(s["p95_mm"].get<double>()) + " | " + fixed(s["max_mm"].get<double>()) + " | " +
            fixed(e["rms_ratio_to_neutral"].get<double>(), 2) + " | " + motion + " |\n";
    }
    md += "\n";
  }
  if (j.contains("expression_truth")) {
    md += "## Expressions against the data set's own expression targets\n\n"
          "The recipe (Table 5-3: main AUs at 1, supplementary at 0.5, or as listed) summed from the AU shapes, "
          "against the data set's whole-expression shape over the inner face: the recipe scan vs the truth "
          "vertex by vertex (sliding counts), and the PDE face of the recipe vs the truth (source -> PDE, point to "
          "surface). mm and degrees.\n\n"
          "| expression | truth shape | truth moves p95 | recipe scan RMS | p95 | max | normal err median | p95 | "
          "PDE RMS | PDE p95 | PDE normal err median | p95 | AUs missing |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    auto num = [](const ordered_json& x, int digits) { return x.is_null() ? std::string("-") : fixed(x.get<double>(), digits); };
    for (const auto& e : j["expression_truth"]) {
      const auto& r = e["recipe_scan_vs_truth"];
      std::string pde_cells = "- | - | - | -";
      if (e.contains("pde_vs_truth")) {
        const auto& p = e["pde_vs_truth"];
        pde_cells = fixed(p["source_to_pde"]["rms_mm"].get<double>()) + " | " + fixed(p["source_to_pde"]["p95_mm"].get<double>()) +
                    " | " + num(p["normal_error_median_deg"], 1) + " | " + num(p["normal_error_p95_deg"], 1);
      }
      std::string missing;
      for (const auto& m : e["missing_aus"]) missing += (missing.empty() ? "" : ", ") + m.get<std::string>();
      md += "| " + e["name"].get<std::string>() + " | " + e["truth_shape"].get<std::string>() + " | " +
            fixed(e["truth_motion_mm"]["p95"].get<double>(), 2) + " | " + fixed(r["rms_mm"].get<double>()) + " | " +
            fixed(r["p95_mm"].get<double>()) + " | " + fixed(r["max_mm"].get<double>()) + " | " +
            num(r["normal_error_median_deg"], 1) + " | " + num(r["normal_error_p95_deg"], 1) + " | " + pde_cells + " | " +
            (missing.empty() ? std::string("-") : missing) + " |\n";
    }
    md += "\n";
  }
  const auto& b = j["bytes"];
  md += "## Bytes\n\n| what | bytes |\n|---|---|\n";
  for (const char* k : {"model_file", "neutral_with_uv", "neutral_without_uv", "uv_curves", "descriptors_total", "name_table",
                        "in_memory_doubles", "source_files_on_disk", "source_obj_uncompressed", "neutral_obj_uncompressed"}) {
    md += std::string("| ") + k + " | " + std::to_string(b[k].get<size_t>()) + " |\n";
  }
  md += "\nThe thesis states 93 KB for its 31-curve neutral face and 18 KB for AU1 (6 curves).\n\n";
  md += "## Cut planes (thesis figure 4-11)\n\n";
  for (const auto& c : cuts) {
    double worst = 0;
    for (const auto& p : c["points"]) {
      if (!p["depth_gap_mm"].is_null()) worst = std::max(worst, std::abs(p["depth_gap_mm"].get<double>()));
    }
    md += "- " + c["subject"].get<std::string>() + ", " + c["plane"].get<std::string>() + ": largest depth gap " +
          fixed(worst, 2) + " mm over 20 points. ![](" + c["svg"].get<std::string>() + ") ![](" +
          c["depth_svg"].get<std::string>() + ")\n";
  }
  md += "\n";
  return md;
}

// The creases along the shared curves of the neutral face, at the report's tessellation, and
// across the welded columns of split curves (null when there are none).
struct Creases {
  ordered_json creases, weld;
  double p95 = std::nan(""), max = std::nan("");
};

Expected<Creases> measure_creases(const FaceModel& model, const Resolution& res) {
  Creases c;
  PDEFACE_ASSIGN_OR_RETURN(const SurfaceSamples crease_samples, solve_surface(model, model.neutral, res));
  std::vector<double> deg = seam_crease_degrees(crease_samples, res.u_per_patch);
  std::sort(deg.begin(), deg.end());
  if (!deg.empty()) {
    double mean = 0;
    for (double d : deg) mean += d;
    mean /= double(deg.size());
    auto pct = [&](double q) { return deg[std::min(deg.size() - 1, size_t(q * double(deg.size())))]; };
    c.p95 = pct(0.95);
    c.max = deg.back();
    c.creases = {{"unit", "degrees"}, {"count", deg.size()}, {"mean", round_to(mean, 2)},
                 {"median", round_to(pct(0.5), 2)}, {"p95", round_to(pct(0.95), 2)}, {"max", round_to(deg.back(), 2)}};
  }
  // Across the welded columns of split curves (beside the eye and mouth openings).
  std::vector<double> weld = weld_crease_degrees(crease_samples);
  std::sort(weld.begin(), weld.end());
  if (!weld.empty()) {
    auto pct = [&](double q) { return weld[std::min(weld.size() - 1, size_t(q * double(weld.size())))]; };
    c.weld = {{"unit", "degrees"}, {"count", weld.size()}, {"median", round_to(pct(0.5), 2)},
              {"p95", round_to(pct(0.95), 2)}, {"max", round_to(weld.back(), 2)}};
  }
  return c;
}

// Where the bytes go: the model file's parts, the model in memory, and the source meshes.
Expected<ordered_json> bytes_json(const FitConfig& config, const FaceModel& model, size_t file_bytes) {
  FaceModel no_names = model;
  no_names.arkit_names.clear();
  FaceModel neutral_only = no_names;
  neutral_only.descriptors.clear();
  FaceModel no_uv = neutral_only;
  no_uv.uv.resize(0, 0);
  Expected<size_t> n_only = saved_size(neutral_only), n_no_uv = saved_size(no_uv), n_no_names = saved_size(no_names);
  if (!n_only || !n_no_uv || !n_no_names) return internal_error("cannot size the model", "report");
  size_t source_gz = 0, source_raw = 0;
  std::set<std::string> files = {config.neutral};
  for (const AuSpec& a : config.aus) {
    for (const ShapeTerm& t : a.terms) files.insert(shape_path(config, t.shape));
  }
  for (const std::string& f : files) {
    std::error_code ec;
    source_gz += size_t(std::filesystem::file_size(f, ec));
    Expected<std::string> raw = read_maybe_gzip(f, size_t(512) << 20);
    if (raw) source_raw += raw->size();
  }
  Expected<std::string> neutral_raw = read_maybe_gzip(config.neutral, size_t(512) << 20);
  return ordered_json{{"model_file", file_bytes},
                     {"neutral_with_uv", *n_only},
                     {"neutral_without_uv", *n_no_uv},
                     {"uv_curves", *n_only - *n_no_uv},
                     {"descriptors_total", *n_no_names - *n_only},
                     {"name_table", file_bytes - *n_no_names},
                     {"in_memory_doubles", in_memory_bytes(model)},
                     {"source_meshes", files.size()},
                     {"source_files_on_disk", source_gz},
                     {"source_obj_uncompressed", source_raw},
                     {"neutral_obj_uncompressed", neutral_raw ? neutral_raw->size() : 0},
                     {"thesis_claim", "93 KB for a 31-curve neutral face, 18 KB for AU1 (6 curves)"}};
}

// The UV error at the covered vertices: the PDE face's UV at the closest surface point
// (`neutral_hits`, one per covered vertex) against the source vertex's UV.
ordered_json texture_json(const SourceData& src, const PdeSurface& neutral_pde, const std::vector<SurfaceHit>& neutral_hits) {
  const std::vector<int>& covered = src.covered;
  std::vector<char> has;
  const Eigen::MatrixX2d suv = vertex_uvs(src.neutral, has);
  std::vector<double> err;
  for (size_t i = 0; i < covered.size(); ++i) {
    if (!has[size_t(covered[i])]) continue;
    Eigen::Vector2d pu = Eigen::Vector2d::Zero();
    for (int c = 0; c < 3; ++c) {
      const int g = neutral_pde.triangles(neutral_hits[i].triangle, c);
      pu += neutral_hits[i].barycentric[c] *
            Eigen::Vector2d(neutral_pde.mesh.uvs[size_t(2 * g)], neutral_pde.mesh.uvs[size_t(2 * g + 1)]);
    }
    err.push_back((pu - suv.row(covered[i]).transpose()).norm());
  }
  std::vector<double> sorted = err;
  std::sort(sorted.begin(), sorted.end());
  const double p95 = sorted.empty() ? 0 : sorted[std::min(sorted.size() - 1, size_t(std::ceil(0.95 * double(sorted.size()))) - 1)];
  const double mx = sorted.empty() ? 0 : sorted.back();
  return ordered_json{{"count", err.size()}, {"median_uv", round_to(median(err), 6)}, {"p95_uv", round_to(p95, 6)},
                     {"max_uv", round_to(mx, 6)}, {"median_px_at_4096", round_to(median(err) * 4096, 2)},
                     {"definition", "UV distance between the PDE face's UV at the closest surface point and the source vertex UV"}};
}

// Each report expression with a whole-expression target (report.expression_truth): the AU
// recipe's scan and the PDE face of the recipe against the target, over the `measured` inner
// face.
Expected<ordered_json> expression_truth_json(const FitConfig& config, const FaceModel& model, const SourceData& src,
                                             const std::vector<int>& measured, const Eigen::MatrixX3i& face_tris,
                                             const Resolution& res, const ProgressFn& progress) {
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  std::map<std::string, const SourceData::Au*> au_by_name;
  for (const auto& a : src.aus) au_by_name[a.name] = &a;
  ordered_json truths = ordered_json::array();
  for (const auto& [name, truth] : src.truth) {
    auto parts = config.report_expressions.find(name);
    if (parts == config.report_expressions.end()) continue;
    DescriptorWeights w;
    Eigen::MatrixX3d recipe = nv;
    std::vector<std::string> missing;
    for (const ShapeTerm& p : parts->second) {
      const int idx = model.descriptor_index(p.shape);
      auto it = au_by_name.find(p.shape);
      if (idx < 0 || it == au_by_name.end() || !it->second->same_topology) {
        missing.push_back(p.shape);
        continue;
      }
      w.emplace_back(idx, p.weight);
      recipe += p.weight * (it->second->mesh.vertices - nv);
    }
    if (progress) progress("expression " + name + " against its ground truth " + config.expression_truth.at(name));
    ordered_json e;
    e["name"] = name;
    e["truth_shape"] = config.expression_truth.at(name);
    ordered_json recipe_json = ordered_json::array();
    for (const ShapeTerm& p : parts->second) recipe_json.push_back({{"au", p.shape}, {"weight", p.weight}});
    e["recipe"] = recipe_json;
    e["missing_aus"] = missing;
    // The recipe's scan against the truth, vertex by vertex (same topology).
    std::vector<double> d;
    for (int v : measured) d.push_back(1e3 * (recipe.row(v) - truth.row(v)).norm());
    double sq = 0;
    for (double x : d) sq += x * x;
    const Eigen::MatrixX3d truth_normals = area_weighted_normals(truth, face_tris);
    const Eigen::MatrixX3d recipe_normals = area_weighted_normals(recipe, face_tris);
    std::vector<double> angles;
    for (int v : measured) {
      const Eigen::Vector3d a = truth_normals.row(v).transpose(), b = recipe_normals.row(v).transpose();
      if (a.z() <= 0 || a.norm() == 0 || b.norm() == 0) continue;
      angles.push_back(std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / std::numbers::pi);
    }
    std::vector<double> truth_moves;
    for (int v : measured) truth_moves.push_back(1e3 * (truth.row(v) - nv.row(v)).norm());
    e["truth_motion_mm"] = {{"max", round_to(*std::max_element(truth_moves.begin(), truth_moves.end()), 3)},
                            {"p95", round_to(percentile(truth_moves, 0.95), 3)}};
    e["recipe_scan_vs_truth"] = {{"vertices", d.size()},
                                 {"rms_mm", round_to(d.empty() ? 0.0 : std::sqrt(sq / double(d.size())), 4)},
                                 {"p95_mm", round_to(percentile(d, 0.95), 4)},
                                 {"max_mm", round_to(d.empty() ? 0.0 : *std::max_element(d.begin(), d.end()), 4)},
                                 {"normal_error_median_deg", number_or_null(percentile(angles, 0.5), 2)},
                                 {"normal_error_p95_deg", number_or_null(percentile(angles, 0.95), 2)}};
    if (!w.empty()) {
      Expected<PdeSurface> pde = make_pde_surface(model, compose(model, w), res);
      if (!pde) return pde.status();
      const DistanceStats st = distance_stats(distances_to(pde->bvh, truth, measured));
      const NormalError ne = normal_error(truth, truth_normals, measured, pde->mesh, pde->bvh);
      e["pde_vs_truth"] = {{"source_to_pde", stats_json(st)},
                           {"normal_error_median_deg", number_or_null(ne.median_deg, 2)},
                           {"normal_error_p95_deg", number_or_null(ne.p95_deg, 2)}};
    }
    truths.push_back(e);
  }
  return truths;
}

// Folded triangles: against the neutral mesh (one index buffer), every descriptor at 0.25, 0.5
// and 1 and each of `fold_subjects` at its weights; at the report's tessellation and at the
// service's default one (Resolution{}), the mesh a viewer of the page gets.
struct FoldedTriangles {
  ordered_json json;
  int worst = 0;
  std::string worst_name = "-";
};

Expected<FoldedTriangles> count_folded_triangles(const FaceModel& model, const Resolution& res,
                                                 const std::vector<std::pair<std::string, DescriptorWeights>>& fold_subjects) {
  FoldedTriangles out;
  int& folded_worst = out.worst;
  std::string& folded_worst_name = out.worst_name;
  const Resolution served{};
  const std::vector<std::pair<std::string, Resolution>> fold_meshes = {{"report", res}, {"served", served}};
  std::vector<ordered_json> fold_rows(model.descriptors.size() + fold_subjects.size());
  for (size_t i = 0; i < model.descriptors.size(); ++i) fold_rows[i] = {{"name", model.descriptors[i].name}};
  for (size_t k = 0; k < fold_subjects.size(); ++k) fold_rows[model.descriptors.size() + k] = {{"name", fold_subjects[k].first}};
  ordered_json fold_tess = ordered_json::object();
  for (const auto& fold_mesh : fold_meshes) {
    // Named copies, not structured bindings: clang 14 (the fuzz build) cannot capture those.
    const std::string mesh_name = fold_mesh.first;
    const Resolution r = fold_mesh.second;
    Expected<FaceBasis> basis = FaceBasis::create(model, r);
    if (!basis) return basis.status();
    const Mesh neutral_mesh = build_mesh(basis->neutral(), model.metres_per_unit(), r.u_per_patch);
    fold_tess[mesh_name] = {{"u_per_patch", r.u_per_patch}, {"v_samples", r.v_samples},
                            {"triangles", neutral_mesh.triangle_count()}};
    auto count = [&](const DescriptorWeights& w, const std::string& what, ordered_json& row,
                     const std::string& key) -> Status {
      Expected<int> n =
          folded_triangles(neutral_mesh, build_mesh(basis->evaluate(w), model.metres_per_unit(), r.u_per_patch));
      if (!n) return n.status();
      row[mesh_name][key] = *n;
      if (*n > folded_worst) {
        folded_worst = *n;
        folded_worst_name = what + ", " + mesh_name + " mesh";
      }
      return {};
    };
    for (size_t i = 0; i < model.descriptors.size(); ++i) {
      for (double w : {0.25, 0.5, 1.0}) {
        PDEFACE_RETURN_IF_ERROR(count({{int(i), w}}, model.descriptors[i].name + " at " + fixed(w, 2), fold_rows[i],
                                      w == 0.25 ? "w0.25" : w == 0.5 ? "w0.5" : "w1"));
      }
    }
    for (size_t k = 0; k < fold_subjects.size(); ++k) {
      PDEFACE_RETURN_IF_ERROR(
          count(fold_subjects[k].second, fold_subjects[k].first, fold_rows[model.descriptors.size() + k], "w1"));
    }
  }
  out.json = {{"meshes", fold_tess}, {"worst", folded_worst}, {"worst_subject", folded_worst_name},
              {"definition", "triangles whose face normal points against the same triangle's normal in "
                             "the neutral mesh (dot < 0)"},
              {"subjects", fold_rows}};
  return out;
}

// The inner face: the source's face vertices inside the front-view convex hull of
// landmarks.inner_face, and the share of them within config.coverage_mm of the neutral PDE
// surface (of the visible ones, and of all).
struct InnerFace {
  std::vector<int> inner;        // inner-face vertices (none without landmarks.inner_face)
  std::vector<char> on_surface;  // per source vertex: on a face triangle
  std::vector<Eigen::Vector2d> hull;  // front-view hull of the landmarks (projection parameters)
  int inner_visible = 0;
  double coverage = 0, coverage_all = 0;
  ordered_json json;
};

InnerFace measure_inner_face(const FitConfig& config, const SourceData& src, const PdeSurface& neutral_pde) {
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  InnerFace f;
  std::vector<Eigen::Vector2d> marks;
  for (int v : config.inner_face) {
    if (v < src.neutral.vertex_count()) marks.push_back(src.curves.projection.parameters(nv.row(v).transpose()));
  }
  f.hull = convex_hull(marks);
  const std::vector<Eigen::Vector2d>& hull = f.hull;
  f.on_surface.assign(size_t(src.neutral.vertex_count()), 0);
  for (int t : src.surface_ids) {
    for (int c = 0; c < 3; ++c) f.on_surface[size_t(src.neutral.triangles(t, c))] = 1;
  }
  int inner_visible_within = 0, inner_within = 0;
  for (int v = 0; v < src.neutral.vertex_count(); ++v) {
    if (!f.on_surface[size_t(v)]) continue;
    const Eigen::Vector3d p = nv.row(v).transpose();
    const Eigen::Vector2d q = src.curves.projection.parameters(p);
    if (!inside_hull(hull, q)) continue;
    f.inner.push_back(v);
    const bool within = neutral_pde.bvh.closest_point(p).distance <= config.coverage_mm * 1e-3;
    inner_within += within;
    Eigen::Vector3d o, d;
    src.curves.projection.ray(q.x(), q.y(), o, d);
    const SurfaceHit h = src.surface_bvh->raycast(o, d, src.curves.projection.reach());
    if (h.valid() && (h.point - p).norm() <= 5e-4) {
      ++f.inner_visible;
      inner_visible_within += within;
    }
  }
  f.coverage = f.inner_visible ? double(inner_visible_within) / f.inner_visible : 0.0;
  f.coverage_all = f.inner.empty() ? 0.0 : double(inner_within) / double(f.inner.size());
  f.json = {{"within_mm", config.coverage_mm}, {"inner_face_vertices_visible", f.inner_visible},
            {"share_visible", round_to(f.coverage, 4)}, {"inner_face_vertices_all", f.inner.size()},
            {"share_all", round_to(f.coverage_all, 4)},
            {"definition", "front-view convex hull of landmarks.inner_face (brows to chin, cheek to cheek)"}};
  return f;
}

// As a viewer sees it (issue 12): the normal error over the front-facing inner-face vertices
// and the distances both ways over the whole inner face (`inner`, or every face vertex when
// it is empty).
struct ViewerMeasures {
  Eigen::MatrixX3i face_tris;     // the source's face triangles
  Eigen::MatrixX3d scan_normals;  // area-weighted, per source vertex
  std::vector<int> measured;      // the inner face's vertices
  BothWays both;
  NormalError nerr;
  ordered_json normal_error, inner_face;
};

ViewerMeasures measure_as_viewed(const SourceData& src, const PdeSurface& neutral_pde, const std::vector<int>& inner,
                                 const std::vector<char>& on_surface) {
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  ViewerMeasures m;
  m.face_tris = rows_of(src.neutral.triangles, src.surface_ids);
  m.scan_normals = area_weighted_normals(nv, m.face_tris);
  // Without landmarks.inner_face, the whole inner face is every vertex of the face triangles.
  std::vector<int>& measured = m.measured;
  measured = inner;
  if (measured.empty()) {
    for (int v = 0; v < src.neutral.vertex_count(); ++v) {
      if (on_surface[size_t(v)]) measured.push_back(v);
    }
  }
  m.both = distances_both_ways(nv, measured, *src.surface_bvh, neutral_pde);
  const BothWays& both = m.both;
  m.nerr = normal_error(nv, m.scan_normals, measured, neutral_pde.mesh, neutral_pde.bvh);
  const NormalError& nerr = m.nerr;
  std::vector<double> nerr_visible;
  {
    std::vector<char> is_occluded(size_t(src.neutral.vertex_count()), 0);
    for (int v : both.occluded) is_occluded[size_t(v)] = 1;
    for (size_t i = 0; i < nerr.vertices.size(); ++i) {
      if (!is_occluded[size_t(nerr.vertices[i])]) nerr_visible.push_back(nerr.degrees[i]);
    }
  }
  // Where the error sits: the rims of the scan's open boundaries (lid margins, lip contact line),
  // where its normals turn into the openings, apart from the rest of the visible face.
  constexpr double kRimMm = 3.0;
  std::vector<double> nerr_away;
  {
    std::map<std::pair<int, int>, int> edge_uses;
    for (Eigen::Index t = 0; t < m.face_tris.rows(); ++t) {
      for (int e = 0; e < 3; ++e) {
        const int a = m.face_tris(t, e), b = m.face_tris(t, (e + 1) % 3);
        ++edge_uses[{std::min(a, b), std::max(a, b)}];
      }
    }
    std::vector<int> rim;
    for (const auto& [edge, uses] : edge_uses) {
      if (uses == 1) rim.push_back(edge.first), rim.push_back(edge.second);
    }
    std::sort(rim.begin(), rim.end());
    rim.erase(std::unique(rim.begin(), rim.end()), rim.end());
    std::vector<char> is_occluded(size_t(src.neutral.vertex_count()), 0);
    for (int v : both.occluded) is_occluded[size_t(v)] = 1;
    const double rim_m = kRimMm * 1e-3;
    for (size_t i = 0; i < nerr.vertices.size(); ++i) {
      const int v = nerr.vertices[i];
      if (is_occluded[size_t(v)]) continue;
      bool near = false;
      for (int r : rim) {
        if ((nv.row(v) - nv.row(r)).squaredNorm() < rim_m * rim_m) {
          near = true;
          break;
        }
      }
      if (!near) nerr_away.push_back(nerr.degrees[i]);
    }
  }
  m.normal_error = {{"unit", "degrees"}, {"count", nerr.vertices.size()},
                       {"median", number_or_null(nerr.median_deg, 2)}, {"p95", number_or_null(nerr.p95_deg, 2)},
                       {"max", number_or_null(nerr.max_deg, 2)}, {"visible_count", nerr_visible.size()},
                       {"visible_median", number_or_null(percentile(nerr_visible, 0.5), 2)},
                       {"visible_p95", number_or_null(percentile(nerr_visible, 0.95), 2)},
                       {"away_from_rims", {{"rim_mm", kRimMm}, {"count", nerr_away.size()},
                                           {"median", number_or_null(percentile(nerr_away, 0.5), 2)},
                                           {"p95", number_or_null(percentile(nerr_away, 0.95), 2)}}},
                       {"definition", "angle between the scan's area-weighted vertex normal and the PDE normal "
                                      "(barycentric interpolation of the PDE mesh's vertex normals) at the closest "
                                      "PDE point, over the inner-face scan vertices whose normal has z > 0"}};
  m.inner_face = {{"vertices", measured.size()},
                     {"from", inner.empty() ? "every face vertex (no landmarks.inner_face)" : "landmarks.inner_face hull"}, {"visible", both.visible.size()}, {"occluded", both.occluded.size()},
                     {"source_to_pde_all", stats_json(both.scan_to_pde_all)},
                     {"source_to_pde_visible", stats_json(both.scan_to_pde_visible)},
                     {"source_to_pde_occluded", stats_json(both.scan_to_pde_occluded)},
                     {"pde_to_source_all", {{"count", both.pde_vertices}, {"rms_mm", round_to(both.pde_to_scan_rms_mm, 4)},
                                            {"p99_mm", round_to(both.pde_to_scan_p99_mm, 4)},
                                            {"max_mm", round_to(both.pde_to_scan_max_mm, 4)},
                                            {"max_at_mm", point_mm(both.pde_to_scan_max_at)}}},
                     {"occluded_vertices", both.occluded},
                     {"definition", "every source face vertex inside the landmarks' front-view hull; occluded = the "
                                    "front ray (-z) meets the scan more than 0.5 mm in front of it; PDE -> source "
                                    "over every PDE vertex, none left out"}};
  return m;
}

// One camera for every picture: the box of the `measured` vertices (of `nv`), front and
// three-quarter (32 deg).
std::vector<View> report_views(const Eigen::MatrixX3d& nv, const std::vector<int>& measured) {
  std::vector<View> views;
  // Without inner-face landmarks, the covered vertices frame the pictures.
  const std::vector<int>& frame = measured;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = Eigen::Vector3d::Constant(-1e30);
  for (int v : frame) {
    lo = lo.cwiseMin(nv.row(v).transpose());
    hi = hi.cwiseMax(nv.row(v).transpose());
  }
  if (frame.empty()) lo = Eigen::Vector3d::Constant(-0.1), hi = Eigen::Vector3d::Constant(0.1);
  views.push_back(framing_view(lo, hi, 0.0, 0.08, 512, 512));
  View three_quarter = views[0];
  three_quarter.yaw_deg = 32;
  views.push_back(three_quarter);
  return views;
}

// The report's subjects: each descriptor at weight 1 that has a source AU, then each report
// expression whose AUs all have one of the neutral's topology (sources summed at the weights).
// *descriptor_subjects: how many of them are descriptors.
std::vector<Subject> report_subjects(const FitConfig& config, const FaceModel& model, const SourceData& src,
                                     const std::map<std::string, const SourceData::Au*>& au_by_name,
                                     size_t* descriptor_subjects) {
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  std::vector<Subject> subjects;
  for (size_t i = 0; i < model.descriptors.size(); ++i) {
    const Descriptor& d = model.descriptors[i];
    auto it = au_by_name.find(d.name);
    if (it == au_by_name.end()) continue;
    Subject s;
    s.name = d.name;
    s.coefficients = compose(model, {{int(i), 1.0}});
    s.same_topology = it->second->same_topology;
    s.source = it->second->mesh.vertices;
    s.mesh = &it->second->mesh;
    subjects.push_back(std::move(s));
  }
  *descriptor_subjects = subjects.size();
  for (const auto& [name, parts] : config.report_expressions) {
    Subject s;
    s.name = name;
    DescriptorWeights w;
    s.source = nv;
    bool ok = true;
    for (const ShapeTerm& p : parts) {
      const int idx = model.descriptor_index(p.shape);
      auto it = au_by_name.find(p.shape);
      if (idx < 0 || it == au_by_name.end() || !it->second->same_topology) {
        ok = false;
        break;
      }
      w.emplace_back(idx, p.weight);
      s.source += p.weight * (it->second->mesh.vertices - nv);
    }
    if (!ok) continue;
    s.coefficients = compose(model, w);
    subjects.push_back(std::move(s));
  }

  return subjects;
}

  // Presets (core/model/action_units.h, what the service offers): pictures against the scan made of
  // the same AU shapes at the same weights, and the same both-way figures.
struct Presets {
  ordered_json json = ordered_json::array();
  ordered_json renders = ordered_json::array();  // report.json "renders" entries of the pictures
  std::vector<std::pair<std::string, DescriptorWeights>> fold_subjects;  // "preset NAME", weights
};

Expected<Presets> measure_presets(const FaceModel& model, const SourceData& src,
                                  const std::map<std::string, const SourceData::Au*>& au_by_name,
                                  const std::vector<int>& measured, const Eigen::MatrixX3i& face_tris,
                                  const std::vector<View>& views, const Resolution& res, const std::string& out_dir,
                                  const ProgressFn& progress) {
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  Presets out;
  ordered_json& presets = out.json;
  ordered_json& renders = out.renders;
  std::vector<std::pair<std::string, DescriptorWeights>>& fold_subjects = out.fold_subjects;
  for (const Expression& ex : expressions()) {
    FaceRequest request;
    request.expression = ex.name;
    Expected<ResolvedRequest> resolved = resolve_request(model, request);
    if (!resolved || resolved->weights.empty()) continue;
    fold_subjects.emplace_back("preset " + ex.name, resolved->weights);
    if (progress) progress("preset " + ex.name);
    Expected<PdeSurface> pde = make_pde_surface(model, compose(model, resolved->weights), res);
    if (!pde) return pde.status();
    ScanPose pose{nv, face_tris};
    std::vector<std::string> left_out = resolved->skipped;
    for (const auto& [idx, w] : resolved->weights) {
      const std::string& dn = model.descriptors[size_t(idx)].name;
      auto it = au_by_name.find(dn);
      if (it == au_by_name.end() || !it->second->same_topology) {
        left_out.push_back(dn);
        continue;
      }
      pose.vertices += w * (it->second->mesh.vertices - nv);
    }
    const MeshBvh pose_bvh(pose.vertices, pose.triangles);
    const PdeToScan back = pde_to_scan(pde->vertices, pose_bvh);
    ordered_json wj = ordered_json::object();
    for (const auto& [idx, w] : resolved->weights) wj[model.descriptors[size_t(idx)].name] = w;
    const std::string file = "render-preset-" + file_safe(ex.name) + ".png";
    PDEFACE_RETURN_IF_ERROR(write_pair_png(out_dir, file, pose, pde->mesh, views));
    renders.push_back({{"subject", ex.name}, {"png", file}});
    presets.push_back({{"name", ex.name}, {"weights", wj}, {"scan_left_out", left_out},
                       {"source_to_pde_inner_face", stats_json(distance_stats(distances_to(pde->bvh, pose.vertices, measured)))},
                       {"pde_to_source_all", pde_to_source_json(back)},
                       {"png", file}});
  }
  return out;
}

// Cut planes (thesis figure 4-11): for each of report.cut_plane_subjects (the neutral or a
// subject whose PDE surface is in `kept_surfaces`) and each plane, 20 points of the scan and of
// the PDE face along the line, written as two SVG plots; returns report.json's "cut_planes".
Expected<ordered_json> write_cut_planes(const FitConfig& config, const FaceModel& model, const SourceData& src,
                                        const PdeSurface& neutral_pde, const std::map<std::string, PdeSurface>& kept_surfaces,
                                        const std::vector<Subject>& subjects, const std::string& out_dir) {
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  ordered_json cuts = ordered_json::array();
  for (const std::string& name : config.cut_plane_subjects) {
    const PdeSurface* pde = nullptr;
    Eigen::MatrixX3d verts = nv;
    if (name == "neutral") {
      pde = &neutral_pde;
    } else {
      auto it = kept_surfaces.find(name);
      if (it == kept_surfaces.end()) continue;
      pde = &it->second;
      for (const Subject& s : subjects) {
        if (s.name == name && s.same_topology) verts = s.source;
      }
    }
    Eigen::MatrixX3i tris(Eigen::Index(src.surface_ids.size()), 3);
    for (size_t k = 0; k < src.surface_ids.size(); ++k) tris.row(Eigen::Index(k)) = src.neutral.triangles.row(src.surface_ids[k]);
    MeshBvh source_bvh(verts, tris);
    for (const CutPlane& cp : config.cut_planes) {
      PlotSeries orig{"original mesh", "#1f77b4", {}, {}, true}, fitted{"PDE face", "#d62728", {}, {}, true};
      PlotSeries orig_z = orig, fitted_z = fitted;
      ordered_json pts = ordered_json::array();
      Eigen::Vector3d first_o, first_p;
      bool have_o = false, have_p = false;
      const double len = std::hypot(cp.x1 - cp.x0, cp.y1 - cp.y0);
      for (int k = 0; k < 20; ++k) {
        const double t = k / 19.0;
        const double x = cp.x0 + t * (cp.x1 - cp.x0), y = cp.y0 + t * (cp.y1 - cp.y0);
        const Eigen::Vector3d o(x, y, 1.0), d(0, 0, -1);
        const SurfaceHit ho = source_bvh.raycast(o, d, 2.0), hp = pde->bvh.raycast(o, d, 2.0);
        double dist_o = std::nan(""), dist_p = std::nan("");
        if (ho.valid()) {
          if (!have_o) first_o = ho.point, have_o = true;
          dist_o = 1e3 * (ho.point - first_o).norm();
        }
        if (hp.valid()) {
          if (!have_p) first_p = hp.point, have_p = true;
          dist_p = 1e3 * (hp.point - first_p).norm();
        }
        orig_z.x.push_back(1e3 * t * len);
        orig_z.y.push_back(ho.valid() ? 1e3 * ho.point.z() : std::nan(""));
        fitted_z.x.push_back(1e3 * t * len);
        fitted_z.y.push_back(hp.valid() ? 1e3 * hp.point.z() : std::nan(""));
        orig.x.push_back(1e3 * t * len);
        orig.y.push_back(dist_o);
        fitted.x.push_back(1e3 * t * len);
        fitted.y.push_back(dist_p);
        pts.push_back({{"along_mm", round_to(1e3 * t * len, 3)},
                       {"original_mm", std::isfinite(dist_o) ? ordered_json(round_to(dist_o, 3)) : ordered_json()},
                       {"pde_mm", std::isfinite(dist_p) ? ordered_json(round_to(dist_p, 3)) : ordered_json()},
                       {"depth_gap_mm", ho.valid() && hp.valid() ? ordered_json(round_to(1e3 * (hp.point.z() - ho.point.z()), 3))
                                                                 : ordered_json()}});
      }
      const std::string file = "cut-" + name + "-" + cp.name + ".svg";
      const std::string svg = svg_line_plot(model.id + ": " + name + ", cut plane " + cp.name +
                                                " (20 points, thesis fig. 4-11)",
                                            "position along the cut line in the front view (mm)",
                                            "distance from the first point (mm)", {orig, fitted});
      PDEFACE_RETURN_IF_ERROR(write_file_atomic((std::filesystem::path(out_dir) / file).string(), svg));
      const std::string depth_file = "cut-" + name + "-" + cp.name + "-depth.svg";
      const std::string depth_svg = svg_line_plot(model.id + ": " + name + ", cut plane " + cp.name + ", depth profile",
                                                  "position along the cut line in the front view (mm)",
                                                  "depth z (mm, nose tip = 0)", {orig_z, fitted_z});
      PDEFACE_RETURN_IF_ERROR(write_file_atomic((std::filesystem::path(out_dir) / depth_file).string(), depth_svg));
      cuts.push_back({{"subject", name}, {"plane", cp.name}, {"from", {cp.x0, cp.y0}}, {"to", {cp.x1, cp.y1}},
                      {"svg", file}, {"depth_svg", depth_file}, {"points", pts}});
    }
  }
  return cuts;
}

// normal-error.png: the scan coloured by each vertex's normal error (grey: not measured),
// front and three-quarter, with the colour bar.
Status write_normal_error_png(const std::string& out_dir, const Eigen::MatrixX3d& nv, const Eigen::MatrixX3i& face_tris,
                              const Eigen::MatrixX3d& scan_normals, const NormalError& nerr, const std::vector<View>& views) {
  RenderMesh heat;
  heat.positions = nv;
  heat.triangles = face_tris;
  heat.normals = scan_normals;
  heat.scalars.assign(size_t(nv.rows()), std::nan(""));
  for (size_t i = 0; i < nerr.vertices.size(); ++i) heat.scalars[size_t(nerr.vertices[i])] = nerr.degrees[i];
  Expected<Image> front = render(heat, views[0]);
  if (!front) return front.status();
  Expected<Image> side = render(heat, views[1]);
  if (!side) return side.status();
  Expected<Image> pair = side_by_side(*front, *side);
  if (!pair) return pair.status();
  Expected<std::string> png = encode_png(with_colour_bar(*pair));
  if (!png) return png.status();
  return write_file_atomic((std::filesystem::path(out_dir) / "normal-error.png").string(), *png);
}

// What the subjects measure: report.json's "action_units" and "expressions", the motion errors
// and worst cases the goals read, the renders of AU27 and AU45, and the PDE surfaces of the
// cut-plane subjects.
struct SubjectResults {
  ordered_json aus = ordered_json::array(), exprs = ordered_json::array();
  ordered_json renders = ordered_json::array();
  std::vector<double> all_motion, au_medians;
  double worst_ratio = 0, worst_back_max = 0;
  std::string worst_name, worst_back_name;
  std::map<std::string, PdeSurface> kept_surfaces;
};

// Each subject's PDE face against its source (the first `descriptor_subjects` are descriptors
// at weight 1, the rest report expressions), at `res`.
Expected<SubjectResults> measure_subjects(const FitConfig& config, const FaceModel& model, const SourceData& src,
                                          const std::vector<Subject>& subjects, size_t descriptor_subjects,
                                          const PdeSurface& neutral_pde, const std::vector<SurfaceHit>& neutral_hits,
                                          double neutral_rms_mm, const ViewerMeasures& viewer,
                                          const std::vector<View>& views, const Resolution& res,
                                          const std::string& out_dir, const ProgressFn& progress) {
  const Eigen::MatrixX3i& face_tris = viewer.face_tris;
  const std::vector<int>& measured = viewer.measured;
  const double neutral_rms = neutral_rms_mm;
  SubjectResults out;
  ordered_json& aus = out.aus;
  ordered_json& exprs = out.exprs;
  ordered_json& renders = out.renders;
  std::vector<double>& all_motion = out.all_motion;
  std::vector<double>& au_medians = out.au_medians;
  double& worst_ratio = out.worst_ratio;
  double& worst_back_max = out.worst_back_max;
  std::string& worst_name = out.worst_name;
  std::string& worst_back_name = out.worst_back_name;
  std::map<std::string, PdeSurface>& kept_surfaces = out.kept_surfaces;
  std::set<std::string> plot_names(config.cut_plane_subjects.begin(), config.cut_plane_subjects.end());
  Expected<size_t> full_size = saved_size(model);
  if (!full_size) return full_size.status();
  for (size_t si = 0; si < subjects.size(); ++si) {
    const Subject& s = subjects[si];
    if (progress) progress("[" + std::to_string(si + 1) + "/" + std::to_string(subjects.size()) + "] measuring " + s.name);
    Expected<PdeSurface> pde = make_pde_surface(model, s.coefficients, res);
    if (!pde) return pde.status();
    ordered_json e;
    e["name"] = s.name;
    const DistanceStats st = subject_to_pde(s, src, *pde);
    e["source_to_pde"] = stats_json(st);
    {
      // The whole inner face and PDE -> scan over every PDE vertex, against this pose's scan.
      const ScanPose pose = subject_pose(s, face_tris);
      if (s.same_topology) {
        e["source_to_pde_inner_face"] = stats_json(distance_stats(distances_to(pde->bvh, s.source, measured)));
      }
      const MeshBvh pose_bvh(pose.vertices, pose.triangles);
      const PdeToScan back = pde_to_scan(pde->vertices, pose_bvh);
      e["pde_to_source_all"] = pde_to_source_json(back);
      if (si < descriptor_subjects && back.max_mm > worst_back_max) {
        worst_back_max = back.max_mm;
        worst_back_name = s.name;
      }
      if (si < descriptor_subjects && (s.name == "AU27" || s.name == "AU45")) {
        const std::string file = "render-" + file_safe(s.name) + ".png";
        if (progress) progress("rendering " + s.name);
        PDEFACE_RETURN_IF_ERROR(write_pair_png(out_dir, file, pose, pde->mesh, views));
        renders.push_back({{"subject", s.name}, {"png", file}});
      }
    }
    const double ratio = neutral_rms > 0 ? st.rms_mm / neutral_rms : 0;
    e["rms_ratio_to_neutral"] = round_to(ratio, 4);
    if (si < descriptor_subjects && ratio > worst_ratio) {
      worst_ratio = ratio;
      worst_name = s.name;
    }
    // Motion error.
    if (s.same_topology) {
      const Motion motion = subject_motion(config, s, src, neutral_pde, neutral_hits, *pde);
      e["motion"] = motion.json;
      if (si < descriptor_subjects && !motion.relative_errors.empty()) {
        all_motion.insert(all_motion.end(), motion.relative_errors.begin(), motion.relative_errors.end());
        au_medians.push_back(motion.median);
      }
    }
    if (si < descriptor_subjects) {
      PDEFACE_RETURN_IF_ERROR(add_descriptor_fields(model, s.name, *full_size, e));
      aus.push_back(e);
    } else {
      exprs.push_back(e);
    }
    if (plot_names.count(s.name)) kept_surfaces.emplace(s.name, std::move(*pde));
  }
  return out;
}

}  // namespace

Status write_report(const FitConfig& config, const std::string& model_path, const std::string& out_dir,
                    const ProgressFn& progress) {
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  Expected<std::string> model_bytes = read_file(model_path);
  if (!model_bytes) return model_bytes.status();
  Expected<FaceModel> loaded = load_model_file(model_path);
  if (!loaded) return loaded.status();
  const FaceModel& model = *loaded;
  Expected<SourceData> source = load_source(config, progress);
  if (!source) return source.status();
  const SourceData& src = *source;
  if (src.curves.curve_count() != model.curve_count()) {
    return invalid_argument("the model has " + std::to_string(model.curve_count()) + " curves, the config " +
                                std::to_string(src.curves.curve_count()),
                            "--config");
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return io_error("cannot create folder: " + ec.message(), out_dir);

  // Refit: does the config reproduce the model, and what did each smoothing value measure?
  say("refitting to check reproducibility and the smoothing choice");
  FitDiagnostics diag;
  Expected<FaceModel> refit = fit_face_model(config, src, &diag, {});
  if (!refit) return refit.status();
  Expected<std::string> refit_bytes = save_pdef(*refit);
  if (!refit_bytes) return refit_bytes.status();
  const bool reproduces = *refit_bytes == *model_bytes;

  const Resolution res{config.eval_u_per_patch, config.eval_v_samples};
  Expected<PdeSurface> neutral_pde = make_pde_surface(model, model.neutral, res);
  if (!neutral_pde) return neutral_pde.status();
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  const std::vector<int>& covered = src.covered;

  ordered_json j;
  j["model"] = {{"id", model.id}, {"file", std::filesystem::path(model_path).filename().string()},
                {"file_bytes", model_bytes->size()}, {"curves", model.curve_count()}, {"patches", model.patch_count()},
                {"modes", model.modes}, {"closure", closure_name(model.closure)},
                {"smoothing", model.smoothing}, {"samples_per_curve", config.samples},
                {"descriptors", model.descriptors.size()}, {"uv_curves", model.uv.rows() > 0},
                {"refit_reproduces_model_bytes", reproduces}};
  ordered_json sweep = ordered_json::array();
  for (const auto& t : diag.smoothing_trials) {
    sweep.push_back({{"a", t.a}, {"source_to_pde_rms_mm", round_to(t.source_to_pde_rms_mm, 4)},
                     {"pde_to_source_rms_mm", round_to(t.pde_to_source_rms_mm, 4)}, {"score_mm", round_to(t.score_mm, 4)}});
  }
  j["smoothing_sweep"] = sweep;
  j["evaluation"] = {{"u_per_patch", res.u_per_patch}, {"v_samples", res.v_samples},
                     {"covered_vertices", covered.size()},
                     {"note", "source vertices within the curves' extent and visible along the projection ray"}};

  // Neutral.
  say("measuring the neutral face");
  const DistanceStats neutral_stats = distance_stats(distances_to(neutral_pde->bvh, nv, covered));
  {
    const DistanceStats back = distance_stats(pde_to_source(*neutral_pde, *src.surface_bvh, src.curves.projection));
    j["neutral"] = {{"source_to_pde", stats_json(neutral_stats)}, {"pde_to_source", stats_json(back)}};
  }
  // Inner face coverage.
  const InnerFace inner_face = measure_inner_face(config, src, *neutral_pde);
  j["coverage"] = inner_face.json;
  const std::vector<int>& inner = inner_face.inner;
  const std::vector<char>& on_surface = inner_face.on_surface;
  const int inner_visible = inner_face.inner_visible;
  const double coverage = inner_face.coverage, coverage_all = inner_face.coverage_all;

  // As a viewer sees it (issue 12): normal error over the front-facing inner-face vertices,
  // distances both ways over the whole inner face, pictures with one camera and light.
  say("measuring normals and both-way distances over the whole inner face");
  const ViewerMeasures viewer = measure_as_viewed(src, *neutral_pde, inner, on_surface);
  j["normal_error"] = viewer.normal_error;
  j["inner_face"] = viewer.inner_face;
  const Eigen::MatrixX3i& face_tris = viewer.face_tris;
  const Eigen::MatrixX3d& scan_normals = viewer.scan_normals;
  const std::vector<int>& measured = viewer.measured;
  const BothWays& both = viewer.both;
  const NormalError& nerr = viewer.nerr;

  // One camera for every picture: the inner face's box, front and three-quarter (32 deg).
  const std::vector<View> views = report_views(nv, measured);
  ordered_json renders = ordered_json::array();
  say("rendering the neutral face and the normal-error heat map");
  PDEFACE_RETURN_IF_ERROR(write_pair_png(out_dir, "render-neutral.png", {nv, face_tris}, neutral_pde->mesh, views));
  renders.push_back({{"subject", "neutral"}, {"png", "render-neutral.png"}});
  PDEFACE_RETURN_IF_ERROR(write_normal_error_png(out_dir, nv, face_tris, scan_normals, nerr, views));

  // Parameters of covered vertices on the neutral PDE surface (for motion and texture).
  std::vector<SurfaceHit> neutral_hits(covered.size());
  for (size_t i = 0; i < covered.size(); ++i) neutral_hits[i] = neutral_pde->bvh.closest_point(nv.row(covered[i]).transpose());

  // Creases along the shared curves of the neutral face, at the report's tessellation.
  PDEFACE_ASSIGN_OR_RETURN(const Creases creases, measure_creases(model, res));
  if (!creases.creases.is_null()) j["creases"] = creases.creases;
  if (!creases.weld.is_null()) j["weld_creases"] = creases.weld;
  const double crease_p95 = creases.p95, crease_max = creases.max;

  // Texture.
  if (model.uv.rows() > 0 && src.neutral.has_texcoords()) j["texture"] = texture_json(src, *neutral_pde, neutral_hits);

  // Subjects: descriptors at weight 1 and the config's expressions.
  std::map<std::string, const SourceData::Au*> au_by_name;
  for (const auto& a : src.aus) au_by_name[a.name] = &a;
  size_t descriptor_subjects = 0;
  const std::vector<Subject> subjects = report_subjects(config, model, src, au_by_name, &descriptor_subjects);
  PDEFACE_ASSIGN_OR_RETURN(SubjectResults measured_subjects,
                           measure_subjects(config, model, src, subjects, descriptor_subjects, *neutral_pde, neutral_hits,
                                            neutral_stats.rms_mm, viewer, views, res, out_dir, progress));
  for (const auto& r : measured_subjects.renders) renders.push_back(r);
  const ordered_json& aus = measured_subjects.aus;
  const ordered_json& exprs = measured_subjects.exprs;
  const std::vector<double>& all_motion = measured_subjects.all_motion;
  const std::vector<double>& au_medians = measured_subjects.au_medians;
  const double worst_ratio = measured_subjects.worst_ratio, worst_back_max = measured_subjects.worst_back_max;
  const std::string& worst_name = measured_subjects.worst_name;
  const std::string& worst_back_name = measured_subjects.worst_back_name;
  const std::map<std::string, PdeSurface>& kept_surfaces = measured_subjects.kept_surfaces;
  j["action_units"] = aus;
  j["expressions"] = exprs;

  // Expressions against whole-expression targets of the data set (report.expression_truth):
  // how far the AU recipe (the sum of the AU shapes at the recipe's weights) is from the data
  // set's own expression, and how far the PDE face of the recipe is from it: distances in mm
  // and normal error in degrees over the inner face.
  PDEFACE_ASSIGN_OR_RETURN(const ordered_json truths,
                           expression_truth_json(config, model, src, measured, face_tris, res, progress));
  if (!truths.empty()) j["expression_truth"] = truths;

  // Presets (core/model/action_units.h, what the service offers): pictures against the scan made of
  // the same AU shapes at the same weights, and the same both-way figures.
  PDEFACE_ASSIGN_OR_RETURN(Presets presets,
                           measure_presets(model, src, au_by_name, measured, face_tris, views, res, out_dir, progress));
  for (const auto& r : presets.renders) renders.push_back(r);
  std::vector<std::pair<std::string, DescriptorWeights>> fold_subjects = std::move(presets.fold_subjects);
  j["presets"] = presets.json;
  j["renders"] = renders;

  // Folded triangles: against the neutral mesh (one index buffer), every descriptor at
  // 0.25, 0.5 and 1, every report expression and every preset; at the report's tessellation
  // and at the service's default one (Resolution{}), the mesh a viewer of the page gets.
  say("counting folded triangles");
  for (const auto& [name, parts] : config.report_expressions) {
    DescriptorWeights w;
    for (const ShapeTerm& p : parts) {
      const int idx = model.descriptor_index(p.shape);
      if (idx >= 0) w.emplace_back(idx, p.weight);
    }
    if (w.size() == parts.size()) fold_subjects.emplace_back("expression " + name, w);
  }
  PDEFACE_ASSIGN_OR_RETURN(const FoldedTriangles folded, count_folded_triangles(model, res, fold_subjects));
  j["folded_triangles"] = folded.json;
  const int folded_worst = folded.worst;
  say("measuring bands");
  BandInputs band_inputs{&model, &src, inner_face.hull, face_tris, measured, both.visible};
  PDEFACE_ASSIGN_OR_RETURN(const Bands bands, measure_bands(band_inputs));
  j["bands"] = bands.json;
  const std::string folded_worst_name = folded.worst_name;
  const double motion_median = median(au_medians);
  j["motion_summary"] = {{"median_of_au_medians", au_medians.empty() ? ordered_json() : ordered_json(round_to(motion_median, 4))},
                         {"median_all_vertices", all_motion.empty() ? ordered_json() : ordered_json(round_to(median(all_motion), 4))},
                         {"worst_au_rms_ratio", round_to(worst_ratio, 4)}, {"worst_au", worst_name}};

  PDEFACE_ASSIGN_OR_RETURN(j["bytes"], bytes_json(config, model, model_bytes->size()));

  // Cut planes.
  PDEFACE_ASSIGN_OR_RETURN(j["cut_planes"], write_cut_planes(config, model, src, *neutral_pde, kept_surfaces, subjects, out_dir));

  ReportFigures figures;
  figures.file_bytes = model_bytes->size();
  figures.reproduces = reproduces;
  figures.covered = covered.size();
  figures.res = res;
  figures.neutral = neutral_stats;
  figures.coverage = coverage;
  figures.coverage_all = coverage_all;
  figures.inner_visible = inner_visible;
  figures.inner = inner.size();
  figures.measured = measured.size();
  figures.motion_median = motion_median;
  figures.au_medians_empty = au_medians.empty();
  figures.all_motion_median = all_motion.empty() ? 0.0 : median(all_motion);
  figures.all_motion_empty = all_motion.empty();
  figures.worst_ratio = worst_ratio;
  figures.worst_name = worst_name;
  figures.worst_back_max = worst_back_max;
  figures.worst_back_name = worst_back_name;
  figures.normal_median = nerr.median_deg;
  figures.normal_p95 = nerr.p95_deg;
  figures.pde_to_source_max = both.pde_to_scan_max_mm;
  figures.inner_rms = both.scan_to_pde_all.rms_mm;
  figures.crease_p95 = crease_p95;
  figures.crease_max = crease_max;
  figures.folded_worst = folded_worst;
  figures.folded_worst_name = folded_worst_name;
  auto figure = [](const ordered_json& x) { return x.is_number() ? x.get<double>() : std::nan(""); };
  figures.normal_away_median = figure(viewer.normal_error["away_from_rims"]["median"]);
  figures.normal_away_p95 = figure(viewer.normal_error["away_from_rims"]["p95"]);
  figures.weld_p95 = j.contains("weld_creases") ? figure(j["weld_creases"]["p95"]) : std::nan("");
  figures.one_ring_worst = bands.worst_one_ring;
  figures.one_ring_worst_name = bands.worst_one_ring_name;
  figures.smooth_skin_worst = bands.worst_smooth;
  figures.smooth_skin_worst_name = bands.worst_smooth_name;
  PDEFACE_ASSIGN_OR_RETURN(figures.blink_gap, blink_gap_mm(model));
  PDEFACE_ASSIGN_OR_RETURN(figures.lip_gap, lip_gap_mm(model));
  j["goals"] = goals_json(config, figures);

  PDEFACE_RETURN_IF_ERROR(write_file_atomic((std::filesystem::path(out_dir) / "report.json").string(), j.dump(2) + "\n"));

  return write_file_atomic((std::filesystem::path(out_dir) / "report.md").string(),
                           report_markdown(j, figures, model, config, diag));
}

}  // namespace pdeface::fit
