// The spline surface form (core/surface/surface_stencil.h): it passes through every curve, it
// is slope-continuous across every curve (where the patch form creases), it reproduces
// quadratics down the face exactly, and the fast path, composition and the file formats hold
// for it as for the patch form.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"
#include "core/surface/surface_stencil.h"
#include "core/surface/tessellate.h"

namespace pdeface {
namespace {

FaceModel as_spline(FaceModel m) {
  m.form = SurfaceForm::kSpline;
  return m;
}

// X (order 0) or X_u of `coeffs` at local u of patch p, v, through the stencil.
Eigen::Vector3d evaluate(const FaceModel& m, const SurfaceStencil& st, const Eigen::MatrixXd& coeffs, int p, double u,
                         double v, int order) {
  const int kc = m.coefficient_count();
  Eigen::VectorXd phi(kc);
  fourier_basis(m.closure, m.modes, v, 0, phi);
  const std::array<int, 4> rows = st.rows(p, u);
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (int k = 0; k < kc; ++k) {
    const std::array<double, 4> w = st.weights(p, mode_of_coefficient(m.closure, k), u, order);
    for (int j = 0; j < 4; ++j) {
      for (int d = 0; d < 3; ++d) x(d) += w[size_t(j)] * phi[k] * coeffs(rows[size_t(j)], k * 3 + d);
    }
  }
  return x;
}

TEST(SplineForm, PassesThroughEveryCurve) {
  for (const FaceModel& m : {as_spline(make_analytic_head_model()), as_spline(make_opening_model())}) {
    auto st = SurfaceStencil::create(m);
    ASSERT_TRUE(st.has_value());
    const Eigen::MatrixXd coeffs = compose(m, {{0, 0.7}});
    const int kc = m.coefficient_count();
    Eigen::VectorXd phi(kc);
    double worst = 0;
    for (int p = 0; p < m.patch_count(); ++p) {
      for (int j = 0; j < 4; ++j) {
        for (double v : {0.3, 1.2, 2.5}) {
          fourier_basis(m.closure, m.modes, v, 0, phi);
          const Eigen::Vector3d got = evaluate(m, *st, coeffs, p, j / 3.0, v, 0);
          for (int d = 0; d < 3; ++d) {
            double want = 0;
            for (int k = 0; k < kc; ++k) want += phi[k] * coeffs(m.patch_curve(p, j), k * 3 + d);
            worst = std::max(worst, std::abs(got(d) - want));
          }
        }
      }
    }
    EXPECT_LT(worst, 1e-12) << m.id;
  }
}

// X_u just above and just below every curve of a chain agree for the spline form; the patch
// form's seams (every third curve) do not, on the same coefficients.
TEST(SplineForm, SlopeIsContinuousAcrossEveryCurve) {
  const FaceModel patches = make_analytic_head_model(8, 41);
  const FaceModel spline = as_spline(patches);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 1e-3);
  Eigen::MatrixXd coeffs = patches.neutral;
  for (Eigen::Index i = 0; i < coeffs.size(); ++i) coeffs.data()[i] += noise(rng);
  auto jump = [&](const FaceModel& m) {
    auto st = SurfaceStencil::create(m);
    EXPECT_TRUE(st.has_value());
    double worst = 0, scale = 0;
    for (int p = 0; p < m.patch_count(); ++p) {
      for (int j = 1; j <= 3; ++j) {  // curves 3p + 1, 3p + 2 inside, 3p + 3 the seam with p + 1
        if (j == 3 && p + 1 == m.patch_count()) continue;
        for (double v : {0.4, 1.1, 1.9, 2.7}) {
          const Eigen::Vector3d below_curve = evaluate(m, *st, coeffs, p, j / 3.0 - 1e-9, v, 1);
          const Eigen::Vector3d above_next =
              j == 3 ? evaluate(m, *st, coeffs, p + 1, 0.0, v, 1) : evaluate(m, *st, coeffs, p, j / 3.0 + 1e-9, v, 1);
          worst = std::max(worst, (below_curve - above_next).norm());
          scale = std::max(scale, below_curve.norm());
        }
      }
    }
    return worst / scale;
  };
  EXPECT_LT(jump(spline), 1e-6);
  EXPECT_GT(jump(patches), 1e-2);
}

// Mode 0 of a chain whose curves lie on a quadratic in the curve index q(c) is that quadratic
// everywhere, the chain's ends included (central and one-sided differences are exact for it).
TEST(SplineForm, ReproducesQuadraticsDownTheFace) {
  FaceModel m = as_spline(make_analytic_head_model());
  m.descriptors.clear();
  m.neutral.setZero();
  auto q = [](double c) { return 0.01 + 0.002 * c - 0.0003 * c * c; };
  for (int c = 0; c < m.curve_count(); ++c) m.neutral(c, 2) = q(c);  // mode 0 of z
  auto st = SurfaceStencil::create(m);
  ASSERT_TRUE(st.has_value());
  Eigen::VectorXd phi(m.coefficient_count());
  fourier_basis(m.closure, m.modes, 1.0, 0, phi);
  double worst = 0;
  for (int p = 0; p < m.patch_count(); ++p) {
    for (int i = 0; i <= 24; ++i) {
      const double u = i / 24.0;
      const Eigen::Vector3d x = evaluate(m, *st, m.neutral, p, u, 1.0, 0);
      worst = std::max(worst, std::abs(x(2) - phi[0] * q(3 * p + 3 * u)));
    }
  }
  // The basis of mode 0 is the cubic, so the only error is rounding.
  EXPECT_LT(worst, 1e-12);
}

TEST(SplineForm, FastPathEqualsDirectSolveAndIsLinear) {
  for (const FaceModel& m : {as_spline(make_analytic_head_model()), as_spline(make_opening_model())}) {
    const Resolution res{6, 33};
    auto basis = FaceBasis::create(m, res);
    ASSERT_TRUE(basis.has_value()) << basis.status().to_string();
    const DescriptorWeights weights = {{0, 0.8}, {2, 0.3}, {int(m.descriptors.size()) - 1, 0.45}};
    const SurfaceSamples fast = basis->evaluate(weights);
    auto direct = solve_surface(m, compose(m, weights), res);
    ASSERT_TRUE(direct.has_value());
    EXPECT_LT((fast.position - direct->position).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((fast.tangent_u - direct->tangent_u).cwiseAbs().maxCoeff(), 1e-10);
    // The grid's shared rows: X_u of the patch above equals the patch below's, and the mesh's
    // seams do not crease.
    const std::vector<double> creases = seam_crease_degrees(*direct, res.u_per_patch);
    ASSERT_FALSE(creases.empty());
    for (double a : creases) EXPECT_LT(a, 1e-4) << m.id;
    auto half = solve_surface(m, compose(m, {{0, 0.5}}), res);
    auto one = solve_surface(m, compose(m, {{0, 1.0}}), res);
    auto base = solve_surface(m, m.neutral, res);
    EXPECT_LT(((half->position - base->position) * 2 - (one->position - base->position)).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(SplineForm, FilesSayTheFormAsVersion4) {
  const FaceModel m = as_spline(make_opening_model());
  for (CoefficientEncoding enc : {CoefficientEncoding::kFloat64, CoefficientEncoding::kQ16}) {
    auto bytes = save_pdef(m, {enc, true});
    ASSERT_TRUE(bytes.has_value()) << bytes.status().to_string();
    EXPECT_EQ(uint8_t((*bytes)[4]), kPdefVersion4);
    auto back = load_pdef(*bytes);
    ASSERT_TRUE(back.has_value()) << back.status().to_string();
    EXPECT_EQ(back->form, SurfaceForm::kSpline);
    EXPECT_EQ(*save_pdef(*back, {enc, true}), *save_pdef(*load_pdef(*save_pdef(*back, {enc, true})), {enc, true}));
  }
  auto json = save_model_json(m);
  ASSERT_TRUE(json.has_value());
  EXPECT_NE(json->find("\"surface_form\": \"spline\""), std::string::npos);
  auto back = load_model_json(*json);
  ASSERT_TRUE(back.has_value()) << back.status().to_string();
  EXPECT_EQ(back->form, SurfaceForm::kSpline);
  // A patch-form model keeps its version and has no surface_form key.
  auto plain = save_model_json(make_opening_model());
  EXPECT_EQ(plain->find("surface_form"), std::string::npos);
  EXPECT_NE(uint8_t((*save_pdef(make_opening_model()))[4]), kPdefVersion4);
  // Bad values name the field.
  std::string bad = *json;
  bad.replace(bad.find("\"spline\""), 8, "\"bezier\"");
  auto refused = load_model_json(bad);
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.status().field(), "surface_form");
}

}  // namespace
}  // namespace pdeface
