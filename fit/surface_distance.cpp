#include "fit/surface_distance.h"

#include <algorithm>
#include <cmath>

namespace pdeface::fit {

DistanceStats distance_stats(const std::vector<double>& d) {
  DistanceStats s;
  s.count = int(d.size());
  if (d.empty()) return s;
  double sum2 = 0, sum = 0, mx = 0;
  for (double x : d) {
    sum2 += x * x;
    sum += x;
    mx = std::max(mx, x);
  }
  std::vector<double> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  // Nearest-rank 95th percentile.
  const size_t rank = size_t(std::ceil(0.95 * double(sorted.size())));
  s.p95_mm = 1e3 * sorted[std::min(sorted.size() - 1, rank == 0 ? 0 : rank - 1)];
  s.rms_mm = 1e3 * std::sqrt(sum2 / double(d.size()));
  s.mean_mm = 1e3 * sum / double(d.size());
  s.max_mm = 1e3 * mx;
  return s;
}

Expected<PdeSurface> make_pde_surface(const FaceModel& model, const Eigen::MatrixXd& coefficients,
                                      const Resolution& resolution) {
  Expected<SurfaceSamples> samples = solve_surface(model, coefficients, resolution);
  if (!samples) return samples.status();
  Mesh mesh = build_mesh(*samples, model.metres_per_unit(), resolution.u_per_patch);
  const Eigen::Index nv = Eigen::Index(mesh.vertex_count()), nt = Eigen::Index(mesh.triangle_count());
  Eigen::MatrixX3d v(nv, 3);
  Eigen::MatrixX3i t(nt, 3);
  for (Eigen::Index i = 0; i < nv; ++i) {
    for (int d = 0; d < 3; ++d) v(i, d) = mesh.positions[size_t(3 * i + d)];
  }
  for (Eigen::Index i = 0; i < nt; ++i) {
    for (int d = 0; d < 3; ++d) t(i, d) = int(mesh.indices[size_t(3 * i + d)]);
  }
  MeshBvh bvh(v, t);
  return PdeSurface{std::move(mesh), std::move(*samples), std::move(v), std::move(t), std::move(bvh)};
}

std::vector<double> distances_to(const MeshBvh& surface, const Eigen::MatrixX3d& points, const std::vector<int>& indices) {
  std::vector<double> out;
  out.reserve(indices.size());
  for (int i : indices) out.push_back(surface.closest_point(points.row(i).transpose()).distance);
  return out;
}

std::vector<double> pde_to_source(const PdeSurface& pde, const MeshBvh& source_surface, const ProjectionMap& projection) {
  std::vector<double> out;
  out.reserve(size_t(pde.vertices.rows()));
  for (Eigen::Index i = 0; i < pde.vertices.rows(); ++i) {
    const Eigen::Vector3d q = pde.vertices.row(i).transpose();
    const Eigen::Vector2d sy = projection.parameters(q);
    Eigen::Vector3d o, d;
    projection.ray(sy.x(), sy.y(), o, d);
    if (!source_surface.raycast(o, d, projection.reach()).valid()) continue;
    out.push_back(source_surface.closest_point(q).distance);
  }
  return out;
}

std::vector<int> covered_vertices(const CurveSet& curves, const MeshBvh& surface_bvh,
                                  const std::vector<int>& triangle_ids, const Eigen::MatrixX3i& triangles,
                                  int vertex_count) {
  std::vector<char> on_surface(size_t(vertex_count), 0);
  for (int t : triangle_ids) {
    for (int c = 0; c < 3; ++c) on_surface[size_t(triangles(t, c))] = 1;
  }
  const Eigen::MatrixX3d& v = surface_bvh.vertices();
  std::vector<int> out;
  for (int i = 0; i < vertex_count; ++i) {
    if (!on_surface[size_t(i)]) continue;
    const Eigen::Vector3d p = v.row(i).transpose();
    const Eigen::Vector2d sy = curves.projection.parameters(p);
    double l = 0, r = 0;
    if (!extent_at(curves, sy.y(), l, r) || sy.x() < l || sy.x() > r) continue;
    Eigen::Vector3d o, d;
    curves.projection.ray(sy.x(), sy.y(), o, d);
    const SurfaceHit h = surface_bvh.raycast(o, d, curves.projection.reach());
    if (!h.valid() || (h.point - p).norm() > 5e-4) continue;
    out.push_back(i);
  }
  return out;
}

}  // namespace pdeface::fit
