// Tessellation of a PDE face into a welded triangle mesh, and the fast path.
//
// Grid: rows = P * u_per_patch + 1 (P patches, u from forehead to chin), cols = v_samples
// (kReflect: v_j = pi j / (cols-1), both ends included; kPeriodic: v_j = 2pi j / cols, wrapped).
// Where two patches share a curve there is one row of vertices. Triangles wind
// counter-clockwise seen from the side the normals face, which is +z for a face fitted the
// way fit/ fits it (u down the face, v from -x to +x); a surface whose normals come out
// facing -z on average is flipped as a whole so the viewer (+z) always sees the front.
#pragma once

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

// Direct solve: tessellates the coefficient matrix `coefficients` (curve_count x 3K, the
// model's layout and units) with the model's modes, closure and smoothing.
Expected<SurfaceSamples> solve_surface(const FaceModel& model, const Eigen::MatrixXd& coefficients,
                                       const Resolution& resolution);

// Creases: for every vertex of every shared curve (all columns but `edge_cols` at each side
// of a kReflect grid), the angle in degrees between the normals of the two patches that meet
// there. Patches are only position-continuous, so this is how visible their seams are.
std::vector<double> seam_crease_degrees(const SurfaceSamples& samples, int u_per_patch, int edge_cols = 3);

// Turns samples into a mesh: metres, unit normals (averaged across seams), indices, UVs
// (the model's uv curves when present, else parametric: s = v / range, t = row / (rows-1)).
Mesh build_mesh(const SurfaceSamples& samples, double metres_per_unit, int u_per_patch);

// The fast path: for one model and resolution, the neutral samples and one sample-delta field
// per descriptor (only the grid rows the descriptor's curves reach). A request is a weighted
// sum; it agrees with solve_surface(compose(...)) to rounding (tested to 1e-9 relative).
class FaceBasis {
 public:
  static Expected<FaceBasis> create(const FaceModel& model, const Resolution& resolution);

  const Resolution& resolution() const { return resolution_; }
  const SurfaceSamples& neutral() const { return neutral_; }
  SurfaceSamples evaluate(const DescriptorWeights& weights) const;
  // Per-vertex position change of descriptor i at weight 1 (rows*cols x 3, model units): the
  // descriptor's exact blendshape at this resolution.
  Eigen::MatrixX3d position_delta(int descriptor) const;
  // Bytes held by the precomputed fields.
  size_t bytes() const;

 private:
  struct DescriptorField {
    int row_begin = 0, row_end = 0;  // affected grid rows [begin, end)
    SurfaceSamples delta;            // fields for those rows only (tangent_u_above covers all seams)
  };
  Resolution resolution_;
  int patch_count_ = 0;
  SurfaceSamples neutral_;
  std::vector<DescriptorField> fields_;
};

}  // namespace pdeface
