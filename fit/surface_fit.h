// Least-squares refinement of all curves at once so that the PDE surface, not only its
// boundary curves, fits the source (FitMethod::kSurface).
//
// The surface is linear in the coefficients (docs/method.md section 1): a point at patch p, local u,
// parameter v is X = sum_{j=0..3} sum_k w_j(n_k, u) phi_k(v) M[3p + j, k]. With parameters
// assigned to the source vertices, the coefficients minimise
//   sum_vertices |X(u_i, v_i) - p_i|^2 + mu * sum_curve_samples |C(v_s) - q_s|^2 + ridge |M - M0|^2,
// one linear system per coordinate, factored once and reused for every action unit.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Cholesky>

#include "core/model/face_model.h"
#include "core/math/pde_patch.h"
#include "core/surface/surface_stencil.h"
#include "core/base/status.h"
#include "fit/curve_extraction.h"
#include "fit/surface_distance.h"

namespace pdeface::fit {

// Surface parameters of a point: U = patch + local u in [0, P], v in the closure's range.
// `patch` names the patch when U sits on a split curve (U = p exactly belongs to the patch above
// at u = 1 for an upper margin, to the patch below at u = 0 for a lower one); -1: floor(U).
struct SurfaceParameter {
  double U = 0, v = 0;
  int patch = -1;
};

// First guess from the projection: U from the height between curves, v by inverting each
// bracketing curve's sample spacing.
SurfaceParameter parameter_from_projection(const CurveSet& curves, const Eigen::Vector3d& p);

// Parameters of the closest point of a tessellated PDE surface (grid of make_pde_surface).
SurfaceParameter parameter_from_surface(const PdeSurface& surface, int u_per_patch, double v_max,
                                        const Eigen::Vector3d& p);

class SurfaceFitter {
 public:
  // model supplies modes, closure, smoothing and the curve count. params: one per data point.
  // mu weights the curve samples (S per curve at v_j = pi j / (S-1)). seam > 0 adds
  // seam * |dX/dy above - dX/dy below|^2 per Fourier coefficient at every shared curve, the
  // u-slopes scaled by the patches' heights (`heights`: curve heights, m): patches meet with
  // position continuity only, and without this term the fit leaves creases at the seams.
  // weld > 0 adds weld * |C_upper(v_s) - C_lower(v_s)|^2 at the curve samples outside the
  // openings of every split (model.splits), so the two margins agree where they are welded.
  // fairness > 0 adds fairness * sum_p sum_i (h_p / 9) * |d2X/dy2|^2 per Fourier coefficient at
  // u = i / 8 (i = 0..8) of every patch p (y the height down the face, m; h_p the patch's
  // height): a bending energy down the face. Without it each patch bends where its four curves
  // make it, and the fit's freedom between curves shows as horizontal ripples (bands) the scan
  // does not have; the term trades them against fit error. across > 0 adds
  // across * sum_k n_k^4 |M[c, k]|^2 for every curve c (n_k the coefficient's mode): the curves'
  // bending along v, which damps the high modes' ringing beside features they cannot hold.
  // point_weights (empty: all 1, else one per point, >= 0) weigh the data points' rows.
  // point_fairness (empty, or one per point, >= 0) adds point_fairness_i * |d2X/dy2|^2 at each
  // point's parameters: a bending energy down the face where the data ask for it (the fit
  // weighs it where the scan is smooth), beside the per-mode fairness that holds everywhere.
  static Expected<SurfaceFitter> create(const FaceModel& model, const std::vector<SurfaceParameter>& params,
                                        int samples_per_curve, double mu, double ridge, double seam = 0,
                                        const std::vector<double>& heights = {}, double weld = 0,
                                        double fairness = 0, double across = 0,
                                        const std::vector<double>& point_weights = {},
                                        const std::vector<double>& point_fairness = {});
  // The fit with the data points' tangential residuals weighed `tangential` (0..1) of their
  // normal ones: after the plain solve, `rounds` times the targets are moved to the fitted
  // surface point plus (tangential I + (1 - tangential) n n^T) of the residual (n: the data's
  // unit normals, points.rows() x 3) and solved again, with the same factor. A sheet whose
  // parameters come from closest points then follows the data across the surface, not along it:
  // the points do not drag the parameterisation (which bends the sheet between curves) where the
  // sheet is already on them. rounds 0 is solve(). `start` (may be null) replaces the plain
  // solve the rounds begin from.
  Eigen::MatrixXd solve_along_normals(const Eigen::MatrixX3d& points, const Eigen::MatrixX3d& normals,
                                      const std::vector<Eigen::MatrixXd>& curve_samples,
                                      const Eigen::MatrixXd& initial, int rounds, double tangential,
                                      const Eigen::MatrixXd* start = nullptr) const;
  // The surface of `coefficients` at every data point's parameters (points x 3, model units).
  Eigen::MatrixX3d surface_points(const Eigen::MatrixXd& coefficients) const;
  // Per data point, the distance (model units) between `coefficients`' surface at the point's
  // parameters and the point.
  Eigen::VectorXd residuals(const Eigen::MatrixX3d& points, const Eigen::MatrixXd& coefficients) const;
  // points: params.size() x 3 targets; curve_samples: per curve S x 3; initial: curves x 3K (for
  // the ridge). Returns curves x 3K.
  Eigen::MatrixXd solve(const Eigen::MatrixX3d& points, const std::vector<Eigen::MatrixXd>& curve_samples,
                        const Eigen::MatrixXd& initial) const;
  // The same fit for coefficients base + D, the terms of the data, the curves and the ridge
  // taken against base's own points and curve samples, and the seam, weld and fairness terms on
  // D alone: a change from `base` (an AU from the neutral) as smooth as this fitter's fairness
  // asks, whatever base's own bending. Returns base + D.
  Eigen::MatrixXd solve_change(const Eigen::MatrixX3d& points, const std::vector<Eigen::MatrixXd>& curve_samples,
                               const Eigen::MatrixXd& initial, const Eigen::MatrixXd& base) const;

 private:
  SurfaceFitter() = default;
  // Non-zero design entries of a point: column = curve * K + k.
  void row(const SurfaceParameter& sp, std::vector<int>& cols, std::vector<double>& vals, int order = 0) const;
  int curves_ = 0, patches_ = 0, k_ = 0, samples_ = 0;
  double mu_ = 1, ridge_ = 0;
  Closure closure_ = Closure::kReflect;
  int modes_ = 0;
  std::vector<SurfaceStencil> stencil_;  // one element
  std::vector<std::vector<int>> cols_;
  std::vector<std::vector<double>> vals_;
  std::vector<double> point_weights_;  // one per data point
  std::vector<std::vector<int>> curve_cols_;
  std::vector<std::vector<double>> curve_vals_;
  Eigen::LDLT<Eigen::MatrixXd> factor_;
};

}  // namespace pdeface::fit
