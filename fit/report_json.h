// report.json's fields from measured figures: the rounding every figure gets, the distance
// stats, a descriptor's curves and bytes, where the model's bytes go, and the goals (fit/report.h).
#pragma once

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "core/base/status.h"
#include "core/model/face_model.h"
#include "fit/face_metrics.h"
#include "fit/fit_config.h"
#include "fit/fit_model.h"
#include "fit/surface_distance.h"

namespace pdeface::fit::report {

using nlohmann::ordered_json;

// `x` rounded to `digits` decimals; `fixed`: printed with `digits` decimals.
double round_to(double x, int digits);
std::string fixed(double x, int digits = 3);

// count, RMS, p95, max and mean, rounded to 0.1 um.
ordered_json stats_json(const DistanceStats& s);

// A rounded number, or null for NaN (nothing measured).
ordered_json number_or_null(double x, int digits);

// A model-frame point (m) as [x, y, z] in mm, rounded to 0.1 mm.
ordered_json point_mm(const Eigen::Vector3d& p);

// report.json's "pde_to_source_all": PDE -> scan over every PDE vertex.
ordered_json pde_to_source_json(const PdeToScan& back);

// Bytes of `m` saved as a .pdef.
Expected<size_t> saved_size(const FaceModel& m);

// A descriptor's own fields in report.json: its curves (1-based), Table 5-5's curves for the
// thesis's 31-curve layout, and the bytes it adds to the model file (`full_size`).
Status add_descriptor_fields(const FaceModel& model, const std::string& name, size_t full_size, ordered_json& e);

// Where the bytes go: the model file's parts, the model in memory, and the source meshes.
Expected<ordered_json> bytes_json(const FitConfig& config, const FaceModel& model, size_t file_bytes);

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
ordered_json goals_json(const FitConfig& config, const ReportFigures& f);

}  // namespace pdeface::fit::report
