#include "core/surface/surface_stencil.h"

#include <algorithm>
#include <cmath>

namespace pdeface {

Expected<SurfaceStencil> SurfaceStencil::create(const FaceModel& model) {
  SurfaceStencil s;
  s.form_ = model.form;
  s.modes_ = model.modes;
  if (model.form == SurfaceForm::kPatches) {
    PDEFACE_ASSIGN_OR_RETURN(PatchSolver solver, PatchSolver::create(model.smoothing, model.modes, model.closure));
    s.patch_.push_back(std::move(solver));
  } else {
    // The same checks as the patch form's (smoothing range, mode cap).
    PDEFACE_RETURN_IF_ERROR(PatchSolver::create(model.smoothing, model.modes, model.closure).status());
    s.segment_.reserve(size_t(model.modes) + 1);
    for (int n = 0; n <= model.modes; ++n) {
      s.segment_.emplace_back(model.smoothing * n / 3.0, BoundaryForm::kPositionsAndDerivatives);
    }
  }
  const int patches = model.patch_count();
  // The chain runs from the first curve to the last, across the splits: the derivative at both
  // margins of a split is the central difference of the curves beside the split, so where the
  // margins are welded (one position) the two sides meet with one slope too.
  auto continues = [&](int p) { return p > 0 && p < patches; };
  for (int p = 0; p < patches; ++p) {
    std::array<int, 6> k{};
    k[0] = continues(p) ? model.patch_curve(p - 1, 2) : -1;
    for (int j = 0; j < 4; ++j) k[size_t(j) + 1] = model.patch_curve(p, j);
    k[5] = continues(p + 1) ? model.patch_curve(p + 1, 1) : -1;
    s.knots_.push_back(k);
    s.shape_.push_back(model.form == SurfaceForm::kPatches ? 0 : (k[0] >= 0 ? 1 : 0) + (k[5] >= 0 ? 2 : 0));
  }
  return s;
}

namespace {

// Segment s (0..2) and its t for local u.
std::pair<int, double> segment_of(double u) {
  const double x = std::clamp(u, 0.0, 1.0) * 3.0;
  const int s = std::min(2, int(std::floor(x)));
  return {s, x - s};
}

}  // namespace

std::array<int, 4> SurfaceStencil::rows(int p, double u) const {
  const std::array<int, 6>& k = knots_[size_t(p)];
  if (form_ == SurfaceForm::kPatches) return {k[1], k[2], k[3], k[4]};
  const int s = segment_of(u).first;
  // Slots c_{s-1}, c_s, c_{s+1}, c_{s+2}: knots s .. s + 3 (knot 0 is the row before).
  std::array<int, 4> r = {k[size_t(s)], k[size_t(s) + 1], k[size_t(s) + 2], k[size_t(s) + 3]};
  if (r[0] < 0) r[0] = r[1];
  if (r[3] < 0) r[3] = r[1];
  return r;
}

std::array<double, 4> SurfaceStencil::weights(int p, int n, double u, int order) const {
  if (form_ == SurfaceForm::kPatches) return patch_[0].weights(n, u, order);
  const std::array<int, 6>& k = knots_[size_t(p)];
  const auto [s, t] = segment_of(u);
  const bool before = k[size_t(s)] >= 0, after = k[size_t(s) + 3] >= 0;
  // Hermite weights of X(0), X(1), X_t(0), X_t(1), scaled from t to the patch's u (du = dt / 3).
  std::array<double, 4> h = segment_[size_t(n)].weights(t, order);
  const double scale = std::pow(3.0, order);
  for (double& x : h) x *= scale;
  // The two derivative conditions over the four slots.
  const std::array<double, 4> d0 = before ? std::array<double, 4>{-0.5, 0, 0.5, 0}
                                          : std::array<double, 4>{0, -1.5, 2, -0.5};
  const std::array<double, 4> d1 = after ? std::array<double, 4>{0, -0.5, 0, 0.5}
                                         : std::array<double, 4>{0.5, -2, 1.5, 0};
  std::array<double, 4> w{};
  for (int j = 0; j < 4; ++j) w[size_t(j)] = h[2] * d0[size_t(j)] + h[3] * d1[size_t(j)];
  w[1] += h[0];
  w[2] += h[1];
  return w;
}

}  // namespace pdeface
