// Bounding-volume hierarchy over a triangle set: closest point on the surface and first ray hit.
// Used for curve extraction (rays from the projection), closest-point correspondence (thesis
// appendix D) and the report's point-to-surface distances.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace pdeface::fit {

struct SurfaceHit {
  int triangle = -1;                            // index into the triangle list given to the BVH
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();  // weights of the triangle's corners
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double distance = 0;                          // closest point: Euclidean; ray: parameter t
  bool valid() const { return triangle >= 0; }
};

class MeshBvh {
 public:
  // vertices: V x 3; triangles: T x 3 indices into vertices. Both are copied.
  MeshBvh(const Eigen::MatrixX3d& vertices, const Eigen::MatrixX3i& triangles);

  // Closest surface point to p (invalid hit for an empty triangle set).
  SurfaceHit closest_point(const Eigen::Vector3d& p) const;
  // First intersection of origin + t * direction, t in (0, t_max]; invalid when none. Both faces
  // count unless set_front_faces_only(true): then only triangles facing the ray (counter-clockwise
  // seen from the origin, dot(normal, direction) < 0), so a ray that passes an opening of a closed
  // mesh does not stop on the inside of the head behind it.
  SurfaceHit raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_max = 1e30) const;

  void set_front_faces_only(bool on) { front_only_ = on; }
  bool front_faces_only() const { return front_only_; }

  const Eigen::MatrixX3d& vertices() const { return vertices_; }
  const Eigen::MatrixX3i& triangles() const { return triangles_; }

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int left = -1, right = -1;  // children, or -1 for a leaf
    int begin = 0, end = 0;     // leaf range into order_
  };
  int build(int begin, int end, std::vector<Eigen::Vector3d>& centroids);
  Eigen::MatrixX3d vertices_;
  Eigen::MatrixX3i triangles_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
  bool front_only_ = false;
};

// Closest point on triangle (a, b, c) to p; returns the barycentric weights of the point.
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace pdeface::fit
