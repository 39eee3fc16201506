#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "core/math/fourier_curve.h"

namespace pdeface {
namespace {

constexpr double kPi = std::numbers::pi;

// Samples a curve given its coefficients, fits it, and expects the same coefficients back.
void expect_recovered(Closure closure, int modes, int samples) {
  const int k = coefficient_count(closure, modes);
  Eigen::RowVectorXd truth = Eigen::RowVectorXd::Random(3 * k);
  Eigen::MatrixXd s(samples, 3);
  for (int j = 0; j < samples; ++j) {
    const double v = closure == Closure::kReflect ? kPi * j / (samples - 1) : 2 * kPi * j / samples;
    s.row(j) = evaluate_fourier_curve(truth, 3, closure, modes, v).transpose();
  }
  auto fit = fit_fourier_curve(s, closure, modes);
  ASSERT_TRUE(fit.has_value()) << fit.status().to_string();
  EXPECT_LT((*fit - truth).cwiseAbs().maxCoeff(), 1e-12) << closure_name(closure) << " N=" << modes;
}

TEST(FourierCurve, FitRecoversKnownCoefficients) {
  for (int modes : {0, 1, 3, 5, 12}) {
    expect_recovered(Closure::kReflect, modes, 37);
    expect_recovered(Closure::kPeriodic, modes, 4 * modes + 3);
  }
}

TEST(FourierCurve, ReflectClosureIsSymmetric) {
  Eigen::RowVectorXd row = Eigen::RowVectorXd::Random(3 * 6);
  for (double v : {0.1, 0.7, 2.0, 3.0}) {
    const Eigen::VectorXd a = evaluate_fourier_curve(row, 3, Closure::kReflect, 5, v);
    const Eigen::VectorXd b = evaluate_fourier_curve(row, 3, Closure::kReflect, 5, 2 * kPi - v);
    EXPECT_LT((a - b).norm(), 1e-12);
  }
}

TEST(FourierCurve, DerivativesMatchFiniteDifferences) {
  for (Closure closure : {Closure::kReflect, Closure::kPeriodic}) {
    const int k = coefficient_count(closure, 5);
    Eigen::RowVectorXd row = Eigen::RowVectorXd::Random(2 * k);
    const double h = 1e-5;
    for (double v : {0.3, 1.1, 2.9}) {
      const Eigen::VectorXd d1 = evaluate_fourier_curve(row, 2, closure, 5, v, 1);
      const Eigen::VectorXd d2 = evaluate_fourier_curve(row, 2, closure, 5, v, 2);
      const Eigen::VectorXd p = evaluate_fourier_curve(row, 2, closure, 5, v + h);
      const Eigen::VectorXd m = evaluate_fourier_curve(row, 2, closure, 5, v - h);
      const Eigen::VectorXd c = evaluate_fourier_curve(row, 2, closure, 5, v);
      EXPECT_LT((d1 - (p - m) / (2 * h)).norm(), 1e-7);
      EXPECT_LT((d2 - (p - 2 * c + m) / (h * h)).norm(), 1e-3);
    }
  }
}

TEST(FourierCurve, RejectsTooFewOrNonFiniteSamples) {
  Eigen::MatrixXd few = Eigen::MatrixXd::Random(4, 3);
  EXPECT_FALSE(fit_fourier_curve(few, Closure::kReflect, 5).has_value());
  Eigen::MatrixXd bad = Eigen::MatrixXd::Random(37, 3);
  bad(5, 1) = std::nan("");
  auto r = fit_fourier_curve(bad, Closure::kReflect, 5);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.status().field(), "samples");
}

}  // namespace
}  // namespace pdeface
