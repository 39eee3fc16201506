#include "core/math/fourier_curve.h"

#include <cmath>
#include <numbers>
#include <string>

#include <Eigen/QR>

namespace pdeface {

const char* closure_name(Closure closure) {
  return closure == Closure::kReflect ? "reflect" : "periodic";
}

Expected<Closure> parse_closure(const std::string& name) {
  if (name == "reflect") return Closure::kReflect;
  if (name == "periodic") return Closure::kPeriodic;
  return invalid_argument("unknown closure '" + name + "' (expected reflect or periodic)", "closure");
}

int coefficient_count(Closure closure, int modes) {
  return closure == Closure::kReflect ? modes + 1 : 2 * modes + 1;
}

double v_range(Closure closure) {
  return closure == Closure::kReflect ? std::numbers::pi : 2.0 * std::numbers::pi;
}

int mode_of_coefficient(Closure closure, int k) {
  return closure == Closure::kReflect ? k : (k + 1) / 2;
}

void fourier_basis(Closure closure, int modes, double v, int order, Eigen::Ref<Eigen::VectorXd> out) {
  assert(out.size() == coefficient_count(closure, modes));
  assert(order >= 0 && order <= 2);
  // d^order/dv^order of cos(nv) and sin(nv).
  auto dcos = [order](int n, double c, double s) {
    const double nn = n;
    switch (order) {
      case 0: return c;
      case 1: return -nn * s;
      default: return -nn * nn * c;
    }
  };
  auto dsin = [order](int n, double c, double s) {
    const double nn = n;
    switch (order) {
      case 0: return s;
      case 1: return nn * c;
      default: return -nn * nn * s;
    }
  };
  out(0) = order == 0 ? 1.0 : 0.0;
  for (int n = 1; n <= modes; ++n) {
    const double c = std::cos(n * v), s = std::sin(n * v);
    if (closure == Closure::kReflect) {
      out(n) = dcos(n, c, s);
    } else {
      out(2 * n - 1) = dcos(n, c, s);
      out(2 * n) = dsin(n, c, s);
    }
  }
}

Expected<Eigen::RowVectorXd> fit_fourier_curve(const Eigen::MatrixXd& samples, const Eigen::VectorXd& v,
                                               Closure closure, int modes) {
  if (modes < 0 || modes > kMaxModes) {
    return out_of_range("modes must be in 0.." + std::to_string(kMaxModes), "modes");
  }
  const int k_count = coefficient_count(closure, modes);
  const Eigen::Index s_count = samples.rows();
  if (v.size() != s_count) return invalid_argument("one parameter per sample is needed", "samples");
  if (s_count < k_count) {
    return invalid_argument("a curve with " + std::to_string(modes) + " modes needs at least " +
                                std::to_string(k_count) + " samples, got " + std::to_string(s_count),
                            "samples");
  }
  if (!samples.allFinite() || !v.allFinite()) return invalid_argument("a sample is not finite", "samples");
  Eigen::MatrixXd basis(s_count, k_count);
  Eigen::VectorXd row(k_count);
  for (Eigen::Index s = 0; s < s_count; ++s) {
    fourier_basis(closure, modes, v(s), 0, row);
    basis.row(s) = row.transpose();
  }
  // Column-pivoted QR: least squares that stays accurate when samples crowd together.
  const Eigen::MatrixXd coeffs = basis.colPivHouseholderQr().solve(samples);  // K x D
  const Eigen::Index dims = samples.cols();
  Eigen::RowVectorXd out(k_count * dims);
  for (int k = 0; k < k_count; ++k) {
    for (Eigen::Index d = 0; d < dims; ++d) out(k * dims + d) = coeffs(k, d);
  }
  return out;
}

Expected<Eigen::RowVectorXd> fit_fourier_curve(const Eigen::MatrixXd& samples, Closure closure, int modes) {
  const Eigen::Index s_count = samples.rows();
  if (s_count < 2) return invalid_argument("a curve needs at least 2 samples", "samples");
  Eigen::VectorXd v(s_count);
  for (Eigen::Index s = 0; s < s_count; ++s) {
    v(s) = closure == Closure::kReflect ? std::numbers::pi * double(s) / double(s_count - 1)
                                        : 2.0 * std::numbers::pi * double(s) / double(s_count);
  }
  return fit_fourier_curve(samples, v, closure, modes);
}

Eigen::VectorXd evaluate_fourier_curve(const Eigen::Ref<const Eigen::RowVectorXd>& row, int dims,
                                       Closure closure, int modes, double v, int order) {
  const int k_count = coefficient_count(closure, modes);
  assert(row.size() == k_count * dims);
  Eigen::VectorXd basis(k_count);
  fourier_basis(closure, modes, v, order, basis);
  Eigen::VectorXd out = Eigen::VectorXd::Zero(dims);
  for (int k = 0; k < k_count; ++k) {
    for (int d = 0; d < dims; ++d) out(d) += basis(k) * row(k * dims + d);
  }
  return out;
}

}  // namespace pdeface
