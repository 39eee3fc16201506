// Curve extraction (fit/curve_extraction.h): the rows' heights, extents and samples on the face
// surface; the surface itself is selected in fit/curve_selection.cpp and its openings found in
// fit/curve_openings.cpp.
#include "fit/curve_extraction.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <set>
#include <string>

#include "fit/curve_openings.h"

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

double CurveSet::row_U(int r) const {
  if (r < patch_curves) return r / 3.0;
  return splits[size_t(r - patch_curves)].curve / 3.0;
}

double CurveSet::height_at(int r, double s) const {
  const Eigen::VectorXd& xs = sample_s[size_t(r)];
  const Eigen::VectorXd& ys = sample_y[size_t(r)];
  const int m = int(xs.size());
  if (m == 0) return heights[size_t(r)];
  if (s <= xs[0]) return ys[0];
  if (s >= xs[m - 1]) return ys[m - 1];
  int j = int(std::upper_bound(xs.data(), xs.data() + m, s) - xs.data()) - 1;
  j = std::clamp(j, 0, m - 2);
  const double span = xs[j + 1] - xs[j];
  const double t = span > 0 ? (s - xs[j]) / span : 0.0;
  return ys[j] + t * (ys[j + 1] - ys[j]);
}

bool extent_at(const CurveSet& curves, double y, double& s_left, double& s_right) {
  const int n = curves.patch_curves > 0 ? curves.patch_curves : curves.curve_count();
  const auto& h = curves.heights;
  if (n == 0 || y > h.front() || y < h[size_t(n - 1)]) return false;
  for (int i = 0; i + 1 < n; ++i) {
    if (y <= h[size_t(i)] && y >= h[size_t(i + 1)]) {
      const double t = h[size_t(i)] == h[size_t(i + 1)] ? 0.0 : (h[size_t(i)] - y) / (h[size_t(i)] - h[size_t(i + 1)]);
      s_left = (1 - t) * curves.s_left[size_t(i)] + t * curves.s_left[size_t(i + 1)];
      s_right = (1 - t) * curves.s_right[size_t(i)] + t * curves.s_right[size_t(i + 1)];
      return true;
    }
  }
  s_left = curves.s_left[size_t(n - 1)];
  s_right = curves.s_right[size_t(n - 1)];
  return true;
}

namespace {

using openings::find_openings;
using openings::Margin;
using openings::MarginPoints;
using openings::OpeningGeometry;
using openings::Openings;

// A curve's height as a function of s: piecewise linear through knots, constant beyond them.
struct HeightFn {
  std::vector<double> s, y;
  static HeightFn level(double y0) { return {{0.0}, {y0}}; }
  double at(double x) const {
    if (s.size() == 1 || x <= s.front()) return y.front();
    if (x >= s.back()) return y.back();
    const size_t j = size_t(std::upper_bound(s.begin(), s.end(), x) - s.begin()) - 1;
    const double span = s[j + 1] - s[j];
    return span > 0 ? y[j] + (x - s[j]) / span * (y[j + 1] - y[j]) : y[j];
  }
};

// Step 1: the scan range of s, the surface's bounds.
std::pair<double, double> scan_range(const MeshBvh& bvh, const std::vector<int>& ids, const ProjectionMap& proj) {
  const Eigen::MatrixX3d& V = bvh.vertices();
  const Eigen::MatrixX3i& T = bvh.triangles();
  double s_min = 1e30, s_max = -1e30;
  for (int k = 0; k < int(ids.size()); ++k) {
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d p = V.row(T(k, c));
      const double s = proj.parameters(p).x();
      s_min = std::min(s_min, s);
      s_max = std::max(s_max, s);
    }
  }
  return {s_min, s_max};
}

// Step 2: the levels (m) of the patch curves without openings, uniform or by arc length on the
// centre line.
Expected<std::vector<double>> curve_levels(const MeshBvh& bvh, const std::vector<int>& ids, const ProjectionMap& proj,
                                           const FitConfig& config) {
  const int n = config.curves;
  std::vector<double> levels(static_cast<size_t>(n));
  if (config.vertical_spacing == VerticalSpacing::kUniform) {
    for (int i = 0; i < n; ++i) levels[size_t(i)] = config.top - (config.top - config.bottom) * i / (n - 1);
    return levels;
  }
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
  ys.front() = config.top;
  ys.back() = config.bottom;
  size_t k = 0;
  for (int i = 0; i < n; ++i) {
    const double target = total * i / (n - 1);
    while (k + 2 < lengths.size() && lengths[k + 1] < target) ++k;
    const double span = lengths[k + 1] - lengths[k];
    const double t = span > 0 ? std::clamp((target - lengths[k]) / span, 0.0, 1.0) : 0.0;
    levels[size_t(i)] = ys[k] + t * (ys[k + 1] - ys[k]);
  }
  levels.front() = config.top;
  levels.back() = config.bottom;
  return levels;
}


// The height functions of the rows: the patch curves first, then one lower margin per split
// curve (the curves that carry openings, ascending).
struct RowHeights {
  std::vector<int> split_curves;
  std::vector<HeightFn> fn;
};

// Step 4: the rows' height functions; between the anchors (the first and last curve, the split
// curves' margins) the lower fn above and the upper fn below are blended.
RowHeights row_heights(const std::vector<double>& levels, const std::vector<OpeningGeometry>& openings, int n) {
  RowHeights out;
  std::vector<int>& split_curves = out.split_curves;
  for (const OpeningGeometry& g : openings) {
    if (split_curves.empty() || split_curves.back() != g.curve) split_curves.push_back(g.curve);
  }
  auto margin_fn = [&](int curve, bool upper) {
    HeightFn f;
    for (const OpeningGeometry& g : openings) {
      if (g.curve != curve) continue;
      const Margin& m = upper ? g.upper : g.lower;
      for (size_t i = 0; i < m.s.size(); ++i) {
        f.s.push_back(m.s[i]);
        f.y.push_back(m.y[i]);
      }
    }
    return f;
  };
  std::map<int, std::pair<HeightFn, HeightFn>> anchors;  // curve -> (upper fn, lower fn)
  anchors[0] = {HeightFn::level(levels.front()), HeightFn::level(levels.front())};
  anchors[n - 1] = {HeightFn::level(levels.back()), HeightFn::level(levels.back())};
  for (int c : split_curves) anchors[c] = {margin_fn(c, true), margin_fn(c, false)};
  const int rows = n + int(split_curves.size());
  std::vector<HeightFn>& fn = out.fn;
  fn.resize(static_cast<size_t>(rows));
  for (int c = 0; c < n; ++c) {
    auto below = anchors.lower_bound(c);
    if (below->first == c) {
      fn[size_t(c)] = below->second.first;
      continue;
    }
    auto above = std::prev(below);
    const double f = double(c - above->first) / double(below->first - above->first);
    if (split_curves.empty()) {
      fn[size_t(c)] = HeightFn::level(levels[size_t(c)]);
      continue;
    }
    // Blend the lower fn of the anchor above with the upper fn of the anchor below, on the
    // union of their knots.
    const HeightFn& a = above->second.second;
    const HeightFn& b = below->second.first;
    HeightFn h;
    std::vector<double> knots = a.s;
    knots.insert(knots.end(), b.s.begin(), b.s.end());
    std::sort(knots.begin(), knots.end());
    knots.erase(std::unique(knots.begin(), knots.end()), knots.end());
    for (double k : knots) {
      h.s.push_back(k);
      h.y.push_back((1 - f) * a.at(k) + f * b.at(k));
    }
    fn[size_t(c)] = h;
  }
  for (size_t k = 0; k < split_curves.size(); ++k) fn[size_t(n) + k] = anchors[split_curves[k]].second;
  return out;
}


// The error of curve i (0-based) that no ray meets: which curve, where its height came from,
// and the height range the face surface covers.
Status missed_curve(const MeshBvh& bvh, const std::vector<int>& ids, const FitConfig& config,
                    const std::vector<int>& split_curves, int i, double y) {
  const int n = config.curves;
  double y_lo = 1e30, y_hi = -1e30;
  for (size_t k = 0; k < ids.size(); ++k) {
    for (int c = 0; c < 3; ++c) {
      const double v = bvh.vertices()(bvh.triangles()(Eigen::Index(k), c), 1);
      y_lo = std::min(y_lo, v);
      y_hi = std::max(y_hi, v);
    }
  }
  char b[160];
  std::snprintf(b, sizeof b, " at y %.1f mm does not cross the face surface, which spans y %.1f to %.1f mm", y * 1000,
                y_lo * 1000, y_hi * 1000);
  std::string which = "curve " + std::to_string(i + 1);
  std::string field = "curves";
  if (i == 0) {
    which += " (the first, " + config.top_origin + ")";
    field = "curves.top";
  } else if (i == n - 1) {
    which += " (the last, " + config.bottom_origin + ")";
    field = "curves.bottom";
  } else if (split_curves.empty() || i < split_curves.front()) {
    // Between the top and the first opening's curve (or the bottom): the blend holds the top.
    which += " (below the first, " + config.top_origin + ")";
    field = "curves.top";
  } else if (i > split_curves.back()) {
    which += " (between the last opening's split curve and the last curve, " + config.bottom_origin + ")";
    field = "curves.bottom";
  }
  std::string why = " (after surface_groups, surface_box and the openings' cuts)";
  if (y > y_hi || y < y_lo) {
    why += (y > y_hi ? ": move the top down or raise surface_box.max[1]" : ": move the bottom up or lower surface_box.min[1]");
    why += ", or give the level by a landmark ({\"vertex\", \"offset\"})";
  } else {
    why += ": at that height no ray toward the face meets a kept triangle (a gap in the selection)";
  }
  return invalid_argument(which + std::string(b) + why, field);
}

// Step 5, the extents: the outermost hits of a dense scan along each patch curve, capped,
// smoothed, trimmed; a lower margin takes its split curve's. Sets cs.s_left, cs.s_right.
Status curve_extents(const MeshBvh& bvh, const std::vector<int>& ids, const FitConfig& config, const RowHeights& rows_fn,
                     const std::vector<OpeningGeometry>& openings, std::pair<double, double> range, CurveSet& cs) {
  const int n = config.curves;
  const std::vector<int>& split_curves = rows_fn.split_curves;
  const std::vector<HeightFn>& fn = rows_fn.fn;
  const ProjectionMap& proj = cs.projection;
  const double s_min = range.first, s_max = range.second;
  const int rows = n + int(split_curves.size());
  const int scan = 1201;
  std::vector<double> raw_left(static_cast<size_t>(n)), raw_right(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    double lo = 1e30, hi = -1e30;
    for (int k = 0; k < scan; ++k) {
      const double s = s_min + (s_max - s_min) * k / (scan - 1);
      if (cast(bvh, ids, proj, s, fn[size_t(i)].at(s)).hit) {
        lo = std::min(lo, s);
        hi = std::max(hi, s);
      }
    }
    if (!(lo < hi)) return missed_curve(bvh, ids, config, split_curves, i, fn[size_t(i)].at(0));
    raw_left[size_t(i)] = std::max(lo, -config.half_width_max);
    raw_right[size_t(i)] = std::min(hi, config.half_width_max);
  }
  cs.s_left.resize(static_cast<size_t>(rows));
  cs.s_right.resize(static_cast<size_t>(rows));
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
    cs.s_left[size_t(i)] = std::max(l, raw_left[size_t(i)]) + config.width_margin;
    cs.s_right[size_t(i)] = std::min(r, raw_right[size_t(i)]) - config.width_margin;
    if (!(cs.s_left[size_t(i)] < cs.s_right[size_t(i)])) {
      return invalid_argument("curve " + std::to_string(i + 1) + " has no width left after curves.width_margin",
                              "curves.width_margin");
    }
  }
  for (size_t k = 0; k < split_curves.size(); ++k) {
    cs.s_left[size_t(n) + k] = cs.s_left[size_t(split_curves[k])];
    cs.s_right[size_t(n) + k] = cs.s_right[size_t(split_curves[k])];
  }
  for (const OpeningGeometry& g : openings) {
    if (!(g.s0 > cs.s_left[size_t(g.curve)] && g.s1 < cs.s_right[size_t(g.curve)])) {
      return invalid_argument("opening " + g.name + " reaches beyond its curve's extent", "curves.openings");
    }
  }
  return Status::ok();
}

// Step 6: the samples' s along patch curve `i` (from cs.s_left to cs.s_right) by the
// configured spacing; arc length is measured on a dense trace (holes bridged by straight
// segments; a split curve's trace runs along its upper margins).
Expected<Eigen::VectorXd> sample_parameters(const MeshBvh& bvh, const std::vector<int>& ids, const FitConfig& config,
                                            const CurveSet& cs, const HeightFn& f, const MarginPoints& margins, int i) {
  const ProjectionMap& proj = cs.projection;
  const int samples = config.samples;
  const double l = cs.s_left[size_t(i)], r = cs.s_right[size_t(i)];
  Eigen::VectorXd s(samples);
  Eigen::VectorXd fraction(samples);
  for (int j = 0; j < samples; ++j) {
    const double v = kPi * j / (samples - 1);
    const bool cheb = config.spacing == SampleSpacing::kChebyshev || config.spacing == SampleSpacing::kArclengthChebyshev;
    fraction[j] = cheb ? 0.5 * (1.0 - std::cos(v)) : double(j) / (samples - 1);
  }
  if (config.spacing == SampleSpacing::kUniform || config.spacing == SampleSpacing::kChebyshev) {
    for (int j = 0; j < samples; ++j) s[j] = l + (r - l) * fraction[j];
    return s;
  }
  const int dense = std::max(8 * samples, 800);
  std::vector<Cast> casts(static_cast<size_t>(dense));
  Eigen::VectorXd ds(dense);
  for (int k = 0; k < dense; ++k) {
    ds[k] = l + (r - l) * k / (dense - 1);
    SurfacePoint mp;
    if (margins.at(i, ds[k], &mp)) {
      casts[size_t(k)].hit = true;
      casts[size_t(k)].point = margins.position(mp);
    } else {
      casts[size_t(k)] = cast(bvh, ids, proj, ds[k], f.at(ds[k]));
    }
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
  return s;
}

// Step 7: neighbouring curves share their v-parameterisation: each curve's sample fractions
// (s - left) / (right - left) become a Gaussian-weighted mean over the curves within
// spacing_smoothing of it, so a feature that only some curves cross (the nose) does not shift
// the samples of the next curve sideways (which shears the sheet between them).
void smooth_spacing(const FitConfig& config, CurveSet& cs) {
  const int n = config.curves;
  const int samples = config.samples;
  if (!(config.spacing_smoothing > 0 && n > 1)) return;
  std::vector<Eigen::VectorXd> fractions(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double l = cs.s_left[size_t(i)], r = cs.s_right[size_t(i)];
    fractions[size_t(i)] = (cs.sample_s[size_t(i)].array() - l) / std::max(1e-300, r - l);
  }
  const double width = config.spacing_smoothing;
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXd mean = Eigen::VectorXd::Zero(samples);
    double total = 0;
    for (int j = 0; j < n; ++j) {
      const double d = (i - j) / width, g = std::exp(-0.5 * d * d);
      if (g < 1e-6) continue;
      mean += g * fractions[size_t(j)];
      total += g;
    }
    mean /= total;
    const double l = cs.s_left[size_t(i)], r = cs.s_right[size_t(i)];
    cs.sample_s[size_t(i)] = (l + (r - l) * mean.array()).matrix();
    cs.sample_s[size_t(i)][0] = l;
    cs.sample_s[size_t(i)][samples - 1] = r;
  }
}

// Step 8: row `i`'s samples on the surface: cast at (s, height(s)), on the margin inside an
// opening, misses filled from their neighbours. Sets cs.heights, sample_s, sample_y, points.
Status sample_row(const MeshBvh& bvh, const std::vector<int>& ids, const FitConfig& config, const RowHeights& rows_fn,
                  const MarginPoints& margins, int i, CurveSet& cs) {
  const int n = config.curves;
  const int samples = config.samples;
  const ProjectionMap& proj = cs.projection;
  const std::vector<int>& split_curves = rows_fn.split_curves;
  const HeightFn& f = rows_fn.fn[size_t(i)];
  cs.heights[size_t(i)] = f.at(0.0);
  const Eigen::VectorXd s = i >= n ? cs.sample_s[size_t(split_curves[size_t(i - n)])] : cs.sample_s[size_t(i)];
  std::vector<Cast> casts(static_cast<size_t>(samples));
  std::vector<SurfacePoint> margin_points(static_cast<size_t>(samples));
  std::vector<char> on_margin(static_cast<size_t>(samples), 0);
  bool any = false;
  Eigen::VectorXd ys(samples);
  for (int j = 0; j < samples; ++j) {
    ys[j] = f.at(s[j]);
    if (margins.at(i, s[j], &margin_points[size_t(j)])) {
      on_margin[size_t(j)] = 1;
      any = true;
      continue;
    }
    casts[size_t(j)] = cast(bvh, ids, proj, s[j], ys[j]);
    any = any || casts[size_t(j)].hit;
  }
  if (!any) return invalid_argument("curve " + std::to_string(i + 1) + " does not cross the face surface", "curves");
  // Margin samples count as hits for filling the row's misses.
  for (int j = 0; j < samples; ++j) {
    if (on_margin[size_t(j)]) casts[size_t(j)].hit = true;
  }
  std::vector<SurfacePoint> row = fill_row(casts, s);
  for (int j = 0; j < samples; ++j) {
    if (on_margin[size_t(j)]) row[size_t(j)] = margin_points[size_t(j)];
  }
  cs.sample_s[size_t(i)] = s;
  cs.sample_y[size_t(i)] = ys;
  cs.points[size_t(i)] = std::move(row);
  return Status::ok();
}

// Step 9: the openings as v-intervals of their split curve's samples.
void opening_intervals(const std::vector<OpeningGeometry>& openings, CurveSet& cs) {
  for (const OpeningGeometry& g : openings) {
    const Eigen::VectorXd& s = cs.sample_s[size_t(g.curve)];
    auto v_of = [&](double x) {
      const int m = int(s.size());
      int j = int(std::upper_bound(s.data(), s.data() + m, x) - s.data()) - 1;
      j = std::clamp(j, 0, m - 2);
      const double f = (x - s[j]) / std::max(1e-300, s[j + 1] - s[j]);
      return kPi * (j + std::clamp(f, 0.0, 1.0)) / (m - 1);
    };
    for (CurveSplit& sp : cs.splits) {
      if (sp.curve == g.curve) sp.openings.push_back({g.name, v_of(g.s0), v_of(g.s1)});
    }
  }
}

}  // namespace

Expected<CurveSet> extract_curves(const MeshBvh& bvh, const std::vector<int>& ids, const FitConfig& config) {
  if (ids.empty()) return invalid_argument("the face surface has no triangles in the vertex range", "surface_vertices");
  CurveSet cs;
  cs.projection.kind = config.projection;
  cs.projection.axis_z = -config.axis_depth;
  const int n = config.curves;
  const std::pair<double, double> range = scan_range(bvh, ids, cs.projection);
  PDEFACE_ASSIGN_OR_RETURN(const std::vector<double> levels, curve_levels(bvh, ids, cs.projection, config));
  PDEFACE_ASSIGN_OR_RETURN(const Openings openings, find_openings(bvh, cs.projection, config));
  const RowHeights heights = row_heights(levels, openings.list, n);
  const std::vector<int>& split_curves = heights.split_curves;
  const int rows = n + int(split_curves.size());
  // Splits in the model's terms (openings as v-intervals, filled in once the samples exist).
  cs.patch_curves = n;
  for (int c : split_curves) {
    CurveSplit sp;
    sp.curve = c;
    cs.splits.push_back(sp);
  }
  for (int c = 0; c < n; ++c) {
    cs.order.push_back(c);
    for (size_t k = 0; k < split_curves.size(); ++k) {
      if (split_curves[k] == c) cs.order.push_back(n + int(k));
    }
  }
  const MarginPoints margins(bvh, ids, openings, split_curves, n);
  PDEFACE_RETURN_IF_ERROR(curve_extents(bvh, ids, config, heights, openings.list, range, cs));
  // Samples: the patch curves' s by the configured spacing; a lower margin takes its split
  // curve's s, so the two margins meet sample for sample outside the openings.
  cs.heights.resize(static_cast<size_t>(rows));
  cs.sample_s.resize(static_cast<size_t>(rows));
  cs.sample_y.resize(static_cast<size_t>(rows));
  cs.points.resize(static_cast<size_t>(rows));
  for (int i = 0; i < n; ++i) {
    PDEFACE_ASSIGN_OR_RETURN(cs.sample_s[size_t(i)],
                             sample_parameters(bvh, ids, config, cs, heights.fn[size_t(i)], margins, i));
  }
  smooth_spacing(config, cs);
  for (int i = 0; i < rows; ++i) PDEFACE_RETURN_IF_ERROR(sample_row(bvh, ids, config, heights, margins, i, cs));
  opening_intervals(openings.list, cs);
  return cs;
}

}  // namespace pdeface::fit
