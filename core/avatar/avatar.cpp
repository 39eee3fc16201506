#include "core/avatar/avatar.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

namespace pdeface {

namespace {

struct V3 {
  double x = 0, y = 0, z = 0;
};
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 operator*(double s, V3 a) { return {s * a.x, s * a.y, s * a.z}; }
double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double norm(V3 a) { return std::sqrt(dot(a, a)); }

V3 at(const std::vector<float>& p, size_t i) { return {p[3 * i], p[3 * i + 1], p[3 * i + 2]}; }
void put(std::vector<float>& p, size_t i, V3 v) {
  p[3 * i] = float(v.x);
  p[3 * i + 1] = float(v.y);
  p[3 * i + 2] = float(v.z);
}

// Closest point of triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5).
V3 closest_on_triangle(V3 p, V3 a, V3 b, V3 c) {
  const V3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const V3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const V3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + (vb * denom) * ab + (vc * denom) * ac;
}

double segment_distance(V3 p, V3 a, V3 b) {
  const V3 ab = b - a;
  const double l2 = dot(ab, ab);
  const double s = l2 > 0 ? std::clamp(dot(p - a, ab) / l2, 0.0, 1.0) : 0.0;
  return norm(p - (a + s * ab));
}

// Area-weighted vertex normals; a vertex on no triangle of area gets +z.
std::vector<float> vertex_normals(const std::vector<float>& positions, const std::vector<uint32_t>& indices) {
  const size_t n = positions.size() / 3;
  std::vector<double> acc(3 * n, 0.0);
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const V3 a = at(positions, indices[t]), b = at(positions, indices[t + 1]), c = at(positions, indices[t + 2]);
    const V3 f = cross(b - a, c - a);
    for (int k = 0; k < 3; ++k) {
      acc[3 * indices[t + k]] += f.x;
      acc[3 * indices[t + k] + 1] += f.y;
      acc[3 * indices[t + k] + 2] += f.z;
    }
  }
  std::vector<float> out(3 * n);
  for (size_t i = 0; i < n; ++i) {
    V3 v{acc[3 * i], acc[3 * i + 1], acc[3 * i + 2]};
    const double l = norm(v);
    put(out, i, l > 0 ? (1.0 / l) * v : V3{0, 0, 1});
  }
  return out;
}

// An eyeball to keep the lids out of: its posed triangles, centre and largest radius (m).
struct EyeBall {
  V3 centre;
  const Mesh* mesh = nullptr;
  double r_max = 0;
};
std::vector<EyeBall> eyeballs(const AvatarModel& avatar, const std::vector<AvatarMeshPart>& parts) {
  std::vector<EyeBall> out;
  for (const AvatarEye& e : avatar.eyes) {
    if (e.part < 0 || size_t(e.part) + 1 >= parts.size()) continue;
    if (avatar.parts[size_t(e.part)].material != AvatarMaterial::kEye) continue;  // the sclera's ball
    EyeBall b;
    b.centre = {e.centre[0], e.centre[1], e.centre[2]};
    b.mesh = &parts[size_t(e.part) + 1].mesh;
    for (size_t i = 0; i < b.mesh->vertex_count(); ++i) b.r_max = std::max(b.r_max, norm(at(b.mesh->positions, i) - b.centre));
    out.push_back(b);
  }
  return out;
}
// Where the ray from the eyeball's centre along unit `dir` leaves its triangles (the farthest
// hit, m); NaN when it meets none (Moller-Trumbore, both facings).
double eyeball_radius(const EyeBall& b, V3 dir) {
  double best = std::numeric_limits<double>::quiet_NaN();
  const std::vector<float>& p = b.mesh->positions;
  const std::vector<uint32_t>& ix = b.mesh->indices;
  for (size_t t = 0; t + 2 < ix.size(); t += 3) {
    const V3 v0 = at(p, ix[t]), e1 = at(p, ix[t + 1]) - v0, e2 = at(p, ix[t + 2]) - v0;
    const V3 h = cross(dir, e2);
    const double det = dot(e1, h);
    if (std::abs(det) < 1e-18) continue;
    const V3 s = b.centre - v0;
    const double u = dot(s, h) / det;
    if (u < 0 || u > 1) continue;
    const V3 q = cross(s, e1);
    const double v = dot(dir, q) / det;
    if (v < 0 || u + v > 1) continue;
    const double dist = dot(e2, q) / det;
    if (dist > 0 && !(dist <= best)) best = dist;
  }
  return best;
}

bool valid_name(const std::string& s) {
  if (s.empty() || s.size() > kMaxNameBytes) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' ||
           c == '-';
  });
}

bool finite(const std::vector<float>& v) {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

int find_part(const std::vector<AvatarMeshPart>& parts, const std::string& name) {
  for (size_t i = 0; i < parts.size(); ++i) {
    if (parts[i].name == name) return int(i);
  }
  return -1;
}

}  // namespace

const char* avatar_material_name(AvatarMaterial m) {
  switch (m) {
    case AvatarMaterial::kSkin: return "skin";
    case AvatarMaterial::kEye: return "eye";
    case AvatarMaterial::kTeeth: return "teeth";
    case AvatarMaterial::kMouth: return "mouth";
    case AvatarMaterial::kIris: return "iris";
    case AvatarMaterial::kPupil: return "pupil";
  }
  return "skin";
}

size_t AvatarModel::vertex_count() const {
  size_t n = 0;
  for (const AvatarPart& p : parts) n += p.vertex_count();
  return n;
}

size_t AvatarModel::held_bytes() const {
  size_t n = sizeof(AvatarModel);
  for (const AvatarPart& p : parts) n += (p.positions.capacity() + p.uvs.capacity() + p.indices.capacity()) * 4;
  for (const AvatarShape& sh : shapes) {
    for (const AvatarPartDelta& pd : sh.parts) n += (pd.vertices.capacity() + pd.deltas.capacity()) * 4 + sizeof(pd);
  }
  for (const AvatarDescriptor& d : descriptors) n += sizeof(d) + d.terms.capacity() * 8;
  n += (seam.ring.capacity() + seam.ring_t.capacity() + seam.blend_vertices.capacity() + seam.blend_ring.capacity() +
        seam.blend_weight.capacity()) * 4;
  return n;
}

size_t AvatarModel::triangle_count() const {
  size_t n = 0;
  for (const AvatarPart& p : parts) n += p.indices.size() / 3;
  return n;
}

Status validate_avatar(const AvatarModel& a) {
  if (!valid_name(a.model_id)) return invalid_argument("must be 1..64 bytes of [A-Za-z0-9._-]", "model_id");
  if (a.parts.empty() || a.parts.size() > kMaxAvatarParts) {
    return invalid_argument("must hold 1.." + std::to_string(kMaxAvatarParts) + " parts", "parts");
  }
  if (a.vertex_count() > kMaxAvatarVertices) return invalid_argument("too many vertices", "parts");
  if (a.triangle_count() > kMaxAvatarTriangles) return invalid_argument("too many triangles", "parts");
  for (size_t i = 0; i < a.parts.size(); ++i) {
    const AvatarPart& p = a.parts[i];
    const std::string f = "parts[" + std::to_string(i) + "]";
    if (!valid_name(p.name) || p.name == "face") return invalid_argument("bad part name", f + ".name");
    for (size_t j = 0; j < i; ++j) {
      if (a.parts[j].name == p.name) return invalid_argument("duplicate part name '" + p.name + "'", f + ".name");
    }
    if (int(p.material) >= kAvatarMaterialCount) return invalid_argument("unknown material", f + ".material");
    const size_t n = p.vertex_count();
    if (n == 0 || p.positions.size() != 3 * n) return invalid_argument("3 numbers per vertex", f + ".positions");
    if (p.uvs.size() != 2 * n) return invalid_argument("2 numbers per vertex", f + ".uvs");
    if (!finite(p.positions) || !finite(p.uvs)) return invalid_argument("non-finite number", f + ".positions");
    // What the file's 16-bit quantization (minimum and step per axis) can hold and read back.
    for (const auto* v : {&p.positions, &p.uvs}) {
      for (float x : *v) {
        if (std::abs(x) > kMaxAvatarCoordinate) {
          return invalid_argument("coordinates must lie within +-1e4", f + (v == &p.uvs ? ".uvs" : ".positions"));
        }
      }
    }
    if (p.indices.empty() || p.indices.size() % 3) return invalid_argument("3 indices per triangle", f + ".indices");
    for (uint32_t v : p.indices) {
      if (v >= n) return invalid_argument("index out of range", f + ".indices");
    }
  }
  auto check_deltas = [&](const std::vector<AvatarPartDelta>& deltas, const std::string& f) -> Status {
    if (deltas.size() != a.parts.size()) return invalid_argument("one entry per part", f + ".parts");
    for (size_t i = 0; i < deltas.size(); ++i) {
      const AvatarPartDelta& pd = deltas[i];
      const std::string g = f + ".parts[" + std::to_string(i) + "]";
      if (pd.deltas.size() != 3 * pd.vertices.size()) return invalid_argument("3 numbers per vertex", g + ".deltas");
      if (!finite(pd.deltas)) return invalid_argument("non-finite delta", g + ".deltas");
      for (size_t k = 0; k < pd.vertices.size(); ++k) {
        if (pd.vertices[k] >= a.parts[i].vertex_count() || (k && pd.vertices[k] <= pd.vertices[k - 1])) {
          return invalid_argument("vertices must be ascending and in range", g + ".vertices");
        }
      }
    }
    return Status::ok();
  };
  if (a.shapes.size() > kMaxDescriptors) return invalid_argument("too many shapes", "shapes");
  for (size_t k = 0; k < a.shapes.size(); ++k) {
    const std::string f = "shapes[" + std::to_string(k) + "]";
    if (!valid_name(a.shapes[k].name)) return invalid_argument("bad shape name", f + ".name");
    PDEFACE_RETURN_IF_ERROR(check_deltas(a.shapes[k].parts, f));
  }
  for (size_t d = 0; d < a.descriptors.size(); ++d) {
    const AvatarDescriptor& ds = a.descriptors[d];
    const std::string f = "descriptors[" + std::to_string(d) + "]";
    if (!valid_name(ds.name)) return invalid_argument("bad descriptor name", f + ".name");
    for (size_t j = 0; j < d; ++j) {
      if (a.descriptors[j].name == ds.name) return invalid_argument("duplicate descriptor '" + ds.name + "'", f);
    }
    if (ds.terms.empty() || ds.terms.size() > 16) return invalid_argument("1..16 terms", f + ".terms");
    for (const auto& [shape, w] : ds.terms) {
      if (shape >= a.shapes.size() || !std::isfinite(w) || std::abs(w) > 16) {
        return invalid_argument("terms name a shape and a finite weight", f + ".terms");
      }
    }
  }
  const AvatarSeam& s = a.seam;
  if (s.part < 0 || size_t(s.part) >= a.parts.size()) return invalid_argument("no such part", "seam.part");
  const size_t hn = a.parts[size_t(s.part)].vertex_count();
  if (s.ring.size() < 3 || s.ring_t.size() != s.ring.size()) return invalid_argument("at least 3, one t each", "seam.ring");
  for (size_t k = 0; k < s.ring.size(); ++k) {
    if (s.ring[k] >= hn) return invalid_argument("vertex out of range", "seam.ring");
    if (!(s.ring_t[k] >= 0 && s.ring_t[k] < 4) || (k && !(s.ring_t[k] > s.ring_t[k - 1]))) {
      return invalid_argument("t must ascend strictly within [0, 4)", "seam.ring_t");
    }
  }
  if (s.blend_ring.size() != s.blend_vertices.size() || s.blend_weight.size() != s.blend_vertices.size()) {
    return invalid_argument("one ring entry and weight per vertex", "seam.blend");
  }
  for (size_t k = 0; k < s.blend_vertices.size(); ++k) {
    if (s.blend_vertices[k] >= hn || s.blend_ring[k] >= s.ring.size()) return invalid_argument("out of range", "seam.blend");
    if (!(s.blend_weight[k] > 0 && s.blend_weight[k] <= 1)) return invalid_argument("weights in (0, 1]", "seam.blend");
  }
  for (size_t e = 0; e < a.eyes.size(); ++e) {
    const AvatarEye& eye = a.eyes[e];
    if (eye.part < 0 || size_t(eye.part) >= a.parts.size()) return invalid_argument("no such part", "eyes.part");
    for (float c : eye.centre) {
      if (!std::isfinite(c)) return invalid_argument("non-finite centre", "eyes.centre");
    }
  }
  return Status::ok();
}

Status check_avatar_matches(const AvatarModel& a, const FaceModel& model) {
  if (a.model_id != model.id) {
    return invalid_argument("avatar is for model '" + a.model_id + "', not '" + model.id + "'", "model_id");
  }
  if (model.closure != Closure::kReflect) return invalid_argument("avatars need a reflect-closure model", "model");
  for (const AvatarDescriptor& d : a.descriptors) {
    if (!model.find_descriptor(d.name)) {
      return invalid_argument("avatar descriptor '" + d.name + "' is not in model '" + model.id + "'", "descriptors");
    }
  }
  return Status::ok();
}

Expected<FaceBoundary> face_boundary(const FaceModel& model, const Mesh& face) {
  if (model.closure != Closure::kReflect || face.wraps) return invalid_argument("needs a reflect-closure face", "model");
  const GridRows g = grid_rows(model, face.u_per_patch);
  const int rows = face.rows, cols = face.cols;
  if (g.rows() != rows || cols < 3 || face.grid_vertex.size() != size_t(rows) * size_t(cols)) {
    return invalid_argument("the mesh is not this model's grid", "mesh");
  }
  const double patches = model.patch_count();
  auto u = [&](int r) { return (g.patch[size_t(r)] + double(g.step[size_t(r)]) / face.u_per_patch) / patches; };
  auto vtx = [&](int r, int c) { return face.grid_vertex[size_t(r) * size_t(cols) + size_t(c)]; };
  FaceBoundary b;
  auto add = [&](uint32_t v, double t) {
    if (!b.vertices.empty() && b.vertices.back() == v) return;
    if (!b.t.empty() && !(t > b.t.back())) return;
    b.vertices.push_back(v);
    b.t.push_back(t);
  };
  for (int c = 0; c < cols; ++c) add(vtx(0, c), double(c) / (cols - 1));
  for (int r = 1; r < rows; ++r) add(vtx(r, cols - 1), 1.0 + u(r));
  for (int c = cols - 2; c >= 0; --c) add(vtx(rows - 1, c), 2.0 + (1.0 - double(c) / (cols - 1)));
  for (int r = rows - 2; r >= 1; --r) add(vtx(r, 0), 3.0 + (1.0 - u(r)));
  return b;
}

void boundary_point(const FaceBoundary& b, const Mesh& face, double t, float out[3]) {
  const size_t n = b.t.size();
  // First entry with t_k > t; the segment is (k - 1, k), cyclic.
  size_t k = size_t(std::upper_bound(b.t.begin(), b.t.end(), t) - b.t.begin());
  size_t i0 = (k + n - 1) % n, i1 = k % n;
  double t0 = b.t[i0], t1 = b.t[i1];
  if (k == 0) t0 -= 4.0;
  if (k == n) t1 += 4.0;
  const double s = t1 > t0 ? std::clamp((t - t0) / (t1 - t0), 0.0, 1.0) : 0.0;
  const V3 p = at(face.positions, b.vertices[i0]), q = at(face.positions, b.vertices[i1]);
  const V3 r = p + s * (q - p);
  out[0] = float(r.x);
  out[1] = float(r.y);
  out[2] = float(r.z);
}

namespace {

// True when the face's triangles run more of its boundary's edges from vertex k + 1 to k than
// from k to k + 1 (the boundary's order). Depends on the index buffer only, not on the pose.
bool face_runs_boundary_backward(const Mesh& face, const FaceBoundary& boundary) {
  const size_t m = boundary.vertices.size();
  std::vector<int64_t> at_k(face.vertex_count(), -1);
  for (size_t k = 0; k < m; ++k) at_k[boundary.vertices[k]] = int64_t(k);
  long forward = 0, backward = 0;
  for (size_t t = 0; t + 2 < face.indices.size(); t += 3) {
    for (int e = 0; e < 3; ++e) {
      const int64_t a = at_k[face.indices[t + size_t(e)]], b = at_k[face.indices[t + size_t((e + 1) % 3)]];
      if (a < 0 || b < 0) continue;
      if (size_t(b) == (size_t(a) + 1) % m) ++forward;
      if (size_t(a) == (size_t(b) + 1) % m) ++backward;
    }
  }
  return backward > forward;
}

}  // namespace

Expected<std::vector<AvatarMeshPart>> assemble_avatar(const FaceModel& model, const AvatarModel& avatar,
                                                      const Mesh& face, const DescriptorWeights& weights,
                                                      const Gaze* gaze) {
  PDEFACE_RETURN_IF_ERROR(check_avatar_matches(avatar, model));
  PDEFACE_ASSIGN_OR_RETURN(const FaceBoundary boundary, face_boundary(model, face));
  std::map<std::string, const AvatarDescriptor*> by_name;
  for (const AvatarDescriptor& d : avatar.descriptors) by_name[d.name] = &d;

  std::vector<AvatarMeshPart> out;
  out.reserve(avatar.parts.size() + 1);
  out.push_back({"face", AvatarMaterial::kSkin, face});
  for (const AvatarPart& p : avatar.parts) {
    AvatarMeshPart m;
    m.name = p.name;
    m.material = p.material;
    m.mesh.positions = p.positions;
    m.mesh.uvs = p.uvs;
    m.mesh.indices = p.indices;
    out.push_back(std::move(m));
  }
  // Pose: rest + sum over the request's descriptors and their shapes of w * weight * delta.
  for (const auto& [index, w] : weights) {
    if (index < 0 || size_t(index) >= model.descriptors.size() || w == 0) continue;
    auto it = by_name.find(model.descriptors[size_t(index)].name);
    if (it == by_name.end()) continue;
    for (const auto& [shape, tw] : it->second->terms) {
      const double f = w * double(tw);
      for (size_t pi = 0; pi < avatar.parts.size(); ++pi) {
        const AvatarPartDelta& pd = avatar.shapes[shape].parts[pi];
        std::vector<float>& pos = out[pi + 1].mesh.positions;
        for (size_t k = 0; k < pd.vertices.size(); ++k) {
          for (int c = 0; c < 3; ++c) pos[3 * pd.vertices[k] + size_t(c)] += float(f * pd.deltas[3 * k + size_t(c)]);
        }
      }
    }
  }

  // Gaze: each eye's parts turn rigidly about the eye's centre.
  if (gaze && !gaze->zero()) {
    for (const AvatarEye& eye : avatar.eyes) {
      const EyeGaze& g = gaze->eyes[eye.centre[0] >= 0 ? 0 : 1];
      if (g.zero()) continue;
      double r[9];
      eye_rotation(g, r);
      const V3 c{eye.centre[0], eye.centre[1], eye.centre[2]};
      std::vector<float>& pos = out[size_t(eye.part) + 1].mesh.positions;
      for (size_t v = 0; v < pos.size() / 3; ++v) {
        const V3 d = at(pos, v) - c;
        put(pos, v, c + V3{r[0] * d.x + r[1] * d.y + r[2] * d.z, r[3] * d.x + r[4] * d.y + r[5] * d.z,
                           r[6] * d.x + r[7] * d.y + r[8] * d.z});
      }
    }
  }

  // The join: ring onto the face's boundary, neighbours follow, a strip closes the rest.
  const AvatarSeam& seam = avatar.seam;
  Mesh& head = out[size_t(seam.part) + 1].mesh;
  std::vector<V3> moved(seam.ring.size());
  for (size_t k = 0; k < seam.ring.size(); ++k) {
    float target[3];
    boundary_point(boundary, face, seam.ring_t[k], target);
    const V3 tv{target[0], target[1], target[2]};
    moved[k] = tv - at(head.positions, seam.ring[k]);
  }
  for (size_t k = 0; k < seam.blend_vertices.size(); ++k) {
    const uint32_t v = seam.blend_vertices[k];
    put(head.positions, v, at(head.positions, v) + double(seam.blend_weight[k]) * moved[seam.blend_ring[k]]);
  }
  for (size_t k = 0; k < seam.ring.size(); ++k) {
    put(head.positions, seam.ring[k], at(head.positions, seam.ring[k]) + moved[k]);
  }
  // Copies of the face's boundary vertices, then the zipper between them and the ring.
  const uint32_t base = uint32_t(head.vertex_count());
  const size_t m = boundary.vertices.size(), n = seam.ring.size();
  for (uint32_t v : boundary.vertices) {
    for (int c = 0; c < 3; ++c) head.positions.push_back(face.positions[3 * size_t(v) + size_t(c)]);
    for (int c = 0; c < 2; ++c) head.uvs.push_back(face.uvs[2 * size_t(v) + size_t(c)]);
  }
  std::vector<uint32_t> strip;
  strip.reserve(3 * (n + m));
  auto ta = [&](size_t i) { return double(seam.ring_t[i % n]) + 4.0 * double(i / n); };
  auto tb = [&](size_t j) { return boundary.t[j % m] + 4.0 * double(j / m); };
  size_t i = 0, j = 0;
  while (i < n || j < m) {
    const bool advance_ring = j >= m || (i < n && ta(i + 1) < tb(j + 1));
    const uint32_t a0 = seam.ring[i % n], b0 = base + uint32_t(j % m);
    if (advance_ring) {
      strip.insert(strip.end(), {a0, seam.ring[(i + 1) % n], b0});
      ++i;
    } else {
      strip.insert(strip.end(), {a0, base + uint32_t((j + 1) % m), b0});
      ++j;
    }
  }
  // Wind the strip as the face is wound, by topology, so that no pose turns it over: a strip
  // triangle (b_j+1, b_j) runs the boundary edge against the face triangle beside it, as two
  // triangles sharing an edge of one consistently wound sheet do. The strip as built runs each
  // copy edge from j + 1 to j, so it is turned when the face runs its boundary that way too.
  if (face_runs_boundary_backward(face, boundary)) {
    for (size_t t = 0; t < strip.size(); t += 3) std::swap(strip[t + 1], strip[t + 2]);
  }
  head.indices.insert(head.indices.end(), strip.begin(), strip.end());
  // Lids onto the posed eyeballs (the face's vertices only; the join is far from the eyes).
  seat_lids_on_eyes(avatar, out);

  for (size_t pi = 1; pi < out.size(); ++pi) {
    Mesh& mm = out[pi].mesh;
    mm.normals = vertex_normals(mm.positions, mm.indices);
  }
  // The join's copies shade as the face does, so the seam does not show in the lighting; so
  // do the ring's vertices (the face's normal at the nearest boundary point), and the head's
  // vertices near the seam turn toward it by their blend weight cubed: under the chin, where
  // the sheet meets the neck at a steep angle, the light then turns over the neck's first
  // millimetres instead of across the narrow strip.
  for (size_t k = 0; k < m; ++k) put(head.normals, base + k, at(face.normals, boundary.vertices[k]));
  auto face_normal_at = [&](double t) {
    const size_t hi = size_t(std::lower_bound(boundary.t.begin(), boundary.t.end(), t) - boundary.t.begin());
    const size_t a = (hi + m - 1) % m, b = hi % m;
    auto gap = [&](size_t q) { return std::min(std::abs(boundary.t[q] - t), 4.0 - std::abs(boundary.t[q] - t)); };
    return at(face.normals, boundary.vertices[gap(a) <= gap(b) ? a : b]);
  };
  for (size_t k = 0; k < seam.blend_vertices.size(); ++k) {
    const double w = std::pow(double(seam.blend_weight[k]), 3);
    const V3 nb = (1 - w) * at(head.normals, seam.blend_vertices[k]) + w * face_normal_at(seam.ring_t[seam.blend_ring[k]]);
    const double l = norm(nb);
    if (l > 0) put(head.normals, seam.blend_vertices[k], (1.0 / l) * nb);
  }
  for (size_t k = 0; k < seam.ring.size(); ++k) put(head.normals, seam.ring[k], face_normal_at(seam.ring_t[k]));
  return out;
}

Expected<SeamMeasure> measure_seam(const FaceModel& model, const AvatarModel& avatar,
                                   const std::vector<AvatarMeshPart>& parts) {
  if (parts.size() != avatar.parts.size() + 1) return invalid_argument("not this avatar's parts", "parts");
  const Mesh& face = parts[0].mesh;
  const Mesh& head = parts[size_t(avatar.seam.part) + 1].mesh;
  PDEFACE_ASSIGN_OR_RETURN(const FaceBoundary b, face_boundary(model, face));
  SeamMeasure s;
  s.boundary_vertices = b.vertices.size();
  s.ring_vertices = avatar.seam.ring.size();
  // The head's triangles near the seam: on a ring vertex, a blended vertex or a copy.
  const size_t rest_vertices = avatar.parts[size_t(avatar.seam.part)].vertex_count();
  std::vector<char> near(head.vertex_count(), 0);
  for (uint32_t v : avatar.seam.ring) near[v] = 1;
  for (uint32_t v : avatar.seam.blend_vertices) near[v] = 1;
  for (size_t v = rest_vertices; v < near.size(); ++v) near[v] = 1;
  std::vector<size_t> tris;
  for (size_t t = 0; t + 2 < head.indices.size(); t += 3) {
    if (near[head.indices[t]] || near[head.indices[t + 1]] || near[head.indices[t + 2]]) tris.push_back(t);
  }
  auto to_head = [&](V3 p) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t t : tris) {
      const V3 q = closest_on_triangle(p, at(head.positions, head.indices[t]), at(head.positions, head.indices[t + 1]),
                                       at(head.positions, head.indices[t + 2]));
      best = std::min(best, norm(p - q));
    }
    return best;
  };
  const size_t m = b.vertices.size(), n = avatar.seam.ring.size();
  for (size_t k = 0; k < m; ++k) {
    const V3 p = at(face.positions, b.vertices[k]), q = at(face.positions, b.vertices[(k + 1) % m]);
    s.gap_mm = std::max({s.gap_mm, 1e3 * to_head(p), 1e3 * to_head(0.5 * (p + q))});
    double ring_d = std::numeric_limits<double>::infinity();
    for (size_t r = 0; r < n; ++r) {
      ring_d = std::min(ring_d, segment_distance(p, at(head.positions, avatar.seam.ring[r]),
                                                 at(head.positions, avatar.seam.ring[(r + 1) % n])));
    }
    s.strip_width_mm = std::max(s.strip_width_mm, 1e3 * ring_d);
  }
  for (size_t r = 0; r < n; ++r) {
    const V3 p = at(head.positions, avatar.seam.ring[r]);
    double d = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < m; ++k) {
      d = std::min(d, segment_distance(p, at(face.positions, b.vertices[k]), at(face.positions, b.vertices[(k + 1) % m])));
    }
    s.ring_gap_mm = std::max(s.ring_gap_mm, 1e3 * d);
  }
  return s;
}

Expected<TeethLipMeasure> measure_teeth_lips(const FaceModel& model, const std::vector<AvatarMeshPart>& parts,
                                             double lip_radius_m) {
  const int teeth_index = find_part(parts, "teeth");
  if (parts.empty() || teeth_index < 0) return invalid_argument("no face or no teeth part", "parts");
  const Mesh& face = parts[0].mesh;
  const Mesh& teeth = parts[size_t(teeth_index)].mesh;
  PDEFACE_ASSIGN_OR_RETURN(const FaceBoundary outer, face_boundary(model, face));
  // The mouth's margins: the face's boundary edges that are not on its outer boundary, below
  // the nose tip (y < 0 in the fitted frame; the eyes' are above it).
  std::map<std::pair<uint32_t, uint32_t>, int> edges;
  for (size_t t = 0; t + 2 < face.indices.size(); t += 3) {
    for (int k = 0; k < 3; ++k) {
      uint32_t a = face.indices[t + size_t(k)], b = face.indices[t + size_t((k + 1) % 3)];
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::vector<char> on_outer(face.vertex_count(), 0);
  for (uint32_t v : outer.vertices) on_outer[v] = 1;
  std::vector<V3> margin;
  for (const auto& [e, count] : edges) {
    if (count != 1 || on_outer[e.first] || on_outer[e.second]) continue;
    for (uint32_t v : {e.first, e.second}) {
      if (face.positions[3 * size_t(v) + 1] < 0) margin.push_back(at(face.positions, v));
    }
  }
  if (margin.empty()) return invalid_argument("the face has no mouth opening", "model");
  std::vector<size_t> lips;
  for (size_t t = 0; t + 2 < face.indices.size(); t += 3) {
    bool near = false;
    for (int k = 0; k < 3 && !near; ++k) {
      const V3 p = at(face.positions, face.indices[t + size_t(k)]);
      for (const V3& q : margin) {
        if (norm(p - q) < lip_radius_m) {
          near = true;
          break;
        }
      }
    }
    if (near) lips.push_back(t);
  }
  TeethLipMeasure r;
  r.lip_triangles = lips.size();
  double best = std::numeric_limits<double>::infinity();
  for (size_t v = 0; v < teeth.vertex_count(); ++v) {
    const V3 p = at(teeth.positions, v);
    bool in_front = false;
    for (size_t t : lips) {
      const V3 a = at(face.positions, face.indices[t]), b = at(face.positions, face.indices[t + 1]),
               c = at(face.positions, face.indices[t + 2]);
      best = std::min(best, norm(p - closest_on_triangle(p, a, b, c)));
      // Straight ahead (+z): barycentric coordinates of p's (x, y) in the triangle's.
      const double det = (b.y - c.y) * (a.x - c.x) + (c.x - b.x) * (a.y - c.y);
      if (std::abs(det) < 1e-14) continue;
      const double l1 = ((b.y - c.y) * (p.x - c.x) + (c.x - b.x) * (p.y - c.y)) / det;
      const double l2 = ((c.y - a.y) * (p.x - c.x) + (a.x - c.x) * (p.y - c.y)) / det;
      const double l3 = 1 - l1 - l2;
      if (l1 < 0 || l2 < 0 || l3 < 0) continue;
      if (p.z > l1 * a.z + l2 * b.z + l3 * c.z) in_front = true;
    }
    if (in_front) ++r.teeth_in_front;
  }
  r.closest_mm = 1e3 * best;
  return r;
}

Expected<EyeLidMeasure> measure_lids_eyes(const AvatarModel& avatar, const std::vector<AvatarMeshPart>& parts) {
  if (parts.size() != avatar.parts.size() + 1) return invalid_argument("not this avatar's parts", "parts");
  const std::vector<EyeBall> balls = eyeballs(avatar, parts);
  if (balls.empty()) return invalid_argument("the avatar has no eyeball", "avatar.eyes");
  const Mesh& face = parts[0].mesh;
  // Rim vertices: on an edge of one triangle. Only those near an eyeball count, which leaves
  // the outer boundary out (on ICT's face it passes no nearer than 19 mm to an eyeball).
  std::map<std::pair<uint32_t, uint32_t>, int> edges;
  for (size_t t = 0; t + 2 < face.indices.size(); t += 3) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = face.indices[t + size_t(k)], b = face.indices[t + size_t((k + 1) % 3)];
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::vector<char> rim(face.vertex_count(), 0);
  for (const auto& [e, count] : edges) {
    if (count == 1) rim[e.first] = rim[e.second] = 1;
  }
  EyeLidMeasure m;
  m.margin_gap_max_mm = -std::numeric_limits<double>::infinity();
  m.margin_gap_min_mm = std::numeric_limits<double>::infinity();
  constexpr double kMarginReach = 0.010;
  for (size_t v = 0; v < face.vertex_count(); ++v) {
    const V3 p = at(face.positions, v);
    for (const EyeBall& b : balls) {
      const double d = norm(p - b.centre);
      if (d > b.r_max + kMarginReach || d <= 0) continue;
      const double r = eyeball_radius(b, (1.0 / d) * (p - b.centre));
      if (!std::isfinite(r)) continue;
      const double gap = d - r;
      if (gap < 0) {
        ++m.inside_vertices;
        m.penetration_mm = std::max(m.penetration_mm, -1e3 * gap);
      }
      if (rim[v] && gap < kMarginReach) {
        ++m.margin_vertices;
        m.margin_gap_max_mm = std::max(m.margin_gap_max_mm, 1e3 * gap);
        m.margin_gap_min_mm = std::min(m.margin_gap_min_mm, 1e3 * gap);
      }
    }
  }
  if (m.margin_vertices == 0) m.margin_gap_max_mm = m.margin_gap_min_mm = 0;
  return m;
}

namespace {

// An orthographic front view (along -z) of a window of the xy plane: per pixel the depth and
// the material of the nearest surface (-1: none).
struct FrontView {
  double x0 = 0, y0 = 0, pixel = 1;
  int nx = 0, ny = 0;
  std::vector<double> depth;
  std::vector<int> material;
  int& at_material(int x, int y) { return material[size_t(y) * size_t(nx) + size_t(x)]; }
  // Draws one triangle of `mesh` (pixel centres inside it, either winding).
  void draw(const Mesh& mesh, size_t t, int mat) {
    const V3 a = at(mesh.positions, mesh.indices[t]), b = at(mesh.positions, mesh.indices[t + 1]),
             c = at(mesh.positions, mesh.indices[t + 2]);
    auto px = [&](double x) { return (x - x0) / pixel - 0.5; };
    auto py = [&](double y) { return (y - y0) / pixel - 0.5; };
    const int xa = std::max(0, int(std::ceil(std::min({px(a.x), px(b.x), px(c.x)}))));
    const int xb = std::min(nx - 1, int(std::floor(std::max({px(a.x), px(b.x), px(c.x)}))));
    const int ya = std::max(0, int(std::ceil(std::min({py(a.y), py(b.y), py(c.y)}))));
    const int yb = std::min(ny - 1, int(std::floor(std::max({py(a.y), py(b.y), py(c.y)}))));
    if (xa > xb || ya > yb) return;
    const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
    if (!(std::abs(area) > 0)) return;
    for (int y = ya; y <= yb; ++y) {
      for (int x = xa; x <= xb; ++x) {
        const double qx = x0 + (x + 0.5) * pixel, qy = y0 + (y + 0.5) * pixel;
        const double w0 = ((b.x - qx) * (c.y - qy) - (b.y - qy) * (c.x - qx)) / area;
        const double w1 = ((c.x - qx) * (a.y - qy) - (c.y - qy) * (a.x - qx)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const double z = w0 * a.z + w1 * b.z + w2 * c.z;
        const size_t i = size_t(y) * size_t(nx) + size_t(x);
        if (z > depth[i]) depth[i] = z, material[i] = mat;
      }
    }
  }
};

// One eye's EyeView from its front view.
EyeView eye_view(FrontView& f) {
  EyeView e;
  double sx = 0, sy = 0;
  for (int y = 0; y < f.ny; ++y) {
    for (int x = 0; x < f.nx; ++x) {
      const int m = f.at_material(x, y);
      if (m == int(AvatarMaterial::kEye)) ++e.opening_pixels;
      if (m == int(AvatarMaterial::kIris)) ++e.opening_pixels, ++e.iris_pixels;
      if (m == int(AvatarMaterial::kPupil)) ++e.opening_pixels, ++e.pupil_pixels, sx += x, sy += y;
    }
  }
  if (e.opening_pixels) {
    e.iris_share = double(e.iris_pixels + e.pupil_pixels) / double(e.opening_pixels);
    e.pupil_share = double(e.pupil_pixels) / double(e.opening_pixels);
  }
  if (!e.pupil_pixels) {
    e.pupil_x = e.pupil_y = std::numeric_limits<double>::quiet_NaN();
    return e;
  }
  const double cx = sx / double(e.pupil_pixels), cy = sy / double(e.pupil_pixels);
  e.pupil_x = f.x0 + (cx + 0.5) * f.pixel;
  e.pupil_y = f.y0 + (cy + 0.5) * f.pixel;
  const int row = std::clamp(int(std::lround(cy)), 0, f.ny - 1);
  int first = f.nx, last = -1;
  for (int x = 0; x < f.nx; ++x) {
    const int m = f.at_material(x, row);
    if (m == int(AvatarMaterial::kIris) || m == int(AvatarMaterial::kPupil)) first = std::min(first, x), last = std::max(last, x);
  }
  bool left = false, right = false;
  for (int x = 0; x < f.nx; ++x) {
    if (f.at_material(x, row) != int(AvatarMaterial::kEye)) continue;
    left = left || x < first;
    right = right || x > last;
  }
  e.sclera_both_sides = left && right;
  e.iris_width_m = last >= first ? (last - first + 1) * f.pixel : 0;
  return e;
}

}  // namespace

Expected<std::vector<EyeView>> measure_eyes_front(const AvatarModel& avatar, const std::vector<AvatarMeshPart>& parts,
                                                  double pixel_m) {
  if (parts.size() != avatar.parts.size() + 1) return invalid_argument("not this avatar's parts", "parts");
  if (!(pixel_m >= 1e-5 && pixel_m <= 1e-2)) return invalid_argument("must be in 1e-5..1e-2 m", "pixel_m");
  std::vector<EyeView> out;
  for (const EyeBall& b : eyeballs(avatar, parts)) {
    double lo[2] = {1e30, 1e30}, hi[2] = {-1e30, -1e30};
    for (size_t i = 0; i < b.mesh->vertex_count(); ++i) {
      for (int k = 0; k < 2; ++k) {
        lo[k] = std::min(lo[k], double(b.mesh->positions[3 * i + size_t(k)]));
        hi[k] = std::max(hi[k], double(b.mesh->positions[3 * i + size_t(k)]));
      }
    }
    FrontView f;
    f.x0 = lo[0], f.y0 = lo[1], f.pixel = pixel_m;
    f.nx = std::max(1, int(std::ceil((hi[0] - lo[0]) / pixel_m)));
    f.ny = std::max(1, int(std::ceil((hi[1] - lo[1]) / pixel_m)));
    if (size_t(f.nx) * size_t(f.ny) > (size_t(1) << 24)) return invalid_argument("too many pixels for the eyeball's size", "pixel_m");
    f.depth.assign(size_t(f.nx) * size_t(f.ny), -std::numeric_limits<double>::infinity());
    f.material.assign(f.depth.size(), -1);
    for (const AvatarMeshPart& p : parts) {
      for (size_t t = 0; t + 2 < p.mesh.indices.size(); t += 3) f.draw(p.mesh, t, int(p.material));
    }
    out.push_back(eye_view(f));
  }
  return out;
}

namespace {

// The face's boundary vertices (on an edge of exactly one triangle), as flags.
std::vector<char> boundary_flags(const Mesh& face) {
  std::vector<uint64_t> keys;
  keys.reserve(face.indices.size());
  for (size_t t = 0; t + 2 < face.indices.size(); t += 3) {
    for (int k = 0; k < 3; ++k) {
      const uint64_t a = face.indices[t + size_t(k)], b = face.indices[t + size_t((k + 1) % 3)];
      keys.push_back(std::min(a, b) << 32 | std::max(a, b));
    }
  }
  std::sort(keys.begin(), keys.end());
  std::vector<char> out(face.vertex_count(), 0);
  for (size_t i = 0; i < keys.size();) {
    size_t j = i;
    while (j < keys.size() && keys[j] == keys[i]) ++j;
    if (j - i == 1) out[keys[i] >> 32] = out[keys[i] & 0xffffffffu] = 1;
    i = j;
  }
  return out;
}

// Quadratic smooth maximum of x and 0 over [-w, w]: x above w, 0 below -w, C1 between.
double smooth_max0(double x, double w) {
  if (x >= w) return x;
  if (x <= -w) return 0;
  return (x + w) * (x + w) / (4 * w);
}

}  // namespace

size_t seat_lids_on_eyes(const AvatarModel& avatar, std::vector<AvatarMeshPart>& parts, const LidSeating& o) {
  if (parts.size() != avatar.parts.size() + 1 || !(o.falloff_m > 0) || !(o.margin_m >= 0) || !(o.seat_radius_m >= 0)) {
    return 0;
  }
  const std::vector<EyeBall> balls = eyeballs(avatar, parts);
  Mesh& face = parts[0].mesh;
  const size_t nv = face.vertex_count();
  std::vector<char> moved(nv, 0);
  // 1. Seat the margins: each rim vertex standing off an eyeball by less than seat_reach_m
  // goes onto it (r + margin), and the lid around it follows with weight (1 - s / R)^2 at
  // distance s from the nearest such rim vertex (R = seat_radius_m), along the ray from the
  // eyeball's centre, inward only.
  if (o.seat_radius_m > 0) {
    const std::vector<char> rim = boundary_flags(face);
    for (const EyeBall& b : balls) {
      std::vector<V3> seated;
      for (size_t v = 0; v < nv; ++v) {
        if (!rim[v]) continue;
        const V3 p = at(face.positions, v);
        const double d = norm(p - b.centre);
        if (d <= 0 || d > b.r_max + o.seat_reach_m) continue;
        const double r = eyeball_radius(b, (1.0 / d) * (p - b.centre));
        if (std::isfinite(r) && d - r < o.seat_reach_m) seated.push_back(p);
      }
      if (seated.empty()) continue;
      std::vector<V3> next(nv);
      std::vector<char> change(nv, 0);
      for (size_t v = 0; v < nv; ++v) {
        const V3 p = at(face.positions, v);
        const double d = norm(p - b.centre);
        if (d <= 0 || d > b.r_max + o.seat_reach_m + o.seat_radius_m) continue;
        double s = std::numeric_limits<double>::infinity();
        for (const V3& q : seated) s = std::min(s, norm(p - q));
        if (s >= o.seat_radius_m) continue;
        const V3 dir = (1.0 / d) * (p - b.centre);
        const double r = eyeball_radius(b, dir);
        if (!std::isfinite(r)) continue;
        const double target = r + o.margin_m;
        if (d <= target) continue;
        const double w = (1 - s / o.seat_radius_m) * (1 - s / o.seat_radius_m);
        next[v] = b.centre + (d + w * (target - d)) * dir;
        change[v] = 1;
      }
      for (size_t v = 0; v < nv; ++v) {
        if (change[v]) put(face.positions, v, next[v]), moved[v] = 1;
      }
    }
  }
  // 2. Push out: no face vertex stays inside an eyeball (+ margin).
  for (size_t v = 0; v < nv; ++v) {
    V3 p = at(face.positions, v);
    bool changed = false;
    for (const EyeBall& b : balls) {
      const double d = norm(p - b.centre);
      if (d >= b.r_max + o.margin_m + o.falloff_m || d <= 0) continue;
      const V3 dir = (1.0 / d) * (p - b.centre);
      const double r = eyeball_radius(b, dir);
      if (!std::isfinite(r)) continue;
      const double target = r + o.margin_m, x = d - target;
      if (x >= o.falloff_m) continue;
      p = b.centre + (target + smooth_max0(x, o.falloff_m)) * dir;
      changed = true;
    }
    if (changed) {
      put(face.positions, v, p);
      moved[v] = 1;
    }
  }
  size_t count = 0;
  for (char m : moved) count += m ? 1 : 0;
  if (count == 0) return 0;
  // The normals of every corner of a triangle that moved: area-weighted over the posed face
  // (they agree with the analytic ones to about 0.1 deg where nothing moved).
  const std::vector<float> n = vertex_normals(face.positions, face.indices);
  std::vector<char> renormal(nv, 0);
  for (size_t t = 0; t + 2 < face.indices.size(); t += 3) {
    const uint32_t a = face.indices[t], b = face.indices[t + 1], c = face.indices[t + 2];
    if (moved[a] || moved[b] || moved[c]) renormal[a] = renormal[b] = renormal[c] = 1;
  }
  // Keep the face's orientation (build_mesh turns its normals toward +z).
  double agree = 0;
  for (size_t v = 0; v < nv; ++v) {
    if (!renormal[v]) agree += dot(at(n, v), at(face.normals, v));
  }
  const double sign = agree < 0 ? -1.0 : 1.0;
  for (size_t v = 0; v < nv; ++v) {
    if (renormal[v]) put(face.normals, v, sign * at(n, v));
  }
  return count;
}

}  // namespace pdeface
