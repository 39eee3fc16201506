// The openings of the face surface (eyes, mouth): holes cut along rim landmarks, and each
// named hole's upper and lower margins, on which a split curve's points lie inside the opening
// (fit/curve_extraction.h).
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/base/status.h"
#include "fit/curve_extraction.h"
#include "fit/fit_config.h"
#include "fit/mesh_bvh.h"

namespace pdeface::fit::openings {

// One margin of an opening: boundary vertices from corner to corner, ascending in s.
struct Margin {
  std::vector<int> vertices;
  std::vector<double> s, y;
};

// An opening on split curve `curve`, between its corners s0 and s1.
struct OpeningGeometry {
  std::string name;
  int curve = 0;
  double s0 = 0, s1 = 0;  // corners
  Margin upper, lower;
};

// The openings of the surface, sorted by curve and s, and where each of the surface's vertices
// is a triangle corner (bvh triangle, barycentric).
struct Openings {
  std::vector<OpeningGeometry> list;
  std::map<int, std::pair<int, Eigen::Vector3d>> corner_of_vertex;
};

// Each named boundary loop (config.openings, step 3 of extract_curves) of the surface, cut at its extreme-s corners into an upper
// and a lower margin.
Expected<Openings> find_openings(const MeshBvh& bvh, const ProjectionMap& proj, const FitConfig& config);

// Inside an opening, a split curve's point is on its margin: the margin's vertices blended
// linearly in s (exact on any mesh of the source topology).
class MarginPoints {
 public:
  MarginPoints(const MeshBvh& bvh, const std::vector<int>& ids, const Openings& openings,
               const std::vector<int>& split_curves, int n)
      : V_(bvh.vertices()), T_(bvh.triangles()), ids_(ids), openings_(openings), split_curves_(split_curves), n_(n) {}

  // Row `row`'s point at `s` when it lies inside an opening (true), else false.
  bool at(int row, double s, SurfacePoint* out) const;

  Eigen::Vector3d position(const SurfacePoint& p) const;

 private:
  const Eigen::MatrixX3d& V_;
  const Eigen::MatrixX3i& T_;
  const std::vector<int>& ids_;
  const Openings& openings_;
  const std::vector<int>& split_curves_;
  int n_;
};

}  // namespace pdeface::fit::openings
