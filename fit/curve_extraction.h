// Curve extraction (thesis 4.3.2): the face's boundary curves as points on the neutral mesh.
//
// Curve i lies in the horizontal plane y = heights[i] of the model frame (top to bottom).
// Points on it are found by casting the projection's rays onto the face surface:
//   planar:      rays along -z through (s, y), s = x;
//   cylindrical: rays toward a vertical axis at z = -axis_depth, s = angle from +z (rad).
// Each curve spans [s_left, s_right], the face's extent at that height (smoothed across
// curves), traced from -x to +x. Every sample is stored as a fixed linear combination of mesh
// triangles' corners (a surface hit, or a blend of two hits across a hole such as an eye), so
// the same curves can be read on any mesh of the same topology (exact correspondence).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/model/face_model.h"
#include "core/base/status.h"
#include "fit/fit_config.h"
#include "fit/mesh_bvh.h"
#include "fit/triangle_mesh.h"

namespace pdeface::fit {

// A point as weights over triangle corners of the source mesh: sum_i weight_i * (b_i . corners).
struct SurfacePoint {
  struct Term {
    int triangle = -1;  // triangle index of the source mesh
    Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
    double weight = 1;
  };
  std::vector<Term> terms;
};

// The projection that maps the model frame to the (s, y) parameter plane and back to rays.
struct ProjectionMap {
  Projection kind = Projection::kCylindrical;
  double axis_z = -0.1;  // cylindrical axis position (m)
  // Parameters (s, y) of a point.
  Eigen::Vector2d parameters(const Eigen::Vector3d& p) const;
  // A ray from outside the face toward it: origin and unit direction; reaches the axis at t = reach().
  void ray(double s, double y, Eigen::Vector3d& origin, Eigen::Vector3d& direction) const;
  double reach() const { return 10.0; }
};

// Curves, indexed as the model's coefficient rows: patch curves 0..n-1 (top to bottom), then
// one lower margin per split. With openings, a curve is not a level line: curve i runs
// through (sample_s[i][j], sample_y[i][j]) in the parameter plane. A split curve follows its
// openings' upper margins (the boundary of the source's hole) and its lower row the lower
// margins; the two coincide outside the openings. The curves between two such anchors (or the
// top and bottom levels) blend their shapes linearly by index, so no two curves cross.
struct CurveSet {
  ProjectionMap projection;
  std::vector<double> heights;                    // per curve: y at s = 0 (m), a representative level
  std::vector<double> s_left, s_right;            // extent of each curve
  std::vector<Eigen::VectorXd> sample_s;          // per curve: s of each sample (ascending)
  std::vector<Eigen::VectorXd> sample_y;          // per curve: y of each sample (m)
  std::vector<std::vector<SurfacePoint>> points;  // per curve: samples, v_j = pi j / (S-1)
  int patch_curves = 0;                           // n: rows 0..n-1; rows n.. are lower margins
  std::vector<CurveSplit> splits;                 // the model's splits (openings in v)
  std::vector<int> order;                         // rows top to bottom (a lower margin after its upper)
  int curve_count() const { return int(heights.size()); }
  int samples() const { return points.empty() ? 0 : int(points[0].size()); }
  // U (patch + local u) of row r: curve index / 3, a lower margin's that of its split curve.
  double row_U(int r) const;
  // y of row r at parameter s (linear between samples, constant beyond the ends).
  double height_at(int r, double s) const;
};

// The face surface: triangles of `mesh` whose three vertices lie in [first, last].
std::vector<int> surface_triangles(const TriangleMesh& mesh, int first, int last);

// The face surface by a selection (ascending triangle indices); `mesh` in the model frame for the
// box. Errors name the field: a range beyond the mesh, a group the file does not have, an empty
// selection.
Expected<std::vector<int>> select_surface(const TriangleMesh& mesh, const SurfaceSelection& selection);

// Openings by landmarks (OpeningSpec::rim) on a surface without holes there: each rim's loop
// (shortest edge paths between consecutive rim vertices) cuts the surface, and only the largest
// part stays (what the loop encloses and any interior piece apart from the face are removed). Returns the remaining triangle ids
// (ascending); `loops` (if given) receives each rim's vertex loop.
Expected<std::vector<int>> cut_openings(const TriangleMesh& mesh, const std::vector<int>& triangle_ids,
                                        const std::vector<OpeningSpec>& openings,
                                        std::vector<std::vector<int>>* loops = nullptr);

// Extracts the curves on `mesh` (model frame). `bvh` holds the surface triangles listed in
// `triangle_ids` (bvh triangle k is mesh triangle triangle_ids[k]).
Expected<CurveSet> extract_curves(const MeshBvh& bvh, const std::vector<int>& triangle_ids, const FitConfig& config);

// S x 3 positions of curve `curve` on a mesh of the source topology (vertices in any frame).
Eigen::MatrixXd curve_positions(const CurveSet& curves, int curve, const Eigen::MatrixX3d& vertices,
                                const Eigen::MatrixX3i& triangles);
// S x 2 texture coordinates of curve `curve` (mesh must have texcoords).
Eigen::MatrixXd curve_texcoords(const CurveSet& curves, int curve, const TriangleMesh& mesh);
// Position of one surface point.
Eigen::Vector3d surface_point_position(const SurfacePoint& point, const Eigen::MatrixX3d& vertices,
                                       const Eigen::MatrixX3i& triangles);

// The extent [s_left, s_right] of the curves at height y (linear between the patch curves'
// representative levels); false outside [bottom, top].
bool extent_at(const CurveSet& curves, double y, double& s_left, double& s_right);

}  // namespace pdeface::fit
