// The openings of the face surface (fit/curve_openings.h).
#include "fit/curve_openings.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>

namespace pdeface::fit {

Expected<std::vector<int>> cut_openings(const TriangleMesh& mesh, const std::vector<int>& triangle_ids,
                                        const std::vector<OpeningSpec>& openings, std::vector<std::vector<int>>* loops) {
  std::vector<int> ids = triangle_ids;
  for (size_t o = 0; o < openings.size(); ++o) {
    const OpeningSpec& spec = openings[o];
    if (spec.rim.empty()) continue;
    const std::string field = "curves.openings[" + std::to_string(o) + "].rim";
    // Edge graph of the current surface.
    std::map<int, std::vector<std::pair<int, double>>> adj;
    std::map<std::pair<int, int>, std::vector<int>> edge_tris;  // edge -> positions in ids
    for (size_t k = 0; k < ids.size(); ++k) {
      for (int c = 0; c < 3; ++c) {
        const int a = mesh.triangles(ids[k], c), b = mesh.triangles(ids[k], (c + 1) % 3);
        const std::pair<int, int> e{std::min(a, b), std::max(a, b)};
        std::vector<int>& list = edge_tris[e];
        if (list.empty()) {
          const double len = (mesh.vertices.row(a) - mesh.vertices.row(b)).norm();
          adj[a].push_back({b, len});
          adj[b].push_back({a, len});
        }
        list.push_back(int(k));
      }
    }
    for (int v : spec.rim) {
      if (!adj.count(v)) {
        return invalid_argument("rim vertex " + std::to_string(v) + " is not on the face surface", field);
      }
    }
    // Shortest edge paths between consecutive rim vertices (Dijkstra), closed into a loop.
    std::vector<int> loop;
    for (size_t r = 0; r < spec.rim.size(); ++r) {
      const int from = spec.rim[r], to = spec.rim[(r + 1) % spec.rim.size()];
      std::map<int, double> dist;
      std::map<int, int> prev;
      std::set<std::pair<double, int>> queue;
      dist[from] = 0;
      queue.insert({0.0, from});
      while (!queue.empty()) {
        const auto [d, v] = *queue.begin();
        queue.erase(queue.begin());
        if (v == to) break;
        for (const auto& [w, len] : adj[v]) {
          auto it = dist.find(w);
          if (it == dist.end() || d + len < it->second) {
            if (it != dist.end()) queue.erase({it->second, w});
            dist[w] = d + len;
            prev[w] = v;
            queue.insert({d + len, w});
          }
        }
      }
      if (!dist.count(to)) {
        return invalid_argument("no path along the surface from rim vertex " + std::to_string(from) + " to " +
                                    std::to_string(to),
                                field);
      }
      std::vector<int> path;
      for (int v = to; v != from; v = prev.at(v)) path.push_back(v);
      std::reverse(path.begin(), path.end());  // from's successor .. to
      loop.push_back(from);
      loop.insert(loop.end(), path.begin(), path.end() - 1);
    }
    std::set<std::pair<int, int>> cut;
    for (size_t i = 0; i < loop.size(); ++i) {
      const int a = loop[i], b = loop[(i + 1) % loop.size()];
      cut.insert({std::min(a, b), std::max(a, b)});
    }
    // Components of the triangles across uncut edges.
    std::vector<int> comp(ids.size(), -1);
    std::vector<int> sizes;
    std::vector<char> touches;
    for (size_t seed = 0; seed < ids.size(); ++seed) {
      if (comp[seed] >= 0) continue;
      const int id = int(sizes.size());
      sizes.push_back(0);
      touches.push_back(0);
      std::vector<int> stack{int(seed)};
      comp[seed] = id;
      while (!stack.empty()) {
        const int k = stack.back();
        stack.pop_back();
        ++sizes.back();
        for (int c = 0; c < 3; ++c) {
          const int a = mesh.triangles(ids[size_t(k)], c), b = mesh.triangles(ids[size_t(k)], (c + 1) % 3);
          const std::pair<int, int> e{std::min(a, b), std::max(a, b)};
          if (cut.count(e)) {
            touches.back() = 1;
            continue;
          }
          for (int nb : edge_tris[e]) {
            if (comp[size_t(nb)] < 0) {
              comp[size_t(nb)] = id;
              stack.push_back(nb);
            }
          }
        }
      }
    }
    const int largest = int(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
    bool encloses = false;
    for (size_t k = 0; k < sizes.size(); ++k) encloses = encloses || (int(k) != largest && touches[k]);
    // Only the largest part stays: what the loop encloses, and any interior piece the surface
    // selection left apart from the face (the back of a mouth cavity cut off by surface_box),
    // which a ray through the opening would otherwise meet.
    std::vector<int> kept;
    for (size_t k = 0; k < ids.size(); ++k) {
      if (comp[k] == largest) kept.push_back(ids[k]);
    }
    if (!encloses) {
      return invalid_argument("the rim's loop encloses nothing: it does not separate any part of the face surface "
                              "(list the vertices in order around the opening)",
                              field);
    }
    ids = std::move(kept);
    if (loops) loops->push_back(loop);
  }
  return ids;
}

namespace openings {
namespace {

// Boundary loops of a triangle set (edges used by one triangle), as vertex cycles.
std::vector<std::vector<int>> boundary_loops(const Eigen::MatrixX3i& tris) {
  std::map<std::pair<int, int>, int> uses;
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    for (int c = 0; c < 3; ++c) {
      const int a = tris(t, c), b = tris(t, (c + 1) % 3);
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::map<int, std::vector<int>> adj;
  for (const auto& [e, n] : uses) {
    if (n != 1) continue;
    adj[e.first].push_back(e.second);
    adj[e.second].push_back(e.first);
  }
  std::set<int> seen;
  std::vector<std::vector<int>> loops;
  for (const auto& [start, next] : adj) {
    if (seen.count(start)) continue;
    std::vector<int> loop{start};
    seen.insert(start);
    int prev = -1, cur = start;
    for (;;) {
      int step = -1;
      for (int v : adj[cur]) {
        if (v != prev && !seen.count(v)) {
          step = v;
          break;
        }
      }
      if (step < 0) break;
      prev = cur;
      cur = step;
      seen.insert(cur);
      loop.push_back(cur);
    }
    if (loop.size() >= 3) loops.push_back(std::move(loop));
  }
  return loops;
}

}  // namespace

Expected<Openings> find_openings(const MeshBvh& bvh, const ProjectionMap& proj, const FitConfig& config) {
  Openings out;
  if (config.openings.empty()) return out;
  const Eigen::MatrixX3d& V = bvh.vertices();
  const Eigen::MatrixX3i& T = bvh.triangles();
  std::vector<OpeningGeometry>& openings = out.list;
  std::map<int, std::pair<int, Eigen::Vector3d>>& corner_of_vertex = out.corner_of_vertex;
  const std::vector<std::vector<int>> loops = boundary_loops(T);
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    for (int c = 0; c < 3; ++c) {
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      b[c] = 1;
      corner_of_vertex.emplace(T(t, c), std::make_pair(int(t), b));
    }
  }
  for (size_t o = 0; o < config.openings.size(); ++o) {
    const OpeningSpec& spec = config.openings[o];
    const std::string field = "curves.openings[" + std::to_string(o) + "]";
    if (spec.vertex >= V.rows()) return out_of_range("vertex is beyond the mesh", field + ".vertex");
    const Eigen::Vector3d q = V.row(spec.vertex).transpose();
    // The loop nearest to the vertex, leaving out the surface's outer boundary (the longest loop).
    size_t outer = 0;
    for (size_t l = 1; l < loops.size(); ++l) {
      if (loops[l].size() > loops[outer].size()) outer = l;
    }
    int best = -1;
    double best_d = 1e30;
    for (size_t l = 0; l < loops.size(); ++l) {
      if (l == outer && loops.size() > 1) continue;
      for (int v : loops[l]) {
        const double d = (V.row(v).transpose() - q).norm();
        if (d < best_d) best_d = d, best = int(l);
      }
    }
    if (best < 0 || best_d > 0.01) {
      return invalid_argument("no hole of the surface within 10 mm of the vertex (is the opening open in the mesh?)",
                              field + ".vertex");
    }
    const std::vector<int>& loop = loops[size_t(best)];
    std::vector<Eigen::Vector2d> sy;
    for (int v : loop) sy.push_back(proj.parameters(V.row(v).transpose()));
    size_t lo = 0, hi = 0;
    for (size_t i = 1; i < loop.size(); ++i) {
      if (sy[i].x() < sy[lo].x()) lo = i;
      if (sy[i].x() > sy[hi].x()) hi = i;
    }
    // The two chains from the lo corner to the hi corner.
    auto chain = [&](int dir) {
      Margin m;
      const size_t count = loop.size();
      for (size_t i = lo;; i = (i + count + size_t(dir)) % count) {
        // Ascending in s: a vertex that steps back (a fold of the margin) is skipped.
        if (m.s.empty() || sy[i].x() > m.s.back() || i == hi) {
          if (i == hi && !m.s.empty() && sy[i].x() <= m.s.back()) m.vertices.pop_back(), m.s.pop_back(), m.y.pop_back();
          m.vertices.push_back(loop[i]);
          m.s.push_back(sy[i].x());
          m.y.push_back(sy[i].y());
        }
        if (i == hi) break;
      }
      return m;
    };
    Margin a = chain(1), b = chain(-1);
    auto mean_y = [](const Margin& m) {
      double t = 0;
      for (double y : m.y) t += y;
      return t / double(m.y.size());
    };
    OpeningGeometry g;
    g.name = spec.name;
    g.curve = spec.curve;
    g.s0 = sy[lo].x();
    g.s1 = sy[hi].x();
    const bool a_up = mean_y(a) >= mean_y(b);
    g.upper = a_up ? a : b;
    g.lower = a_up ? b : a;
    openings.push_back(std::move(g));
  }
  std::sort(openings.begin(), openings.end(), [](const OpeningGeometry& x, const OpeningGeometry& y) {
    return x.curve != y.curve ? x.curve < y.curve : x.s0 < y.s0;
  });
  for (size_t i = 1; i < openings.size(); ++i) {
    if (openings[i].curve == openings[i - 1].curve && openings[i].s0 <= openings[i - 1].s1) {
      return invalid_argument("openings " + openings[i - 1].name + " and " + openings[i].name + " overlap", "curves.openings");
    }
  }
  return out;
}

bool MarginPoints::at(int row, double s, SurfacePoint* out) const {
  const bool upper = row < n_;
  const int curve = upper ? row : split_curves_[size_t(row - n_)];
  for (const OpeningGeometry& g : openings_.list) {
    if (g.curve != curve || !(s > g.s0 && s < g.s1)) continue;
    const Margin& m = upper ? g.upper : g.lower;
    size_t j = size_t(std::upper_bound(m.s.begin(), m.s.end(), s) - m.s.begin());
    j = std::clamp<size_t>(j, 1, m.s.size() - 1) - 1;
    const double span = m.s[j + 1] - m.s[j];
    const double t = span > 0 ? std::clamp((s - m.s[j]) / span, 0.0, 1.0) : 0.0;
    SurfacePoint p;
    const auto& ca = openings_.corner_of_vertex.at(m.vertices[j]);
    const auto& cb = openings_.corner_of_vertex.at(m.vertices[j + 1]);
    p.terms.push_back({ids_[size_t(ca.first)], ca.second, 1.0 - t});
    p.terms.push_back({ids_[size_t(cb.first)], cb.second, t});
    *out = p;
    return true;
  }
  return false;
}

Eigen::Vector3d MarginPoints::position(const SurfacePoint& p) const {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (const SurfacePoint::Term& t : p.terms) {
    // Terms name mesh triangles; the bvh holds them in `ids` order.
    const auto it = std::lower_bound(ids_.begin(), ids_.end(), t.triangle);
    const int k = int(it - ids_.begin());
    for (int c = 0; c < 3; ++c) x += t.weight * t.barycentric[c] * V_.row(T_(k, c)).transpose();
  }
  return x;
}

}  // namespace openings
}  // namespace pdeface::fit
