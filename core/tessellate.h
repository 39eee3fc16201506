// Tessellation of a PDE face into a welded triangle mesh, and the per-model solver that makes
// it fast.
//
// Grid: rows = P * u_per_patch + 1 (P patches, u from forehead to chin), cols = v_samples
// (kReflect: v_j = pi j / (cols-1), both ends included; kPeriodic: v_j = 2pi j / cols, wrapped).
// Where two patches share a curve there is one row of vertices. Triangles wind
// counter-clockwise seen from the side the normals face, which is +z for a face fitted the
// way fit/ fits it (u down the face, v from -x to +x); a surface whose normals come out
// facing -z on average is flipped as a whole so the viewer (+z) always sees the front.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/face_model.h"
#include "core/pde_patch.h"
#include "core/status.h"

namespace pdeface {

struct Resolution {
  int u_per_patch = 12;  // grid rows per patch, 1..kMaxUPerPatch
  int v_samples = 73;    // grid columns, 3..kMaxVSamples
};
inline constexpr int kMaxUPerPatch = 64;
inline constexpr int kMaxVSamples = 512;
// Largest grid any request may ask for (rows * cols); with the caps above and 10 patches a
// mesh is at most 641 x 512 = 328,192 vertices (about 26 MB of doubles for the samples).
inline constexpr int64_t kMaxGridVertices = 641LL * 512LL;

Status validate_resolution(const Resolution& resolution, int patch_count);

// Samples of the surface in double precision, model units; every field is linear in the
// coefficients, which is what makes the fast path exact.
struct SurfaceSamples {
  int rows = 0, cols = 0;
  bool wraps = false;  // kPeriodic grid
  Eigen::MatrixX3d position;   // rows*cols x 3, row-major grid order (r * cols + c)
  Eigen::MatrixX3d tangent_u;  // X_u; on a shared row, the patch below's X_u (u = 0)
  Eigen::MatrixX3d tangent_u_above;  // (P-1)*cols x 3: X_u of the patch above (u = 1) on shared rows
  // X_v; at the ends of a kReflect grid, where X_v vanishes, +X_vv (v = 0) and -X_vv (v = pi):
  // the limit direction of X_v there, so the normal stays defined.
  Eigen::MatrixX3d tangent_v;
  Eigen::MatrixX2d uv;         // rows*cols x 2 when the model has uv curves, else empty
};

// A triangle mesh ready for the writers.
struct Mesh {
  int rows = 0, cols = 0, u_per_patch = 0;
  bool wraps = false;            // kPeriodic: the last column connects to the first
  std::vector<float> positions;  // 3 per vertex, metres
  std::vector<float> normals;    // 3 per vertex, unit length
  std::vector<float> uvs;        // 2 per vertex, in [0, 1] for parametric UVs
  std::vector<uint32_t> indices; // 3 per triangle
  size_t vertex_count() const { return positions.size() / 3; }
  size_t triangle_count() const { return indices.size() / 3; }
  // Patch (0-based) of triangle t, for colouring patches.
  int patch_of_triangle(size_t t) const;
};

// Solves whole grids of a model's patches at one resolution. What depends only on the model's
// form (smoothing a, N modes, closure, patch count) and on the resolution is computed once: the
// mode weights w_j(n, u) at the grid's u values (orders 0 and 1, from the extended-precision
// inverses of pde_patch.h) and the Fourier basis at its v values. A solve is then, per field,
// the u-function coefficients of every grid row (4 weighted curve rows) and one matrix product
// with the v basis: no exponential is evaluated per request. The tables are a few KB
// (bytes()); nothing scales with the number of descriptors.
class SurfaceSolver {
 public:
  static Expected<SurfaceSolver> create(const FaceModel& model, const Resolution& resolution);

  // X, X_u, X_v (and uv when `uv` is given: curve_count x 2K) on the grid for `coefficients`
  // (curve_count x 3K, the model's layout and units).
  Expected<SurfaceSamples> solve(const Eigen::MatrixXd& coefficients, const Eigen::MatrixXd* uv = nullptr) const;
  // Positions only (rows*cols x 3).
  Expected<Eigen::MatrixX3d> positions(const Eigen::MatrixXd& coefficients) const;

  const Resolution& resolution() const { return resolution_; }
  int rows() const { return patches_ * resolution_.u_per_patch + 1; }
  size_t bytes() const;

 private:
  Status check(const Eigen::MatrixXd& m, int dims, const char* field) const;
  // K x rows matrix of component d's u-function coefficients (order 0 or 1) of every grid row.
  void row_coefficients(const Eigen::MatrixXd& m, int dims, int d, int order, Eigen::MatrixXd& out) const;
  // Same for the shared rows as seen from the patch above (u = 1 of patch p - 1): K x (P - 1).
  void above_coefficients(const Eigen::MatrixXd& m, int d, Eigen::MatrixXd& out) const;
  const std::array<double, 4>& weight(int order, int i, int n) const {
    return weights_[(size_t(order) * size_t(resolution_.u_per_patch + 1) + size_t(i)) * size_t(modes_ + 1) +
                    size_t(n)];
  }

  Resolution resolution_;
  int patches_ = 0, curves_ = 0, modes_ = 0, k_ = 0;
  bool reflect_ = false;
  std::vector<int> mode_of_k_;
  std::vector<std::array<double, 4>> weights_;  // [order][i = u index 0..upp][n]
  Eigen::MatrixXd b0_, b1_, b2_;                // cols x K: the v basis, d/dv, d2/dv2
};

// Direct solve: tessellates the coefficient matrix `coefficients` (curve_count x 3K, the
// model's layout and units) with the model's modes, closure and smoothing (and its uv curves).
Expected<SurfaceSamples> solve_surface(const FaceModel& model, const Eigen::MatrixXd& coefficients,
                                       const Resolution& resolution);

// Creases: for every vertex of every shared curve (all columns but `edge_cols` at each side
// of a kReflect grid), the angle in degrees between the normals of the two patches that meet
// there. Patches are only position-continuous, so this is how visible their seams are.
std::vector<double> seam_crease_degrees(const SurfaceSamples& samples, int u_per_patch, int edge_cols = 3);

// Turns samples into a mesh: metres, unit normals (averaged across seams), indices, UVs
// (the model's uv curves when present, else parametric: s = v / range, t = row / (rows-1)).
Mesh build_mesh(const SurfaceSamples& samples, double metres_per_unit, int u_per_patch);

// A model ready to serve at one resolution: its SurfaceSolver, its coefficients and its
// texture coordinates.
// A request composes neutral + sum_i w_i delta_i in coefficient space (the descriptors are
// sparse: a few curves each) and solves once, so it holds O(model) bytes, not one sample
// field per descriptor; it equals solve_surface(compose(...)) to rounding (tested to 1e-9).
class FaceBasis {
 public:
  static Expected<FaceBasis> create(const FaceModel& model, const Resolution& resolution);

  const Resolution& resolution() const { return solver_.resolution(); }
  SurfaceSamples neutral() const { return evaluate({}); }
  SurfaceSamples evaluate(const DescriptorWeights& weights) const;
  // Per-vertex position change of descriptor i at weight 1 (rows*cols x 3, model units): the
  // descriptor's exact blendshape at this resolution.
  Eigen::MatrixX3d position_delta(int descriptor) const;
  // Bytes held (solver tables and coefficients).
  size_t bytes() const;

 private:
  SurfaceSolver solver_;
  Eigen::MatrixXd neutral_;  // coefficients
  Eigen::MatrixX2d uv_;      // the neutral's texture coordinates (rows*cols x 2), or empty
  std::vector<Descriptor> descriptors_;
};

}  // namespace pdeface
