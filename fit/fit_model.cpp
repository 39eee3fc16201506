#include "fit/fit_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>

#include "core/math/fourier_curve.h"
#include "fit/face_metrics.h"
#include "fit/obj_reader.h"
#include "fit/preprocess.h"
#include "fit/surface_distance.h"
#include "fit/surface_fit.h"

namespace pdeface::fit {
namespace {

void say(const ProgressFn& progress, const std::string& text) {
  if (progress) progress(text);
}

// Splits "AU12" into ("AU", 12); names without a trailing number get -1.
std::pair<std::string, long> split_name(const std::string& s) {
  size_t i = s.size();
  while (i > 0 && std::isdigit(static_cast<unsigned char>(s[i - 1]))) --i;
  if (i == s.size() || s.size() - i > 9) return {s, -1};
  return {s.substr(0, i), std::stol(s.substr(i))};
}

int prefix_rank(const std::string& p) {
  if (p == "AU") return 0;
  if (p == "L") return 1;
  if (p == "R") return 2;
  return 3;
}

Expected<Eigen::RowVectorXd> fit_curve(const Eigen::MatrixXd& samples, Closure closure, int modes) {
  if (closure == Closure::kReflect) return fit_fourier_curve(samples, closure, modes);
  // Periodic closure of an open profile: trace it forward over [0, pi] and back over (pi, 2pi).
  const Eigen::Index s = samples.rows();
  const Eigen::Index total = 2 * (s - 1);
  Eigen::MatrixXd closed(total, samples.cols());
  Eigen::VectorXd v(total);
  for (Eigen::Index j = 0; j < total; ++j) {
    const Eigen::Index src = j < s ? j : total - j;
    closed.row(j) = samples.row(src);
    v[j] = std::numbers::pi * double(j) / double(s - 1);
  }
  return fit_fourier_curve(closed, v, closure, modes);
}

Expected<Eigen::MatrixXd> fit_curves(const std::vector<Eigen::MatrixXd>& samples, Closure closure, int modes) {
  const int k = coefficient_count(closure, modes);
  const int dims = int(samples[0].cols());
  Eigen::MatrixXd out(Eigen::Index(samples.size()), dims * k);
  for (size_t c = 0; c < samples.size(); ++c) {
    Expected<Eigen::RowVectorXd> row = fit_curve(samples[c], closure, modes);
    if (!row) return Status(row.status().code(), "curve " + std::to_string(c + 1) + ": " + row.status().message(), "curves");
    out.row(Eigen::Index(c)) = *row;
  }
  return out;
}

}  // namespace

bool descriptor_name_less(const std::string& a, const std::string& b) {
  const auto [pa, na] = split_name(a);
  const auto [pb, nb] = split_name(b);
  const int ra = prefix_rank(pa), rb = prefix_rank(pb);
  if (ra != rb) return ra < rb;
  if (pa != pb) return pa < pb;
  if (na != nb) return na < nb;
  return a < b;
}

Expected<SourceData> load_source(const FitConfig& config, const ProgressFn& progress) {
  SourceData src;
  say(progress, "reading " + config.neutral);
  Expected<TriangleMesh> neutral = read_obj_file(config.neutral);
  if (!neutral) return neutral.status();
  PDEFACE_RETURN_IF_ERROR(validate_mesh(*neutral));
  Expected<ModelFrame> frame = neutral_frame(*neutral, config);
  if (!frame) return frame.status();
  const Eigen::MatrixX3d neutral_source = neutral->vertices;
  src.neutral = std::move(*neutral);
  src.neutral.vertices = frame->apply(neutral_source);

  Expected<std::vector<int>> selected = select_surface(src.neutral, config.surface);
  if (!selected) return selected.status();
  Expected<std::vector<int>> cut = cut_openings(src.neutral, *selected, config.openings);
  if (!cut) return cut.status();
  src.surface_ids = std::move(*cut);
  Eigen::MatrixX3i tris(Eigen::Index(src.surface_ids.size()), 3);
  for (size_t k = 0; k < src.surface_ids.size(); ++k) tris.row(Eigen::Index(k)) = src.neutral.triangles.row(src.surface_ids[k]);
  src.surface_bvh = std::make_unique<MeshBvh>(src.neutral.vertices, tris);
  src.surface_bvh->set_front_faces_only(config.ray_faces == RayFaces::kFront);
  say(progress, "extracting " + std::to_string(config.curves) + " curves x " + std::to_string(config.samples) + " samples");
  Expected<CurveSet> curves = extract_curves(*src.surface_bvh, src.surface_ids, config);
  if (!curves) return curves.status();
  src.curves = std::move(*curves);
  src.covered = covered_vertices(src.curves, *src.surface_bvh, src.surface_ids, src.neutral.triangles,
                                 src.neutral.vertex_count());

  // Action-unit meshes: AU = neutral + sum w (shape - neutral), each shape read once.
  std::map<std::string, TriangleMesh> shapes;
  std::vector<AuSpec> aus = config.aus;
  std::sort(aus.begin(), aus.end(), [](const AuSpec& a, const AuSpec& b) { return descriptor_name_less(a.name, b.name); });
  int index = 0;
  for (const AuSpec& spec : aus) {
    ++index;
    for (const ShapeTerm& term : spec.terms) {
      if (shapes.count(term.shape)) continue;
      const std::string path = shape_path(config, term.shape);
      say(progress, "[" + std::to_string(index) + "/" + std::to_string(aus.size()) + "] reading " + path);
      // A `.target` is sparse deltas of the neutral in its source units and axes.
      const bool target = path.size() > 7 && path.compare(path.size() - 7, 7, ".target") == 0;
      TriangleMesh base = src.neutral;
      if (target) base.vertices = neutral_source;
      Expected<TriangleMesh> m = target ? read_target_file(path, base) : read_obj_file(path);
      if (!m) return Status(m.status().code(), m.status().message(), m.status().field().empty() ? "aus." + spec.name : m.status().field());
      PDEFACE_RETURN_IF_ERROR(validate_mesh(*m));
      shapes.emplace(term.shape, std::move(*m));
    }
    SourceData::Au au;
    au.name = spec.name;
    const TriangleMesh& first = shapes.at(spec.terms[0].shape);
    const bool same = first.vertex_count() == src.neutral.vertex_count();
    if (same) {
      Eigen::MatrixX3d v = neutral_source;
      for (const ShapeTerm& term : spec.terms) {
        const TriangleMesh& m = shapes.at(term.shape);
        if (m.vertex_count() != src.neutral.vertex_count()) {
          return invalid_argument("shape " + term.shape + " has " + std::to_string(m.vertex_count()) +
                                      " vertices, the neutral " + std::to_string(src.neutral.vertex_count()),
                                  "aus." + spec.name);
        }
        v += term.weight * (m.vertices - neutral_source);
      }
      au.mesh = src.neutral;
      au.mesh.name = spec.name;
      au.mesh.vertices = frame->apply(v);
      au.same_topology = true;
    } else {
      if (config.correspondence != Correspondence::kClosestPoint) {
        return invalid_argument("shape " + spec.terms[0].shape + " does not share the neutral's topology; use "
                                "\"correspondence\": \"closest-point\"",
                                "aus." + spec.name);
      }
      if (spec.terms.size() != 1 || spec.terms[0].weight != 1.0) {
        return invalid_argument("an AU of another topology must be one shape at weight 1", "aus." + spec.name);
      }
      au.mesh = first;
      au.mesh.vertices = frame->apply(first.vertices);
      au.same_topology = false;
    }
    src.aus.push_back(std::move(au));
  }
  for (const auto& [name, shape] : config.expression_truth) {
    const std::string path = shape_path(config, shape);
    say(progress, "reading " + path + " (ground truth of " + name + ")");
    const bool target = path.size() > 7 && path.compare(path.size() - 7, 7, ".target") == 0;
    TriangleMesh base = src.neutral;
    if (target) base.vertices = neutral_source;
    Expected<TriangleMesh> m = target ? read_target_file(path, base) : read_obj_file(path);
    if (!m) {
      return Status(m.status().code(), m.status().message(), "report.expression_truth." + name);
    }
    if (m->vertex_count() != src.neutral.vertex_count()) {
      return invalid_argument("shape " + shape + " does not share the neutral's topology", "report.expression_truth." + name);
    }
    src.truth[name] = frame->apply(m->vertices);
  }
  return src;
}

std::vector<Eigen::MatrixXd> au_curve_samples(const FitConfig& config, const SourceData& source, const SourceData::Au& au) {
  const int n = source.curves.curve_count();
  std::vector<Eigen::MatrixXd> out(static_cast<size_t>(n));
  if (config.correspondence == Correspondence::kBarycentric && au.same_topology) {
    for (int c = 0; c < n; ++c) out[size_t(c)] = curve_positions(source.curves, c, au.mesh.vertices, au.mesh.triangles);
    return out;
  }
  // Closest point (thesis appendix D): each neutral curve point moves to the nearest point of
  // the AU mesh's face surface.
  std::vector<int> ids = au.same_topology ? source.surface_ids
                                          : surface_triangles(au.mesh, 0, au.mesh.vertex_count() - 1);
  Eigen::MatrixX3i tris(Eigen::Index(ids.size()), 3);
  for (size_t k = 0; k < ids.size(); ++k) tris.row(Eigen::Index(k)) = au.mesh.triangles.row(ids[k]);
  MeshBvh bvh(au.mesh.vertices, tris);
  for (int c = 0; c < n; ++c) {
    Eigen::MatrixXd p = curve_positions(source.curves, c, source.neutral.vertices, source.neutral.triangles);
    for (Eigen::Index j = 0; j < p.rows(); ++j) p.row(j) = bvh.closest_point(p.row(j).transpose()).point.transpose();
    out[size_t(c)] = p;
  }
  return out;
}

namespace {

// Two name tables (both ascending by shape and, within one, by descriptor) alike.
bool same_names(const std::vector<ArkitShape>& a, const std::vector<ArkitShape>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](const ArkitShape& x, const ArkitShape& y) {
    return x.name == y.name &&
           std::equal(x.terms.begin(), x.terms.end(), y.terms.begin(), y.terms.end(),
                      [](const AuTerm& p, const AuTerm& q) { return p.au == q.au && p.weight == q.weight; });
  });
}

// Step 1: what the model says of itself (names, source, basis), before any fit.
FaceModel model_header(const FitConfig& config, const SourceData& src) {
  FaceModel model;
  model.id = config.id;
  model.name = config.name;
  model.units = "m";
  model.source = config.source;
  model.licence = config.licence;
  model.modes = config.modes;
  model.closure = config.closure;
  model.smoothing = config.smoothing.value_or(config.smoothing_candidates.front());
  model.form = config.surface_form;
  model.splits = src.curves.splits;
  model.arkit_names = same_names(config.arkit_names, ict_name_table()) ? std::vector<ArkitShape>{} : config.arkit_names;
  return model;
}

// The least-squares curve fits of the neutral face, its texture coordinates and each AU face
// (independent of the smoothing), with the samples they were fitted to.
struct CurveFits {
  std::vector<Eigen::MatrixXd> neutral_samples;  // one S x 3 matrix a curve, metres
  Eigen::MatrixXd neutral;                       // curves x coefficients * 3
  Eigen::MatrixXd uv;                            // empty unless the config fits UVs
  std::vector<std::vector<Eigen::MatrixXd>> au_samples;
  std::vector<Eigen::MatrixXd> aus;
};

// Step 2: the curve fits.
Expected<CurveFits> fit_source_curves(const FitConfig& config, const SourceData& src, const ProgressFn& progress) {
  CurveFits fits;
  const int n = src.curves.curve_count();
  fits.neutral_samples.resize(static_cast<size_t>(n));
  for (int c = 0; c < n; ++c) {
    fits.neutral_samples[size_t(c)] = curve_positions(src.curves, c, src.neutral.vertices, src.neutral.triangles);
  }
  say(progress, "fitting the neutral face: " + std::to_string(n) + " curves, N = " + std::to_string(config.modes));
  PDEFACE_ASSIGN_OR_RETURN(fits.neutral, fit_curves(fits.neutral_samples, config.closure, config.modes));

  if (config.fit_uv && src.neutral.has_texcoords()) {
    std::vector<Eigen::MatrixXd> uv(static_cast<size_t>(n));
    for (int c = 0; c < n; ++c) uv[size_t(c)] = curve_texcoords(src.curves, c, src.neutral);
    PDEFACE_ASSIGN_OR_RETURN(fits.uv, fit_curves(uv, config.closure, config.modes));
  }

  for (size_t i = 0; i < src.aus.size(); ++i) {
    fits.au_samples.push_back(au_curve_samples(config, src, src.aus[i]));
    Expected<Eigen::MatrixXd> m = fit_curves(fits.au_samples.back(), config.closure, config.modes);
    if (!m) return Status(m.status().code(), m.status().message(), "aus." + src.aus[i].name);
    fits.aus.push_back(*m);
  }
  say(progress, "fitted " + std::to_string(src.aus.size()) + " action units");
  return fits;
}

// The source's covered vertices, the targets of the surface refinement and of the smoothing's
// score.
struct CoveredPoints {
  std::vector<int> ids;    // into src.neutral.vertices
  Eigen::MatrixX3d points; // their neutral positions, metres
  std::vector<int> all;    // 0 .. ids.size() - 1
};

CoveredPoints covered_points(const SourceData& src) {
  CoveredPoints c;
  c.ids = src.covered;
  c.points.resize(Eigen::Index(c.ids.size()), 3);
  for (size_t i = 0; i < c.ids.size(); ++i) c.points.row(Eigen::Index(i)) = src.neutral.vertices.row(c.ids[i]);
  c.all.resize(c.ids.size());
  for (size_t i = 0; i < c.all.size(); ++i) c.all[i] = int(i);
  return c;
}

// The face triangles of the source (its neutral's surface_ids).
Eigen::MatrixX3i face_triangles(const SourceData& src) {
  Eigen::MatrixX3i tris(Eigen::Index(src.surface_ids.size()), 3);
  for (size_t t = 0; t < src.surface_ids.size(); ++t) tris.row(Eigen::Index(t)) = src.neutral.triangles.row(src.surface_ids[t]);
  return tris;
}

// Unit normals of a pose of the source (the neutral's topology) at the covered points.
Eigen::MatrixX3d covered_normals(const Eigen::MatrixX3d& vertices, const Eigen::MatrixX3i& tris,
                                 const CoveredPoints& covered) {
  const Eigen::MatrixX3d n = area_weighted_normals(vertices, tris);
  Eigen::MatrixX3d out(Eigen::Index(covered.ids.size()), 3);
  for (size_t i = 0; i < covered.ids.size(); ++i) out.row(Eigen::Index(i)) = n.row(covered.ids[i]);
  return out;
}

// The pointwise fairness of the surface fit (surface_smooth_fairness_weight): per covered point,
// the weight times 1 where the scan's roughness at 3 mm is at most its median, falling to 0 at
// twice the median. Empty when the weight is 0.
std::vector<double> smooth_skin_fairness(const FitConfig& config, const SourceData& src, const CoveredPoints& covered) {
  if (!(config.surface_smooth_fairness_weight > 0) || covered.ids.empty()) return {};
  const Eigen::MatrixX3d normals = area_weighted_normals(src.neutral.vertices, face_triangles(src));
  const std::vector<double> r = point_roughness_deg(src.neutral.vertices, normals, covered.ids);
  std::vector<double> finite;
  for (double x : r) {
    if (std::isfinite(x)) finite.push_back(x);
  }
  if (finite.empty()) return {};
  std::nth_element(finite.begin(), finite.begin() + std::ptrdiff_t(finite.size() / 2), finite.end());
  const double median = std::max(1e-9, finite[finite.size() / 2]);
  std::vector<double> out(r.size(), 0.0);
  for (size_t i = 0; i < r.size(); ++i) {
    if (std::isfinite(r[i])) out[i] = config.surface_smooth_fairness_weight * std::clamp(2.0 - r[i] / median, 0.0, 1.0);
  }
  return out;
}

// Step 3: the surface refinement for `m`'s smoothing: sets m.neutral and, when `aus_out` is
// given, the AU coefficient matrices (the curve fits when the method is curves only).
Status refine_surface(const FitConfig& config, const SourceData& src, const CurveFits& fits,
                      const CoveredPoints& covered, FaceModel& m, std::vector<Eigen::MatrixXd>* aus_out) {
  const Resolution eval{config.eval_u_per_patch, config.eval_v_samples};
  m.neutral = fits.neutral;
  if (aus_out) *aus_out = fits.aus;
  if (config.method != FitMethod::kSurface) return Status::ok();
  const Eigen::MatrixX3d& points = covered.points;
  std::vector<SurfaceParameter> params(covered.ids.size());
  for (size_t i = 0; i < covered.ids.size(); ++i) {
    params[i] = parameter_from_projection(src.curves, points.row(Eigen::Index(i)).transpose());
  }
  std::vector<double> point_weights;  // the robust fit's, from the previous round
  const std::vector<double> point_fairness = smooth_skin_fairness(config, src, covered);
  const Eigen::MatrixX3i tris = face_triangles(src);
  const Eigen::MatrixX3d neutral_normals =
      config.surface_normal_rounds > 0 ? covered_normals(src.neutral.vertices, tris, covered) : Eigen::MatrixX3d();
  for (int it = 0; it < std::max(1, config.surface_iterations); ++it) {
    Expected<SurfaceFitter> fitter = SurfaceFitter::create(m, params, src.curves.samples(), config.surface_curve_weight,
                                                           config.surface_regularization, config.surface_seam_weight,
                                                           src.curves.heights, config.surface_weld_weight,
                                                           config.surface_fairness_weight,
                                                           config.surface_across_fairness_weight, point_weights,
                                                           point_fairness);
    if (!fitter) return fitter.status();
    m.neutral = fitter->solve_along_normals(points, neutral_normals, fits.neutral_samples, fits.neutral,
                                            config.surface_normal_rounds, config.surface_tangential_weight);
    if (it + 1 < config.surface_iterations) {
      if (config.surface_robust_mm > 0) {
        const Eigen::VectorXd r = fitter->residuals(points, m.neutral) * (1e3 * m.metres_per_unit());
        point_weights.resize(size_t(r.size()));
        for (Eigen::Index i = 0; i < r.size(); ++i) {
          // The margins' own rows (within a curve of a split) keep their weight: the lips' and
          // lids' contact lines are what the margins are fitted to.
          bool margin = false;
          for (const CurveSplit& sp : m.splits) margin = margin || std::abs(params[size_t(i)].U - sp.curve / 3.0) < 0.34;
          point_weights[size_t(i)] =
              !margin && r(i) > config.surface_robust_mm ? config.surface_robust_mm / r(i) : 1.0;
        }
      }
      PDEFACE_ASSIGN_OR_RETURN(PdeSurface s, make_pde_surface(m, m.neutral, eval));
      for (size_t i = 0; i < covered.ids.size(); ++i) {
        params[i] = parameter_from_surface(s, eval.u_per_patch, v_range(m.closure), points.row(Eigen::Index(i)).transpose());
      }
    } else if (aus_out) {
      // The AUs: whole, with the neutral's terms, or (a descriptor fairness given) as changes
      // from the fitted neutral with their own fairness.
      const bool change = config.surface_descriptor_fairness_weight >= 0;
      const double au_fairness = change ? config.surface_descriptor_fairness_weight : config.surface_fairness_weight;
      std::optional<SurfaceFitter> change_fitter;
      if (change) {
        PDEFACE_ASSIGN_OR_RETURN(change_fitter,
                                 SurfaceFitter::create(m, params, src.curves.samples(), config.surface_curve_weight,
                                                       config.surface_regularization, config.surface_seam_weight,
                                                       src.curves.heights, config.surface_weld_weight, au_fairness,
                                                       config.surface_across_fairness_weight, point_weights,
                                                       point_fairness));
      }
      Eigen::MatrixX3d au_normals;  // the AU shape's normals at the covered points (normal rounds only)
      auto fit_au = [&](const SurfaceFitter& f, const Eigen::MatrixX3d& targets, size_t a) {
        if (change) return f.solve_change(targets, fits.au_samples[a], fits.aus[a], m.neutral);
        if (config.surface_normal_rounds == 0) return f.solve(targets, fits.au_samples[a], fits.aus[a]);
        return f.solve_along_normals(targets, au_normals, fits.au_samples[a], fits.aus[a], config.surface_normal_rounds,
                                     config.surface_tangential_weight);
      };
      for (size_t a = 0; a < src.aus.size(); ++a) {
        if (!src.aus[a].same_topology) continue;  // no vertex correspondence: keep the curve fit
        Eigen::MatrixX3d targets(Eigen::Index(covered.ids.size()), 3);
        for (size_t i = 0; i < covered.ids.size(); ++i) {
          targets.row(Eigen::Index(i)) = src.aus[a].mesh.vertices.row(covered.ids[i]);
        }
        if (config.surface_normal_rounds > 0) au_normals = covered_normals(src.aus[a].mesh.vertices, tris, covered);
        if (config.surface_au_motion) {
          // The AU as the neutral plus the fit of the scan's own motion (AU vertices minus
          // neutral vertices) at the neutral's parameters: every weight blends one
          // correspondence, whatever the neutral's fit did along the surface.
          std::vector<Eigen::MatrixXd> motion_samples = fits.au_samples[a];
          for (size_t c = 0; c < motion_samples.size(); ++c) motion_samples[c] -= fits.neutral_samples[c];
          (*aus_out)[a] = m.neutral + fitter->solve(targets - points, motion_samples, fits.aus[a] - fits.neutral);
          if (config.surface_normal_rounds > 0) {
            // Then along the AU's normals from there: the motion keeps the neutral's
            // correspondence, the normal rounds put the sheet on the pose.
            const Eigen::MatrixXd start = (*aus_out)[a];
            (*aus_out)[a] = fitter->solve_along_normals(targets, au_normals, fits.au_samples[a], fits.aus[a],
                                                        config.surface_normal_rounds, config.surface_tangential_weight,
                                                        &start);
          }
          continue;
        }
        (*aus_out)[a] = fit_au(change ? *change_fitter : *fitter, targets, a);
        for (int extra = 0; extra < config.surface_au_iterations; ++extra) {
          PDEFACE_ASSIGN_OR_RETURN(PdeSurface s, make_pde_surface(m, (*aus_out)[a], eval));
          std::vector<SurfaceParameter> au_params(covered.ids.size());
          for (size_t i = 0; i < covered.ids.size(); ++i) {
            au_params[i] = parameter_from_surface(s, eval.u_per_patch, v_range(m.closure),
                                                  targets.row(Eigen::Index(i)).transpose());
          }
          Expected<SurfaceFitter> au_fitter = SurfaceFitter::create(m, au_params, src.curves.samples(),
                                                                    config.surface_curve_weight,
                                                                    config.surface_regularization,
                                                                    config.surface_seam_weight, src.curves.heights,
                                                                    config.surface_weld_weight, au_fairness,
                                                                    config.surface_across_fairness_weight,
                                                                    point_weights, point_fairness);
          if (!au_fitter) return au_fitter.status();
          (*aus_out)[a] = fit_au(*au_fitter, targets, a);
        }
      }
    }
  }
  return Status::ok();
}

// Step 4: the smoothing a, fixed or the candidate with the smallest symmetric neutral RMS.
Expected<double> choose_smoothing(const FitConfig& config, const SourceData& src, const CurveFits& fits,
                                  const CoveredPoints& covered, const FaceModel& model, FitDiagnostics* diagnostics,
                                  const ProgressFn& progress) {
  const Resolution eval{config.eval_u_per_patch, config.eval_v_samples};
  std::vector<double> candidates = config.smoothing ? std::vector<double>{*config.smoothing} : config.smoothing_candidates;
  double best_rms = 1e300, best_a = candidates.front();
  for (double a : candidates) {
    FaceModel trial = model;
    trial.smoothing = a;
    PDEFACE_RETURN_IF_ERROR(refine_surface(config, src, fits, covered, trial, nullptr));
    PDEFACE_ASSIGN_OR_RETURN(PdeSurface s, make_pde_surface(trial, trial.neutral, eval));
    const DistanceStats st = distance_stats(distances_to(s.bvh, covered.points, covered.all));
    const DistanceStats back = distance_stats(pde_to_source(s, *src.surface_bvh, src.curves.projection));
    const double score = std::sqrt(0.5 * (st.rms_mm * st.rms_mm + back.rms_mm * back.rms_mm));
    if (diagnostics) diagnostics->smoothing_trials.push_back({a, st.rms_mm, back.rms_mm, score});
    char line[200];
    std::snprintf(line, sizeof line, "smoothing a = %.3g: neutral RMS source->PDE %.3f mm, PDE->source %.3f mm", a,
                  st.rms_mm, back.rms_mm);
    say(progress, line);
    if (score < best_rms) {
      best_rms = score;
      best_a = a;
    }
  }
  return best_a;
}

// Step 5: sparse descriptors, the rows that move more than the threshold, small coefficients
// zeroed.
std::vector<Descriptor> sparse_descriptors(const FitConfig& config, const SourceData& src,
                                           const std::vector<Eigen::MatrixXd>& au_final, const Eigen::MatrixXd& neutral) {
  const double threshold = config.descriptor_threshold_mm * 1e-3;
  const double floor = config.coefficient_floor_mm * 1e-3;
  std::vector<Descriptor> out;
  for (size_t a = 0; a < src.aus.size(); ++a) {
    const Eigen::MatrixXd delta = au_final[a] - neutral;
    Descriptor d;
    d.name = src.aus[a].name;
    for (int c = 0; c < int(delta.rows()); ++c) {
      if (delta.row(c).cwiseAbs().maxCoeff() > threshold) d.rows.push_back(c);
    }
    d.delta.resize(Eigen::Index(d.rows.size()), delta.cols());
    for (size_t r = 0; r < d.rows.size(); ++r) {
      d.delta.row(Eigen::Index(r)) = delta.row(d.rows[r]);
      for (Eigen::Index k = 0; k < delta.cols(); ++k) {
        if (std::abs(d.delta(Eigen::Index(r), k)) < floor) d.delta(Eigen::Index(r), k) = 0;
      }
    }
    out.push_back(std::move(d));
  }
  return out;
}

// A descriptor's deltas rounded to `step` (m) with smooth_round along every run of
// neighbouring patch curves (rows r, r + 1, ... up to the last patch curve), per coefficient;
// the margin rows of the openings (after the patch curves) round to the nearest step.
void smooth_snap(Descriptor& d, double step, int last_patch_curve) {
  size_t start = 0;
  while (start < d.rows.size()) {
    size_t end = start + 1;
    while (end < d.rows.size() && d.rows[end] == d.rows[end - 1] + 1 && d.rows[end] <= last_patch_curve) ++end;
    for (Eigen::Index k = 0; k < d.delta.cols(); ++k) {
      std::vector<double> x;
      for (size_t r = start; r < end; ++r) x.push_back(d.delta(Eigen::Index(r), k) / step);
      const std::vector<double> q = d.rows[start] <= last_patch_curve ? smooth_round(x) : std::vector<double>{};
      for (size_t r = start; r < end; ++r) {
        d.delta(Eigen::Index(r), k) = step * (q.empty() ? std::round(x[r - start]) : q[r - start]);
      }
    }
    start = end;
  }
}

// Step 6, size options: the q16 file step is a power of two, so values rounded to a coarser
// power of two share low zero bits that deflate removes; zeroed high modes cost almost nothing.
void apply_size_options(const FitConfig& config, FaceModel& model) {
  auto snap = [](Eigen::MatrixXd& m, double quantum) {
    if (quantum <= 0) return;
    const double step = std::ldexp(1.0, int(std::floor(std::log2(quantum))));
    m = (m / step).array().round().matrix() * step;
  };
  auto cap_modes = [&](Eigen::MatrixXd& m, int dims, int max_mode) {
    if (max_mode < 0) return;
    for (int k = 0; k < model.coefficient_count(); ++k) {
      if (mode_of_coefficient(model.closure, k) > max_mode) m.middleCols(k * dims, dims).setZero();
    }
  };
  snap(model.neutral, config.quantum_mm * 1e-3);
  for (Descriptor& d : model.descriptors) {
    cap_modes(d.delta, 3, config.descriptor_modes);
    if (config.descriptor_smooth_rounding && config.descriptor_quantum_mm > 0) {
      const double q = config.descriptor_quantum_mm * 1e-3;
      smooth_snap(d, std::ldexp(1.0, int(std::floor(std::log2(q)))), 3 * model.patch_count());
    } else {
      snap(d.delta, config.descriptor_quantum_mm * 1e-3);
    }
  }
  if (model.uv.size() > 0) {
    cap_modes(model.uv, 2, config.uv_modes);
    snap(model.uv, config.uv_quantum);
  }
}

}  // namespace

// Dynamic programming over the last two choices (4 states); the cost of a sequence is
// sum (e_{i-1} - 2 e_i + e_{i+1})^2 + sum e_i^2 / 16, e_i the rounding errors.
std::vector<double> smooth_round(const std::vector<double>& x) {
  const size_t n = x.size();
  std::vector<double> out(n);
  if (n < 3) {
    for (size_t i = 0; i < n; ++i) out[i] = std::round(x[i]);
    return out;
  }
  auto err = [&](size_t i, int c) { return std::floor(x[i]) + c - x[i]; };
  auto pull = [&](size_t i, int c) { return err(i, c) * err(i, c) / 16.0; };
  // cost[s]: state s = (choice at i-1) * 2 + (choice at i); back[i][s]: choice at i-2.
  std::vector<std::array<double, 4>> cost(n);
  std::vector<std::array<int, 4>> back(n);
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 2; ++b) cost[1][a * 2 + b] = pull(0, a) + pull(1, b);
  }
  for (size_t i = 2; i < n; ++i) {
    for (int b = 0; b < 2; ++b) {
      for (int c = 0; c < 2; ++c) {
        double best = 1e300;
        int arg = 0;
        for (int a = 0; a < 2; ++a) {
          const double d2 = err(i - 2, a) - 2 * err(i - 1, b) + err(i, c);
          const double total = cost[i - 1][a * 2 + b] + d2 * d2;
          if (total < best) best = total, arg = a;
        }
        cost[i][b * 2 + c] = best + pull(i, c);
        back[i][b * 2 + c] = arg;
      }
    }
  }
  int s = 0;
  for (int k = 1; k < 4; ++k) {
    if (cost[n - 1][k] < cost[n - 1][s]) s = k;
  }
  int b = s / 2, c = s % 2;
  for (size_t i = n - 1; i >= 2; --i) {
    out[i] = std::floor(x[i]) + c;
    const int a = back[i][b * 2 + c];
    c = b;
    b = a;
  }
  out[1] = std::floor(x[1]) + c;
  out[0] = std::floor(x[0]) + b;
  return out;
}

Expected<FaceModel> fit_face_model(const FitConfig& config, const SourceData& src, FitDiagnostics* diagnostics,
                                   const ProgressFn& progress) {
  FaceModel model = model_header(config, src);
  PDEFACE_ASSIGN_OR_RETURN(const CurveFits fits, fit_source_curves(config, src, progress));
  model.neutral = fits.neutral;
  if (fits.uv.size() > 0) model.uv = fits.uv;
  const CoveredPoints covered = covered_points(src);
  PDEFACE_ASSIGN_OR_RETURN(model.smoothing, choose_smoothing(config, src, fits, covered, model, diagnostics, progress));
  std::vector<Eigen::MatrixXd> au_final;
  PDEFACE_RETURN_IF_ERROR(refine_surface(config, src, fits, covered, model, &au_final));
  model.descriptors = sparse_descriptors(config, src, au_final, model.neutral);
  apply_size_options(config, model);
  PDEFACE_RETURN_IF_ERROR(validate_model(model));
  return model;
}

}  // namespace pdeface::fit
