// Where a point of a face's surface comes from: the four coefficient rows it depends on and
// their weights, mode by mode, for either surface form (core/model/face_model.h).
//
// A point of patch p at local u in [0, 1] is, for Fourier mode n,
//   A_n(u) = sum_j w_j(n, u) row_j,
// for its four rows. kPatches: the patch's four curves, the weights of the four-position PDE
// solution (core/math/pde_patch.h). kSpline: segment s = floor(3u) of the patch (curves s and
// s + 1 of it) at t = 3u - s; the segment is the PDE patch of the position-and-derivative form,
// lambda = a n / 3 (the PDE written in t), with
//   X(0) = c_s, X(1) = c_{s+1}, X_t(0) = (c_{s+1} - c_{s-1}) / 2, X_t(1) = (c_{s+2} - c_s) / 2,
// its rows c_{s-1} .. c_{s+2}, reaching into the neighbouring patches across shared curves and
// across splits (at a split's margins the curves beside the split, the same for both margins,
// so welded margins meet with one slope). At the first and the last curve of the face (no
// c_{s-1}, or no c_{s+2}) the derivative is the one-sided second-order difference
// (-3 c_s + 4 c_{s+1} - c_{s+2}) / 2, and likewise at the other end; the missing row is then
// listed as c_s with weight 0. Both forms are linear in the rows, which the fast path, the rigs
// and the fit rely on.
#pragma once

#include <array>
#include <vector>

#include "core/model/face_model.h"
#include "core/math/pde_patch.h"
#include "core/base/status.h"

namespace pdeface {

class SurfaceStencil {
 public:
  static Expected<SurfaceStencil> create(const FaceModel& model);

  SurfaceForm form() const { return form_; }
  int patches() const { return int(knots_.size()); }
  // The four coefficient rows a point of patch p at local u depends on.
  std::array<int, 4> rows(int p, double u) const;
  // Their weights for mode n: the order-th derivative in the patch's u (0..2) of the mode's
  // u-function is sum_j w_j row_j.
  std::array<double, 4> weights(int p, int n, double u, int order) const;
  // Patches with the same shape have the same weights at every (n, u, order): 0 for every patch
  // of kPatches; for kSpline, 1 where the curve before the patch's first is in the chain, plus
  // 2 where the curve after its last is.
  int shape(int p) const { return shape_[size_t(p)]; }
  static constexpr int kShapes = 4;

 private:
  SurfaceStencil() = default;
  SurfaceForm form_ = SurfaceForm::kPatches;
  int modes_ = 0;
  std::vector<PatchSolver> patch_;        // kPatches: one solver
  std::vector<ModeSystem> segment_;       // kSpline: per mode n, lambda = a n / 3
  std::vector<std::array<int, 6>> knots_; // per patch: the row before (or -1), its four, the row after (or -1)
  std::vector<int> shape_;
};

}  // namespace pdeface
