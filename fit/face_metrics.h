// Measures of a PDE face as a viewer sees it: how far its shading departs
// from the scan's (normal error), how far apart the two surfaces are in both directions over
// the whole inner face (a membrane over an eye or the mouth shows in PDE -> scan), and how
// many triangles an expression turns inside out against the neutral.
//
// Frames and units: the scan (TriangleMesh vertices, model frame) and the PDE Mesh positions
// are metres in the same frame, the face looking toward +z; distances come out in mm through
// DistanceStats, angles in degrees.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/base/status.h"
#include "core/surface/tessellate.h"
#include "fit/mesh_bvh.h"
#include "fit/surface_distance.h"

namespace pdeface::fit {

// Vertex normals: for each of the V vertices, the area-weighted average of the normals of the
// triangles (T x 3 indices, counter-clockwise from outside) that use it, unit length; a zero
// row where no triangle (or only degenerate ones) uses the vertex. Returns V x 3.
Eigen::MatrixX3d area_weighted_normals(const Eigen::MatrixX3d& vertices, const Eigen::MatrixX3i& triangles);

// The PDE surface normal at a closest-point hit on `mesh` (hit.triangle indexes mesh's
// triangles, as in a MeshBvh built from them): the barycentric interpolation of the three
// vertex normals, renormalised (the shading normal a renderer uses, not the flat face normal).
Eigen::Vector3d interpolated_normal(const Mesh& mesh, const SurfaceHit& hit);

// Visibility from the front: a vertex is occluded when the ray from z = +1 m straight down -z
// through it first meets the scan surface more than `tolerance_m` in front of it (a nostril,
// the inside of a lip, a fold under the eye). `scan_surface` is the scan's face triangles.
// Returns one flag per index in `vertices`, in order.
std::vector<char> occluded_from_front(const MeshBvh& scan_surface, const Eigen::MatrixX3d& points,
                                      const std::vector<int>& vertices, double tolerance_m = 5e-4);

// Nearest-rank percentile (q in [0, 1]) of `values`; NaN when empty.
double percentile(std::vector<double> values, double q);

struct NormalError {
  std::vector<int> vertices;    // scan vertices measured: front-facing (normal.z > 0) candidates
  std::vector<double> degrees;  // angle per measured vertex, same order, in [0, 180]
  double median_deg = 0, p95_deg = 0, max_deg = 0;  // NaN when no vertex qualifies
};

// Normal error: for every candidate scan vertex whose normal (scan_normals, V x 3 unit, e.g.
// from area_weighted_normals) faces the viewer (z > 0), the angle between it and the PDE
// normal (interpolated_normal) at the vertex's closest point on `pde` (`pde_bvh` built from
// pde's positions and indices, e.g. PdeSurface::bvh). scan_points: V x 3 (m).
NormalError normal_error(const Eigen::MatrixX3d& scan_points, const Eigen::MatrixX3d& scan_normals,
                         const std::vector<int>& candidates, const Mesh& pde, const MeshBvh& pde_bvh);

struct BothWays {
  std::vector<int> visible, occluded;  // the inner-face vertices, split by occluded_from_front
  DistanceStats scan_to_pde_all;       // every inner-face vertex to the PDE surface
  DistanceStats scan_to_pde_visible;   // the visible ones
  DistanceStats scan_to_pde_occluded;  // the occluded ones, listed apart
  int pde_vertices = 0;                // PDE vertices measured (all of them)
  double pde_to_scan_p99_mm = 0, pde_to_scan_max_mm = 0, pde_to_scan_rms_mm = 0;
  Eigen::Vector3d pde_to_scan_max_at = Eigen::Vector3d::Zero();  // where the max is (m, a PDE vertex)
};

// Distances both ways. scan -> PDE: each of `inner_face` (indices into scan_points, V x 3 m)
// to the closest point of the PDE surface; visibility by occluded_from_front on
// `scan_surface`. PDE -> scan: every vertex of the PDE surface to the closest point of
// `scan_surface`, with no vertex left out, so a sheet spanning an opening counts.
BothWays distances_both_ways(const Eigen::MatrixX3d& scan_points, const std::vector<int>& inner_face,
                             const MeshBvh& scan_surface, const PdeSurface& pde);

// PDE -> scan only (p99 and max in mm, and the count): every vertex of `pde` to `scan_surface`.
struct PdeToScan {
  int count = 0;
  double p99_mm = 0, max_mm = 0, rms_mm = 0;
  Eigen::Vector3d max_at = Eigen::Vector3d::Zero();  // the PDE vertex farthest from the scan (m)
};
PdeToScan pde_to_scan(const Eigen::MatrixX3d& pde_vertices, const MeshBvh& scan_surface);

// Folded triangles: how many triangles of `posed` (an expression's mesh) have a face normal
// pointing against the same triangle's face normal in `neutral` (dot < 0). Both meshes must
// share the index buffer (the same model, resolution and openings); degenerate triangles in
// either are not counted. Invalid argument when the index buffers differ.
Expected<int> folded_triangles(const Mesh& neutral, const Mesh& posed);

// Band measures: how rough a surface's shading is, so that bands (row-to-row steps of the
// normals across a face, at rest or in motion) show as a figure.
//
// One-ring roughness at a vertex: the angle (deg) between its normal and the mean of the
// normals of its one-ring (the vertices sharing an edge with it). `normals` V x 3 unit (a
// Mesh's shading normals, or area_weighted_normals of a scan); NaN where a vertex has no
// neighbour or the neighbours' mean vanishes. Returns V values.
std::vector<double> one_ring_roughness(const Eigen::MatrixX3d& normals, const Eigen::MatrixX3i& triangles);

// Flags (one per vertex of `vertex_count`) of the vertices at least `rings` edges away from
// every boundary vertex (a vertex on an edge that only one triangle uses); 0 for vertices no
// triangle uses.
std::vector<char> away_from_boundary(int vertex_count, const Eigen::MatrixX3i& triangles, int rings);

// The p99 of one_ring_roughness over the vertices of `region` (indices; NaN values skipped):
// the figure the one-ring ratio divides, a pose's over its own neutral's on the same region.
double one_ring_p99(const Eigen::MatrixX3d& normals, const Eigen::MatrixX3i& triangles, const std::vector<int>& region);

// A Mesh's positions, normals and triangles as Eigen matrices.
Eigen::MatrixX3d mesh_positions(const Mesh& mesh);
Eigen::MatrixX3d mesh_normals(const Mesh& mesh);
Eigen::MatrixX3i mesh_triangles(const Mesh& mesh);

// Per vertex of `ids` (indices into points, V x 3 m), the angle (deg) between its normal (unit)
// and the mean normal over the vertices of `ids` within radius_m: the roughness of a surface at
// that scale, the scan's side of smooth_skin_roughness.
std::vector<double> point_roughness_deg(const Eigen::MatrixX3d& points, const Eigen::MatrixX3d& normals,
                                        const std::vector<int>& ids, double radius_m = 3e-3);

struct SmoothSkin {
  int points = 0;           // candidates measured (smoother than the scan's median)
  double scan_p95_deg = 0;  // the scan's roughness over them
  double pde_p95_deg = 0;   // the PDE's at the same points
  double ratio = 0;         // pde over scan; NaN when nothing qualifies
};

// Smooth-skin roughness at `radius_m` (3 mm): at each candidate scan vertex v (indices into
// scan_points, V x 3 m), the scan's roughness is the angle between its normal (scan_normals,
// unit) and the mean scan normal over the candidates within radius_m of v; the PDE's is the
// same angle between the PDE shading normal at v's closest PDE point (interpolated_normal) and
// the mean of those normals over the same neighbours. Both are read where the scan is smoother
// than its median (cheeks, forehead: where a band shows most): p95 of each, and PDE over scan.
// A surface against itself measures 1.
SmoothSkin smooth_skin_roughness(const Eigen::MatrixX3d& scan_points, const Eigen::MatrixX3d& scan_normals,
                                 const std::vector<int>& candidates, const Mesh& pde, const MeshBvh& pde_bvh,
                                 double radius_m = 3e-3);

// The openings' gaps on the mesh the service serves (build_mesh of FaceBasis::evaluate at
// `resolution`): the widest 3D distance (mm) between an opening's upper and lower margins at
// one column (core opening_gaps).
// Blink gap: the largest over AU45 at weight 1 (both eye openings: names beginning "eye"),
// L45 at 1 (eye_left), R45 at 1 (eye_right) and L45 + R45 at 1 (both), as far as the model
// has those descriptors; -1 when it has none of them or no eye opening.
Expected<double> blink_gap_mm(const FaceModel& model, const Resolution& resolution = {});
// Lip gap: the widest gap of the openings named "mouth" at rest; -1 when there is none.
Expected<double> lip_gap_mm(const FaceModel& model, const Resolution& resolution = {});

}  // namespace pdeface::fit
