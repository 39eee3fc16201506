// What the report measures (fit/report_measures.h).
#include "fit/report_measures.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "core/model/action_units.h"
#include "core/request/face_request.h"
#include "fit/report_figures.h"
#include "fit/report_json.h"

namespace pdeface::fit::report {
namespace {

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

}  // namespace

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Eigen::MatrixX3i rows_of(const Eigen::MatrixX3i& triangles, const std::vector<int>& ids) {
  Eigen::MatrixX3i out(Eigen::Index(ids.size()), 3);
  for (size_t k = 0; k < ids.size(); ++k) out.row(Eigen::Index(k)) = triangles.row(ids[k]);
  return out;
}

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
      // The jaw drop (AU27, or FACSHuman's AU26 where the model has no AU27) and the blink.
      const bool jaw = s.name == "AU27" || (s.name == "AU26" && !model.find_descriptor("AU27"));
      if (si < descriptor_subjects && (jaw || s.name == "AU45")) {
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

}  // namespace pdeface::fit::report
