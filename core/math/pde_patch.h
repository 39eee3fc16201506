// Bloor-Wilson PDE patches: closed-form solutions of (d2/du2 + a^2 d2/dv2)^2 X = 0 on
// u in [0, 1] (docs/method.md section 1, thesis eq. 3.12-3.28).
//
// Mode by mode the solution is A_n(u) cos(nv) + B_n(u) sin(nv) with
//   A_0(u) = cubic in u,  A_n(u) = (a1 + a3 u) e^{an(u-1)} + (a2 + a4 u) e^{-anu}   (n >= 1),
// the exponentials scaled so that none exceeds 1 on [0, 1]. Four boundary conditions fix the
// four unknowns; the 4x4 system depends only on (n, a) and the boundary form, so it is
// inverted once (in extended precision) and a solution is a weighted sum of the conditions:
//   A_n(u) = sum_j w_j(n, u) c_j.
// Linearity in the boundary data is what the fast path and the blendshape rigs rely on.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "core/math/fourier_curve.h"
#include "core/base/status.h"

namespace pdeface {

enum class BoundaryForm {
  // X at u = 0, 1/3, 2/3, 1 (four positional curves; the form the face uses, thesis 3.25-3.28).
  kFourPositions,
  // X(0), X(1), X_u(0), X_u(1) (two positions and two derivatives, thesis 3.13-3.16).
  kPositionsAndDerivatives,
};

// Knot parameters of the kFourPositions form.
inline constexpr std::array<double, 4> kPositionKnots = {0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0};

// Valid smoothing parameters a. Below the lower bound the exponential basis degenerates to
// the cubic; above the upper bound the four-knot solution of the highest modes overshoots
// between knots by factors of e^{a n / 3} and the inversion loses precision.
inline constexpr double kMinSmoothing = 0.05;
inline constexpr double kMaxSmoothing = 8.0;

// One mode's 4x4 system, inverted: lambda = a * n (lambda = 0 selects the cubic of mode 0).
class ModeSystem {
 public:
  ModeSystem(double lambda, BoundaryForm form);
  // Weights w_j such that the mode's u-function (its `order`-th u-derivative, order 0..4) at u
  // equals sum_j w_j * condition_j, for the conditions in the order BoundaryForm lists them.
  std::array<double, 4> weights(double u, int order) const;
  double lambda() const { return lambda_; }

 private:
  double lambda_;
  // coefficients = inverse_ * conditions; kept in extended precision because its entries grow
  // like 1/lambda^3 for small lambda and cancel when weights are formed.
  Eigen::Matrix<long double, 4, 4> inverse_;
};

// All modes of a patch for a given smoothing a, N modes and closure.
class PatchSolver {
 public:
  static Expected<PatchSolver> create(double smoothing, int modes, Closure closure,
                                      BoundaryForm form = BoundaryForm::kFourPositions);

  double smoothing() const { return smoothing_; }
  int modes() const { return modes_; }
  Closure closure() const { return closure_; }
  BoundaryForm form() const { return form_; }
  int coefficient_count() const;

  // Weights of the four conditions for mode n at u (order-th u-derivative).
  std::array<double, 4> weights(int n, double u, int order = 0) const {
    return systems_[static_cast<size_t>(n)].weights(u, order);
  }

  // The patch's u-function coefficients at u: given the four condition rows (4 x D*K, the
  // layout of fourier_curve.h), returns the 1 x D*K row of A_n(u) / B_n(u) (or their
  // u_order-th derivative). Evaluating that row as a Fourier curve gives X(u, v).
  Eigen::RowVectorXd coefficients_at(const Eigen::Ref<const Eigen::MatrixXd>& conditions, int dims, double u,
                                     int u_order = 0) const;

  // X, or a mixed derivative d^{u_order+v_order} X / du^{u_order} dv^{v_order} (v_order <= 2),
  // at (u, v): D values.
  Eigen::VectorXd evaluate(const Eigen::Ref<const Eigen::MatrixXd>& conditions, int dims, double u, double v,
                           int u_order = 0, int v_order = 0) const;

 private:
  PatchSolver(double smoothing, int modes, Closure closure, BoundaryForm form);
  double smoothing_;
  int modes_;
  Closure closure_;
  BoundaryForm form_;
  std::vector<ModeSystem> systems_;  // index n = 0..modes
};

// The remainder (corrector) term of thesis eq. 3.23,
//   R(u, v) = (r1 + r2 u) e^{w u} + (r3 + r4 u) e^{-w u},
// which makes a finite-mode solution meet sampled boundary data exactly: given, at one v, the
// four boundary residuals (sampled data minus the Fourier series, in the condition order of
// `form`; D columns), returns R or its order-th u-derivative at u. w is usually a (N + 1).
class Remainder {
 public:
  Remainder(double w, BoundaryForm form) : system_(w, form) {}
  Eigen::VectorXd evaluate(const Eigen::Ref<const Eigen::MatrixXd>& residuals, double u, int order = 0) const;

 private:
  ModeSystem system_;
};

}  // namespace pdeface
