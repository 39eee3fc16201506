#include "fit/face_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <unordered_map>

#include <Eigen/Geometry>

namespace pdeface::fit {
namespace {

Eigen::Vector3d mesh_position(const Mesh& m, uint32_t v) {
  return {m.positions[size_t(3) * v], m.positions[size_t(3) * v + 1], m.positions[size_t(3) * v + 2]};
}

// Unnormalised face normal (twice the area) of triangle t of a Mesh.
Eigen::Vector3d face_cross(const Mesh& m, size_t t) {
  const Eigen::Vector3d a = mesh_position(m, m.indices[3 * t]), b = mesh_position(m, m.indices[3 * t + 1]),
                        c = mesh_position(m, m.indices[3 * t + 2]);
  return (b - a).cross(c - a);
}

// The angle (deg) between unit vector n and the direction of sum (NaN when sum vanishes).
double angle_to_mean(const Eigen::Vector3d& n, const Eigen::Vector3d& sum) {
  if (!(sum.norm() > 0) || !(n.norm() > 0)) return std::numeric_limits<double>::quiet_NaN();
  return std::atan2(n.cross(sum).norm(), n.dot(sum)) * 180.0 / M_PI;
}

// Undirected edges of a triangle list, each with the number of triangles using it.
std::map<std::pair<int, int>, int> edge_uses(const Eigen::MatrixX3i& triangles) {
  std::map<std::pair<int, int>, int> uses;
  for (Eigen::Index t = 0; t < triangles.rows(); ++t) {
    for (int e = 0; e < 3; ++e) {
      const int a = triangles(t, e), b = triangles(t, (e + 1) % 3);
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  return uses;
}

// Points in cubic cells of one size: the indices within a radius of a point.
class PointGrid {
 public:
  PointGrid(const Eigen::MatrixX3d& points, const std::vector<int>& ids, double cell) : points_(points), cell_(cell) {
    for (int i : ids) cells_[key(cell_of(points.row(i).transpose()))].push_back(i);
  }
  template <typename F>
  void within(const Eigen::Vector3d& p, double radius, F&& visit) const {
    const Eigen::Vector3i c = cell_of(p);
    const int reach = int(std::ceil(radius / cell_));
    for (int dx = -reach; dx <= reach; ++dx) {
      for (int dy = -reach; dy <= reach; ++dy) {
        for (int dz = -reach; dz <= reach; ++dz) {
          auto it = cells_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (int i : it->second) {
            if ((points_.row(i).transpose() - p).squaredNorm() <= radius * radius) visit(i);
          }
        }
      }
    }
  }

 private:
  Eigen::Vector3i cell_of(const Eigen::Vector3d& p) const {
    return {int(std::floor(p.x() / cell_)), int(std::floor(p.y() / cell_)), int(std::floor(p.z() / cell_))};
  }
  static int64_t key(const Eigen::Vector3i& c) {
    return (int64_t(c.x() + (1 << 20)) << 42) | (int64_t(c.y() + (1 << 20)) << 21) | int64_t(c.z() + (1 << 20));
  }
  const Eigen::MatrixX3d& points_;
  double cell_;
  std::unordered_map<int64_t, std::vector<int>> cells_;
};

}  // namespace

Eigen::MatrixX3d area_weighted_normals(const Eigen::MatrixX3d& vertices, const Eigen::MatrixX3i& triangles) {
  Eigen::MatrixX3d n = Eigen::MatrixX3d::Zero(vertices.rows(), 3);
  for (Eigen::Index t = 0; t < triangles.rows(); ++t) {
    const Eigen::Vector3d a = vertices.row(triangles(t, 0)).transpose(), b = vertices.row(triangles(t, 1)).transpose(),
                          c = vertices.row(triangles(t, 2)).transpose();
    // The cross product's length is twice the area: summing it weights by area.
    const Eigen::RowVector3d w = (b - a).cross(c - a).transpose();
    for (int k = 0; k < 3; ++k) n.row(triangles(t, k)) += w;
  }
  for (Eigen::Index v = 0; v < n.rows(); ++v) {
    const double len = n.row(v).norm();
    if (len > 0) n.row(v) /= len;
  }
  return n;
}

Eigen::Vector3d interpolated_normal(const Mesh& mesh, const SurfaceHit& hit) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    const size_t v = mesh.indices[size_t(3 * hit.triangle + k)];
    n += hit.barycentric[k] * Eigen::Vector3d(mesh.normals[3 * v], mesh.normals[3 * v + 1], mesh.normals[3 * v + 2]);
  }
  const double len = n.norm();
  if (len > 0) return n / len;
  // Opposite vertex normals cancelled: fall back to the face normal.
  const Eigen::Vector3d f = face_cross(mesh, size_t(hit.triangle));
  return f.norm() > 0 ? Eigen::Vector3d(f.normalized()) : Eigen::Vector3d::UnitZ();
}

std::vector<char> occluded_from_front(const MeshBvh& scan_surface, const Eigen::MatrixX3d& points,
                                      const std::vector<int>& vertices, double tolerance_m) {
  std::vector<char> out(vertices.size(), 0);
  for (size_t i = 0; i < vertices.size(); ++i) {
    const Eigen::Vector3d p = points.row(vertices[i]).transpose();
    const Eigen::Vector3d o(p.x(), p.y(), 1.0);
    const SurfaceHit h = scan_surface.raycast(o, -Eigen::Vector3d::UnitZ(), 2.0);
    out[i] = h.valid() && h.point.z() > p.z() + tolerance_m;
  }
  return out;
}

double percentile(std::vector<double> values, double q) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const size_t rank = size_t(std::ceil(std::clamp(q, 0.0, 1.0) * double(values.size())));
  return values[std::min(values.size() - 1, rank == 0 ? 0 : rank - 1)];
}

NormalError normal_error(const Eigen::MatrixX3d& scan_points, const Eigen::MatrixX3d& scan_normals,
                         const std::vector<int>& candidates, const Mesh& pde, const MeshBvh& pde_bvh) {
  NormalError e;
  for (int v : candidates) {
    const Eigen::Vector3d n = scan_normals.row(v).transpose();
    if (!(n.z() > 0)) continue;
    const SurfaceHit h = pde_bvh.closest_point(scan_points.row(v).transpose());
    if (!h.valid()) continue;
    const Eigen::Vector3d m = interpolated_normal(pde, h);
    // atan2 of |cross| and dot stays accurate near 0 and 180 degrees, unlike acos.
    const double deg = std::atan2(n.cross(m).norm(), n.dot(m)) * 180.0 / M_PI;
    e.vertices.push_back(v);
    e.degrees.push_back(deg);
  }
  e.median_deg = percentile(e.degrees, 0.5);
  e.p95_deg = percentile(e.degrees, 0.95);
  e.max_deg = percentile(e.degrees, 1.0);
  return e;
}

PdeToScan pde_to_scan(const Eigen::MatrixX3d& pde_vertices, const MeshBvh& scan_surface) {
  std::vector<double> d;
  d.reserve(size_t(pde_vertices.rows()));
  double sum2 = 0;
  PdeToScan out;
  for (Eigen::Index i = 0; i < pde_vertices.rows(); ++i) {
    const SurfaceHit h = scan_surface.closest_point(pde_vertices.row(i).transpose());
    if (!h.valid()) continue;
    if (d.empty() || h.distance > 1e-3 * out.max_mm) {
      out.max_mm = 1e3 * h.distance;
      out.max_at = pde_vertices.row(i).transpose();
    }
    d.push_back(h.distance);
    sum2 += h.distance * h.distance;
  }
  out.count = int(d.size());
  if (d.empty()) return out;
  out.rms_mm = 1e3 * std::sqrt(sum2 / double(d.size()));
  out.p99_mm = 1e3 * percentile(d, 0.99);
  return out;
}

BothWays distances_both_ways(const Eigen::MatrixX3d& scan_points, const std::vector<int>& inner_face,
                             const MeshBvh& scan_surface, const PdeSurface& pde) {
  BothWays b;
  const std::vector<char> occluded = occluded_from_front(scan_surface, scan_points, inner_face);
  for (size_t i = 0; i < inner_face.size(); ++i) (occluded[i] ? b.occluded : b.visible).push_back(inner_face[i]);
  b.scan_to_pde_all = distance_stats(distances_to(pde.bvh, scan_points, inner_face));
  b.scan_to_pde_visible = distance_stats(distances_to(pde.bvh, scan_points, b.visible));
  b.scan_to_pde_occluded = distance_stats(distances_to(pde.bvh, scan_points, b.occluded));
  const PdeToScan back = pde_to_scan(pde.vertices, scan_surface);
  b.pde_vertices = back.count;
  b.pde_to_scan_p99_mm = back.p99_mm;
  b.pde_to_scan_max_mm = back.max_mm;
  b.pde_to_scan_rms_mm = back.rms_mm;
  b.pde_to_scan_max_at = back.max_at;
  return b;
}

Expected<int> folded_triangles(const Mesh& neutral, const Mesh& posed) {
  if (neutral.indices != posed.indices || neutral.positions.size() != posed.positions.size()) {
    return invalid_argument("the two meshes do not share one index buffer (" + std::to_string(neutral.triangle_count()) +
                                " and " + std::to_string(posed.triangle_count()) + " triangles)",
                            "posed");
  }
  int folded = 0;
  for (size_t t = 0; t < neutral.triangle_count(); ++t) {
    const Eigen::Vector3d a = face_cross(neutral, t), b = face_cross(posed, t);
    if (a.norm() == 0 || b.norm() == 0) continue;
    folded += a.dot(b) < 0;
  }
  return folded;
}

std::vector<double> one_ring_roughness(const Eigen::MatrixX3d& normals, const Eigen::MatrixX3i& triangles) {
  const Eigen::Index n = normals.rows();
  Eigen::MatrixX3d sum = Eigen::MatrixX3d::Zero(n, 3);
  for (const auto& [edge, uses] : edge_uses(triangles)) {
    sum.row(edge.first) += normals.row(edge.second);
    sum.row(edge.second) += normals.row(edge.first);
  }
  std::vector<double> out(static_cast<size_t>(n));
  for (Eigen::Index v = 0; v < n; ++v) out[size_t(v)] = angle_to_mean(normals.row(v).transpose(), sum.row(v).transpose());
  return out;
}

std::vector<char> away_from_boundary(int vertex_count, const Eigen::MatrixX3i& triangles, int rings) {
  const std::map<std::pair<int, int>, int> uses = edge_uses(triangles);
  std::vector<int> dist(static_cast<size_t>(vertex_count), -1);  // rings from the boundary; -1 unknown
  std::vector<int> front;
  for (const auto& [edge, count] : uses) {
    if (count != 1) continue;
    for (int v : {edge.first, edge.second}) {
      if (dist[size_t(v)] < 0) dist[size_t(v)] = 0, front.push_back(v);
    }
  }
  std::vector<std::vector<int>> ring(static_cast<size_t>(vertex_count));
  for (const auto& [edge, count] : uses) {
    ring[size_t(edge.first)].push_back(edge.second);
    ring[size_t(edge.second)].push_back(edge.first);
  }
  for (int r = 1; r < rings && !front.empty(); ++r) {
    std::vector<int> next;
    for (int v : front) {
      for (int w : ring[size_t(v)]) {
        if (dist[size_t(w)] < 0) dist[size_t(w)] = r, next.push_back(w);
      }
    }
    front = std::move(next);
  }
  std::vector<char> out(static_cast<size_t>(vertex_count), 0);
  for (int v = 0; v < vertex_count; ++v) out[size_t(v)] = !ring[size_t(v)].empty() && dist[size_t(v)] < 0;
  return out;
}

double one_ring_p99(const Eigen::MatrixX3d& normals, const Eigen::MatrixX3i& triangles, const std::vector<int>& region) {
  const std::vector<double> r = one_ring_roughness(normals, triangles);
  std::vector<double> picked;
  picked.reserve(region.size());
  for (int v : region) {
    if (std::isfinite(r[size_t(v)])) picked.push_back(r[size_t(v)]);
  }
  return percentile(std::move(picked), 0.99);
}

Eigen::MatrixX3d mesh_positions(const Mesh& mesh) {
  Eigen::MatrixX3d p(Eigen::Index(mesh.vertex_count()), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) p.row(i) = mesh_position(mesh, uint32_t(i)).transpose();
  return p;
}

Eigen::MatrixX3d mesh_normals(const Mesh& mesh) {
  Eigen::MatrixX3d n(Eigen::Index(mesh.vertex_count()), 3);
  for (Eigen::Index i = 0; i < n.rows(); ++i) {
    for (int d = 0; d < 3; ++d) n(i, d) = mesh.normals[size_t(3 * i + d)];
  }
  return n;
}

Eigen::MatrixX3i mesh_triangles(const Mesh& mesh) {
  Eigen::MatrixX3i t(Eigen::Index(mesh.triangle_count()), 3);
  for (Eigen::Index i = 0; i < t.rows(); ++i) {
    for (int d = 0; d < 3; ++d) t(i, d) = int(mesh.indices[size_t(3 * i + d)]);
  }
  return t;
}

std::vector<double> point_roughness_deg(const Eigen::MatrixX3d& points, const Eigen::MatrixX3d& normals,
                                        const std::vector<int>& ids, double radius_m) {
  const PointGrid grid(points, ids, radius_m);
  std::vector<double> out;
  out.reserve(ids.size());
  for (int v : ids) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    grid.within(points.row(v).transpose(), radius_m, [&](int w) { sum += normals.row(w).transpose(); });
    out.push_back(angle_to_mean(normals.row(v).transpose(), sum));
  }
  return out;
}

SmoothSkin smooth_skin_roughness(const Eigen::MatrixX3d& scan_points, const Eigen::MatrixX3d& scan_normals,
                                 const std::vector<int>& candidates, const Mesh& pde, const MeshBvh& pde_bvh,
                                 double radius_m) {
  SmoothSkin out;
  // The PDE shading normal at each candidate's closest point, stored per scan vertex.
  Eigen::MatrixX3d pde_normals = Eigen::MatrixX3d::Zero(scan_points.rows(), 3);
  for (int v : candidates) {
    const SurfaceHit h = pde_bvh.closest_point(scan_points.row(v).transpose());
    if (h.valid()) pde_normals.row(v) = interpolated_normal(pde, h).transpose();
  }
  const PointGrid grid(scan_points, candidates, radius_m);
  std::vector<double> scan_r, pde_r;
  scan_r.reserve(candidates.size());
  pde_r.reserve(candidates.size());
  for (int v : candidates) {
    Eigen::Vector3d scan_sum = Eigen::Vector3d::Zero(), pde_sum = Eigen::Vector3d::Zero();
    grid.within(scan_points.row(v).transpose(), radius_m, [&](int w) {
      scan_sum += scan_normals.row(w).transpose();
      pde_sum += pde_normals.row(w).transpose();
    });
    scan_r.push_back(angle_to_mean(scan_normals.row(v).transpose(), scan_sum));
    pde_r.push_back(angle_to_mean(pde_normals.row(v).transpose(), pde_sum));
  }
  std::vector<double> finite;
  for (double r : scan_r) {
    if (std::isfinite(r)) finite.push_back(r);
  }
  const double median = percentile(finite, 0.5);
  std::vector<double> scan_smooth, pde_smooth;
  for (size_t i = 0; i < scan_r.size(); ++i) {
    if (!(scan_r[i] <= median) || !std::isfinite(pde_r[i])) continue;
    scan_smooth.push_back(scan_r[i]);
    pde_smooth.push_back(pde_r[i]);
  }
  out.points = int(scan_smooth.size());
  out.scan_p95_deg = percentile(scan_smooth, 0.95);
  out.pde_p95_deg = percentile(pde_smooth, 0.95);
  out.ratio = out.scan_p95_deg > 0 ? out.pde_p95_deg / out.scan_p95_deg : std::numeric_limits<double>::quiet_NaN();
  return out;
}

namespace {

// The widest gap over the openings whose name begins with `prefix`, at `weights`; -1 for none.
double widest_gap(const FaceModel& model, const FaceBasis& basis, const DescriptorWeights& weights,
                  const std::string& prefix) {
  const SurfaceSamples s = basis.evaluate(weights);
  const Mesh mesh = build_mesh(s, model.metres_per_unit(), basis.resolution().u_per_patch);
  double widest = -1;
  for (const OpeningGap& g : opening_gaps(s.openings, mesh)) {
    if (g.name.rfind(prefix, 0) == 0 && g.column >= 0) widest = std::max(widest, g.widest_mm);
  }
  return widest;
}

}  // namespace

Expected<double> blink_gap_mm(const FaceModel& model, const Resolution& resolution) {
  PDEFACE_ASSIGN_OR_RETURN(const FaceBasis basis, FaceBasis::create(model, resolution));
  const int both = model.descriptor_index("AU45"), left = model.descriptor_index("L45"),
            right = model.descriptor_index("R45");
  double widest = -1;
  if (both >= 0) widest = std::max(widest, widest_gap(model, basis, {{both, 1.0}}, "eye"));
  if (left >= 0) widest = std::max(widest, widest_gap(model, basis, {{left, 1.0}}, "eye_left"));
  if (right >= 0) widest = std::max(widest, widest_gap(model, basis, {{right, 1.0}}, "eye_right"));
  if (left >= 0 && right >= 0) widest = std::max(widest, widest_gap(model, basis, {{left, 1.0}, {right, 1.0}}, "eye"));
  return widest;
}

Expected<double> lip_gap_mm(const FaceModel& model, const Resolution& resolution) {
  PDEFACE_ASSIGN_OR_RETURN(const FaceBasis basis, FaceBasis::create(model, resolution));
  return widest_gap(model, basis, {}, "mouth");
}

}  // namespace pdeface::fit
