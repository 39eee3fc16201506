// report.md (fit/report_markdown.h).
#include "fit/report_markdown.h"

#include <algorithm>
#include <cmath>

#include "fit/bands.h"

namespace pdeface::fit::report {
namespace {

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

// The goals table and, for each goal missed, the config's note on why.
std::string goals_markdown(const ordered_json& goals) {
  std::string md;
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
  return md;
}

// The smoothing sweep, the neutral face both ways, coverage, creases and texture.
std::string neutral_markdown(const ordered_json& j, const ReportFigures& f, const FaceModel& model,
                             const FitConfig& config, const FitDiagnostics& diag) {
  std::string md;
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
  return md;
}

// Each action unit at weight 1 against its source, and the motion error summary.
std::string action_units_markdown(const ordered_json& j, const ReportFigures& f, const FaceModel& model,
                                  const FitConfig& config) {
  const ordered_json& aus = j["action_units"];
  std::string md;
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
  return md;
}

// The report expressions against their scans, and against the data set's own expression targets.
std::string expressions_markdown(const ordered_json& j) {
  const ordered_json& exprs = j["expressions"];
  std::string md;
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
  return md;
}

// Where the bytes go, and the cut planes.
std::string bytes_markdown(const ordered_json& j) {
  const ordered_json& cuts = j["cut_planes"];
  std::string md;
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

}  // namespace

std::string report_markdown(const ordered_json& j, const ReportFigures& f, const FaceModel& model, const FitConfig& config,
                            const FitDiagnostics& diag) {
  const ordered_json& goals = j["goals"];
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
  if (!goals.empty()) md += goals_markdown(goals);
  md += neutral_markdown(j, f, model, config, diag);
  md += viewer_markdown(j);
  if (j.contains("bands")) md += bands_markdown(j["bands"]);
  md += action_units_markdown(j, f, model, config);
  md += expressions_markdown(j);
  md += bytes_markdown(j);
  return md;
}

}  // namespace pdeface::fit::report
