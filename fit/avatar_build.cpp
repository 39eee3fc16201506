#include "fit/avatar_build.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "core/formats/model_io.h"
#include "core/surface/tessellate.h"
#include "fit/curve_extraction.h"

namespace pdeface::fit {

namespace {

using nlohmann::json;

Expected<AvatarMaterial> parse_material(const std::string& s, const std::string& field) {
  if (s == "skin") return AvatarMaterial::kSkin;
  if (s == "eye") return AvatarMaterial::kEye;
  if (s == "teeth") return AvatarMaterial::kTeeth;
  if (s == "mouth") return AvatarMaterial::kMouth;
  if (s == "iris") return AvatarMaterial::kIris;
  if (s == "pupil") return AvatarMaterial::kPupil;
  return invalid_argument("unknown material '" + s.substr(0, 64) + "' (expected skin, eye, iris, pupil, teeth or mouth)",
                          field);
}

// Even-odd test of p in the closed polygon `poly` (2-D).
bool inside(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      in = !in;
    }
  }
  return in;
}

// Least-squares sphere centre of the points: |p|^2 = 2 c.p + k.
Eigen::Vector3d sphere_centre(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::MatrixXd a(Eigen::Index(pts.size()), 4);
  Eigen::VectorXd b(Eigen::Index(pts.size()));
  for (size_t i = 0; i < pts.size(); ++i) {
    a.row(Eigen::Index(i)) << 2 * pts[i].x(), 2 * pts[i].y(), 2 * pts[i].z(), 1.0;
    b(Eigen::Index(i)) = pts[i].squaredNorm();
  }
  const Eigen::Vector4d x = a.colPivHouseholderQr().solve(b);
  return x.head<3>();
}

// Where the ray from `c` along unit `d` leaves the triangles (the farthest hit, m); -1 for none
// (Moller-Trumbore, both facings).
double ray_exit(const std::vector<float>& p, const std::vector<uint32_t>& ix, const Eigen::Vector3d& c,
                const Eigen::Vector3d& d) {
  double best = -1;
  auto at = [&](uint32_t v) { return Eigen::Vector3d(p[3 * v], p[3 * v + 1], p[3 * v + 2]); };
  for (size_t t = 0; t + 2 < ix.size(); t += 3) {
    const Eigen::Vector3d v0 = at(ix[t]), e1 = at(ix[t + 1]) - v0, e2 = at(ix[t + 2]) - v0;
    const Eigen::Vector3d h = d.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-18) continue;
    const Eigen::Vector3d s = c - v0;
    const double u = s.dot(h) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    best = std::max(best, e2.dot(q) / det);
  }
  return best;
}

// An eye's sclera for its caps: the part, its centre and its axis (toward the cornea's apex).
struct Sclera {
  const AvatarPart* part = nullptr;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero(), axis = Eigen::Vector3d::UnitZ();
};

// An eye's axis at rest, from its centre `c`: toward the cornea's apex (the sclera vertex
// farthest from `c`) when the cornea bulges out of the ball by more than kCorneaBulge of its
// median radius (ICT's eyeballs: 6.5%), else the face's front, +z, where gaze turns from
// (core/model/gaze.h): on a plain ball (MakeHuman's helper eyes: 0.04%) the farthest vertex
// is any vertex, up and back as likely as forward (hm08's: 112 degrees off +z).
constexpr double kCorneaBulge = 0.01;
Eigen::Vector3d eye_axis(const AvatarPart& sclera, const Eigen::Vector3d& c) {
  std::vector<double> radii;
  double far = -1;
  Eigen::Vector3d apex = Eigen::Vector3d::UnitZ();
  for (size_t v = 0; v < sclera.vertex_count(); ++v) {
    const Eigen::Vector3d q(sclera.positions[3 * v], sclera.positions[3 * v + 1], sclera.positions[3 * v + 2]);
    radii.push_back((q - c).norm());
    if (radii.back() > far) far = radii.back(), apex = (q - c).normalized();
  }
  if (radii.empty()) return Eigen::Vector3d::UnitZ();
  std::nth_element(radii.begin(), radii.begin() + std::ptrdiff_t(radii.size() / 2), radii.end());
  const double median = radii[radii.size() / 2];
  return far > (1 + kCorneaBulge) * median ? apex : Eigen::Vector3d::UnitZ();
}

// An eye cap as its own mesh: rings from `from` to `to` degrees off the eye's axis (a centre
// vertex when `from` is 0), kCapSegments around, each vertex where the ray from the eye's
// centre leaves the sclera, plus kCapLiftM; wound counter-clockwise seen from outside; UVs
// polar (s = around / 1, t = the ring's angle / `to`). `src` gets, per vertex, the source
// vertex of the sclera nearest it (its deltas under the scan's shapes).
constexpr int kCapSegments = 48, kCapRings = 6;
AvatarPart cap_part(const AvatarPartSpec& spec, const Sclera& eye, const std::vector<int>& sclera_source,
                    const Eigen::MatrixX3d& nv, std::vector<int>& src) {
  AvatarPart part;
  part.name = spec.name;
  part.material = spec.material;
  const Eigen::Vector3d a = eye.axis;
  const Eigen::Vector3d e1 = (std::abs(a.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY()).cross(a).normalized();
  const Eigen::Vector3d e2 = a.cross(e1);
  auto add = [&](double theta_deg, double phi) {
    const double t = theta_deg * M_PI / 180;
    const Eigen::Vector3d d = std::cos(t) * a + std::sin(t) * (std::cos(phi) * e1 + std::sin(phi) * e2);
    double r = ray_exit(eye.part->positions, eye.part->indices, eye.centre, d);
    // A ray through a vertex of the sclera (the apex, on the axis) may slip between its
    // triangles: a step aside finds them.
    for (int k = 1; !(r > 0) && k <= 4; ++k) {
      r = ray_exit(eye.part->positions, eye.part->indices, eye.centre, (d + 1e-4 * k * (e1 + e2)).normalized());
    }
    if (!(r > 0)) r = 0.012;  // an eyeball's radius, should no ray find the sclera
    const Eigen::Vector3d p = eye.centre + (r + kCapLiftM) * d;
    for (int c = 0; c < 3; ++c) part.positions.push_back(float(p(c)));
    part.uvs.push_back(float(phi / (2 * M_PI)));
    part.uvs.push_back(float(theta_deg / spec.cap_to_deg));
    int best = sclera_source.front();
    double bd = 1e18;
    for (int v : sclera_source) {
      const double dd = (nv.row(v).transpose() - p).squaredNorm();
      if (dd < bd) bd = dd, best = v;
    }
    src.push_back(best);
  };
  const bool disc = spec.cap_from_deg <= 0;
  const int first_ring = disc ? 1 : 0;
  if (disc) add(0, 0);
  for (int i = first_ring; i <= kCapRings; ++i) {
    const double theta = spec.cap_from_deg + (spec.cap_to_deg - spec.cap_from_deg) * i / kCapRings;
    for (int j = 0; j < kCapSegments; ++j) add(theta, 2 * M_PI * j / kCapSegments);
  }
  auto ring = [&](int i, int j) {
    return uint32_t((disc ? 1 : 0) + (i - first_ring) * kCapSegments + (j % kCapSegments));
  };
  // Seen from outside (along -axis), phi runs counter-clockwise: e1 -> e2 with a = e1 x e2.
  for (int j = 0; j < kCapSegments && disc; ++j) part.indices.insert(part.indices.end(), {0u, ring(1, j), ring(1, j + 1)});
  for (int i = first_ring; i < kCapRings; ++i) {
    for (int j = 0; j < kCapSegments; ++j) {
      part.indices.insert(part.indices.end(), {ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      part.indices.insert(part.indices.end(), {ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  }
  return part;
}


// The triangles of a part: every corner in its vertex range, and its group, box and cut rules.
Expected<std::vector<int>> part_triangles(const FitConfig& config, const SourceData& source, const AvatarPartSpec& spec,
                                          const std::function<bool(int)>& in_range) {
  const TriangleMesh& mesh = source.neutral;
  int group = -1;
  if (!spec.group.empty()) {
    for (size_t g = 0; g < mesh.group_names.size(); ++g) {
      if (mesh.group_names[g] == spec.group) group = int(g);
    }
    if (group < 0) return invalid_argument("the neutral mesh has no group '" + spec.group + "'", spec.name);
  }
  std::vector<char> selected;
  if (spec.cut || spec.uncut) {
    PDEFACE_ASSIGN_OR_RETURN(const std::vector<int> sel, select_surface(mesh, config.surface));
    selected.assign(size_t(mesh.triangle_count()), 0);
    for (int t : sel) selected[size_t(t)] = 1;
    for (int t : source.surface_ids) selected[size_t(t)] = 0;
  }
  const std::array<double, 3>& s = config.layout.scale;
  std::vector<int> tris;
  for (int t = 0; t < mesh.triangle_count(); ++t) {
    bool keep = true;
    for (int c = 0; c < 3 && keep; ++c) {
      const int v = mesh.triangles(t, c);
      keep = in_range(v);
      for (int k = 0; k < 3 && keep && spec.has_box; ++k) {
        keep = mesh.vertices(v, k) >= spec.box_min[size_t(k)] * s[size_t(k)] &&
               mesh.vertices(v, k) <= spec.box_max[size_t(k)] * s[size_t(k)];
      }
    }
    if (keep && group >= 0) keep = size_t(t) < mesh.triangle_group.size() && mesh.triangle_group[size_t(t)] == group;
    if (keep && spec.cut) keep = selected[size_t(t)] != 0;
    if (keep && spec.uncut) keep = selected[size_t(t)] == 0;
    if (keep) tris.push_back(t);
  }
  return tris;
}

// The seam part's triangles: what the PDE sheet does not cover (no face vertex inside its
// outline) and, of that, what connects through kept triangles to the part beyond the face.
std::vector<int> seam_part_triangles(const TriangleMesh& mesh, const SourceData& source, const AvatarPartSpec& spec,
                                     const std::set<int>& surface_vertices, const std::vector<Eigen::Vector2d>& outline,
                                     const std::vector<int>& part_tris) {
  const Eigen::MatrixX3d& nv = mesh.vertices;
  auto in_range = [&](int v) { return v >= spec.first && v <= spec.last; };
  std::vector<int> tris;
  // Leave out what the PDE sheet covers: triangles on a face vertex inside its outline.
  std::vector<char> covered(size_t(mesh.vertex_count()), 0);
  for (int v : surface_vertices) {
    const Eigen::Vector3d p = nv.row(v).transpose();
    if (in_range(v) && inside(outline, source.curves.projection.parameters(p))) covered[size_t(v)] = 1;
  }
  std::vector<int> kept;
  for (int t : part_tris) {
    if (!covered[size_t(mesh.triangles(t, 0))] && !covered[size_t(mesh.triangles(t, 1))] &&
        !covered[size_t(mesh.triangles(t, 2))]) {
      kept.push_back(t);
    }
  }
  // Of the rest, what connects (through kept triangles) to the part beyond the face.
  std::map<int, int> parent;
  std::function<int(int)> find = [&](int x) {
    auto it = parent.find(x);
    if (it == parent.end()) return parent[x] = x;
    if (it->second == x) return x;
    return it->second = find(it->second);
  };
  for (int t : kept) {
    const int r0 = find(mesh.triangles(t, 0));
    for (int c = 1; c < 3; ++c) {
      const int rc = find(mesh.triangles(t, c));
      if (rc != r0) parent[rc] = r0;
    }
  }
  std::set<int> roots;
  for (int t : kept) {
    for (int c = 0; c < 3; ++c) {
      if (mesh.triangles(t, c) >= spec.beyond_face && spec.beyond_face >= 0) roots.insert(find(mesh.triangles(t, c)));
    }
  }
  for (int t : kept) {
    if (spec.beyond_face < 0 || roots.count(find(mesh.triangles(t, 0)))) tris.push_back(t);
  }
  return tris;
}

// A part's mesh: one vertex per (vertex, texcoord) corner pair of its triangles; `src` gets
// each part vertex's source vertex.
AvatarPart part_mesh(const TriangleMesh& mesh, const AvatarPartSpec& spec, const std::vector<int>& tris,
                     std::vector<int>& src) {
  const Eigen::MatrixX3d& nv = mesh.vertices;
  AvatarPart part;
  part.name = spec.name;
  part.material = spec.material;
  std::map<std::pair<int, int>, uint32_t> corner;
  for (int t : tris) {
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.triangles(t, c), w = mesh.tex_triangles(t, c);
      auto [it, added] = corner.emplace(std::make_pair(v, w), uint32_t(src.size()));
      if (added) {
        src.push_back(v);
        for (int d = 0; d < 3; ++d) part.positions.push_back(float(nv(v, d)));
        part.uvs.push_back(w >= 0 ? float(mesh.texcoords(w, 0)) : 0.0f);
        part.uvs.push_back(w >= 0 ? float(mesh.texcoords(w, 1)) : 0.0f);
      }
      part.indices.push_back(it->second);
    }
  }
  return part;
}

// Boundary loops of `tris` by source vertex (UV seams are not holes), as the triangles wind.
std::vector<std::vector<int>> source_boundary_loops(const TriangleMesh& mesh, const std::vector<int>& tris) {
  std::map<std::pair<int, int>, int> edge_count;
  for (int t : tris) {
    for (int c = 0; c < 3; ++c) {
      const int x = mesh.triangles(t, c), y = mesh.triangles(t, (c + 1) % 3);
      ++edge_count[{std::min(x, y), std::max(x, y)}];
    }
  }
  std::multimap<int, int> next;  // directed boundary half-edges, as the triangles wind
  for (int t : tris) {
    for (int c = 0; c < 3; ++c) {
      const int x = mesh.triangles(t, c), y = mesh.triangles(t, (c + 1) % 3);
      if (edge_count[{std::min(x, y), std::max(x, y)}] == 1) next.emplace(x, y);
    }
  }
  std::vector<std::vector<int>> loops;
  while (!next.empty()) {
    std::vector<int> loop;
    int start = next.begin()->first, cur = start;
    for (;;) {
      auto it = next.find(cur);
      if (it == next.end()) break;
      loop.push_back(cur);
      cur = it->second;
      next.erase(it);
      if (cur == start) break;
    }
    loops.push_back(loop);
  }
  return loops;
}

// The seam part's ring, the loop of its boundary nearest the sheet, each ring vertex at the
// nearest point of the face's boundary loop, and the falloff of the vertices near the ring.
Expected<AvatarSeam> build_seam(const TriangleMesh& mesh, const AvatarPartSpec& spec, int part_index,
                                const std::vector<int>& tris, const std::vector<int>& src,
                                const std::vector<Eigen::Vector3d>& bpos, const FaceBoundary& boundary,
                                double seam_blend_mm) {
  const Eigen::MatrixX3d& nv = mesh.vertices;
  std::vector<std::vector<int>> loops = source_boundary_loops(mesh, tris);
  auto to_outline = [&](int v) {
    const Eigen::Vector3d p = nv.row(v).transpose();
    double best = 1e9;
    for (size_t k = 0; k < bpos.size(); ++k) best = std::min(best, (bpos[k] - p).norm());
    return best;
  };
  size_t best_loop = 0;
  double best_score = 1e18;
  for (size_t l = 0; l < loops.size(); ++l) {
    if (loops[l].size() < 8) continue;
    double sum = 0;
    for (int v : loops[l]) sum += to_outline(v);
    const double score = sum / double(loops[l].size());
    if (score < best_score) best_score = score, best_loop = l;
  }
  if (loops.empty()) return invalid_argument("the seam part has no hole for the face", spec.name);
  std::vector<int> ring = loops[best_loop];
  // t of each ring vertex: the nearest point of the face's boundary loop.
  const size_t m = bpos.size();
  std::vector<double> t(ring.size());
  for (size_t k = 0; k < ring.size(); ++k) {
    const Eigen::Vector3d p = nv.row(ring[k]).transpose();
    double best = 1e18;
    for (size_t j = 0; j < m; ++j) {
      const Eigen::Vector3d a0 = bpos[j], a1 = bpos[(j + 1) % m];
      const double l2 = (a1 - a0).squaredNorm();
      const double s = l2 > 0 ? std::clamp((p - a0).dot(a1 - a0) / l2, 0.0, 1.0) : 0.0;
      const double d = (a0 + s * (a1 - a0) - p).norm();
      if (d < best) {
        best = d;
        const double t0 = boundary.t[j], t1 = j + 1 < m ? boundary.t[j + 1] : boundary.t[0] + 4.0;
        t[k] = std::fmod(t0 + s * (t1 - t0), 4.0);
      }
    }
  }
  // Unwrap around the loop; the ring runs the way t grows, or is reversed.
  auto wrap = [](double d) { return d - 4.0 * std::floor((d + 2.0) / 4.0); };
  double total = 0;
  for (size_t k = 0; k < ring.size(); ++k) total += wrap(t[(k + 1) % ring.size()] - t[k]);
  if (total < 0) {
    std::reverse(ring.begin(), ring.end());
    std::reverse(t.begin(), t.end());
  }
  size_t start = size_t(std::min_element(t.begin(), t.end()) - t.begin());
  std::rotate(ring.begin(), ring.begin() + long(start), ring.end());
  std::rotate(t.begin(), t.begin() + long(start), t.end());
  // Strictly ascending, within one turn: a running maximum with a minimum step, then
  // rescaled into [t0, t0 + 4) if the steps pushed it past.
  const double eps = 3.0 / 65536.0;
  std::vector<double> u(ring.size());
  u[0] = t[0];
  for (size_t k = 1; k < ring.size(); ++k) {
    double x = t[k];
    while (x < u[k - 1] - 2.0) x += 4.0;
    u[k] = std::max(x, u[k - 1] + eps);
  }
  const double limit = u[0] + 4.0 - eps;
  if (u.back() > limit) {
    for (double& x : u) x = u[0] + (x - u[0]) * (limit - u[0]) / (u.back() - u[0]);
  }
  // Into [0, 4) ascending (the ones past 4 come first).
  std::vector<std::pair<double, int>> order;
  for (size_t k = 0; k < ring.size(); ++k) order.push_back({std::fmod(u[k], 4.0), ring[k]});
  std::sort(order.begin(), order.end());
  // Each ring source vertex: one part vertex in the ring, its UV copies follow it exactly.
  std::map<int, std::vector<uint32_t>> copies;
  for (uint32_t pv = 0; pv < src.size(); ++pv) copies[src[pv]].push_back(pv);
  AvatarSeam seam;
  seam.part = part_index;
  std::set<uint32_t> in_ring;
  std::map<int, uint32_t> ring_index_of_source;
  for (const auto& [tv, sv] : order) {
    ring_index_of_source[sv] = uint32_t(seam.ring.size());
    seam.ring.push_back(copies[sv][0]);
    seam.ring_t.push_back(float(tv));
    for (uint32_t pv : copies[sv]) in_ring.insert(pv);
  }
  // Falloff: vertices within seam_blend_mm of the ring follow its nearest vertex.
  const double radius = seam_blend_mm * 1e-3;
  for (uint32_t pv = 0; pv < src.size(); ++pv) {
    if (in_ring.count(pv)) {
      const uint32_t r = ring_index_of_source[src[pv]];
      if (seam.ring[r] != pv) {
        seam.blend_vertices.push_back(pv);
        seam.blend_ring.push_back(r);
        seam.blend_weight.push_back(1.0f);
      }
      continue;
    }
    const Eigen::Vector3d p = nv.row(src[pv]).transpose();
    double best = 1e18;
    uint32_t best_r = 0;
    for (uint32_t r = 0; r < seam.ring.size(); ++r) {
      const double d = (nv.row(src[seam.ring[r]]).transpose() - p).norm();
      if (d < best) best = d, best_r = r;
    }
    if (best >= radius) continue;
    const double s = best / radius;
    const double w = 1.0 - s * s * (3.0 - 2.0 * s);
    if (w * 255.0 < 0.5) continue;
    seam.blend_vertices.push_back(pv);
    seam.blend_ring.push_back(best_r);
    seam.blend_weight.push_back(float(w));
  }
  return seam;
}

// Irises (eye parts other than the sclera) share their eye's centre.
void share_eye_centres(const AvatarConfig& ac, AvatarModel& a) {
  for (size_t pi = 0; pi < ac.parts.size(); ++pi) {
    const AvatarPartSpec& spec = ac.parts[pi];
    if (!spec.eye || spec.material == AvatarMaterial::kEye) continue;
    for (size_t e = 0, n = a.eyes.size(); e < n; ++e) {
      if (ac.parts[size_t(a.eyes[e].part)].eye_group == spec.eye_group) {
        AvatarEye eye = a.eyes[e];
        eye.part = int(pi);
        a.eyes.push_back(eye);
        break;
      }
    }
  }
}

// Descriptor deltas from the same shapes the config maps each AU to, each shape stored once:
// a shape is known from an AU that is that one shape (its delta over its weight); an AU
// with a shape no such AU has is stored as a shape of its own.
void add_descriptor_shapes(const FitConfig& config, const SourceData& source, const FaceModel& model,
                           const AvatarConfig& ac, const std::vector<std::vector<int>>& part_source, AvatarModel& a) {
  const Eigen::MatrixX3d& nv = source.neutral.vertices;
  const double threshold = ac.delta_threshold_mm * 1e-3;
  std::map<std::string, const AuSpec*> spec_of;
  for (const AuSpec& s : config.aus) spec_of[s.name] = &s;
  std::map<std::string, uint32_t> shape_index;
  auto add_shape = [&](const std::string& name, const SourceData::Au& au, double scale) {
    AvatarShape sh;
    sh.name = name;
    for (size_t pi = 0; pi < a.parts.size(); ++pi) {
      AvatarPartDelta pd;
      const std::vector<int>& src = part_source[pi];
      for (uint32_t pv = 0; pv < src.size(); ++pv) {
        const Eigen::Vector3d delta = scale * (au.mesh.vertices.row(src[pv]) - nv.row(src[pv])).transpose();
        if (delta.cwiseAbs().maxCoeff() <= threshold) continue;
        pd.vertices.push_back(pv);
        for (int c = 0; c < 3; ++c) pd.deltas.push_back(float(delta(c)));
      }
      sh.parts.push_back(std::move(pd));
    }
    shape_index[name] = uint32_t(a.shapes.size());
    a.shapes.push_back(std::move(sh));
  };
  for (const SourceData::Au& au : source.aus) {
    auto it = spec_of.find(au.name);
    if (it == spec_of.end() || !au.same_topology || it->second->terms.size() != 1) continue;
    const ShapeTerm& t = it->second->terms[0];
    if (!shape_index.count(t.shape) && t.weight != 0) add_shape(t.shape, au, 1.0 / t.weight);
  }
  for (const SourceData::Au& au : source.aus) {
    auto it = spec_of.find(au.name);
    if (!model.find_descriptor(au.name) || it == spec_of.end() || !au.same_topology) continue;
    AvatarDescriptor d;
    d.name = au.name;
    bool known = true;
    for (const ShapeTerm& t : it->second->terms) known = known && shape_index.count(t.shape);
    if (known) {
      for (const ShapeTerm& t : it->second->terms) d.terms.push_back({shape_index[t.shape], float(t.weight)});
    } else {
      add_shape(au.name, au, 1.0);
      d.terms.push_back({shape_index[au.name], 1.0f});
    }
    a.descriptors.push_back(std::move(d));
  }
}

}  // namespace

Expected<AvatarConfig> load_avatar_config(const std::string& path) {
  PDEFACE_ASSIGN_OR_RETURN(const std::string text, read_file(path, 1u << 20));
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return invalid_argument(path + ": not a JSON object", "avatar_config");
  AvatarConfig c;
  for (const auto& [key, value] : j.items()) {
    if (key != "parts" && key != "seam_blend_mm" && key != "delta_threshold_mm") {
      return invalid_argument(path + ": unknown key '" + key + "'", key);
    }
  }
  if (j.contains("seam_blend_mm")) c.seam_blend_mm = j["seam_blend_mm"].get<double>();
  if (j.contains("delta_threshold_mm")) c.delta_threshold_mm = j["delta_threshold_mm"].get<double>();
  if (!j.contains("parts") || !j["parts"].is_array()) return invalid_argument(path + ": needs a parts array", "parts");
  int seams = 0;
  for (size_t i = 0; i < j["parts"].size(); ++i) {
    const json& p = j["parts"][i];
    const std::string field = "parts[" + std::to_string(i) + "]";
    if (!p.is_object() || !p.contains("name") || !p.contains("vertices") || !p["vertices"].is_array() ||
        p["vertices"].size() != 2) {
      return invalid_argument(path + ": a part needs name and vertices [first, last]", field);
    }
    AvatarPartSpec s;
    s.name = p["name"].get<std::string>();
    s.first = p["vertices"][0].get<int>();
    s.last = p["vertices"][1].get<int>();
    if (s.first < 0 || s.last < s.first) return invalid_argument(path + ": bad vertex range", field + ".vertices");
    PDEFACE_ASSIGN_OR_RETURN(s.material, parse_material(p.value("material", "skin"), field + ".material"));
    s.seam = p.value("seam", false);
    s.beyond_face = p.value("beyond_face", -1);
    s.eye_group = p.value("eye", "");
    s.eye = !s.eye_group.empty();
    if (p.contains("cap_deg")) {
      const json& cap = p["cap_deg"];
      if (!cap.is_array() || cap.size() != 2 || !cap[0].is_number() || !cap[1].is_number() || !s.eye ||
          !(cap[0].get<double>() >= 0 && cap[0].get<double>() < cap[1].get<double>() && cap[1].get<double>() <= 90)) {
        return invalid_argument(path + ": cap_deg is [from, to] in 0..90 degrees, from < to, on an eye part",
                                field + ".cap_deg");
      }
      s.cap_from_deg = cap[0].get<double>();
      s.cap_to_deg = cap[1].get<double>();
    }
    s.group = p.value("group", "");
    s.cut = p.value("cut", false);
    s.uncut = p.value("uncut", false);
    if (p.contains("box")) {
      const json& b = p["box"];
      for (const char* key : {"min", "max"}) {
        if (!b.is_object() || !b.contains(key) || !b[key].is_array() || b[key].size() != 3) {
          return invalid_argument(path + ": box is {\"min\": [x, y, z], \"max\": [x, y, z]} in metres", field + ".box");
        }
        for (int k = 0; k < 3; ++k) {
          if (!b[key][size_t(k)].is_number()) return invalid_argument(path + ": box holds numbers", field + ".box");
          (key[1] == 'i' ? s.box_min : s.box_max)[size_t(k)] = b[key][size_t(k)].get<double>();
        }
      }
      s.has_box = true;
    }
    seams += s.seam;
    c.parts.push_back(s);
  }
  if (seams != 1) return invalid_argument(path + ": exactly one part must have \"seam\": true", "parts");
  return c;
}

Expected<AvatarModel> build_avatar(const FitConfig& config, const SourceData& source, const FaceModel& model,
                                   const AvatarConfig& ac) {
  const TriangleMesh& mesh = source.neutral;
  const Eigen::MatrixX3d& nv = mesh.vertices;
  if (!mesh.has_texcoords()) return invalid_argument("the neutral mesh has no texture coordinates", "neutral");
  // The neutral PDE face, fine enough to stand for the sheet's boundary.
  const Resolution fine{12, 145};
  PDEFACE_ASSIGN_OR_RETURN(const SurfaceSamples samples, solve_surface(model, model.neutral, fine));
  const Mesh face = build_mesh(samples, model.metres_per_unit(), fine.u_per_patch);
  PDEFACE_ASSIGN_OR_RETURN(const FaceBoundary boundary, face_boundary(model, face));
  std::vector<Eigen::Vector2d> outline;
  std::vector<Eigen::Vector3d> bpos;
  for (uint32_t v : boundary.vertices) {
    const Eigen::Vector3d p(face.positions[3 * v], face.positions[3 * v + 1], face.positions[3 * v + 2]);
    bpos.push_back(p);
    outline.push_back(source.curves.projection.parameters(p));
  }
  const std::set<int> surface_vertices = [&] {
    std::set<int> s;
    for (int t : source.surface_ids) {
      for (int c = 0; c < 3; ++c) s.insert(mesh.triangles(t, c));
    }
    return s;
  }();

  AvatarModel a;
  a.model_id = model.id;
  std::vector<std::vector<int>> part_source;  // per part: source vertex of each part vertex
  std::map<std::string, std::pair<size_t, Sclera>> scleras;  // eye group: the sclera part's index and axes
  for (size_t pi = 0; pi < ac.parts.size(); ++pi) {
    const AvatarPartSpec& spec = ac.parts[pi];
    if (spec.last >= mesh.vertex_count()) return invalid_argument("vertex range beyond the mesh", spec.name);
    auto in_range = [&](int v) { return v >= spec.first && v <= spec.last; };
    PDEFACE_ASSIGN_OR_RETURN(std::vector<int> tris, part_triangles(config, source, spec, in_range));
    if (spec.seam) {
      tris = seam_part_triangles(mesh, source, spec, surface_vertices, outline, tris);
    }
    if (spec.cap_to_deg > 0) {
      auto it = scleras.find(spec.eye_group);
      if (it == scleras.end()) return invalid_argument("an eye cap needs its eye's sclera listed before it", spec.name);
      Sclera& eye = it->second.second;
      eye.part = &a.parts[it->second.first];
      std::vector<int> src;
      AvatarPart part = cap_part(spec, eye, part_source[it->second.first], nv, src);
      part_source.push_back(std::move(src));
      a.parts.push_back(std::move(part));
      continue;
    }
    if (tris.empty()) return invalid_argument("part has no triangles", spec.name);
    std::vector<int> src;
    AvatarPart part = part_mesh(mesh, spec, tris, src);
    if (spec.seam) {
      PDEFACE_ASSIGN_OR_RETURN(a.seam, build_seam(mesh, spec, int(pi), tris, src, bpos, boundary, ac.seam_blend_mm));
    }
    if (spec.eye && (spec.material == AvatarMaterial::kEye)) {
      std::vector<Eigen::Vector3d> pts;
      for (int v = spec.first; v <= spec.last; ++v) pts.push_back(nv.row(v).transpose());
      const Eigen::Vector3d c = sphere_centre(pts);
      AvatarEye eye;
      eye.part = int(pi);
      for (int d = 0; d < 3; ++d) eye.centre[d] = float(c(d));
      a.eyes.push_back(eye);
      Sclera sc;
      sc.centre = c;
      sc.axis = eye_axis(part, c);
      scleras[spec.eye_group] = {pi, sc};
    }
    part_source.push_back(std::move(src));
    a.parts.push_back(std::move(part));
  }
  share_eye_centres(ac, a);
  add_descriptor_shapes(config, source, model, ac, part_source, a);
  (void)config;
  PDEFACE_RETURN_IF_ERROR(validate_avatar(a));
  return a;
}

}  // namespace pdeface::fit
