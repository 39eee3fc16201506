// Point-to-surface measurement between a PDE face and a source mesh (report and the fit's
// choice of smoothing). Distances are metres in, millimetres out of the statistics.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/model/face_model.h"
#include "core/base/status.h"
#include "core/surface/tessellate.h"
#include "fit/curve_extraction.h"
#include "fit/mesh_bvh.h"
#include "fit/triangle_mesh.h"

namespace pdeface::fit {

struct DistanceStats {
  int count = 0;
  double rms_mm = 0, p95_mm = 0, max_mm = 0, mean_mm = 0;
};

// Statistics of distances given in metres.
DistanceStats distance_stats(const std::vector<double>& distances_m);

// A tessellated PDE face (metres) with a BVH for closest-point queries.
struct PdeSurface {
  Mesh mesh;
  SurfaceSamples samples;
  Eigen::MatrixX3d vertices;  // mesh positions as doubles (m)
  Eigen::MatrixX3i triangles;
  MeshBvh bvh;
};

// Solves and tessellates `coefficients` (the model's layout) at `resolution`.
Expected<PdeSurface> make_pde_surface(const FaceModel& model, const Eigen::MatrixXd& coefficients,
                                      const Resolution& resolution);

// Distances (m) from points[indices[i]] to the surface.
std::vector<double> distances_to(const MeshBvh& surface, const Eigen::MatrixX3d& points, const std::vector<int>& indices);

// Distances (m) from the PDE surface's vertices to the source surface, leaving out vertices
// over holes of the source (eyes, mouth): those whose projection ray misses the source.
std::vector<double> pde_to_source(const PdeSurface& pde, const MeshBvh& source_surface, const ProjectionMap& projection);

// The source vertices (model frame) that the curves cover: within the curves' extent in the
// projection's parameter plane and visible along the projection ray (the first surface hit is
// within 0.5 mm of the vertex), so folds the single-valued PDE sheet cannot show are left out.
// surface_bvh holds the face triangles `triangle_ids` of the mesh with `vertices`.
std::vector<int> covered_vertices(const CurveSet& curves, const MeshBvh& surface_bvh,
                                  const std::vector<int>& triangle_ids, const Eigen::MatrixX3i& triangles,
                                  int vertex_count);

}  // namespace pdeface::fit
