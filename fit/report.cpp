// `pdeface report` (fit/report.h): loads the model and its sources, runs the measures
// (fit/report_measures.h), writes the figures (fit/report_figures.h), report.json
// (fit/report_json.h) and report.md (fit/report_markdown.h).
#include "fit/report.h"

#include <filesystem>
#include <map>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/formats/model_io.h"
#include "fit/bands.h"
#include "fit/face_metrics.h"
#include "fit/obj_reader.h"
#include "fit/report_figures.h"
#include "fit/report_json.h"
#include "fit/report_markdown.h"
#include "fit/report_measures.h"

namespace pdeface::fit {

using namespace report;

namespace {

// The model file, the model and the sources it was fitted from, checked to match.
struct ReportInputs {
  std::string model_bytes;
  FaceModel model;
  SourceData src;
};

Expected<ReportInputs> load_report_inputs(const FitConfig& config, const std::string& model_path,
                                          const std::string& out_dir, const ProgressFn& progress) {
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
  return ReportInputs{std::move(*model_bytes), std::move(*loaded), std::move(*source)};
}

// report.json's "model", "smoothing_sweep" and "evaluation".
void add_model_fields(const FitConfig& config, const FaceModel& model, const std::string& model_path,
                      size_t file_bytes, bool reproduces, const FitDiagnostics& diag, const Resolution& res,
                      size_t covered, ordered_json& j) {
  j["model"] = {{"id", model.id}, {"file", std::filesystem::path(model_path).filename().string()},
                {"file_bytes", file_bytes}, {"curves", model.curve_count()}, {"patches", model.patch_count()},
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
                     {"covered_vertices", covered},
                     {"note", "source vertices within the curves' extent and visible along the projection ray"}};
}

// Each report expression whose AUs are all descriptors, as "expression NAME" at its weights.
std::vector<std::pair<std::string, DescriptorWeights>> expression_fold_subjects(const FitConfig& config,
                                                                                const FaceModel& model) {
  std::vector<std::pair<std::string, DescriptorWeights>> out;
  for (const auto& [name, parts] : config.report_expressions) {
    DescriptorWeights w;
    for (const ShapeTerm& p : parts) {
      const int idx = model.descriptor_index(p.shape);
      if (idx >= 0) w.emplace_back(idx, p.weight);
    }
    if (w.size() == parts.size()) out.emplace_back("expression " + name, w);
  }
  return out;
}

// The measures of the report that the goals and report.md read exactly.
struct Measured {
  size_t file_bytes = 0;
  bool reproduces = false;
  Resolution res;
  DistanceStats neutral;
  const std::vector<int>* covered = nullptr;
  const InnerFace* inner_face = nullptr;
  const ViewerMeasures* viewer = nullptr;
  const SubjectResults* subjects = nullptr;
  const Creases* creases = nullptr;
  const FoldedTriangles* folded = nullptr;
  const Bands* bands = nullptr;
};

Expected<ReportFigures> report_figures(const Measured& m, const FaceModel& model, const ordered_json& j) {
  const SubjectResults& s = *m.subjects;
  const BothWays& both = m.viewer->both;
  ReportFigures figures;
  figures.file_bytes = m.file_bytes;
  figures.reproduces = m.reproduces;
  figures.covered = m.covered->size();
  figures.res = m.res;
  figures.neutral = m.neutral;
  figures.coverage = m.inner_face->coverage;
  figures.coverage_all = m.inner_face->coverage_all;
  figures.inner_visible = m.inner_face->inner_visible;
  figures.inner = m.inner_face->inner.size();
  figures.measured = m.viewer->measured.size();
  figures.motion_median = median(s.au_medians);
  figures.au_medians_empty = s.au_medians.empty();
  figures.all_motion_median = s.all_motion.empty() ? 0.0 : median(s.all_motion);
  figures.all_motion_empty = s.all_motion.empty();
  figures.worst_ratio = s.worst_ratio;
  figures.worst_name = s.worst_name;
  figures.worst_back_max = s.worst_back_max;
  figures.worst_back_name = s.worst_back_name;
  figures.normal_median = m.viewer->nerr.median_deg;
  figures.normal_p95 = m.viewer->nerr.p95_deg;
  figures.pde_to_source_max = both.pde_to_scan_max_mm;
  figures.inner_rms = both.scan_to_pde_all.rms_mm;
  figures.crease_p95 = m.creases->p95;
  figures.crease_max = m.creases->max;
  figures.folded_worst = m.folded->worst;
  figures.folded_worst_name = m.folded->worst_name;
  auto figure = [](const ordered_json& x) { return x.is_number() ? x.get<double>() : std::nan(""); };
  figures.normal_away_median = figure(m.viewer->normal_error["away_from_rims"]["median"]);
  figures.normal_away_p95 = figure(m.viewer->normal_error["away_from_rims"]["p95"]);
  figures.weld_p95 = j.contains("weld_creases") ? figure(j["weld_creases"]["p95"]) : std::nan("");
  figures.one_ring_worst = m.bands->worst_one_ring;
  figures.one_ring_worst_name = m.bands->worst_one_ring_name;
  figures.smooth_skin_worst = m.bands->worst_smooth;
  figures.smooth_skin_worst_name = m.bands->worst_smooth_name;
  PDEFACE_ASSIGN_OR_RETURN(figures.blink_gap, blink_gap_mm(model));
  PDEFACE_ASSIGN_OR_RETURN(figures.lip_gap, lip_gap_mm(model));
  return figures;
}

}  // namespace


Status write_report(const FitConfig& config, const std::string& model_path, const std::string& out_dir,
                    const ProgressFn& progress) {
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  PDEFACE_ASSIGN_OR_RETURN(const ReportInputs inputs, load_report_inputs(config, model_path, out_dir, progress));
  const FaceModel& model = inputs.model;
  const SourceData& src = inputs.src;

  // Refit: does the config reproduce the model, and what did each smoothing value measure?
  say("refitting to check reproducibility and the smoothing choice");
  FitDiagnostics diag;
  Expected<FaceModel> refit = fit_face_model(config, src, &diag, {});
  if (!refit) return refit.status();
  Expected<std::string> refit_bytes = save_pdef(*refit);
  if (!refit_bytes) return refit_bytes.status();
  const bool reproduces = *refit_bytes == inputs.model_bytes;

  const Resolution res{config.eval_u_per_patch, config.eval_v_samples};
  Expected<PdeSurface> neutral_pde = make_pde_surface(model, model.neutral, res);
  if (!neutral_pde) return neutral_pde.status();
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  const std::vector<int>& covered = src.covered;

  ordered_json j;
  add_model_fields(config, model, model_path, inputs.model_bytes.size(), reproduces, diag, res, covered.size(), j);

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

  // As a viewer sees it: normal error over the front-facing inner-face vertices,
  // distances both ways over the whole inner face, pictures with one camera and light.
  say("measuring normals and both-way distances over the whole inner face");
  const ViewerMeasures viewer = measure_as_viewed(src, *neutral_pde, inner_face.inner, inner_face.on_surface);
  j["normal_error"] = viewer.normal_error;
  j["inner_face"] = viewer.inner_face;
  const Eigen::MatrixX3i& face_tris = viewer.face_tris;
  const std::vector<int>& measured = viewer.measured;

  // One camera for every picture: the inner face's box, front and three-quarter (32 deg).
  const std::vector<View> views = report_views(nv, measured);
  ordered_json renders = ordered_json::array();
  say("rendering the neutral face and the normal-error heat map");
  PDEFACE_RETURN_IF_ERROR(write_pair_png(out_dir, "render-neutral.png", {nv, face_tris}, neutral_pde->mesh, views));
  renders.push_back({{"subject", "neutral"}, {"png", "render-neutral.png"}});
  PDEFACE_RETURN_IF_ERROR(write_normal_error_png(out_dir, nv, face_tris, viewer.scan_normals, viewer.nerr, views));

  // Parameters of covered vertices on the neutral PDE surface (for motion and texture).
  std::vector<SurfaceHit> neutral_hits(covered.size());
  for (size_t i = 0; i < covered.size(); ++i) neutral_hits[i] = neutral_pde->bvh.closest_point(nv.row(covered[i]).transpose());

  // Creases along the shared curves of the neutral face, at the report's tessellation.
  PDEFACE_ASSIGN_OR_RETURN(const Creases creases, measure_creases(model, res));
  if (!creases.creases.is_null()) j["creases"] = creases.creases;
  if (!creases.weld.is_null()) j["weld_creases"] = creases.weld;

  // Texture.
  if (model.uv.rows() > 0 && src.neutral.has_texcoords()) j["texture"] = texture_json(src, *neutral_pde, neutral_hits);

  // Subjects: descriptors at weight 1 and the config's expressions.
  std::map<std::string, const SourceData::Au*> au_by_name;
  for (const auto& a : src.aus) au_by_name[a.name] = &a;
  size_t descriptor_subjects = 0;
  const std::vector<Subject> subjects = report_subjects(config, model, src, au_by_name, &descriptor_subjects);
  PDEFACE_ASSIGN_OR_RETURN(const SubjectResults measured_subjects,
                           measure_subjects(config, model, src, subjects, descriptor_subjects, *neutral_pde, neutral_hits,
                                            neutral_stats.rms_mm, viewer, views, res, out_dir, progress));
  for (const auto& r : measured_subjects.renders) renders.push_back(r);
  j["action_units"] = measured_subjects.aus;
  j["expressions"] = measured_subjects.exprs;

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
  for (auto& subject : expression_fold_subjects(config, model)) fold_subjects.push_back(std::move(subject));
  PDEFACE_ASSIGN_OR_RETURN(const FoldedTriangles folded, count_folded_triangles(model, res, fold_subjects));
  j["folded_triangles"] = folded.json;
  say("measuring bands");
  BandInputs band_inputs{&model, &src, inner_face.hull, face_tris, measured, viewer.both.visible};
  PDEFACE_ASSIGN_OR_RETURN(const Bands bands, measure_bands(band_inputs));
  j["bands"] = bands.json;
  const std::vector<double>& au_medians = measured_subjects.au_medians;
  const std::vector<double>& all_motion = measured_subjects.all_motion;
  j["motion_summary"] = {{"median_of_au_medians", au_medians.empty() ? ordered_json() : ordered_json(round_to(median(au_medians), 4))},
                         {"median_all_vertices", all_motion.empty() ? ordered_json() : ordered_json(round_to(median(all_motion), 4))},
                         {"worst_au_rms_ratio", round_to(measured_subjects.worst_ratio, 4)},
                         {"worst_au", measured_subjects.worst_name}};

  PDEFACE_ASSIGN_OR_RETURN(j["bytes"], bytes_json(config, model, inputs.model_bytes.size()));

  // Cut planes.
  PDEFACE_ASSIGN_OR_RETURN(j["cut_planes"], write_cut_planes(config, model, src, *neutral_pde,
                                                            measured_subjects.kept_surfaces, subjects, out_dir));

  const Measured m{inputs.model_bytes.size(), reproduces, res, neutral_stats, &covered, &inner_face, &viewer,
                   &measured_subjects, &creases, &folded, &bands};
  PDEFACE_ASSIGN_OR_RETURN(const ReportFigures figures, report_figures(m, model, j));
  j["goals"] = goals_json(config, figures);

  PDEFACE_RETURN_IF_ERROR(write_file_atomic((std::filesystem::path(out_dir) / "report.json").string(), j.dump(2) + "\n"));

  return write_file_atomic((std::filesystem::path(out_dir) / "report.md").string(),
                           report_markdown(j, figures, model, config, diag));
}

}  // namespace pdeface::fit
