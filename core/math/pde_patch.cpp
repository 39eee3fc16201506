#include "core/math/pde_patch.h"

#include <cmath>
#include <string>

#include <Eigen/LU>

namespace pdeface {

namespace {

using Matrix4ld = Eigen::Matrix<long double, 4, 4>;

// Basis of the mode's u-function, scaled so every function is at most 1 on [0, 1]:
//   lambda > 0:  e^{l(u-1)}, e^{-lu}, u e^{l(u-1)}, u e^{-lu}
//   lambda = 0:  1, u, u^2, u^3
template <typename T>
T basis_value(T lambda, int j, T u, int order) {
  if (lambda == 0) {
    const int p = j;  // u^p
    if (order > p) return 0;
    T coef = 1;
    for (int i = 0; i < order; ++i) coef *= T(p - i);
    return coef * std::pow(u, T(p - order));
  }
  // e = exp(s * lambda * (u - shift)), s = +1 for j in {0, 2}, -1 for j in {1, 3}.
  const bool rising = (j == 0 || j == 2);
  const T s = rising ? T(1) : T(-1);
  const T e = rising ? std::exp(lambda * (u - 1)) : std::exp(-lambda * u);
  const T sl = s * lambda;
  T sl_pow_m = 1;  // (s lambda)^order
  for (int i = 0; i < order; ++i) sl_pow_m *= sl;
  if (j < 2) return sl_pow_m * e;
  // d^m [u e] = (s l)^m u e + m (s l)^{m-1} e
  const T sl_pow_m1 = order == 0 ? T(0) : sl_pow_m / sl;
  return (sl_pow_m * u + T(order) * sl_pow_m1) * e;
}

}  // namespace

ModeSystem::ModeSystem(double lambda, BoundaryForm form) : lambda_(lambda) {
  const long double l = lambda;
  Matrix4ld m;
  for (int j = 0; j < 4; ++j) {
    if (form == BoundaryForm::kFourPositions) {
      for (int i = 0; i < 4; ++i) m(i, j) = basis_value<long double>(l, j, kPositionKnots[size_t(i)], 0);
    } else {
      m(0, j) = basis_value<long double>(l, j, 0.0L, 0);
      m(1, j) = basis_value<long double>(l, j, 1.0L, 0);
      m(2, j) = basis_value<long double>(l, j, 0.0L, 1);
      m(3, j) = basis_value<long double>(l, j, 1.0L, 1);
    }
  }
  inverse_ = m.fullPivLu().inverse();
}


std::array<double, 4> ModeSystem::weights(double u, int order) const {
  // A(u) = phi(u)^T inverse * c, so the weights are inverse^T phi(u).
  Eigen::Matrix<long double, 4, 1> phi;
  for (int j = 0; j < 4; ++j) phi(j) = basis_value<long double>(lambda_, j, u, order);
  const Eigen::Matrix<long double, 4, 1> w = inverse_.transpose() * phi;
  return {double(w(0)), double(w(1)), double(w(2)), double(w(3))};
}

PatchSolver::PatchSolver(double smoothing, int modes, Closure closure, BoundaryForm form)
    : smoothing_(smoothing), modes_(modes), closure_(closure), form_(form) {
  systems_.reserve(size_t(modes) + 1);
  for (int n = 0; n <= modes; ++n) systems_.emplace_back(smoothing * n, form);
}

Expected<PatchSolver> PatchSolver::create(double smoothing, int modes, Closure closure, BoundaryForm form) {
  if (!std::isfinite(smoothing) || smoothing < kMinSmoothing || smoothing > kMaxSmoothing) {
    return out_of_range("smoothing must be a finite number in [" + std::to_string(kMinSmoothing) + ", " +
                            std::to_string(kMaxSmoothing) + "]",
                        "smoothing");
  }
  if (modes < 0 || modes > kMaxModes) {
    return out_of_range("modes must be in 0.." + std::to_string(kMaxModes), "modes");
  }
  return PatchSolver(smoothing, modes, closure, form);
}

int PatchSolver::coefficient_count() const { return pdeface::coefficient_count(closure_, modes_); }

Eigen::RowVectorXd PatchSolver::coefficients_at(const Eigen::Ref<const Eigen::MatrixXd>& conditions, int dims,
                                                double u, int u_order) const {
  const int k_count = coefficient_count();
  assert(conditions.rows() == 4 && conditions.cols() == k_count * dims);
  Eigen::RowVectorXd out(k_count * dims);
  for (int k = 0; k < k_count; ++k) {
    const auto w = weights(mode_of_coefficient(closure_, k), u, u_order);
    for (int d = 0; d < dims; ++d) {
      const int c = k * dims + d;
      out(c) = w[0] * conditions(0, c) + w[1] * conditions(1, c) + w[2] * conditions(2, c) + w[3] * conditions(3, c);
    }
  }
  return out;
}

Eigen::VectorXd PatchSolver::evaluate(const Eigen::Ref<const Eigen::MatrixXd>& conditions, int dims, double u,
                                      double v, int u_order, int v_order) const {
  const Eigen::RowVectorXd row = coefficients_at(conditions, dims, u, u_order);
  return evaluate_fourier_curve(row, dims, closure_, modes_, v, v_order);
}

Eigen::VectorXd Remainder::evaluate(const Eigen::Ref<const Eigen::MatrixXd>& residuals, double u, int order) const {
  assert(residuals.rows() == 4);
  const auto w = system_.weights(u, order);
  Eigen::VectorXd out = Eigen::VectorXd::Zero(residuals.cols());
  for (int j = 0; j < 4; ++j) out += w[size_t(j)] * residuals.row(j).transpose();
  return out;
}

}  // namespace pdeface
