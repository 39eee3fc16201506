// What the report measures: the inner face and its coverage, the face as a viewer sees it,
// creases, texture, each subject (descriptor at weight 1, report expression) against its
// source, the presets, the expressions against their ground truth, and folded triangles
// (fit/report.h lists the measures).
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/base/status.h"
#include "core/model/face_model.h"
#include "core/surface/tessellate.h"
#include "fit/face_metrics.h"
#include "fit/fit_config.h"
#include "fit/fit_model.h"
#include "fit/render.h"
#include "fit/surface_distance.h"

namespace pdeface::fit::report {

using nlohmann::ordered_json;

// Median of `v`; NaN when empty.
double median(std::vector<double> v);

// A scan pose for the pictures and the viewer-side measures: vertices (m, model frame) and
// the face triangles over them.
struct ScanPose {
  Eigen::MatrixX3d vertices;
  Eigen::MatrixX3i triangles;
};

// The rows `ids` of `triangles`.
Eigen::MatrixX3i rows_of(const Eigen::MatrixX3i& triangles, const std::vector<int>& ids);

// A pose the report measures: a descriptor at weight 1 or a report expression, with its source.
struct Subject {
  std::string name;
  Eigen::MatrixXd coefficients;   // PDE coefficients
  Eigen::MatrixX3d source;        // source vertices (model frame), neutral topology
  const TriangleMesh* mesh = nullptr;  // for other-topology AUs
  bool same_topology = true;
};

// The creases along the shared curves of the neutral face, at the report's tessellation, and
// across the welded columns of split curves (null when there are none).
struct Creases {
  ordered_json creases, weld;
  double p95 = std::nan(""), max = std::nan("");
};

Expected<Creases> measure_creases(const FaceModel& model, const Resolution& res);

// The UV error at the covered vertices: the PDE face's UV at the closest surface point
// (`neutral_hits`, one per covered vertex) against the source vertex's UV.
ordered_json texture_json(const SourceData& src, const PdeSurface& neutral_pde, const std::vector<SurfaceHit>& neutral_hits);

// Each report expression with a whole-expression target (report.expression_truth): the AU
// recipe's scan and the PDE face of the recipe against the target, over the `measured` inner
// face.
Expected<ordered_json> expression_truth_json(const FitConfig& config, const FaceModel& model, const SourceData& src,
                                             const std::vector<int>& measured, const Eigen::MatrixX3i& face_tris,
                                             const Resolution& res, const ProgressFn& progress);

// Folded triangles: against the neutral mesh (one index buffer), every descriptor at 0.25, 0.5
// and 1 and each of `fold_subjects` at its weights; at the report's tessellation and at the
// service's default one (Resolution{}), the mesh a viewer of the page gets.
struct FoldedTriangles {
  ordered_json json;
  int worst = 0;
  std::string worst_name = "-";
};

Expected<FoldedTriangles> count_folded_triangles(const FaceModel& model, const Resolution& res,
                                                 const std::vector<std::pair<std::string, DescriptorWeights>>& fold_subjects);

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

InnerFace measure_inner_face(const FitConfig& config, const SourceData& src, const PdeSurface& neutral_pde);

// As a viewer sees it: the normal error over the front-facing inner-face vertices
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
                                 const std::vector<char>& on_surface);

// The report's subjects: each descriptor at weight 1 that has a source AU, then each report
// expression whose AUs all have one of the neutral's topology (sources summed at the weights).
// *descriptor_subjects: how many of them are descriptors.
std::vector<Subject> report_subjects(const FitConfig& config, const FaceModel& model, const SourceData& src,
                                     const std::map<std::string, const SourceData::Au*>& au_by_name,
                                     size_t* descriptor_subjects);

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
                                  const ProgressFn& progress);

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
                                          const std::string& out_dir, const ProgressFn& progress);

}  // namespace pdeface::fit::report
