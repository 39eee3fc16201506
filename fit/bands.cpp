#include "fit/bands.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>

#include "core/model/action_units.h"
#include "core/request/face_request.h"
#include "core/surface/tessellate.h"
#include "fit/face_metrics.h"
#include "fit/mesh_bvh.h"

namespace pdeface::fit {
namespace {

using nlohmann::ordered_json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double rounded(double x, int digits) {
  const double s = std::pow(10.0, digits);
  return std::round(x * s) / s;
}

ordered_json number_or_null(double x, int digits) { return std::isfinite(x) ? ordered_json(rounded(x, digits)) : ordered_json(); }

bool inside_convex(const std::vector<Eigen::Vector2d>& h, const Eigen::Vector2d& q) {
  if (h.size() < 3) return true;  // no hull: the whole front face
  for (size_t i = 0; i < h.size(); ++i) {
    const Eigen::Vector2d& a = h[i];
    const Eigen::Vector2d& b = h[(i + 1) % h.size()];
    if ((b.x() - a.x()) * (q.y() - a.y()) - (b.y() - a.y()) * (q.x() - a.x()) < 0) return false;
  }
  return true;
}

// A pose to measure: its weights and, where the scan has every shape of it, the scan's vertices.
struct Pose {
  std::string name;
  DescriptorWeights weights;
  bool has_scan = false;
  Eigen::MatrixX3d scan;
};

// The scan of a pose: the neutral plus each weighted AU shape's change (same topology only).
bool scan_of(const DescriptorWeights& w, const FaceModel& model, const SourceData& src,
             const std::map<std::string, const SourceData::Au*>& au_by_name, Eigen::MatrixX3d& out) {
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  out = nv;
  for (const auto& [idx, weight] : w) {
    auto it = au_by_name.find(model.descriptors[size_t(idx)].name);
    if (it == au_by_name.end() || !it->second->same_topology) return false;
    out += weight * (it->second->mesh.vertices - nv);
  }
  return true;
}

// The served mesh of the neutral's front inner face: vertices two rings from the boundary whose
// normal faces the front and whose projection falls inside the inner face's hull.
std::vector<int> pde_region(const Mesh& rest, const Eigen::MatrixX3i& tris, const BandInputs& in) {
  const std::vector<char> away = away_from_boundary(int(rest.vertex_count()), tris, 2);
  const Eigen::MatrixX3d p = mesh_positions(rest), n = mesh_normals(rest);
  std::vector<int> region;
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    if (!away[size_t(v)] || !(n(v, 2) > 0)) continue;
    if (inside_convex(in.hull, in.src->curves.projection.parameters(p.row(v).transpose()))) region.push_back(int(v));
  }
  return region;
}

std::vector<int> scan_region(const BandInputs& in, const Eigen::MatrixX3d& normals) {
  const std::vector<char> away = away_from_boundary(in.src->neutral.vertex_count(), in.face_tris, 2);
  std::vector<int> region;
  for (int v : in.inner) {
    if (away[size_t(v)] && normals(v, 2) > 0) region.push_back(v);
  }
  return region;
}

}  // namespace

Expected<Bands> measure_bands(const BandInputs& in) {
  const FaceModel& model = *in.model;
  const SourceData& src = *in.src;
  std::map<std::string, const SourceData::Au*> au_by_name;
  for (const auto& a : src.aus) au_by_name[a.name] = &a;
  std::vector<Pose> poses;
  for (size_t i = 0; i < model.descriptors.size(); ++i) {
    for (double w : {0.5, 1.0}) {
      Pose p{model.descriptors[i].name + (w == 1.0 ? "" : " at 0.5"), {{int(i), w}}};
      p.has_scan = scan_of(p.weights, model, src, au_by_name, p.scan);
      poses.push_back(std::move(p));
    }
  }
  for (const Expression& ex : expressions()) {
    FaceRequest request;
    request.expression = ex.name;
    Expected<ResolvedRequest> resolved = resolve_request(model, request);
    if (!resolved || resolved->weights.empty()) continue;
    Pose p{"preset " + ex.name, resolved->weights};
    p.has_scan = scan_of(p.weights, model, src, au_by_name, p.scan);
    poses.push_back(std::move(p));
  }

  Resolution served{};
  if (const char* e = std::getenv("PDEFACE_BANDS_RES")) std::sscanf(e, "%dx%d", &served.u_per_patch, &served.v_samples);
  PDEFACE_ASSIGN_OR_RETURN(const FaceBasis basis, FaceBasis::create(model, served));
  const double mpu = model.metres_per_unit();
  const Mesh rest = build_mesh(basis.neutral(), mpu, served.u_per_patch);
  const Eigen::MatrixX3i tris = mesh_triangles(rest);
  const std::vector<int> region = pde_region(rest, tris, in);
  const double rest_p99 = one_ring_p99(mesh_normals(rest), tris, region);
  const Eigen::MatrixX3d& nv = src.neutral.vertices;
  const Eigen::MatrixX3d scan_rest_n = area_weighted_normals(nv, in.face_tris);
  const std::vector<int> sregion = scan_region(in, scan_rest_n);
  const double scan_rest_p99 = one_ring_p99(scan_rest_n, in.face_tris, sregion);
  // Smooth skin: the visible inner face that faces the front.
  std::vector<int> candidates;
  for (int v : in.visible) {
    if (scan_rest_n(v, 2) > 0) candidates.push_back(v);
  }
  auto smooth = [&](const Mesh& pde, const Eigen::MatrixX3d& scan) {
    const MeshBvh bvh(mesh_positions(pde), tris);
    return smooth_skin_roughness(scan, area_weighted_normals(scan, in.face_tris), candidates, pde, bvh);
  };
  auto skin_json = [](const SmoothSkin& s) {
    return ordered_json{{"points", s.points}, {"scan_p95_deg", number_or_null(s.scan_p95_deg, 3)},
                        {"pde_p95_deg", number_or_null(s.pde_p95_deg, 3)}, {"ratio", number_or_null(s.ratio, 3)}};
  };

  Bands out;
  out.worst_one_ring = out.worst_smooth = out.scan_worst_one_ring = kNaN;
  const SmoothSkin rest_skin = smooth(rest, nv);
  out.worst_smooth = rest_skin.ratio;
  out.worst_smooth_name = "neutral";
  ordered_json rows = ordered_json::array();
  double worst_p99 = kNaN;  // the roughest pose's own one-ring p99 (deg), the ratio's numerator
  for (const Pose& p : poses) {
    const Mesh posed = build_mesh(basis.evaluate(p.weights), mpu, served.u_per_patch);
    const double p99 = one_ring_p99(mesh_normals(posed), tris, region), ratio = p99 / rest_p99;
    if (!(p99 <= worst_p99)) worst_p99 = p99;
    ordered_json row = {{"pose", p.name}, {"one_ring_ratio", number_or_null(ratio, 3)}};
    if (!(ratio <= out.worst_one_ring)) out.worst_one_ring = ratio, out.worst_one_ring_name = p.name;
    if (p.has_scan) {
      const double scan_ratio = one_ring_p99(area_weighted_normals(p.scan, in.face_tris), in.face_tris, sregion) / scan_rest_p99;
      row["scan_one_ring_ratio"] = number_or_null(scan_ratio, 3);
      if (!(scan_ratio <= out.scan_worst_one_ring)) out.scan_worst_one_ring = scan_ratio;
      // Smooth skin at weight 1 (descriptors) and for every preset.
      if (p.name.find(" at 0.5") == std::string::npos) {
        const SmoothSkin s = smooth(posed, p.scan);
        row["smooth_skin"] = skin_json(s);
        if (!(s.ratio <= out.worst_smooth)) out.worst_smooth = s.ratio, out.worst_smooth_name = p.name;
      }
    }
    rows.push_back(std::move(row));
  }
  out.json = {
      {"mesh", {{"u_per_patch", served.u_per_patch}, {"v_samples", served.v_samples}, {"region_vertices", region.size()}}},
      {"one_ring_definition",
       "p99 over the served mesh's front inner face (two rings from any boundary, normal z > 0, inside the inner "
       "face's hull) of the angle between each vertex normal and the mean normal of its one-ring; a pose's over its "
       "neutral's. The scan's ratio: the same on the scan's pose over the scan's neutral"},
      {"smooth_skin_definition",
       "at each visible front-facing inner-face scan vertex, the angle between the normal and the mean normal of the "
       "scan vertices within 3 mm, for the scan and for the PDE's shading normal at the closest points; p95 over the "
       "vertices where the scan is smoother than its median; PDE over scan, the pose's PDE against the pose's scan"},
      {"neutral_one_ring_p99_deg", number_or_null(rest_p99, 3)},
      {"scan_neutral_one_ring_p99_deg", number_or_null(scan_rest_p99, 3)},
      {"neutral_smooth_skin", skin_json(rest_skin)},
      {"worst_one_ring_ratio", number_or_null(out.worst_one_ring, 3)}, {"worst_one_ring_pose", out.worst_one_ring_name},
      {"worst_pose_one_ring_p99_deg", number_or_null(worst_p99, 3)},
      {"scan_worst_one_ring_ratio", number_or_null(out.scan_worst_one_ring, 3)},
      {"worst_smooth_skin_ratio", number_or_null(out.worst_smooth, 3)}, {"worst_smooth_skin_pose", out.worst_smooth_name},
      {"poses", rows}};
  return out;
}

std::string bands_markdown(const ordered_json& b) {
  auto num = [](const ordered_json& x, int digits = 2) {
    if (!x.is_number()) return std::string("-");
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", digits, x.get<double>());
    return std::string(buf);
  };
  std::string md = "### Bands\n\nTwo measures of bands, on the served mesh (" +
                   std::to_string(b["mesh"]["u_per_patch"].get<int>()) + " x " +
                   std::to_string(b["mesh"]["v_samples"].get<int>()) + "). One-ring ratio: " +
                   b["one_ring_definition"].get<std::string>() + ". Smooth-skin roughness: " +
                   b["smooth_skin_definition"].get<std::string>() + ".\n\n";
  const ordered_json& rs = b["neutral_smooth_skin"];
  md += "Neutral: one-ring p99 " + num(b["neutral_one_ring_p99_deg"]) + " deg (scan " +
        num(b["scan_neutral_one_ring_p99_deg"]) + "); smooth skin " + num(rs["pde_p95_deg"]) + " deg against the scan's " +
        num(rs["scan_p95_deg"]) + " (ratio " + num(rs["ratio"]) + ", " + std::to_string(rs["points"].get<int>()) +
        " points). Worst one-ring ratio " + num(b["worst_one_ring_ratio"]) + " (" +
        b["worst_one_ring_pose"].get<std::string>() + "; the scan's own worst over the same poses " +
        num(b["scan_worst_one_ring_ratio"]) + "; the roughest pose's own one-ring p99 " +
        num(b.contains("worst_pose_one_ring_p99_deg") ? b["worst_pose_one_ring_p99_deg"] : ordered_json()) + " deg), worst smooth-skin ratio " + num(b["worst_smooth_skin_ratio"]) + " (" +
        b["worst_smooth_skin_pose"].get<std::string>() + ").\n\n";
  md += "| pose | one-ring ratio | scan's one-ring ratio | smooth skin PDE / scan (deg) | ratio |\n|---|---|---|---|---|\n";
  for (const auto& r : b["poses"]) {
    const bool skin = r.contains("smooth_skin");
    md += "| " + r["pose"].get<std::string>() + " | " + num(r["one_ring_ratio"]) + " | " +
          (r.contains("scan_one_ring_ratio") ? num(r["scan_one_ring_ratio"]) : std::string("-")) + " | " +
          (skin ? num(r["smooth_skin"]["pde_p95_deg"]) + " / " + num(r["smooth_skin"]["scan_p95_deg"]) : std::string("-")) +
          " | " + (skin ? num(r["smooth_skin"]["ratio"]) : std::string("-")) + " |\n";
  }
  return md + "\n";
}

}  // namespace pdeface::fit
