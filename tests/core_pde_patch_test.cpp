#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "core/math/pde_patch.h"

namespace pdeface {
namespace {

constexpr double kPi = std::numbers::pi;

struct Case {
  double smoothing;
  int modes;
  Closure closure;
};

const Case kCases[] = {{0.1, 5, Closure::kReflect}, {1.0, 5, Closure::kReflect}, {2.5, 8, Closure::kReflect},
                       {1.0, 4, Closure::kPeriodic}, {6.0, 3, Closure::kPeriodic}};

Eigen::MatrixXd random_conditions(const Case& c, int dims) {
  return Eigen::MatrixXd::Random(4, dims * coefficient_count(c.closure, c.modes));
}

TEST(PdePatch, PassesThroughItsFourCurvesAtTheKnots) {
  for (const Case& c : kCases) {
    auto solver = PatchSolver::create(c.smoothing, c.modes, c.closure);
    ASSERT_TRUE(solver.has_value());
    const Eigen::MatrixXd conds = random_conditions(c, 3);
    for (int j = 0; j < 4; ++j) {
      for (double v : {0.0, 0.4, 1.7, 3.1}) {
        const Eigen::VectorXd x = solver->evaluate(conds, 3, kPositionKnots[size_t(j)], v);
        const Eigen::VectorXd curve = evaluate_fourier_curve(conds.row(j), 3, c.closure, c.modes, v);
        EXPECT_LT((x - curve).cwiseAbs().maxCoeff(), 1e-12) << "a=" << c.smoothing << " knot " << j;
      }
    }
  }
}

// (d2/du2 + a^2 d2/dv2)^2 X by a 13-point finite-difference stencil (two 5-point Laplacians).
double residual_ratio(const PatchSolver& s, const Eigen::MatrixXd& conds, double u, double v) {
  const double a = s.smoothing(), h = 1e-3;
  auto x = [&](double uu, double vv) { return s.evaluate(conds, 3, uu, vv); };
  auto lap = [&](double uu, double vv) {
    return Eigen::VectorXd((x(uu + h, vv) - 2 * x(uu, vv) + x(uu - h, vv)) / (h * h) +
                           a * a * (x(uu, vv + h) - 2 * x(uu, vv) + x(uu, vv - h)) / (h * h));
  };
  const Eigen::VectorXd r = (lap(u + h, v) - 2 * lap(u, v) + lap(u - h, v)) / (h * h) +
                            a * a * (lap(u, v + h) - 2 * lap(u, v) + lap(u, v - h)) / (h * h);
  // Scale: the size of the fourth u-derivative alone, which the residual must cancel.
  const Eigen::VectorXd xuuuu = s.evaluate(conds, 3, u, v, 4, 0);
  return r.norm() / std::max(1e-30, xuuuu.norm());
}

TEST(PdePatch, SatisfiesTheBiharmonicEquationInside) {
  for (const Case& c : kCases) {
    auto solver = PatchSolver::create(c.smoothing, c.modes, c.closure);
    ASSERT_TRUE(solver.has_value());
    const Eigen::MatrixXd conds = random_conditions(c, 3);
    for (double u : {0.2, 0.5, 0.83}) {
      for (double v : {0.5, 2.0}) EXPECT_LT(residual_ratio(*solver, conds, u, v), 2e-3) << "a=" << c.smoothing;
    }
  }
}

TEST(PdePatch, AnalyticDerivativesMatchFiniteDifferences) {
  const Case c{1.3, 5, Closure::kReflect};
  auto solver = PatchSolver::create(c.smoothing, c.modes, c.closure);
  const Eigen::MatrixXd conds = random_conditions(c, 3);
  const double h = 1e-6;
  for (double u : {0.1, 0.5, 0.9}) {
    for (double v : {0.3, 1.5}) {
      const Eigen::VectorXd xu = solver->evaluate(conds, 3, u, v, 1, 0);
      const Eigen::VectorXd xv = solver->evaluate(conds, 3, u, v, 0, 1);
      const Eigen::VectorXd fu = (solver->evaluate(conds, 3, u + h, v) - solver->evaluate(conds, 3, u - h, v)) / (2 * h);
      const Eigen::VectorXd fv = (solver->evaluate(conds, 3, u, v + h) - solver->evaluate(conds, 3, u, v - h)) / (2 * h);
      EXPECT_LT((xu - fu).norm(), 1e-6 * (1 + xu.norm()));
      EXPECT_LT((xv - fv).norm(), 1e-6 * (1 + xv.norm()));
    }
  }
}

TEST(PdePatch, DerivativeFormMeetsPositionsAndDerivatives) {
  auto solver = PatchSolver::create(1.0, 5, Closure::kReflect, BoundaryForm::kPositionsAndDerivatives);
  ASSERT_TRUE(solver.has_value());
  const Eigen::MatrixXd conds = Eigen::MatrixXd::Random(4, 3 * 6);
  for (double v : {0.2, 1.9}) {
    auto curve = [&](int j, int order) { return evaluate_fourier_curve(conds.row(j), 3, Closure::kReflect, 5, v, order); };
    EXPECT_LT((solver->evaluate(conds, 3, 0.0, v) - curve(0, 0)).norm(), 1e-12);
    EXPECT_LT((solver->evaluate(conds, 3, 1.0, v) - curve(1, 0)).norm(), 1e-12);
    EXPECT_LT((solver->evaluate(conds, 3, 0.0, v, 1) - curve(2, 0)).norm(), 1e-11);
    EXPECT_LT((solver->evaluate(conds, 3, 1.0, v, 1) - curve(3, 0)).norm(), 1e-11);
  }
}

TEST(PdePatch, RemainderMakesSampledBoundaryDataExact) {
  // Sampled boundary data that a 3-mode series cannot represent: the remainder term restores
  // the samples exactly at every knot.
  const int modes = 3, samples = 25;
  auto solver = PatchSolver::create(1.0, modes, Closure::kReflect);
  Eigen::MatrixXd data[4];
  Eigen::MatrixXd conds(4, 3 * (modes + 1));
  for (int j = 0; j < 4; ++j) {
    data[j].resize(samples, 3);
    for (int s = 0; s < samples; ++s) {
      const double v = kPi * s / (samples - 1);
      data[j].row(s) << std::cos(v), 0.3 * j, std::abs(std::sin(3 * v)) + 0.1 * j;
    }
    conds.row(j) = *fit_fourier_curve(data[j], Closure::kReflect, modes);
  }
  const Remainder remainder(1.0 * (modes + 1), BoundaryForm::kFourPositions);
  double worst_plain = 0, worst_corrected = 0;
  for (int s = 0; s < samples; ++s) {
    const double v = kPi * s / (samples - 1);
    Eigen::MatrixXd residuals(4, 3);
    for (int j = 0; j < 4; ++j) {
      residuals.row(j) = data[j].row(s) - evaluate_fourier_curve(conds.row(j), 3, Closure::kReflect, modes, v).transpose();
    }
    for (int j = 0; j < 4; ++j) {
      const double u = kPositionKnots[size_t(j)];
      const Eigen::VectorXd plain = solver->evaluate(conds, 3, u, v);
      const Eigen::VectorXd corrected = plain + remainder.evaluate(residuals, u);
      worst_plain = std::max(worst_plain, (plain - data[j].row(s).transpose()).norm());
      worst_corrected = std::max(worst_corrected, (corrected - data[j].row(s).transpose()).norm());
    }
  }
  EXPECT_GT(worst_plain, 1e-3);  // the truncated series really misses the data
  EXPECT_LT(worst_corrected, 1e-12);
}

TEST(PdePatch, RejectsSmoothingOutsideItsRange) {
  for (double a : {0.0, -1.0, 100.0, std::nan("")}) {
    auto s = PatchSolver::create(a, 5, Closure::kReflect);
    ASSERT_FALSE(s.has_value());
    EXPECT_EQ(s.status().field(), "smoothing");
  }
}

}  // namespace
}  // namespace pdeface
