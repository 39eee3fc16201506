// Truncated Fourier curves: C(v) = c_0 + sum_{n=1..N} (c_n cos(nv) + s_n sin(nv)), one series
// per coordinate, v in [0, 2pi). The face's boundary curves (docs/method.md section 2).
//
// Coefficient layout, used by every matrix in pdeface: for a curve with D coordinates
// (3 for positions, 2 for texture coordinates) and K = coefficient_count(closure, N)
// coefficients per coordinate, a row of D*K numbers with column k*D + d holding
// coefficient k of coordinate d, where
//   kReflect  (the face's default): k = n is the cos(nv) coefficient, n = 0..N (K = N+1);
//             the curve is the open profile traced over v in [0, pi] and back, C(2pi-v)=C(v).
//   kPeriodic: k = 0 constant, k = 2n-1 cos(nv), k = 2n sin(nv) (K = 2N+1).
#pragma once

#include <Eigen/Core>

#include "core/base/status.h"

namespace pdeface {

enum class Closure { kReflect = 0, kPeriodic = 1 };

const char* closure_name(Closure closure);               // "reflect" / "periodic"
Expected<Closure> parse_closure(const std::string& name);

// Largest number of modes N any model may use (keeps matrices and basis tables bounded).
inline constexpr int kMaxModes = 64;

// K: coefficients per coordinate.
int coefficient_count(Closure closure, int modes);

// The parameter range a closure tessellates: pi for kReflect (one traversal), 2pi for kPeriodic.
double v_range(Closure closure);

// Basis values at v: out(k) multiplies coefficient k. `order` 0 = value, 1 = d/dv, 2 = d2/dv2.
// out must have coefficient_count(closure, modes) entries.
void fourier_basis(Closure closure, int modes, double v, int order, Eigen::Ref<Eigen::VectorXd> out);

// Mode number n of coefficient k (0 for the constant term).
int mode_of_coefficient(Closure closure, int k);

// Least-squares fit of a closed curve's coefficients from K >= 1 samples.
// samples: S x D matrix, row s is the curve point at parameter v(s) (any unit).
//   kReflect: samples trace the open profile over v in [0, pi], v(s) = pi * s / (S-1) (S >= 2);
//             the reflected half is implied, so the fit is a cosine series.
//   kPeriodic: samples cover the closed curve, v(s) = 2pi * s / S.
// Returns a 1 x (D*K) row in the layout above. Fails when S is too small for N
// (S < N+1 for kReflect, S < 2N+1 for kPeriodic) or a sample is not finite.
Expected<Eigen::RowVectorXd> fit_fourier_curve(const Eigen::MatrixXd& samples, Closure closure, int modes);

// Same, with explicit parameters v(s) for each sample (in radians, within the closure's range).
Expected<Eigen::RowVectorXd> fit_fourier_curve(const Eigen::MatrixXd& samples, const Eigen::VectorXd& v,
                                               Closure closure, int modes);

// Evaluates a coefficient row (layout above, D coordinates) at v: returns D values of the
// `order`-th derivative.
Eigen::VectorXd evaluate_fourier_curve(const Eigen::Ref<const Eigen::RowVectorXd>& row, int dims,
                                       Closure closure, int modes, double v, int order = 0);

}  // namespace pdeface
