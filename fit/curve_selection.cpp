// The face surface the curves are traced on: triangles by vertex range, OBJ group and box
// (fit/curve_extraction.h).
#include <algorithm>
#include <string>

#include "fit/curve_extraction.h"

namespace pdeface::fit {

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

Expected<std::vector<int>> select_surface(const TriangleMesh& mesh, const SurfaceSelection& sel) {
  const int n = mesh.vertex_count();
  for (const auto& r : sel.ranges) {
    if (r[1] >= n) {
      return out_of_range("range [" + std::to_string(r[0]) + ", " + std::to_string(r[1]) + "] is beyond the neutral mesh (" +
                              std::to_string(n) + " vertices)",
                          "surface_vertices");
    }
  }
  std::vector<char> in_range(size_t(n), sel.ranges.empty() ? 1 : 0), excluded(size_t(n), 0);
  for (const auto& r : sel.ranges) std::fill(in_range.begin() + r[0], in_range.begin() + r[1] + 1, 1);
  for (const auto& r : sel.exclude) {
    if (r[0] >= n) continue;
    std::fill(excluded.begin() + r[0], excluded.begin() + std::min(r[1], n - 1) + 1, 1);
  }
  std::vector<char> group_ok;
  if (!sel.groups.empty()) {
    group_ok.assign(mesh.group_names.size(), 0);
    for (const std::string& g : sel.groups) {
      auto it = std::find(mesh.group_names.begin(), mesh.group_names.end(), g);
      if (it == mesh.group_names.end()) {
        return invalid_argument("the neutral mesh has no OBJ group '" + g.substr(0, 64) + "' (" +
                                    std::to_string(mesh.group_names.size()) + " groups)",
                                "surface_groups");
      }
      group_ok[size_t(it - mesh.group_names.begin())] = 1;
    }
  }
  std::vector<int> ids;
  for (int t = 0; t < mesh.triangle_count(); ++t) {
    if (!group_ok.empty()) {
      const int g = size_t(t) < mesh.triangle_group.size() ? mesh.triangle_group[size_t(t)] : -1;
      if (g < 0 || !group_ok[size_t(g)]) continue;
    }
    bool inside = true;
    for (int c = 0; c < 3 && inside; ++c) {
      const int v = mesh.triangles(t, c);
      inside = in_range[size_t(v)] && !excluded[size_t(v)];
      if (inside && sel.has_box) {
        for (int k = 0; k < 3; ++k) {
          const double x = mesh.vertices(v, k);
          inside = inside && x >= sel.box_min[size_t(k)] && x <= sel.box_max[size_t(k)];
        }
      }
    }
    if (inside) ids.push_back(t);
  }
  if (ids.empty()) return invalid_argument("the selection holds no triangle of the neutral mesh", "surface_vertices");
  return ids;
}

}  // namespace pdeface::fit
