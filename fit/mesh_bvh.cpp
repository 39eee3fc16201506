#include "fit/mesh_bvh.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

namespace pdeface::fit {
namespace {
constexpr int kLeafSize = 8;

double box_distance2(const Eigen::Vector3d& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const Eigen::Vector3d d = (lo - p).cwiseMax(Eigen::Vector3d::Zero()).cwiseMax(p - hi);
  return d.squaredNorm();
}

// Slab test; returns entry t or +inf when the ray misses the box within [0, t_max].
double ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& inv, const Eigen::Vector3d& lo,
               const Eigen::Vector3d& hi, double t_max) {
  double t0 = 0, t1 = t_max;
  for (int d = 0; d < 3; ++d) {
    double a = (lo[d] - o[d]) * inv[d], b = (hi[d] - o[d]) * inv[d];
    if (a > b) std::swap(a, b);
    if (std::isnan(a) || std::isnan(b)) continue;  // 0 * inf: origin on the slab plane
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return std::numeric_limits<double>::infinity();
  }
  return t0;
}
}  // namespace

Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  // Ericson, Real-Time Collision Detection, 5.1.5.
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return {1, 0, 0};  // degenerate triangle
  const double v = vb / denom, w = vc / denom;
  return {1 - v - w, v, w};
}

MeshBvh::MeshBvh(const Eigen::MatrixX3d& vertices, const Eigen::MatrixX3i& triangles)
    : vertices_(vertices), triangles_(triangles) {
  const int n = int(triangles_.rows());
  order_.resize(static_cast<size_t>(n));
  std::vector<Eigen::Vector3d> centroids(static_cast<size_t>(n));
  for (int t = 0; t < n; ++t) {
    order_[size_t(t)] = t;
    centroids[size_t(t)] = (vertices_.row(triangles_(t, 0)) + vertices_.row(triangles_(t, 1)) +
                            vertices_.row(triangles_(t, 2))).transpose() / 3.0;
  }
  nodes_.reserve(static_cast<size_t>(2 * n / kLeafSize + 2));
  if (n > 0) build(0, n, centroids);
}

int MeshBvh::build(int begin, int end, std::vector<Eigen::Vector3d>& centroids) {
  Node node;
  node.lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  node.hi = -node.lo;
  Eigen::Vector3d clo = node.lo, chi = node.hi;
  for (int i = begin; i < end; ++i) {
    const int t = order_[size_t(i)];
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d v = vertices_.row(triangles_(t, c)).transpose();
      node.lo = node.lo.cwiseMin(v);
      node.hi = node.hi.cwiseMax(v);
    }
    clo = clo.cwiseMin(centroids[size_t(t)]);
    chi = chi.cwiseMax(centroids[size_t(t)]);
  }
  const int index = int(nodes_.size());
  nodes_.push_back(node);
  if (end - begin <= kLeafSize) {
    nodes_[size_t(index)].begin = begin;
    nodes_[size_t(index)].end = end;
    return index;
  }
  int axis = 0;
  (chi - clo).maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int a, int b) { return centroids[size_t(a)][axis] < centroids[size_t(b)][axis]; });
  const int left = build(begin, mid, centroids);
  const int right = build(mid, end, centroids);
  nodes_[size_t(index)].left = left;
  nodes_[size_t(index)].right = right;
  return index;
}

SurfaceHit MeshBvh::closest_point(const Eigen::Vector3d& p) const {
  SurfaceHit best;
  if (nodes_.empty()) return best;
  double best_d2 = std::numeric_limits<double>::infinity();
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[size_t(stack[--top])];
    if (box_distance2(p, node.lo, node.hi) >= best_d2) continue;
    if (node.left < 0) {
      for (int i = node.begin; i < node.end; ++i) {
        const int t = order_[size_t(i)];
        const Eigen::Vector3d a = vertices_.row(triangles_(t, 0)), b = vertices_.row(triangles_(t, 1)),
                              c = vertices_.row(triangles_(t, 2));
        const Eigen::Vector3d w = closest_point_on_triangle(p, a, b, c);
        const Eigen::Vector3d q = w[0] * a + w[1] * b + w[2] * c;
        const double d2 = (q - p).squaredNorm();
        if (d2 < best_d2) {
          best_d2 = d2;
          best.triangle = t;
          best.barycentric = w;
          best.point = q;
        }
      }
      continue;
    }
    const Node& l = nodes_[size_t(node.left)];
    const Node& r = nodes_[size_t(node.right)];
    const double dl = box_distance2(p, l.lo, l.hi), dr = box_distance2(p, r.lo, r.hi);
    // Push the farther child first so the nearer one is searched first.
    if (dl < dr) {
      stack[top++] = node.right;
      stack[top++] = node.left;
    } else {
      stack[top++] = node.left;
      stack[top++] = node.right;
    }
  }
  best.distance = std::sqrt(best_d2);
  return best;
}

SurfaceHit MeshBvh::raycast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double t_max) const {
  SurfaceHit best;
  if (nodes_.empty()) return best;
  const Eigen::Vector3d inv = direction.cwiseInverse();
  double best_t = t_max;
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[size_t(stack[--top])];
    if (!(ray_box(origin, inv, node.lo, node.hi, best_t) <= best_t)) continue;
    if (node.left < 0) {
      for (int i = node.begin; i < node.end; ++i) {
        const int t = order_[size_t(i)];
        const Eigen::Vector3d a = vertices_.row(triangles_(t, 0)), b = vertices_.row(triangles_(t, 1)),
                              c = vertices_.row(triangles_(t, 2));
        // Moller-Trumbore, both faces (det = -direction . (e1 x e2): > 0 for a front face).
        const Eigen::Vector3d e1 = b - a, e2 = c - a;
        const Eigen::Vector3d pv = direction.cross(e2);
        const double det = e1.dot(pv);
        if (std::abs(det) < 1e-300 || (front_only_ && det <= 0)) continue;
        const double inv_det = 1.0 / det;
        const Eigen::Vector3d tv = origin - a;
        const double u = tv.dot(pv) * inv_det;
        if (u < 0 || u > 1) continue;
        const Eigen::Vector3d qv = tv.cross(e1);
        const double v = direction.dot(qv) * inv_det;
        if (v < 0 || u + v > 1) continue;
        const double tt = e2.dot(qv) * inv_det;
        if (tt > 0 && tt < best_t) {
          best_t = tt;
          best.triangle = t;
          best.barycentric = {1 - u - v, u, v};
          best.point = origin + tt * direction;
          best.distance = tt;
        }
      }
      continue;
    }
    stack[top++] = node.left;
    stack[top++] = node.right;
  }
  return best;
}

}  // namespace pdeface::fit
