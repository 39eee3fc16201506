#include "fit/surface_fit.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace pdeface::fit {

SurfaceParameter parameter_from_projection(const CurveSet& curves, const Eigen::Vector3d& p) {
  const Eigen::Vector2d sy = curves.projection.parameters(p);
  // Rows from top to bottom (a split's lower margin right after its upper one).
  std::vector<int> order = curves.order;
  if (order.empty()) {
    for (int r = 0; r < curves.curve_count(); ++r) order.push_back(r);
  }
  const int n = int(order.size());
  auto y_of = [&](int slot) { return curves.height_at(order[size_t(slot)], sy.x()); };
  int i = 0;
  while (i + 2 < n && sy.y() < y_of(i + 1)) ++i;
  const double ya = y_of(i), yb = y_of(i + 1);
  const double t = ya > yb ? std::clamp((ya - sy.y()) / (ya - yb), 0.0, 1.0) : 0.0;
  const int ra = order[size_t(i)], rb = order[size_t(i + 1)];
  auto v_on = [&](int c) {
    const Eigen::VectorXd& s = curves.sample_s[size_t(c)];
    const int m = int(s.size());
    if (sy.x() <= s[0]) return 0.0;
    if (sy.x() >= s[m - 1]) return std::numbers::pi;
    int j = int(std::upper_bound(s.data(), s.data() + m, sy.x()) - s.data()) - 1;
    j = std::clamp(j, 0, m - 2);
    const double f = (sy.x() - s[j]) / std::max(1e-300, s[j + 1] - s[j]);
    return std::numbers::pi * (j + f) / (m - 1);
  };
  SurfaceParameter out;
  const double ua = curves.row_U(ra), ub = curves.row_U(rb);
  out.v = (1 - t) * v_on(ra) + t * v_on(rb);
  if (ub > ua) {
    out.U = ua + t * (ub - ua);
    out.patch = std::clamp(int(std::floor(ua + 1e-9)), 0, std::max(0, (curves.patch_curves > 0 ? curves.patch_curves : n) / 3 - 1));
  } else {
    // Between the two margins of a split (inside an opening): the nearer margin's patch.
    out.U = ua;
    out.patch = t < 0.5 ? int(std::lround(ua)) - 1 : int(std::lround(ua));
  }
  return out;
}

SurfaceParameter parameter_from_surface(const PdeSurface& surface, int u_per_patch, double v_max,
                                        const Eigen::Vector3d& p) {
  const SurfaceHit h = surface.bvh.closest_point(p);
  SurfaceParameter out;
  const Mesh& mesh = surface.mesh;
  const SurfaceSamples& s = surface.samples;
  const int cols = mesh.cols;
  // The triangle's band is the grid row of its topmost corner; every corner's u is taken in
  // that band's patch (a welded margin vertex is u = 1 of the patch above, u = 0 below).
  int grid[3], top_row = 1 << 30;
  for (int c = 0; c < 3; ++c) {
    const int vid = surface.triangles(h.triangle, c);
    grid[c] = mesh.vertex_grid.empty() ? vid : int(mesh.vertex_grid[size_t(vid)]);
    top_row = std::min(top_row, grid[c] / cols);
  }
  const bool tables = !s.row_patch.empty();
  const int patch = tables ? s.row_patch[size_t(top_row)] : std::min(top_row / u_per_patch, (s.rows - 2) / u_per_patch);
  for (int c = 0; c < 3; ++c) {
    const int r = grid[c] / cols, col = grid[c] % cols;
    double U = tables ? s.row_patch[size_t(r)] + double(s.row_step[size_t(r)]) / u_per_patch : double(r) / u_per_patch;
    // A welded vertex stands for the patch above's last row too.
    if (tables && s.row_patch[size_t(r)] == patch + 1 && s.row_step[size_t(r)] == 0) U = patch + 1.0;
    out.U += h.barycentric[c] * U;
    out.v += h.barycentric[c] * v_max * col / (cols - 1);
  }
  out.patch = patch;
  return out;
}

void SurfaceFitter::row(const SurfaceParameter& sp, std::vector<int>& cols, std::vector<double>& vals,
                        int order) const {
  const int p = std::clamp(sp.patch >= 0 ? sp.patch : int(std::floor(sp.U)), 0, patches_ - 1);
  const double u = std::clamp(sp.U - p, 0.0, 1.0), v = sp.v;
  Eigen::VectorXd phi(k_);
  fourier_basis(closure_, modes_, v, 0, phi);
  cols.clear();
  vals.clear();
  const SurfaceStencil& stencil = stencil_[0];
  std::vector<std::array<double, 4>> w(static_cast<size_t>(modes_ + 1));
  for (int n = 0; n <= modes_; ++n) w[size_t(n)] = stencil.weights(p, n, u, order);
  const std::array<int, 4> rows = stencil.rows(p, u);
  for (int j = 0; j < 4; ++j) {
    for (int k = 0; k < k_; ++k) {
      const double x = w[size_t(mode_of_coefficient(closure_, k))][size_t(j)] * phi[k];
      cols.push_back(rows[size_t(j)] * k_ + k);
      vals.push_back(x);
    }
  }
}

namespace {

// The normal equations A^T A of the surface fit, summed row by row: `cols` and `vals` hold the
// non-zero entries of the row being added.
struct NormalSystem {
  Eigen::MatrixXd ata;
  std::vector<int> cols;
  std::vector<double> vals;
  void accumulate(double weight) {
    for (size_t a = 0; a < cols.size(); ++a) {
      for (size_t b = 0; b < cols.size(); ++b) ata(cols[a], cols[b]) += weight * vals[a] * vals[b];
    }
  }
};

// What the terms of the system read of the fitter: the unknowns' layout and the surface's stencil.
struct FitLayout {
  int curves = 0, patches = 0, k = 0, modes = 0;
  Closure closure = Closure::kReflect;
  const SurfaceStencil* stencil = nullptr;
};

// Design entries of scale * the k-th coefficient's u-function (order-th u-derivative) at local
// u of patch p.
void add_u_function(const FitLayout& f, int p, double u, int order, int k, double scale, NormalSystem& sys) {
  const std::array<int, 4> rows = f.stencil->rows(p, u);
  const std::array<double, 4> w = f.stencil->weights(p, mode_of_coefficient(f.closure, k), u, order);
  for (int j = 0; j < 4; ++j) {
    sys.cols.push_back(rows[size_t(j)] * f.k + k);
    sys.vals.push_back(scale * w[size_t(j)]);
  }
}

// Design entries of sign * C_c(v): curve c's Fourier basis at v.
void add_curve(const FitLayout& f, int c, double v, double sign, Eigen::VectorXd& phi, NormalSystem& sys) {
  fourier_basis(f.closure, f.modes, v, 0, phi);
  for (int k = 0; k < f.k; ++k) {
    sys.cols.push_back(c * f.k + k);
    sys.vals.push_back(sign * phi[k]);
  }
}

// Seams: slope continuity across each shared curve, mode by mode (the Fourier basis is
// orthogonal in v, so matching coefficients matches the slopes along the whole curve).
void add_seams(const FitLayout& f, const FaceModel& model, const std::vector<double>& heights, double seam,
               NormalSystem& sys) {
  auto is_split = [&](int curve) {
    for (const CurveSplit& sp : model.splits) {
      if (sp.curve == curve) return true;
    }
    return false;
  };
  for (int p = 0; p + 1 < f.patches; ++p) {
    if (is_split(3 * p + 3)) continue;  // the margins of an opening need not meet smoothly
    const double h_above = std::max(1e-9, heights[size_t(3 * p)] - heights[size_t(3 * p + 3)]);
    const double h_below = std::max(1e-9, heights[size_t(3 * p + 3)] - heights[size_t(3 * p + 6)]);
    for (int k = 0; k < f.k; ++k) {
      sys.cols.clear();
      sys.vals.clear();
      add_u_function(f, p, 1.0, 1, k, 1.0 / h_above, sys);
      add_u_function(f, p + 1, 0.0, 1, k, -1.0 / h_below, sys);
      sys.accumulate(seam);
    }
  }
}

// Whether v lies inside one of the split's openings.
bool inside_opening(const CurveSplit& sp, double v) {
  bool inside = false;
  for (const Opening& o : sp.openings) inside = inside || (v > o.v_begin && v < o.v_end);
  return inside;
}

// Welds: the two margins of each split agree at the samples outside its openings.
void add_welds(const FitLayout& f, const FaceModel& model, int samples_per_curve, double weld, NormalSystem& sys) {
  Eigen::VectorXd phi(f.k);
  for (size_t k = 0; k < model.splits.size(); ++k) {
    const CurveSplit& sp = model.splits[k];
    const int up = sp.curve, lo = model.lower_row(k);
    for (int s = 0; s < samples_per_curve; ++s) {
      const double v = std::numbers::pi * s / (samples_per_curve - 1);
      if (inside_opening(sp, v)) continue;
      sys.cols.clear();
      sys.vals.clear();
      add_curve(f, up, v, 1.0, phi, sys);
      add_curve(f, lo, v, -1.0, phi, sys);
      sys.accumulate(weld);
    }
  }
}

// Welded margins also meet smoothly: X_u of the patch above (its last curve the upper margin)
// equals X_u of the patch below (its first curve the lower margin) at each welded sample.
// Unlike a plain seam this holds pointwise in v, not mode by mode, since only part of the
// curve is welded.
void add_weld_slopes(const FitLayout& f, const FaceModel& model, const std::vector<double>& heights,
                     int samples_per_curve, double seam, NormalSystem& sys) {
  Eigen::VectorXd basis(f.k);
  for (const CurveSplit& sp : model.splits) {
    const int p = sp.curve / 3 - 1;
    if (p < 0 || p + 1 >= f.patches) continue;
    const double h_above = std::max(1e-9, heights[size_t(3 * p)] - heights[size_t(3 * p + 3)]);
    const double h_below = std::max(1e-9, heights[size_t(3 * p + 3)] - heights[size_t(3 * p + 6)]);
    for (int s = 0; s < samples_per_curve; ++s) {
      const double v = std::numbers::pi * s / (samples_per_curve - 1);
      if (inside_opening(sp, v)) continue;
      fourier_basis(f.closure, f.modes, v, 0, basis);
      sys.cols.clear();
      sys.vals.clear();
      for (int k = 0; k < f.k; ++k) {
        add_u_function(f, p, 1.0, 1, k, basis[k] / h_above, sys);
        add_u_function(f, p + 1, 0.0, 1, k, -basis[k] / h_below, sys);
      }
      sys.accumulate(seam * 2.0 / double(samples_per_curve));  // as heavy as a seam's per-mode rows
    }
  }
}

// Fairness: the bending energy down the face, mode by mode (orthogonal in v like the seams).
void add_fairness(const FitLayout& f, const FaceModel& model, const std::vector<double>& heights, double fairness,
                  NormalSystem& sys) {
  constexpr int kFairSamples = 9;
  for (int p = 0; p < f.patches; ++p) {
    const std::array<int, 4> rows = {model.patch_curve(p, 0), model.patch_curve(p, 1), model.patch_curve(p, 2),
                                     model.patch_curve(p, 3)};
    const double h = std::max(1e-9, heights[size_t(rows[0])] - heights[size_t(rows[3])]);
    const double weight = fairness * h / kFairSamples;
    for (int i = 0; i < kFairSamples; ++i) {
      const double u = double(i) / (kFairSamples - 1);
      for (int k = 0; k < f.k; ++k) {
        sys.cols.clear();
        sys.vals.clear();
        add_u_function(f, p, u, 2, k, 1.0 / (h * h), sys);
        sys.accumulate(weight);
      }
    }
  }
}

// Fairness across the face: each curve's bending along v, sum_k n_k^4 c_k^2 (the integral of
// |d2C/dv2|^2 over the cosine series, up to a constant), so the high modes ring less between
// the features the low ones cannot hold.
void add_across(const FitLayout& f, double across, Eigen::MatrixXd& ata) {
  for (int c = 0; c < f.curves; ++c) {
    for (int k = 0; k < f.k; ++k) {
      const double n = mode_of_coefficient(f.closure, k);
      ata(c * f.k + k, c * f.k + k) += across * n * n * n * n;
    }
  }
}

}  // namespace

Expected<SurfaceFitter> SurfaceFitter::create(const FaceModel& model, const std::vector<SurfaceParameter>& params,
                                              int samples_per_curve, double mu, double ridge, double seam,
                                              const std::vector<double>& heights, double weld,
                                              double fairness, double across,
                                              const std::vector<double>& point_weights,
                                              const std::vector<double>& point_fairness) {
  if (!point_weights.empty() && point_weights.size() != params.size()) {
    return invalid_argument("one weight per data point", "point_weights");
  }
  if (!point_fairness.empty() && (point_fairness.size() != params.size() || heights.empty())) {
    return invalid_argument("one fairness weight per data point, and the curves' heights", "point_fairness");
  }
  Expected<SurfaceStencil> stencil = SurfaceStencil::create(model);
  if (!stencil) return stencil.status();
  SurfaceFitter f;
  f.curves_ = model.curve_count();
  f.patches_ = model.patch_count();
  f.k_ = model.coefficient_count();
  f.closure_ = model.closure;
  f.modes_ = model.modes;
  f.samples_ = samples_per_curve;
  f.mu_ = mu;
  f.ridge_ = ridge;
  f.stencil_.push_back(*stencil);
  const FitLayout layout{f.curves_, f.patches_, f.k_, f.modes_, f.closure_, &f.stencil_[0]};
  const int unknowns = f.curves_ * f.k_;
  NormalSystem sys{Eigen::MatrixXd::Zero(unknowns, unknowns), {}, {}};
  for (const SurfaceParameter& sp : params) {
    f.row(sp, sys.cols, sys.vals);
    f.point_weights_.push_back(point_weights.empty() ? 1.0 : point_weights[f.cols_.size()]);
    sys.accumulate(f.point_weights_.back());
    f.cols_.push_back(sys.cols);
    f.vals_.push_back(sys.vals);
  }
  // Pointwise fairness: X_uu at the point's parameters, in metres per m^2 of height down the face
  // (the patch's height h: d2X/dy2 = X_uu / h^2).
  for (size_t i = 0; i < point_fairness.size(); ++i) {
    if (!(point_fairness[i] > 0)) continue;
    const SurfaceParameter& sp = params[i];
    const int p = std::clamp(sp.patch >= 0 ? sp.patch : int(std::floor(sp.U)), 0, f.patches_ - 1);
    const double h = std::max(1e-9, heights[size_t(model.patch_curve(p, 0))] - heights[size_t(model.patch_curve(p, 3))]);
    f.row(sp, sys.cols, sys.vals, 2);
    for (double& x : sys.vals) x /= h * h;
    sys.accumulate(point_fairness[i]);
  }
  // Curve samples: a point on curve c is X at U = c / 3 (the last curve closes the last patch).
  Eigen::VectorXd phi(f.k_);
  for (int c = 0; c < f.curves_; ++c) {
    for (int s = 0; s < samples_per_curve; ++s) {
      const double v = std::numbers::pi * s / (samples_per_curve - 1);
      sys.cols.clear();
      sys.vals.clear();
      add_curve(layout, c, v, 1.0, phi, sys);
      sys.accumulate(mu);
      f.curve_cols_.push_back(sys.cols);
      f.curve_vals_.push_back(sys.vals);
    }
  }
  const bool have_heights = int(heights.size()) == f.curves_;
  if (seam > 0 && have_heights) add_seams(layout, model, heights, seam, sys);
  if (weld > 0) add_welds(layout, model, samples_per_curve, weld, sys);
  if (seam > 0 && have_heights) add_weld_slopes(layout, model, heights, samples_per_curve, seam, sys);
  if (fairness > 0 && have_heights) add_fairness(layout, model, heights, fairness, sys);
  sys.ata.diagonal().array() += ridge;
  if (across > 0) add_across(layout, across, sys.ata);
  f.factor_.compute(sys.ata);
  if (f.factor_.info() != Eigen::Success) return internal_error("surface least-squares system is singular", "fit");
  return f;
}

Eigen::MatrixXd SurfaceFitter::solve(const Eigen::MatrixX3d& points, const std::vector<Eigen::MatrixXd>& curve_samples,
                                     const Eigen::MatrixXd& initial) const {
  const int unknowns = curves_ * k_;
  Eigen::MatrixXd out(curves_, 3 * k_);
  for (int d = 0; d < 3; ++d) {
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(unknowns);
    for (size_t i = 0; i < cols_.size(); ++i) {
      const double target = point_weights_[i] * points(Eigen::Index(i), d);
      for (size_t a = 0; a < cols_[i].size(); ++a) rhs[cols_[i][a]] += vals_[i][a] * target;
    }
    size_t r = 0;
    for (int c = 0; c < curves_; ++c) {
      for (int s = 0; s < samples_; ++s, ++r) {
        const double target = curve_samples[size_t(c)](s, d);
        for (size_t a = 0; a < curve_cols_[r].size(); ++a) rhs[curve_cols_[r][a]] += mu_ * curve_vals_[r][a] * target;
      }
    }
    for (int c = 0; c < curves_; ++c) {
      for (int k = 0; k < k_; ++k) rhs[c * k_ + k] += ridge_ * initial(c, k * 3 + d);
    }
    const Eigen::VectorXd x = factor_.solve(rhs);
    for (int c = 0; c < curves_; ++c) {
      for (int k = 0; k < k_; ++k) out(c, k * 3 + d) = x[c * k_ + k];
    }
  }
  return out;
}

Eigen::MatrixX3d SurfaceFitter::surface_points(const Eigen::MatrixXd& coefficients) const {
  Eigen::MatrixX3d out(Eigen::Index(cols_.size()), 3);
  for (size_t i = 0; i < cols_.size(); ++i) {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (size_t a = 0; a < cols_[i].size(); ++a) {
      for (int d = 0; d < 3; ++d) x(d) += vals_[i][a] * coefficients(cols_[i][a] / k_, (cols_[i][a] % k_) * 3 + d);
    }
    out.row(Eigen::Index(i)) = x.transpose();
  }
  return out;
}

Eigen::VectorXd SurfaceFitter::residuals(const Eigen::MatrixX3d& points, const Eigen::MatrixXd& coefficients) const {
  return (surface_points(coefficients) - points).rowwise().norm();
}

Eigen::MatrixXd SurfaceFitter::solve_along_normals(const Eigen::MatrixX3d& points, const Eigen::MatrixX3d& normals,
                                                   const std::vector<Eigen::MatrixXd>& curve_samples,
                                                   const Eigen::MatrixXd& initial, int rounds,
                                                   double tangential, const Eigen::MatrixXd* start) const {
  Eigen::MatrixXd m = start ? *start : solve(points, curve_samples, initial);
  for (int r = 0; r < rounds; ++r) {
    const Eigen::MatrixX3d x = surface_points(m);
    Eigen::MatrixX3d targets(points.rows(), 3);
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
      const Eigen::Vector3d res = (points.row(i) - x.row(i)).transpose();
      const Eigen::Vector3d n = normals.row(i).transpose();
      const Eigen::Vector3d along = n * n.dot(res);
      targets.row(i) = (x.row(i).transpose() + along + tangential * (res - along)).transpose();
    }
    m = solve(targets, curve_samples, initial);
  }
  return m;
}

Eigen::MatrixXd SurfaceFitter::solve_change(const Eigen::MatrixX3d& points,
                                            const std::vector<Eigen::MatrixXd>& curve_samples,
                                            const Eigen::MatrixXd& initial, const Eigen::MatrixXd& base) const {
  // base's points at the data's parameters and its curves at the curve samples, by the design's
  // own rows.
  Eigen::MatrixX3d rest = points;
  std::vector<Eigen::MatrixXd> rest_samples = curve_samples;
  for (int d = 0; d < 3; ++d) {
    for (size_t i = 0; i < cols_.size(); ++i) {
      double x = 0;
      for (size_t a = 0; a < cols_[i].size(); ++a) x += vals_[i][a] * base(cols_[i][a] / k_, (cols_[i][a] % k_) * 3 + d);
      rest(Eigen::Index(i), d) = points(Eigen::Index(i), d) - x;
    }
    size_t r = 0;
    for (int c = 0; c < curves_; ++c) {
      for (int s = 0; s < samples_; ++s, ++r) {
        double x = 0;
        for (size_t a = 0; a < curve_cols_[r].size(); ++a) {
          x += curve_vals_[r][a] * base(curve_cols_[r][a] / k_, (curve_cols_[r][a] % k_) * 3 + d);
        }
        rest_samples[size_t(c)](s, d) = curve_samples[size_t(c)](s, d) - x;
      }
    }
  }
  return base + solve(rest, rest_samples, initial - base);
}

}  // namespace pdeface::fit
