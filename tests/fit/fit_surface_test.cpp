// The surface fit's two ways of fitting an action unit and its fairness across the face
// (fit/surface_fit.h), on the bundled ict-hifi's layout: a change from a base is the same fit
// as the whole one when only the data, curve and ridge terms hold (those are taken against the
// base's own points), and the fairness across the face lowers the curves' bending along v.
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/math/fourier_curve.h"
#include "core/formats/model_io.h"
#include "fit/surface_fit.h"

namespace pdeface::fit {
namespace {

struct Problem {
  FaceModel model;
  std::vector<SurfaceParameter> params;
  Eigen::MatrixX3d points;
  std::vector<Eigen::MatrixXd> samples;
  static constexpr int kSamples = 31;
};

// Random parameters over the bundled model's patches, random targets and curve samples (m).
Problem problem() {
  Problem p;
  Expected<FaceModel> m = load_model_file(std::string(PDEFACE_MODELS_DIR) + "/ict-hifi.pdef");
  EXPECT_TRUE(m) << m.status().to_string();
  p.model = *m;
  p.model.splits.clear();  // no openings: every curve sample is a plain row
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(0.0, double(p.model.patch_count()) - 1e-9), v(0.0, 3.14159), x(-0.05, 0.05);
  for (int i = 0; i < 3000; ++i) p.params.push_back({U(rng), v(rng), -1});
  p.points.resize(Eigen::Index(p.params.size()), 3);
  for (Eigen::Index i = 0; i < p.points.rows(); ++i) p.points.row(i) = Eigen::RowVector3d(x(rng), x(rng), x(rng));
  for (int c = 0; c < p.model.curve_count(); ++c) {
    Eigen::MatrixXd s(Problem::kSamples, 3);
    for (Eigen::Index r = 0; r < s.rows(); ++r) s.row(r) = Eigen::RowVector3d(x(rng), x(rng), x(rng));
    p.samples.push_back(s);
  }
  return p;
}

// sum over curves and coefficients of n^4 c^2: the curves' bending along v.
double bending_along_v(const FaceModel& model, const Eigen::MatrixXd& m) {
  double e = 0;
  for (Eigen::Index c = 0; c < m.rows(); ++c) {
    for (int k = 0; k < model.coefficient_count(); ++k) {
      const double n = mode_of_coefficient(model.closure, k);
      for (int d = 0; d < 3; ++d) e += n * n * n * n * m(c, 3 * k + d) * m(c, 3 * k + d);
    }
  }
  return e;
}

TEST(SurfaceFit, AChangeFromABaseIsTheWholeFitWithoutSeamWeldOrFairness) {
  const Problem p = problem();
  Expected<SurfaceFitter> f = SurfaceFitter::create(p.model, p.params, Problem::kSamples, 0.1, 1e-6);
  ASSERT_TRUE(f) << f.status().to_string();
  const Eigen::MatrixXd initial = Eigen::MatrixXd::Zero(p.model.neutral.rows(), p.model.neutral.cols());
  const Eigen::MatrixXd whole = f->solve(p.points, p.samples, initial);
  // The base: the model's own neutral, far from the random data.
  const Eigen::MatrixXd change = f->solve_change(p.points, p.samples, initial, p.model.neutral);
  const double scale = whole.cwiseAbs().maxCoeff();
  EXPECT_LT((change - whole).cwiseAbs().maxCoeff(), 1e-9 * scale) << "the base's points were not taken off";
}

TEST(SurfaceFit, FairnessAcrossTheFaceLowersTheCurvesBendingAlongV) {
  const Problem p = problem();
  const Eigen::MatrixXd initial = Eigen::MatrixXd::Zero(p.model.neutral.rows(), p.model.neutral.cols());
  auto bending = [&](double across) {
    Expected<SurfaceFitter> f = SurfaceFitter::create(p.model, p.params, Problem::kSamples, 0.1, 1e-6, 0, {}, 0, 0, across);
    EXPECT_TRUE(f) << f.status().to_string();
    return bending_along_v(p.model, f->solve(p.points, p.samples, initial));
  };
  const double none = bending(0), light = bending(1e-5), heavy = bending(1e-3);
  std::printf("bending along v: %.4g without, %.4g at 1e-5, %.4g at 1e-3\n", none, light, heavy);
  EXPECT_LT(light, none);
  EXPECT_LT(heavy, 0.5 * light);
}

}  // namespace
}  // namespace pdeface::fit
