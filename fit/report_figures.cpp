// The report's pictures (fit/report_figures.h).
#include "fit/report_figures.h"

#include <cctype>
#include <cmath>
#include <filesystem>

#include "core/formats/model_io.h"
#include "fit/obj_reader.h"
#include "fit/report_json.h"
#include "fit/svg_plot.h"

namespace pdeface::fit::report {
namespace {

// The pictures' light: the renderer's default with a highlight like the web page's skin
// material, so bands and ripples catch the light as a viewer sees them.
Light report_light() {
  Light l;
  l.specular = 0.18;
  l.shininess = 24;
  return l;
}
const Light kReportLight = report_light();

}  // namespace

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

}  // namespace pdeface::fit::report
