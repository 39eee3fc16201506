// The surface fit's two ways of fitting an action unit and its fairness across the face
// (fit/surface_fit.h), on the bundled ict-hifi's layout: a change from a base is the same fit
// as the whole one when only the data, curve and ridge terms hold (those are taken against the
// base's own points), and the fairness across the face lowers the curves' bending along v.
#include <random>
#include <vector>

#include <Eigen/Geometry>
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

// The model's own curves at the fitter's curve-sample parameters (v_s = pi s / (S - 1)).
std::vector<Eigen::MatrixXd> curve_samples_of(const FaceModel& model, const Eigen::MatrixXd& m, int samples) {
  std::vector<Eigen::MatrixXd> out;
  Eigen::VectorXd phi(model.coefficient_count());
  for (int c = 0; c < model.curve_count(); ++c) {
    Eigen::MatrixXd s = Eigen::MatrixXd::Zero(samples, 3);
    for (int j = 0; j < samples; ++j) {
      fourier_basis(model.closure, model.modes, 3.141592653589793 * j / (samples - 1), 0, phi);
      for (int k = 0; k < model.coefficient_count(); ++k) {
        for (int d = 0; d < 3; ++d) s(j, d) += phi[k] * m(c, 3 * k + d);
      }
    }
    out.push_back(s);
  }
  return out;
}

// Data on the model's own surface, each point dragged 1.5 mm along the surface in bands down
// the face (as closest-point parameters slide): the plain fit bends the sheet to follow the
// drag, the fit along the normals (tangential weight 0) stays on the surface.
TEST(SurfaceFit, AlongTheNormalsTheDataDoNotDragTheSheet) {
  Problem p = problem();
  const FaceModel& model = p.model;
  Expected<SurfaceFitter> f = SurfaceFitter::create(model, p.params, Problem::kSamples, 0.1, 1e-6);
  ASSERT_TRUE(f) << f.status().to_string();
  const Eigen::MatrixX3d truth = f->surface_points(model.neutral);
  // Normals and the drag direction from the surface's own tangents (finite differences).
  const double e = 1e-5;
  std::vector<SurfaceParameter> pu = p.params, pv = p.params;
  for (size_t i = 0; i < pu.size(); ++i) {
    pu[i].U = std::min(pu[i].U + e, model.patch_count() - 1e-9);
    pv[i].v += e;
  }
  const Eigen::MatrixX3d xu = (SurfaceFitter::create(model, pu, Problem::kSamples, 0.1, 1e-6)->surface_points(model.neutral) - truth);
  const Eigen::MatrixX3d xv = (SurfaceFitter::create(model, pv, Problem::kSamples, 0.1, 1e-6)->surface_points(model.neutral) - truth);
  Eigen::MatrixX3d normals(truth.rows(), 3), data(truth.rows(), 3);
  for (Eigen::Index i = 0; i < truth.rows(); ++i) {
    const Eigen::Vector3d tu = xu.row(i).transpose().normalized(), tv = xv.row(i).transpose().normalized();
    normals.row(i) = tu.cross(tv).normalized().transpose();
    const double band = std::sin(12.0 * p.params[size_t(i)].U) > 0 ? 1.0 : -1.0;
    data.row(i) = truth.row(i) + 1.5e-3 * band * tu.transpose();
  }
  const std::vector<Eigen::MatrixXd> samples = curve_samples_of(model, model.neutral, Problem::kSamples);
  auto off_surface_mm = [&](const Eigen::MatrixXd& m) {
    const Eigen::MatrixX3d x = f->surface_points(m);
    double sum = 0;
    for (Eigen::Index i = 0; i < x.rows(); ++i) sum += std::abs((x.row(i) - truth.row(i)).dot(normals.row(i)));
    return 1e3 * sum / double(x.rows());
  };
  const Eigen::MatrixXd plain = f->solve(data, samples, model.neutral);
  const Eigen::MatrixXd along = f->solve_along_normals(data, normals, samples, model.neutral, 3, 0.0);
  const double plain_mm = off_surface_mm(plain), along_mm = off_surface_mm(along);
  std::printf("mean distance off the surface along its normals: plain %.4f mm, along the normals %.4f mm\n", plain_mm,
              along_mm);
  EXPECT_LT(along_mm, 0.5 * plain_mm);
  // Tangential weight 1 is the plain fit, and 0 rounds too.
  EXPECT_LT((f->solve_along_normals(data, normals, samples, model.neutral, 2, 1.0) - plain).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(f->solve_along_normals(data, normals, samples, model.neutral, 0, 0.0), plain);
}

// The pointwise fairness: zero weights change nothing; weights at the data points lower the
// surface's bending down the face there (second differences in U, finite differences).
TEST(SurfaceFit, PointFairnessLowersTheBendingWhereItIsAsked) {
  const Problem p = problem();
  const FaceModel& model = p.model;
  std::vector<double> heights;
  for (int c = 0; c < model.curve_count(); ++c) heights.push_back(0.1 - 0.2 * c / (model.curve_count() - 1));
  const Eigen::MatrixXd initial = Eigen::MatrixXd::Zero(model.neutral.rows(), model.neutral.cols());
  auto fit = [&](double w) {
    Expected<SurfaceFitter> f = SurfaceFitter::create(model, p.params, Problem::kSamples, 0.1, 1e-6, 0, heights, 0, 0,
                                                      0, {}, std::vector<double>(p.params.size(), w));
    EXPECT_TRUE(f) << f.status().to_string();
    return f->solve(p.points, p.samples, initial);
  };
  Expected<SurfaceFitter> plain = SurfaceFitter::create(model, p.params, Problem::kSamples, 0.1, 1e-6, 0, heights);
  const Eigen::MatrixXd none = plain->solve(p.points, p.samples, initial);
  EXPECT_LT((fit(0.0) - none).cwiseAbs().maxCoeff(), 1e-12);
  // Second differences of the surface at the data's parameters, 1e-3 of a patch apart.
  std::vector<SurfaceParameter> lo = p.params, hi = p.params;
  for (size_t i = 0; i < lo.size(); ++i) {
    lo[i].U = std::clamp(lo[i].U, 2e-3, model.patch_count() - 2e-3) - 1e-3;
    hi[i].U = lo[i].U + 2e-3;
    lo[i].patch = hi[i].patch = int(std::floor(lo[i].U + 1e-3));
  }
  auto bending = [&](const Eigen::MatrixXd& m) {
    std::vector<SurfaceParameter> mid = lo;
    for (size_t i = 0; i < mid.size(); ++i) mid[i].U += 1e-3;
    const Eigen::MatrixX3d a = SurfaceFitter::create(model, lo, Problem::kSamples, 0.1, 1e-6)->surface_points(m);
    const Eigen::MatrixX3d b = SurfaceFitter::create(model, mid, Problem::kSamples, 0.1, 1e-6)->surface_points(m);
    const Eigen::MatrixX3d c = SurfaceFitter::create(model, hi, Problem::kSamples, 0.1, 1e-6)->surface_points(m);
    return (a - 2 * b + c).squaredNorm();
  };
  const double before = bending(none), after = bending(fit(1e-9));
  std::printf("bending down the face at the points: %.4g without, %.4g with point fairness 1e-9\n", before, after);
  EXPECT_LT(after, 0.5 * before);
}

// A data point of weight 0 is one the fit does not have.
TEST(SurfaceFit, APointOfWeightZeroIsNotInTheFit) {
  const Problem p = problem();
  std::vector<double> weights(p.params.size(), 1.0);
  for (size_t i = 0; i < 500; ++i) weights[i] = 0.0;
  const Eigen::MatrixXd initial = Eigen::MatrixXd::Zero(p.model.neutral.rows(), p.model.neutral.cols());
  Expected<SurfaceFitter> weighed =
      SurfaceFitter::create(p.model, p.params, Problem::kSamples, 0.1, 1e-6, 0, {}, 0, 0, 0, weights);
  ASSERT_TRUE(weighed) << weighed.status().to_string();
  const std::vector<SurfaceParameter> rest(p.params.begin() + 500, p.params.end());
  Expected<SurfaceFitter> without = SurfaceFitter::create(p.model, rest, Problem::kSamples, 0.1, 1e-6);
  const Eigen::MatrixXd a = weighed->solve(p.points, p.samples, initial);
  const Eigen::MatrixXd b = without->solve(p.points.bottomRows(p.points.rows() - 500), p.samples, initial);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9 * b.cwiseAbs().maxCoeff());
  // One weight per point, or the error names the field.
  weights.pop_back();
  Expected<SurfaceFitter> bad = SurfaceFitter::create(p.model, p.params, Problem::kSamples, 0.1, 1e-6, 0, {}, 0, 0, 0, weights);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.status().field(), "point_weights");
}

}  // namespace
}  // namespace pdeface::fit
