// Curve extraction and fitting recover known coefficients exactly.
//
// The synthetic mesh is a grid whose rows lie at the curve heights and whose columns lie at
// the Chebyshev sample positions x_j = -w cos(v_j): every sample ray passes through a grid
// vertex, so the samples are exact points of known cosine series and the fit must return
// those series to rounding.
#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "core/math/fourier_curve.h"
#include "core/surface/tessellate.h"
#include "fit/surface_distance.h"
#include "fit/curve_extraction.h"
#include "fit/fit_model.h"
#include "fit/mesh_bvh.h"

namespace pdeface::fit {
namespace {

constexpr int kCurves = 7, kModes = 4, kSamples = 9;
constexpr double kTop = 0.06, kBottom = -0.06, kHalfWidth = 0.05;

// Known z coefficients of curve i (cosine series, metres).
double z_coefficient(int i, int k) { return k == 0 ? 0.02 - 0.001 * i : 0.004 * std::cos(0.7 * i + k) / (k + 1); }

double curve_z(int i, double v) {
  double z = 0;
  for (int k = 0; k <= kModes; ++k) z += z_coefficient(i, k) * std::cos(k * v);
  return z;
}

FitConfig synthetic_config() {
  FitConfig c;
  c.curves = kCurves;
  c.top = kTop;
  c.bottom = kBottom;
  c.projection = Projection::kPlanar;
  c.half_width_max = kHalfWidth;
  c.width_smoothing = 0;
  c.samples = kSamples;
  c.spacing = SampleSpacing::kChebyshev;
  c.modes = kModes;
  c.closure = Closure::kReflect;
  c.smoothing = 1.0;
  return c;
}

// Grid: an extra column beyond each end and an extra row above and below, so no sample ray
// runs along the mesh border.
TriangleMesh synthetic_mesh(const FitConfig& c, double dz) {
  std::vector<double> xs = {-1.5 * kHalfWidth};
  for (int j = 0; j < kSamples; ++j) xs.push_back(-kHalfWidth * std::cos(std::numbers::pi * j / (kSamples - 1)));
  xs.push_back(1.5 * kHalfWidth);
  std::vector<double> ys = {kTop + 0.01};
  for (int i = 0; i < c.curves; ++i) ys.push_back(c.top - (c.top - c.bottom) * i / (c.curves - 1));
  ys.push_back(kBottom - 0.01);
  const int nx = int(xs.size()), ny = int(ys.size());
  TriangleMesh m;
  m.name = "synthetic";
  m.vertices.resize(nx * ny, 3);
  for (int r = 0; r < ny; ++r) {
    const int i = std::clamp(r - 1, 0, c.curves - 1);
    for (int col = 0; col < nx; ++col) {
      const int j = std::clamp(col - 1, 0, kSamples - 1);
      const double v = std::numbers::pi * j / (kSamples - 1);
      m.vertices.row(r * nx + col) << xs[size_t(col)], ys[size_t(r)], curve_z(i, v) + dz;
    }
  }
  m.triangles.resize(2 * (nx - 1) * (ny - 1), 3);
  int t = 0;
  for (int r = 0; r + 1 < ny; ++r) {
    for (int col = 0; col + 1 < nx; ++col) {
      const int a = r * nx + col, b = a + 1, d = a + nx, e = d + 1;
      m.triangles.row(t++) << a, d, b;
      m.triangles.row(t++) << b, d, e;
    }
  }
  return m;
}

SourceData source_for(const FitConfig& c, const TriangleMesh& mesh) {
  SourceData s;
  s.neutral = mesh;
  s.surface_ids = surface_triangles(mesh, 0, mesh.vertex_count() - 1);
  s.surface_bvh = std::make_unique<MeshBvh>(mesh.vertices, mesh.triangles);
  Expected<CurveSet> curves = extract_curves(*s.surface_bvh, s.surface_ids, c);
  EXPECT_TRUE(curves) << curves.status().to_string();
  s.curves = std::move(*curves);
  s.covered = covered_vertices(s.curves, *s.surface_bvh, s.surface_ids, mesh.triangles, mesh.vertex_count());
  return s;
}

TEST(FitCurves, KnownCoefficientsAreRecovered) {
  const FitConfig c = synthetic_config();
  const SourceData src = source_for(c, synthetic_mesh(c, 0.0));
  Expected<FaceModel> model = fit_face_model(c, src);
  ASSERT_TRUE(model) << model.status().to_string();
  ASSERT_EQ(model->curve_count(), kCurves);
  for (int i = 0; i < kCurves; ++i) {
    const double y = c.top - (c.top - c.bottom) * i / (c.curves - 1);
    for (int k = 0; k <= kModes; ++k) {
      EXPECT_NEAR(model->neutral(i, 3 * k + 0), k == 1 ? -kHalfWidth : 0.0, 1e-12) << "curve " << i << " k " << k;
      EXPECT_NEAR(model->neutral(i, 3 * k + 1), k == 0 ? y : 0.0, 1e-12) << "curve " << i << " k " << k;
      EXPECT_NEAR(model->neutral(i, 3 * k + 2), z_coefficient(i, k), 1e-12) << "curve " << i << " k " << k;
    }
  }
}

TEST(FitCurves, SurfacePassesThroughCurveSamples) {
  const FitConfig c = synthetic_config();
  const SourceData src = source_for(c, synthetic_mesh(c, 0.0));
  for (int i = 0; i < kCurves; ++i) {
    const Eigen::MatrixXd p = curve_positions(src.curves, i, src.neutral.vertices, src.neutral.triangles);
    for (int j = 0; j < kSamples; ++j) {
      EXPECT_NEAR(p(j, 2), curve_z(i, std::numbers::pi * j / (kSamples - 1)), 1e-12);
    }
  }
}

TEST(FitCurves, BarycentricDescriptorOfAShiftIsExact) {
  // The AU mesh is the neutral moved 1 mm toward the viewer: every curve's constant z term
  // changes by exactly 1 mm, nothing else.
  FitConfig c = synthetic_config();
  c.descriptor_threshold_mm = 0.01;
  SourceData src = source_for(c, synthetic_mesh(c, 0.0));
  SourceData::Au au;
  au.name = "AU1";
  au.mesh = synthetic_mesh(c, 0.001);
  src.aus.push_back(std::move(au));
  Expected<FaceModel> model = fit_face_model(c, src);
  ASSERT_TRUE(model) << model.status().to_string();
  ASSERT_EQ(model->descriptors.size(), 1u);
  const Descriptor& d = model->descriptors[0];
  ASSERT_EQ(int(d.rows.size()), kCurves);
  for (int r = 0; r < kCurves; ++r) {
    for (int col = 0; col < d.delta.cols(); ++col) EXPECT_NEAR(d.delta(r, col), col == 2 ? 0.001 : 0.0, 1e-12);
  }
}

TEST(FitCurves, ClosestPointSamplesLieOnTheAuMesh) {
  // Closest-point correspondence (thesis appendix D) with an AU mesh of another topology: the
  // shifted grid with its diagonals flipped. Each AU sample lies on the AU surface, within the
  // shift of its neutral point.
  FitConfig c = synthetic_config();
  c.correspondence = Correspondence::kClosestPoint;
  SourceData src = source_for(c, synthetic_mesh(c, 0.0));
  SourceData::Au au;
  au.name = "AU1";
  au.mesh = synthetic_mesh(c, 0.001);
  for (int t = 0; t < au.mesh.triangle_count(); ++t) std::swap(au.mesh.triangles(t, 1), au.mesh.triangles(t, 2));
  au.same_topology = false;
  const std::vector<Eigen::MatrixXd> samples = au_curve_samples(c, src, au);
  const MeshBvh au_bvh(au.mesh.vertices, au.mesh.triangles);
  for (int i = 0; i < kCurves; ++i) {
    const Eigen::MatrixXd n = curve_positions(src.curves, i, src.neutral.vertices, src.neutral.triangles);
    for (int j = 0; j < kSamples; ++j) {
      const Eigen::Vector3d p = samples[size_t(i)].row(j).transpose();
      EXPECT_LT(au_bvh.closest_point(p).distance, 1e-12);
      EXPECT_LE((p - n.row(j).transpose()).norm(), 0.001 + 1e-12);
    }
  }
  src.aus.push_back(std::move(au));
  Expected<FaceModel> model = fit_face_model(c, src);
  ASSERT_TRUE(model) << model.status().to_string();
  EXPECT_EQ(model->descriptors.size(), 1u);
}

// Largest jump of the u-slope across the seam rows (uniform curve spacing, so equal scales).
double seam_slope_jump(const FaceModel& m) {
  Expected<SurfaceSamples> s = solve_surface(m, m.neutral, {8, 33});
  EXPECT_TRUE(s) << s.status().to_string();
  double worst = 0;
  for (int p = 1; p < m.patch_count(); ++p) {
    for (int c = 0; c < s->cols; ++c) {
      const int row = p * 8;
      worst = std::max(worst, (s->tangent_u.row(row * s->cols + c) - s->tangent_u_above.row((p - 1) * s->cols + c)).norm());
    }
  }
  return worst;
}

TEST(FitCurves, SeamWeightSmoothsPatchJoins) {
  FitConfig c = synthetic_config();
  c.method = FitMethod::kSurface;
  c.surface_iterations = 1;
  const SourceData src = source_for(c, synthetic_mesh(c, 0.0));
  ASSERT_GT(src.covered.size(), 20u);
  Expected<FaceModel> plain = fit_face_model(c, src);
  ASSERT_TRUE(plain) << plain.status().to_string();
  c.surface_seam_weight = 1.0;
  Expected<FaceModel> smooth = fit_face_model(c, src);
  ASSERT_TRUE(smooth) << smooth.status().to_string();
  EXPECT_LT(seam_slope_jump(*smooth), 0.5 * seam_slope_jump(*plain));
}

// Sample fractions (s - left) / (right - left) of curve i.
Eigen::VectorXd sample_fractions(const CurveSet& cs, int i) {
  return (cs.sample_s[size_t(i)].array() - cs.s_left[size_t(i)]) / (cs.s_right[size_t(i)] - cs.s_left[size_t(i)]);
}

TEST(FitCurves, SpacingSmoothingSharesTheSamplesOfNeighbouringCurves) {
  // A ridge on the middle curve's row only (a "nose" the others do not cross): spaced by arc
  // length, its samples crowd onto the ridge and leave the neighbours' apart, which shears
  // the sheet between them; with spacing_smoothing the curves share one spacing.
  FitConfig c = synthetic_config();
  c.spacing = SampleSpacing::kArclength;
  TriangleMesh mesh = synthetic_mesh(c, 0.0);
  const int middle_row = 1 + kCurves / 2, nx = kSamples + 2;
  for (int col = 3; col < nx - 3; ++col) mesh.vertices(middle_row * nx + col, 2) += 0.03;
  const SourceData per_curve = source_for(c, mesh);
  const Eigen::VectorXd f_mid = sample_fractions(per_curve.curves, kCurves / 2);
  const Eigen::VectorXd f_top = sample_fractions(per_curve.curves, 0);
  EXPECT_GT((f_mid - f_top).cwiseAbs().maxCoeff(), 0.02) << "the ridge should move the middle curve's samples";

  c.spacing_smoothing = 1e3;  // wide: one spacing for every curve
  const SourceData shared = source_for(c, mesh);
  for (int i = 1; i < kCurves; ++i) {
    EXPECT_LT((sample_fractions(shared.curves, i) - sample_fractions(shared.curves, 0)).cwiseAbs().maxCoeff(), 1e-6)
        << "curve " << i;
  }
  const Eigen::VectorXd f = sample_fractions(shared.curves, 0);
  for (int j = 1; j < f.size(); ++j) EXPECT_GT(f[j], f[j - 1]) << "samples stay in order";
  EXPECT_EQ(f[0], 0.0);
  EXPECT_EQ(f[f.size() - 1], 1.0);

  c.spacing_smoothing = 1.0;  // narrow: the middle curve is still the most crowded, but less so
  const SourceData local = source_for(c, mesh);
  const double jump_local = (sample_fractions(local.curves, kCurves / 2) - sample_fractions(local.curves, kCurves / 2 - 1))
                                .cwiseAbs().maxCoeff();
  const double jump_per_curve = (f_mid - sample_fractions(per_curve.curves, kCurves / 2 - 1)).cwiseAbs().maxCoeff();
  EXPECT_LT(jump_local, 0.7 * jump_per_curve);
}

TEST(FitCurves, ClosestPointFindsNearestSurfacePoint) {
  Eigen::MatrixX3d v(3, 3);
  v << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  Eigen::MatrixX3i t(1, 3);
  t << 0, 1, 2;
  const MeshBvh bvh(v, t);
  const SurfaceHit h = bvh.closest_point(Eigen::Vector3d(0.25, 0.25, 2.0));
  ASSERT_TRUE(h.valid());
  EXPECT_NEAR(h.distance, 2.0, 1e-15);
  EXPECT_NEAR((h.point - Eigen::Vector3d(0.25, 0.25, 0)).norm(), 0.0, 1e-15);
  const SurfaceHit r = bvh.raycast(Eigen::Vector3d(0.2, 0.3, 1.0), Eigen::Vector3d(0, 0, -1));
  ASSERT_TRUE(r.valid());
  EXPECT_NEAR(r.distance, 1.0, 1e-15);
}

// descriptor_rounding "smooth": a slowly rising run of values (a descriptor coefficient over
// neighbouring curves, in steps) rounds within one step of each value, and its errors bend
// far less from value to value than nearest rounding's, which jump by up to a step.
TEST(SmoothRound, ErrorsStayWithinAStepAndBendLessThanNearestRounding) {
  std::vector<double> x;
  for (int i = 0; i < 40; ++i) x.push_back(0.23 * i + 0.1 * std::sin(0.3 * i));
  const std::vector<double> q = smooth_round(x);
  ASSERT_EQ(q.size(), x.size());
  auto bend = [&](const std::vector<double>& r) {
    double sum = 0;
    for (size_t i = 1; i + 1 < x.size(); ++i) {
      const double d2 = (r[i - 1] - x[i - 1]) - 2 * (r[i] - x[i]) + (r[i + 1] - x[i + 1]);
      sum += d2 * d2;
    }
    return sum;
  };
  std::vector<double> nearest;
  for (double v : x) nearest.push_back(std::round(v));
  for (size_t i = 0; i < x.size(); ++i) {
    EXPECT_EQ(q[i], std::round(q[i]));
    EXPECT_LT(std::abs(q[i] - x[i]), 1.0);
  }
  EXPECT_LT(bend(q), 0.5 * bend(nearest)) << bend(q) << " against " << bend(nearest);
  // Values already on the steps stay there.
  EXPECT_EQ(smooth_round({1, 2, 3, 5, 8}), (std::vector<double>{1, 2, 3, 5, 8}));
}

}  // namespace
}  // namespace pdeface::fit
