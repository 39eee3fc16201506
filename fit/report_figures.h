// The report's pictures: PNG renders of scan beside PDE face with one camera and light, the
// normal-error heat map, and the cut-plane SVG plots (fit/report.h).
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/base/status.h"
#include "fit/face_metrics.h"
#include "fit/fit_config.h"
#include "fit/fit_model.h"
#include "fit/render.h"
#include "fit/report_measures.h"
#include "fit/surface_distance.h"

namespace pdeface::fit::report {

// Renders the scan (left) and the PDE face (right) in each of `views` (one row per view, top
// to bottom) with one light, and writes the PNG into out_dir.
Status write_pair_png(const std::string& out_dir, const std::string& file, const ScanPose& scan, const Mesh& pde,
                      const std::vector<View>& views);

// `name` with every character but letters, digits, - and _ replaced by -.
std::string file_safe(std::string name);

// One camera for every picture: the box of the `measured` vertices (of `nv`), front and
// three-quarter (32 deg).
std::vector<View> report_views(const Eigen::MatrixX3d& nv, const std::vector<int>& measured);

// Cut planes (thesis figure 4-11): for each of report.cut_plane_subjects (the neutral or a
// subject whose PDE surface is in `kept_surfaces`) and each plane, 20 points of the scan and of
// the PDE face along the line, written as two SVG plots; returns report.json's "cut_planes".
Expected<ordered_json> write_cut_planes(const FitConfig& config, const FaceModel& model, const SourceData& src,
                                        const PdeSurface& neutral_pde, const std::map<std::string, PdeSurface>& kept_surfaces,
                                        const std::vector<Subject>& subjects, const std::string& out_dir);

// normal-error.png: the scan coloured by each vertex's normal error (grey: not measured),
// front and three-quarter, with the colour bar.
Status write_normal_error_png(const std::string& out_dir, const Eigen::MatrixX3d& nv, const Eigen::MatrixX3i& face_tris,
                              const Eigen::MatrixX3d& scan_normals, const NormalError& nerr, const std::vector<View>& views);

}  // namespace pdeface::fit::report
