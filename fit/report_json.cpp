// report.json's fields from measured figures (fit/report_json.h).
#include "fit/report_json.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>

#include "core/formats/model_io.h"
#include "core/model/action_units.h"
#include "fit/obj_reader.h"

namespace pdeface::fit::report {
namespace {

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

}  // namespace

double round_to(double x, int digits) {
  const double f = std::pow(10.0, digits);
  return std::round(x * f) / f;
}

std::string fixed(double x, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, x);
  return b;
}

ordered_json stats_json(const DistanceStats& s) {
  return {{"count", s.count}, {"rms_mm", round_to(s.rms_mm, 4)}, {"p95_mm", round_to(s.p95_mm, 4)},
          {"max_mm", round_to(s.max_mm, 4)}, {"mean_mm", round_to(s.mean_mm, 4)}};
}

ordered_json number_or_null(double x, int digits) {
  return std::isfinite(x) ? ordered_json(round_to(x, digits)) : ordered_json();
}

ordered_json point_mm(const Eigen::Vector3d& p) {
  return {round_to(1e3 * p.x(), 1), round_to(1e3 * p.y(), 1), round_to(1e3 * p.z(), 1)};
}

ordered_json pde_to_source_json(const PdeToScan& back) {
  return {{"count", back.count}, {"rms_mm", round_to(back.rms_mm, 4)}, {"p99_mm", round_to(back.p99_mm, 4)},
          {"max_mm", round_to(back.max_mm, 4)}, {"max_at_mm", point_mm(back.max_at)}};
}

Expected<size_t> saved_size(const FaceModel& m) {
  Expected<std::string> b = save_pdef(m);
  if (!b) return b.status();
  return b->size();
}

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
  // As a viewer sees it.
  goal("normal_error_median_deg", "normal error median (deg) <=", f.normal_median, true);
  goal("normal_error_p95_deg", "normal error p95 (deg) <=", f.normal_p95, true);
  goal("pde_to_source_max_mm", "neutral PDE -> source max, every PDE vertex (mm) <=", f.pde_to_source_max, true);
  goal("au_pde_to_source_max_mm", "worst AU at weight 1: PDE -> source max (mm) <=", f.worst_back_max, true, f.worst_back_name);
  goal("inner_rms_mm", "neutral source -> PDE RMS, all inner-face vertices (mm) <=", f.inner_rms, true);
  goal("crease_p95_deg", "crease p95 (deg) <=", f.crease_p95, true);
  goal("crease_max_deg", "crease max (deg) <=", f.crease_max, true);
  goal("folded_triangles", "folded triangles, worst AU at 0.25 / 0.5 / 1, expression or preset <=", double(f.folded_worst), true,
       f.folded_worst_name);
  // Features away from the rims, the welds, and the bands.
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

}  // namespace pdeface::fit::report
