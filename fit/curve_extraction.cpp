#include "fit/curve_extraction.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace pdeface::fit {
namespace {

constexpr double kPi = std::numbers::pi;

struct Cast {
  bool hit = false;
  int triangle = -1;  // mesh triangle
  Eigen::Vector3d barycentric, point;
};

Cast cast(const MeshBvh& bvh, const std::vector<int>& ids, const ProjectionMap& proj, double s, double y) {
  Eigen::Vector3d o, d;
  proj.ray(s, y, o, d);
  const SurfaceHit h = bvh.raycast(o, d, proj.reach());
  Cast c;
  if (!h.valid()) return c;
  c.hit = true;
  c.triangle = ids[size_t(h.triangle)];
  c.barycentric = h.barycentric;
  c.point = h.point;
  return c;
}

// Fills misses of a row of casts by blending the nearest hits on either side (linear in s).
std::vector<SurfacePoint> fill_row(const std::vector<Cast>& casts, const Eigen::VectorXd& s) {
  const int n = int(casts.size());
  std::vector<SurfacePoint> out(static_cast<size_t>(n));
  auto single = [&](int i) {
    SurfacePoint p;
    p.terms.push_back({casts[size_t(i)].triangle, casts[size_t(i)].barycentric, 1.0});
    return p;
  };
  for (int i = 0; i < n; ++i) {
    if (casts[size_t(i)].hit) {
      out[size_t(i)] = single(i);
      continue;
    }
    int a = i - 1, b = i + 1;
    while (a >= 0 && !casts[size_t(a)].hit) --a;
    while (b < n && !casts[size_t(b)].hit) ++b;
    if (a < 0 && b >= n) continue;  // caller checks
    if (a < 0) {
      out[size_t(i)] = single(b);
    } else if (b >= n) {
      out[size_t(i)] = single(a);
    } else {
      const double t = (s[i] - s[a]) / (s[b] - s[a]);
      SurfacePoint p;
      p.terms.push_back({casts[size_t(a)].triangle, casts[size_t(a)].barycentric, 1.0 - t});
      p.terms.push_back({casts[size_t(b)].triangle, casts[size_t(b)].barycentric, t});
      out[size_t(i)] = p;
    }
  }
  return out;
}

}  // namespace

Eigen::Vector2d ProjectionMap::parameters(const Eigen::Vector3d& p) const {
  if (kind == Projection::kPlanar) return {p.x(), p.y()};
  return {std::atan2(p.x(), p.z() - axis_z), p.y()};
}

void ProjectionMap::ray(double s, double y, Eigen::Vector3d& origin, Eigen::Vector3d& direction) const {
  if (kind == Projection::kPlanar) {
    origin = {s, y, reach() * 0.5};
    direction = {0, 0, -1};
    return;
  }
  const Eigen::Vector3d out(std::sin(s), 0, std::cos(s));
  origin = Eigen::Vector3d(0, y, axis_z) + reach() * out;
  direction = -out;
}

std::vector<int> surface_triangles(const TriangleMesh& mesh, int first, int last) {
  std::vector<int> ids;
  if (last < 0) last = mesh.vertex_count() - 1;
  for (int t = 0; t < mesh.triangle_count(); ++t) {
    bool inside = true;
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.triangles(t, c);
      inside = inside && v >= first && v <= last;
    }
    if (inside) ids.push_back(t);
  }
  return ids;
}

Eigen::Vector3d surface_point_position(const SurfacePoint& point, const Eigen::MatrixX3d& vertices,
                                       const Eigen::MatrixX3i& triangles) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (const SurfacePoint::Term& t : point.terms) {
    for (int c = 0; c < 3; ++c) {
      p += t.weight * t.barycentric[c] * vertices.row(triangles(t.triangle, c)).transpose();
    }
  }
  return p;
}

Eigen::MatrixXd curve_positions(const CurveSet& curves, int curve, const Eigen::MatrixX3d& vertices,
                                const Eigen::MatrixX3i& triangles) {
  const auto& pts = curves.points[size_t(curve)];
  Eigen::MatrixXd out(Eigen::Index(pts.size()), 3);
  for (size_t j = 0; j < pts.size(); ++j) {
    out.row(Eigen::Index(j)) = surface_point_position(pts[j], vertices, triangles).transpose();
  }
  return out;
}

Eigen::MatrixXd curve_texcoords(const CurveSet& curves, int curve, const TriangleMesh& mesh) {
  const auto& pts = curves.points[size_t(curve)];
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(Eigen::Index(pts.size()), 2);
  for (size_t j = 0; j < pts.size(); ++j) {
    for (const SurfacePoint::Term& t : pts[j].terms) {
      for (int c = 0; c < 3; ++c) {
        const int w = mesh.tex_triangles(t.triangle, c);
        if (w >= 0) out.row(Eigen::Index(j)) += t.weight * t.barycentric[c] * mesh.texcoords.row(w);
      }
    }
  }
  return out;
}

bool extent_at(const CurveSet& curves, double y, double& s_left, double& s_right) {
  const auto& h = curves.heights;
  if (h.empty() || y > h.front() || y < h.back()) return false;
  for (size_t i = 0; i + 1 < h.size(); ++i) {
    if (y <= h[i] && y >= h[i + 1]) {
      const double t = h[i] == h[i + 1] ? 0.0 : (h[i] - y) / (h[i] - h[i + 1]);
      s_left = (1 - t) * curves.s_left[i] + t * curves.s_left[i + 1];
      s_right = (1 - t) * curves.s_right[i] + t * curves.s_right[i + 1];
      return true;
    }
  }
  s_left = curves.s_left.back();
  s_right = curves.s_right.back();
  return true;
}

Expected<CurveSet> extract_curves(const MeshBvh& bvh, const std::vector<int>& ids, const FitConfig& config) {
  if (ids.empty()) return invalid_argument("the face surface has no triangles in the vertex range", "surface_vertices");
  CurveSet cs;
  cs.projection.kind = config.projection;
  cs.projection.axis_z = -config.axis_depth;
  const ProjectionMap& proj = cs.projection;
  const int n = config.curves;
  const int samples = config.samples;

  // Scan range of s: the surface's bounds.
  double s_min = 1e30, s_max = -1e30;
  for (int k = 0; k < int(ids.size()); ++k) {
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d p = bvh.vertices().row(bvh.triangles()(k, c));
      const double s = proj.parameters(p).x();
      s_min = std::min(s_min, s);
      s_max = std::max(s_max, s);
    }
  }

  // Heights.
  cs.heights.resize(static_cast<size_t>(n));
  if (config.vertical_spacing == VerticalSpacing::kUniform) {
    for (int i = 0; i < n; ++i) cs.heights[size_t(i)] = config.top - (config.top - config.bottom) * i / (n - 1);
  } else {
    // Equal 3-D arc length along the centre profile (s = 0).
    const int dense = 2000;
    std::vector<double> ys, lengths;
    Eigen::Vector3d prev;
    bool have_prev = false;
    double total = 0;
    for (int k = 0; k <= dense; ++k) {
      const double y = config.top - (config.top - config.bottom) * k / dense;
      const Cast c = cast(bvh, ids, proj, 0.0, y);
      if (!c.hit) continue;
      if (have_prev) total += (c.point - prev).norm();
      prev = c.point;
      have_prev = true;
      ys.push_back(y);
      lengths.push_back(total);
    }
    if (ys.size() < 2) return invalid_argument("the centre line hits no surface between top and bottom", "curves");
    // Lengths start at the first hit; pin the ends to top and bottom.
    ys.front() = config.top;
    ys.back() = config.bottom;
    size_t k = 0;
    for (int i = 0; i < n; ++i) {
      const double target = total * i / (n - 1);
      while (k + 2 < lengths.size() && lengths[k + 1] < target) ++k;
      const double span = lengths[k + 1] - lengths[k];
      const double t = span > 0 ? std::clamp((target - lengths[k]) / span, 0.0, 1.0) : 0.0;
      cs.heights[size_t(i)] = ys[k] + t * (ys[k + 1] - ys[k]);
    }
    cs.heights.front() = config.top;
    cs.heights.back() = config.bottom;
  }

  // Extents: outermost hits of a dense scan at each height, capped, smoothed, trimmed.
  const int scan = 1201;
  std::vector<double> raw_left(static_cast<size_t>(n)), raw_right(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    double lo = 1e30, hi = -1e30;
    for (int k = 0; k < scan; ++k) {
      const double s = s_min + (s_max - s_min) * k / (scan - 1);
      if (cast(bvh, ids, proj, s, cs.heights[size_t(i)]).hit) {
        lo = std::min(lo, s);
        hi = std::max(hi, s);
      }
    }
    if (!(lo < hi)) {
      return invalid_argument("curve " + std::to_string(i + 1) + " at height " + std::to_string(cs.heights[size_t(i)]) +
                                  " m does not cross the face surface",
                              "curves");
    }
    raw_left[size_t(i)] = std::max(lo, -config.half_width_max);
    raw_right[size_t(i)] = std::min(hi, config.half_width_max);
  }
  cs.s_left.resize(static_cast<size_t>(n));
  cs.s_right.resize(static_cast<size_t>(n));
  const int w = config.width_smoothing;
  for (int i = 0; i < n; ++i) {
    double l = 0, r = 0;
    int count = 0;
    for (int k = std::max(0, i - w); k <= std::min(n - 1, i + w); ++k) {
      l += raw_left[size_t(k)];
      r += raw_right[size_t(k)];
      ++count;
    }
    l /= count;
    r /= count;
    // Never beyond this curve's own hits, then trimmed by the margin.
    cs.s_left[size_t(i)] = std::max(l, raw_left[size_t(i)]) + config.width_margin;
    cs.s_right[size_t(i)] = std::min(r, raw_right[size_t(i)]) - config.width_margin;
    if (!(cs.s_left[size_t(i)] < cs.s_right[size_t(i)])) {
      return invalid_argument("curve " + std::to_string(i + 1) + " has no width left after curves.width_margin",
                              "curves.width_margin");
    }
  }

  // Samples.
  cs.sample_s.resize(static_cast<size_t>(n));
  cs.points.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double y = cs.heights[size_t(i)], l = cs.s_left[size_t(i)], r = cs.s_right[size_t(i)];
    Eigen::VectorXd fraction(samples);
    for (int j = 0; j < samples; ++j) {
      const double v = kPi * j / (samples - 1);
      const bool cheb = config.spacing == SampleSpacing::kChebyshev || config.spacing == SampleSpacing::kArclengthChebyshev;
      fraction[j] = cheb ? 0.5 * (1.0 - std::cos(v)) : double(j) / (samples - 1);
    }
    Eigen::VectorXd s(samples);
    if (config.spacing == SampleSpacing::kUniform || config.spacing == SampleSpacing::kChebyshev) {
      for (int j = 0; j < samples; ++j) s[j] = l + (r - l) * fraction[j];
    } else {
      // Arc length of a dense trace (holes bridged by straight segments).
      const int dense = std::max(8 * samples, 800);
      std::vector<Cast> casts(static_cast<size_t>(dense));
      Eigen::VectorXd ds(dense);
      for (int k = 0; k < dense; ++k) {
        ds[k] = l + (r - l) * k / (dense - 1);
        casts[size_t(k)] = cast(bvh, ids, proj, ds[k], y);
      }
      if (std::none_of(casts.begin(), casts.end(), [](const Cast& c) { return c.hit; })) {
        return invalid_argument("curve " + std::to_string(i + 1) + " does not cross the face surface", "curves");
      }
      std::vector<double> length(size_t(dense), 0.0);
      std::vector<Eigen::Vector3d> p3(static_cast<size_t>(dense));
      for (int k = 0; k < dense; ++k) {
        Eigen::Vector3d q = Eigen::Vector3d::Zero();
        if (casts[size_t(k)].hit) {
          q = casts[size_t(k)].point;
        } else {
          int a = k - 1, b = k + 1;
          while (a >= 0 && !casts[size_t(a)].hit) --a;
          while (b < dense && !casts[size_t(b)].hit) ++b;
          if (a < 0) q = casts[size_t(b)].point;
          else if (b >= dense) q = casts[size_t(a)].point;
          else {
            const double t = (ds[k] - ds[a]) / (ds[b] - ds[a]);
            q = (1 - t) * casts[size_t(a)].point + t * casts[size_t(b)].point;
          }
        }
        p3[size_t(k)] = q;
        if (k > 0) length[size_t(k)] = length[size_t(k - 1)] + (q - p3[size_t(k - 1)]).norm();
      }
      const double total = length.back();
      size_t k = 0;
      for (int j = 0; j < samples; ++j) {
        const double target = total * fraction[j];
        while (k + 2 < length.size() && length[k + 1] < target) ++k;
        const double span = length[k + 1] - length[k];
        const double t = span > 0 ? std::clamp((target - length[k]) / span, 0.0, 1.0) : 0.0;
        s[j] = ds[Eigen::Index(k)] + t * (ds[Eigen::Index(k + 1)] - ds[Eigen::Index(k)]);
      }
      s[0] = l;
      s[samples - 1] = r;
    }
    std::vector<Cast> casts(static_cast<size_t>(samples));
    bool any = false;
    for (int j = 0; j < samples; ++j) {
      casts[size_t(j)] = cast(bvh, ids, proj, s[j], y);
      any = any || casts[size_t(j)].hit;
    }
    if (!any) return invalid_argument("curve " + std::to_string(i + 1) + " does not cross the face surface", "curves");
    cs.sample_s[size_t(i)] = s;
    cs.points[size_t(i)] = fill_row(casts, s);
  }
  return cs;
}

}  // namespace pdeface::fit
