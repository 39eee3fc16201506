// Properties of the viewer-side measures (fit/face_metrics.h): a surface measured against
// itself has no normal error and no distance, turned-over normals measure 180 degrees, a
// sheet over a hole shows in PDE -> scan, a triangle turned inside out is counted as folded.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "fit/face_metrics.h"

namespace pdeface::fit {
namespace {

// A square grid of n x n vertices over [-h, h]^2 at height z (m), facing +z; `skip` leaves
// out the quads whose centre lies within `hole` of the origin (both coordinates).
TriangleMesh grid(int n, double h, double z = 0, double hole = 0) {
  TriangleMesh m;
  m.vertices.resize(n * n, 3);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const double x = -h + 2 * h * c / (n - 1), y = -h + 2 * h * r / (n - 1);
      m.vertices.row(r * n + c) << x, y, z + 0.01 * std::sin(7 * x) * std::cos(5 * y);
    }
  }
  std::vector<Eigen::Vector3i> t;
  for (int r = 0; r + 1 < n; ++r) {
    for (int c = 0; c + 1 < n; ++c) {
      const double cx = -h + 2 * h * (c + 0.5) / (n - 1), cy = -h + 2 * h * (r + 0.5) / (n - 1);
      if (std::abs(cx) < hole && std::abs(cy) < hole) continue;
      const int a = r * n + c;
      t.emplace_back(a, a + 1, a + n + 1);
      t.emplace_back(a, a + n + 1, a + n);
    }
  }
  m.triangles.resize(Eigen::Index(t.size()), 3);
  for (size_t i = 0; i < t.size(); ++i) m.triangles.row(Eigen::Index(i)) = t[i].transpose();
  return m;
}

// The same surface as a PDE-style Mesh (and as a PdeSurface with its BVH), normals given.
PdeSurface as_pde(const TriangleMesh& m, const Eigen::MatrixX3d& normals) {
  Mesh mesh;
  for (Eigen::Index v = 0; v < m.vertices.rows(); ++v) {
    for (int d = 0; d < 3; ++d) {
      mesh.positions.push_back(float(m.vertices(v, d)));
      mesh.normals.push_back(float(normals(v, d)));
    }
  }
  for (Eigen::Index t = 0; t < m.triangles.rows(); ++t) {
    for (int d = 0; d < 3; ++d) mesh.indices.push_back(uint32_t(m.triangles(t, d)));
  }
  Eigen::MatrixX3d v(m.vertices.rows(), 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i) {
    for (int d = 0; d < 3; ++d) v(i, d) = mesh.positions[size_t(3 * i + d)];
  }
  MeshBvh bvh(v, m.triangles);
  return PdeSurface{std::move(mesh), {}, v, m.triangles, std::move(bvh)};
}

std::vector<int> all_vertices(const TriangleMesh& m) {
  std::vector<int> out(size_t(m.vertex_count()));
  for (int i = 0; i < m.vertex_count(); ++i) out[size_t(i)] = i;
  return out;
}

TEST(FaceMetrics, AreaWeightedNormalsAreUnitAndFaceTheFront) {
  const TriangleMesh m = grid(21, 0.05);
  const Eigen::MatrixX3d n = area_weighted_normals(m.vertices, m.triangles);
  for (Eigen::Index v = 0; v < n.rows(); ++v) {
    EXPECT_NEAR(n.row(v).norm(), 1.0, 1e-12);
    EXPECT_GT(n(v, 2), 0.5);
  }
}

TEST(FaceMetrics, NormalErrorOfASurfaceAgainstItselfIsZero) {
  const TriangleMesh m = grid(31, 0.05);
  const Eigen::MatrixX3d n = area_weighted_normals(m.vertices, m.triangles);
  const PdeSurface pde = as_pde(m, n);
  const NormalError e = normal_error(m.vertices, n, all_vertices(m), pde.mesh, pde.bvh);
  ASSERT_EQ(e.vertices.size(), size_t(m.vertex_count()));  // every vertex faces +z
  EXPECT_LT(e.max_deg, 1e-3);
  EXPECT_LT(e.median_deg, 1e-4);
  // The PDE normals turned over: every angle is 180 degrees.
  const PdeSurface flipped = as_pde(m, -n);
  const NormalError f = normal_error(m.vertices, n, all_vertices(m), flipped.mesh, flipped.bvh);
  EXPECT_NEAR(f.median_deg, 180.0, 1e-3);
}

TEST(FaceMetrics, NormalErrorSkipsVerticesFacingAway) {
  const TriangleMesh m = grid(11, 0.05);
  const Eigen::MatrixX3d n = area_weighted_normals(m.vertices, m.triangles);
  const PdeSurface pde = as_pde(m, n);
  const NormalError e = normal_error(m.vertices, -n, all_vertices(m), pde.mesh, pde.bvh);
  EXPECT_TRUE(e.vertices.empty());
  EXPECT_TRUE(std::isnan(e.median_deg));
}

TEST(FaceMetrics, BothWaysOfASurfaceAgainstItselfAreZero) {
  const TriangleMesh m = grid(25, 0.05);
  const PdeSurface pde = as_pde(m, area_weighted_normals(m.vertices, m.triangles));
  const BothWays b = distances_both_ways(m.vertices, all_vertices(m), pde.bvh, pde);
  EXPECT_EQ(b.visible.size(), size_t(m.vertex_count()));
  EXPECT_TRUE(b.occluded.empty());
  EXPECT_LT(b.scan_to_pde_all.max_mm, 1e-3);
  EXPECT_EQ(b.pde_vertices, m.vertex_count());
  EXPECT_LT(b.pde_to_scan_max_mm, 1e-3);
}

TEST(FaceMetrics, ASheetOverAHoleShowsInPdeToScanOnly) {
  // Scan with a 20 mm square hole, PDE face the same surface without it.
  const TriangleMesh scan = grid(41, 0.05, 0, 0.01);
  const TriangleMesh full = grid(41, 0.05);
  const PdeSurface pde = as_pde(full, area_weighted_normals(full.vertices, full.triangles));
  MeshBvh scan_bvh(scan.vertices, scan.triangles);
  const BothWays b = distances_both_ways(scan.vertices, all_vertices(scan), scan_bvh, pde);
  EXPECT_LT(b.scan_to_pde_all.max_mm, 1e-3);
  // The hole's centre vertex is 10 mm from its rim (the surface is nearly flat).
  EXPECT_GT(b.pde_to_scan_max_mm, 9.0);
  EXPECT_LT(b.pde_to_scan_max_mm, 11.0);
  // ... at the hole's centre.
  EXPECT_LT(b.pde_to_scan_max_at.head<2>().norm(), 2e-3);
}

TEST(FaceMetrics, AVertexBehindAnotherSheetIsOccluded) {
  TriangleMesh two = grid(11, 0.05, 0);
  const TriangleMesh front = grid(11, 0.02, 0.03);
  const Eigen::Index nv = two.vertices.rows(), nt = two.triangles.rows();
  two.vertices.conservativeResize(nv + front.vertices.rows(), 3);
  two.vertices.bottomRows(front.vertices.rows()) = front.vertices;
  two.triangles.conservativeResize(nt + front.triangles.rows(), 3);
  two.triangles.bottomRows(front.triangles.rows()) = front.triangles.array() + int(nv);
  MeshBvh bvh(two.vertices, two.triangles);
  const std::vector<int> centre = {5 * 11 + 5, 0, int(nv) + 60};  // behind the front sheet; a corner; on it
  const std::vector<char> occ = occluded_from_front(bvh, two.vertices, centre);
  EXPECT_EQ(occ, (std::vector<char>{1, 0, 0}));
}

TEST(FaceMetrics, FoldedTrianglesCountsTheFlippedOne) {
  const TriangleMesh m = grid(5, 0.05);
  const PdeSurface neutral = as_pde(m, area_weighted_normals(m.vertices, m.triangles));
  Expected<int> none = folded_triangles(neutral.mesh, neutral.mesh);
  ASSERT_TRUE(none) << none.status().to_string();
  EXPECT_EQ(*none, 0);
  // Push the centre vertex (2, 2) across its neighbours: every triangle around it that it
  // crosses turns over, the rest do not.
  Mesh posed = neutral.mesh;
  const size_t centre = 2 * 5 + 2;
  posed.positions[3 * centre] += float(0.05);  // one grid step is 0.025 m: past the next column
  Expected<int> some = folded_triangles(neutral.mesh, posed);
  ASSERT_TRUE(some);
  EXPECT_GE(*some, 1);
  EXPECT_LT(*some, 6);
  // A mirrored copy folds every triangle.
  Mesh mirrored = neutral.mesh;
  for (size_t v = 0; v < mirrored.vertex_count(); ++v) mirrored.positions[3 * v] = -mirrored.positions[3 * v];
  Expected<int> all = folded_triangles(neutral.mesh, mirrored);
  ASSERT_TRUE(all);
  EXPECT_EQ(*all, int(neutral.mesh.triangle_count()));
  // Another index buffer is refused.
  Mesh other = neutral.mesh;
  std::swap(other.indices[0], other.indices[1]);
  EXPECT_FALSE(folded_triangles(neutral.mesh, other));
}

TEST(FaceMetrics, PercentileIsNearestRank) {
  EXPECT_EQ(percentile({5, 1, 4, 2, 3}, 0.5), 3);
  EXPECT_EQ(percentile({5, 1, 4, 2, 3}, 1.0), 5);
  EXPECT_EQ(percentile({5, 1, 4, 2, 3}, 0.0), 1);
  EXPECT_TRUE(std::isnan(percentile({}, 0.5)));
}

}  // namespace
}  // namespace pdeface::fit
