// Tessellation of a PDE face into a welded triangle mesh, and the per-model solver that makes
// it fast.
//
// Grid: rows = P * u_per_patch + 1 + S (P patches, u from forehead to chin, S split curves),
// cols = v_samples (kReflect: v_j = pi j / (cols-1), both ends included; kPeriodic:
// v_j = 2pi j / cols, wrapped). Where two patches share a curve there is one row of vertices;
// where they meet at a split curve (an eye or mouth opening, face_model.h) there are two grid
// rows, the upper margin (the patch above at u = 1) then the lower margin (the patch below at
// u = 0): the mesh welds them into one vertex per column outside the openings and leaves
// no triangle between them, so inside the openings they are the two lips or lids of a hole. Triangles wind
// counter-clockwise seen from the side the normals face, which is +z for a face fitted the
// way fit/ fits it (u down the face, v from -x to +x); a surface whose normals come out
// facing -z on average is flipped as a whole so the viewer (+z) always sees the front.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/model/face_model.h"
#include "core/math/pde_patch.h"
#include "core/base/status.h"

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

// The grid of `model` at `resolution`: P * u_per_patch + 1 + S rows (P patches, S split
// curves, whose rows are drawn twice) by v_samples columns. Every buffer of a solved face, every
// bound of a reply and the cap below are sized by it.
struct GridSize {
  size_t rows = 0, cols = 0;
  size_t vertices() const { return rows * cols; }
};
GridSize grid_size(const FaceModel& model, const Resolution& resolution);

// Checks a requested resolution against its caps and the grid it makes on `model` against
// kMaxGridVertices; the error names the field.
Status validate_resolution(const Resolution& resolution, const FaceModel& model);

// The openings of a tessellated model, carried by its samples and its mesh (SurfaceSolver
// computes them once per model and resolution), for the glTF extras and for clients that
// rebuild the grid from a mesh (the web page's patch and curve views): per opening, its split curve, the grid row of its upper
// margin, and the first and last grid columns where the margins part (first > last: no
// column falls inside). A mesh's vertices are the grid samples in row-major order less the
// welded samples of each split's upper row (those outside every opening of that row).
struct MeshOpening {
  std::string name;
  int curve = 0, upper_row = 0, first_column = 0, last_column = -1;
};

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
  // Per grid row: its patch and local step i (u = i / u_per_patch), and the seam index p - 1
  // into tangent_u_above when the row is the shared (welded) curve of patches p - 1 and p, else -1.
  std::vector<int> row_patch, row_step, row_seam;
  // Openings: the grid row of each split's upper margin (its lower margin is the next row)
  // and, per column, 1 where the two part (inside an opening), 0 where they are welded.
  struct Split {
    int upper_row = 0;
    std::vector<uint8_t> parted;
    // Per column, from the model's neutral (SurfaceSolver::create): the rest height of the
    // column's opening (its widest separation along "up", model units; 0 where welded) and,
    // for an opening closed at rest (rest height under kClosedAtRestMm: lips together, which
    // the fitted sheet leaves a little apart), its rest gap, lower margin - upper (cols x 3,
    // model units; zero elsewhere).
    std::vector<double> rest_height;
    Eigen::MatrixX3d rest_gap;
  };
  std::vector<Split> splits;
  std::vector<MeshOpening> openings;  // one per opening of every split, in split order
};

// The grid rows of a model at a resolution: patch and step of each row, in grid order.
struct GridRows {
  std::vector<int> patch, step;
  std::vector<int> split_upper_rows;  // per split of the model, the row of its upper margin
  int rows() const { return int(patch.size()); }
};
GridRows grid_rows(const FaceModel& model, int u_per_patch);

// A triangle mesh ready for the writers.
struct Mesh {
  int rows = 0, cols = 0, u_per_patch = 0;
  bool wraps = false;            // kPeriodic: the last column connects to the first
  std::vector<float> positions;  // 3 per vertex, metres
  std::vector<float> normals;    // 3 per vertex, unit length
  std::vector<float> uvs;        // 2 per vertex, in [0, 1] for parametric UVs
  std::vector<uint32_t> indices; // 3 per triangle
  // rows*cols: the mesh vertex of each grid sample (welded margins share one); a vertex's first
  // grid sample is vertex_grid[v]. Without splits both are the identity.
  std::vector<uint32_t> grid_vertex, vertex_grid;
  std::vector<MeshOpening> openings;  // the samples' openings (SurfaceSamples::openings)
  size_t vertex_count() const { return positions.size() / 3; }
  size_t triangle_count() const { return indices.size() / 3; }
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
  int rows() const { return grid_.rows(); }
  size_t bytes() const;

 private:
  Status check(const Eigen::MatrixXd& m, int dims, const char* field) const;
  // K x rows matrix of component d's u-function coefficients (order 0 or 1) of every grid row.
  void row_coefficients(const Eigen::MatrixXd& m, int dims, int d, int order, Eigen::MatrixXd& out) const;
  // Same for the shared rows as seen from the patch above (u = 1 of patch p - 1): K x (P - 1).
  void above_coefficients(const Eigen::MatrixXd& m, int d, Eigen::MatrixXd& out) const;
  // Weights of mode n at step i (u = i / u_per_patch) of patch p, and the four rows they weigh.
  const std::array<double, 4>& weight(int p, int order, int i, int n) const {
    const size_t upp1 = size_t(resolution_.u_per_patch + 1);
    return weights_[size_t(patch_shape_[size_t(p)]) * 2 * upp1 * size_t(modes_ + 1) +
                    (size_t(order) * upp1 + size_t(i)) * size_t(modes_ + 1) + size_t(n)];
  }
  const std::array<int, 4>& step_rows(int p, int i) const {
    return step_rows_[size_t(p) * size_t(resolution_.u_per_patch + 1) + size_t(i)];
  }

  Resolution resolution_;
  GridRows grid_;
  std::vector<std::array<int, 4>> step_rows_;   // [p][i]: the coefficient rows of step i of patch p
  std::vector<int> patch_shape_;                // SurfaceStencil::shape of each patch
  std::vector<SurfaceSamples::Split> splits_;   // parted columns per split
  std::vector<MeshOpening> openings_;            // SurfaceSamples::openings
  int patches_ = 0, curves_ = 0, modes_ = 0, k_ = 0;
  bool reflect_ = false;
  std::vector<int> mode_of_k_;
  std::vector<std::array<double, 4>> weights_;  // [shape][order][i = u index 0..upp][n]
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
// The same across the welded columns of split curves (outside the openings): the patch above
// the upper margin against the patch below the lower one. Near an opening's corners (the eye's
// canthi, the mouth's corners) the two meet at the angle of the corner itself.
std::vector<double> weld_crease_degrees(const SurfaceSamples& samples, int edge_cols = 3);

// Turns samples into a mesh: metres, unit normals (averaged across seams and welds), indices,
// UVs (the model's uv curves when present, else parametric: s = v / range, t = row / (rows-1)).
// Split margins are welded outside their openings (one vertex at the mean of the two samples);
// inside, margins meet. Per opening (a run of parted columns of a split), with h its widest
// separation along the surface's "up" (the mean of -X_u: u runs down the face) and h0 its rest
// height (SurfaceSamples::Split):
//   - an opening closed at rest (h0 under kClosedAtRestMm: the lips) has its rest gap taken
//     out: each column's upper margin moves by half the rest gap toward the lower, the lower
//     by half toward the upper, in every pose (a constant, so the motion is the descriptors'
//     own and rigs stay linear): the lips meet at rest and part as the descriptors part them;
//   - an opening open at rest (the eyes) closes with c = 1 - smoothstep((h / h0 - r1) /
//     (r2 - r1)), r1 = kShutRatio, r2 = kOpenRatio: 1 for a lid within r1 of the rest height
//     from the lower one seen from the front (a blink at its end), 0 beyond r2; each column's
//     margins move toward their midpoint by c / 2 of their 3D distance, so an opening closed
//     from the front is closed in depth too;
//   - where an upper margin has passed below the lower one, both take their midpoint.
// The rows of the patch above (below) within a third of a patch follow the upper (lower)
// margin with weight (1 - k / K)^2 at k of K rows, and the normals of what moved are taken
// from the moved triangles (area-weighted).
// `closure` (may be null) receives what meeting moved, 3 per vertex (m; zero elsewhere): the
// part of the mesh that is not the coefficients' linear image, for the rigs' targets.
inline constexpr double kClosedAtRestMm = 3.0;
inline constexpr double kShutRatio = 0.2, kOpenRatio = 0.3;
Mesh build_mesh(const SurfaceSamples& samples, double metres_per_unit, int u_per_patch,
                std::vector<float>* closure = nullptr);


// How far an opening's margins stand apart in a mesh: per column of the opening, the 3D
// distance (mm) between the upper margin's vertex and the lower margin's at that column; the
// widest of them. 0 where lips or lids meet everywhere. `mesh` is build_mesh's (or a copy of
// it whose positions were moved, as an assembled avatar's face) for the grid of `openings`.
struct OpeningGap {
  std::string name;
  double widest_mm = 0;
  int column = -1;  // where it is widest; -1 when the opening has no column
};
std::vector<OpeningGap> opening_gaps(const std::vector<MeshOpening>& openings, const Mesh& mesh);

// A per-grid-sample field (rows*cols x 3, e.g. a descriptor's position delta) as a per-vertex
// field of `mesh` (vertex_count x 3): welded samples take the mean of their two, as
// build_mesh does for positions.
Eigen::MatrixX3d vertex_field(const Mesh& mesh, const Eigen::MatrixX3d& grid_field);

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
