#include "core/rig/avatar_rig.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace pdeface {

namespace {

// Area-weighted vertex normals (as assemble_avatar makes them); +z on no triangle of area.
std::vector<float> area_normals(const std::vector<float>& p, const std::vector<uint32_t>& idx) {
  std::vector<double> acc(p.size(), 0.0);
  for (size_t t = 0; t + 2 < idx.size(); t += 3) {
    const float* a = &p[3 * idx[t]];
    const float* b = &p[3 * idx[t + 1]];
    const float* c = &p[3 * idx[t + 2]];
    const double u[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double v[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    const double f[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    for (int k = 0; k < 3; ++k) {
      for (int d = 0; d < 3; ++d) acc[3 * idx[t + size_t(k)] + size_t(d)] += f[d];
    }
  }
  std::vector<float> out(p.size());
  for (size_t i = 0; i < p.size(); i += 3) {
    const double l = std::sqrt(acc[i] * acc[i] + acc[i + 1] * acc[i + 1] + acc[i + 2] * acc[i + 2]);
    for (int d = 0; d < 3; ++d) out[i + size_t(d)] = l > 0 ? float(acc[i + size_t(d)] / l) : (d == 2 ? 1.0f : 0.0f);
  }
  return out;
}

}  // namespace

Expected<RigPlan> plan_avatar_rig(const FaceModel& model, const std::vector<std::string>& requested,
                                  TargetNaming naming) {
  const bool arkit = naming == TargetNaming::kArkit;
  if (requested.empty()) {
    // plan_rig's cap is the face's; the avatar's is checked below.
    RigPlan plan;
    if (auto face = plan_rig(model, {}, naming)) {
      plan = std::move(face).value();
    } else {
      return face.status();
    }
    for (auto& [name, gaze] : all_gaze_targets(arkit)) {
      RigTargetPlan t;
      t.name = name;
      t.gaze = gaze;
      plan.targets.push_back(std::move(t));
    }
    auto gazed = [](const std::string& s) { return gaze_of_name(s).has_value(); };
    plan.unavailable.erase(std::remove_if(plan.unavailable.begin(), plan.unavailable.end(), gazed), plan.unavailable.end());
    plan.skipped.erase(std::remove_if(plan.skipped.begin(), plan.skipped.end(), gazed), plan.skipped.end());
    if (plan.targets.size() > kMaxAvatarRigTargets) {
      return out_of_range("the avatar has more than " + std::to_string(kMaxAvatarRigTargets) + " targets; list them in aus",
                          "aus");
    }
    return plan;
  }
  if (requested.size() > kMaxAvatarRigTargets) {
    return out_of_range("at most " + std::to_string(kMaxAvatarRigTargets) + " targets per rig", "aus");
  }
  RigPlan plan;
  std::set<std::string> seen;
  for (const std::string& raw : requested) {
    std::vector<RigTargetPlan> targets;
    if (auto gazes = gaze_targets(raw, arkit); !gazes.empty()) {
      for (auto& [name, gaze] : gazes) {
        RigTargetPlan t;
        t.name = name;
        t.gaze = gaze;
        targets.push_back(std::move(t));
      }
    } else {
      PDEFACE_ASSIGN_OR_RETURN(NamePlan one, plan_name(model, raw, naming));
      if (!one.skipped.empty()) {
        if (std::find(plan.skipped.begin(), plan.skipped.end(), one.skipped) == plan.skipped.end()) {
          plan.skipped.push_back(one.skipped);
        }
        continue;
      }
      targets = std::move(one.targets);
    }
    PDEFACE_RETURN_IF_ERROR(append_targets(plan, targets, seen, raw, kMaxAvatarRigTargets));
  }
  return plan;
}

Expected<AvatarRigBuilder> AvatarRigBuilder::create(const FaceModel& model, const AvatarModel& avatar,
                                                    const Resolution& resolution, bool normals,
                                                    const FaceBasis* basis) {
  AvatarRigBuilder b;
  b.model_ = &model;
  b.avatar_ = &avatar;
  b.normals_ = normals;
  PDEFACE_ASSIGN_OR_RETURN(RigTargetSolver solver, RigTargetSolver::create(model, resolution, normals, basis));
  b.solver_.emplace(std::move(solver));
  PDEFACE_ASSIGN_OR_RETURN(b.neutral_, assemble_avatar(model, avatar, b.solver_->neutral(), {}));
  PDEFACE_ASSIGN_OR_RETURN(b.boundary_, face_boundary(model, b.solver_->neutral()));
  return b;
}

Status AvatarRigBuilder::target(const RigTargetPlan& t, std::vector<SparseMorphTarget>& out) const {
  out.assign(neutral_.size(), SparseMorphTarget());
  for (const auto& [index, w] : t.recipe) {
    if (index < 0 || size_t(index) >= model_->descriptors.size()) {
      return invalid_argument("descriptor index out of range", "targets." + t.name);
    }
  }
  const Mesh& face_neutral = solver_->neutral();
  std::vector<AvatarMeshPart> posed;
  if (!t.recipe.empty()) {
    PDEFACE_ASSIGN_OR_RETURN(const MorphTarget face_delta, solver_->solve(t.name, t.recipe));
    // The face at weight 1 of the target, as a renderer plays it: neutral + delta.
    Mesh face = face_neutral;
    for (size_t i = 0; i < face.positions.size(); ++i) face.positions[i] += face_delta.positions[i];
    if (normals_) {
      for (size_t i = 0; i < face.normals.size(); ++i) face.normals[i] += face_delta.normals[i];
    }
    PDEFACE_ASSIGN_OR_RETURN(posed, assemble_avatar(*model_, *avatar_, face, t.recipe, t.gaze.zero() ? nullptr : &t.gaze));
  } else {
    PDEFACE_ASSIGN_OR_RETURN(posed, assemble_avatar(*model_, *avatar_, face_neutral, {}, &t.gaze));
  }
  // Every part's delta is the assembled avatar's at weight 1 less the neutral's: for the face the
  // PDE delta plus what seating the lids on the eyeballs changes (assemble_avatar), for the
  // others the scan shapes, the seam's motion and gaze.
  const size_t head = size_t(avatar_->seam.part) + 1;
  const size_t head_rest = avatar_->parts[size_t(avatar_->seam.part)].vertex_count();
  std::vector<float> face_dp, face_dn;
  for (size_t p = 0; p < neutral_.size(); ++p) {
    const Mesh& a = neutral_[p].mesh;
    const Mesh& b = posed[p].mesh;
    if (a.positions.size() != b.positions.size()) return internal_error("the avatar's parts changed under " + t.name);
    std::vector<float> dp(a.positions.size()), dn;
    for (size_t i = 0; i < dp.size(); ++i) dp[i] = b.positions[i] - a.positions[i];
    if (normals_) {
      // One topology for every target: the rig keeps the neutral's triangles. assemble_avatar
      // winds the strip by the face's facing, which a target may turn over (AU27 of the refitted
      // ict-hifi); the strip's vertices are the same, so only the normals are taken again here
      // with the neutral's winding.
      const std::vector<float> bn = a.indices == b.indices ? b.normals : area_normals(b.positions, a.indices);
      dn.resize(a.normals.size());
      for (size_t i = 0; i < dn.size(); ++i) dn[i] = bn[i] - a.normals[i];
    }
    if (p == head) {
      // The strip's copies of the face's boundary carry the face's own deltas, bit for bit: the
      // face and the head then meet at every weight, not only at 0 and 1.
      for (size_t k = 0; k < boundary_.vertices.size(); ++k) {
        const size_t v = head_rest + k, f = boundary_.vertices[k];
        for (int c = 0; c < 3; ++c) {
          dp[3 * v + size_t(c)] = face_dp[3 * f + size_t(c)];
          if (normals_) dn[3 * v + size_t(c)] = face_dn[3 * f + size_t(c)];
        }
      }
    }
    out[p] = sparse_morph_target(dp, dn);
    // The face has every descriptor's target; the other parts (and the face under gaze) the
    // targets that move them.
    out[p].present = (p == 0 && !t.recipe.empty()) || !out[p].vertices.empty();
    if (p == 0) {
      face_dp = std::move(dp);
      face_dn = std::move(dn);
    }
  }
  return Status::ok();
}

Expected<std::string> write_avatar_rig(const FaceModel& model, const AvatarModel& avatar, const Resolution& resolution,
                                       const RigPlan& plan, const AvatarRigWriteOptions& options,
                                       const WeightsAnimation* animation, const FaceBasis* basis,
                                       AvatarRigCounts* counts) {
  if (plan.targets.size() > kMaxAvatarRigTargets) {
    return out_of_range("at most " + std::to_string(kMaxAvatarRigTargets) + " targets per avatar rig", "aus");
  }
  PDEFACE_ASSIGN_OR_RETURN(const AvatarRigBuilder builder,
                           AvatarRigBuilder::create(model, avatar, resolution, options.normals, basis));
  const std::vector<AvatarMeshPart>& parts = builder.neutral();
  size_t nv = 0, nt = 0;
  std::vector<ScenePart> scene = avatar_scene(parts, &nv, &nt);
  scene[0].extras = options.extras;
  SceneMorphs morphs;
  for (const RigTargetPlan& t : plan.targets) morphs.names.push_back(t.name);
  morphs.normals = options.normals;
  morphs.source = [&](size_t t, std::vector<SparseMorphTarget>& out) {
    PDEFACE_RETURN_IF_ERROR(builder.target(plan.targets[t], out));
    return options.edit_target ? options.edit_target(t, out) : Status::ok();
  };
  morphs.animation = animation;
  morphs.reserve_bytes = options.reserve_bytes;
  SceneOptions o;
  o.binary = options.binary;
  o.draco = false;
  o.meshopt = options.meshopt;
  o.quantize = options.quantize;
  o.edit_document = options.edit_document;
  std::vector<size_t> per_part;
  auto bytes = write_gltf_scene(scene, avatar_materials(), o, &morphs, &per_part);
  if (!bytes) return bytes.status();
  if (counts) {
    counts->vertices = nv;
    counts->triangles = nt;
    counts->targets_per_part = std::move(per_part);
  }
  return bytes;
}

Expected<AvatarRigSizes> measure_avatar_rig(const FaceModel& model, const AvatarModel& avatar,
                                            const Resolution& resolution, const FaceBasis* basis) {
  PDEFACE_ASSIGN_OR_RETURN(const AvatarRigBuilder builder, AvatarRigBuilder::create(model, avatar, resolution, true, basis));
  AvatarRigSizes sizes;
  sizes.resolution = resolution;
  for (const AvatarMeshPart& p : builder.neutral()) sizes.part_vertices.push_back(uint32_t(p.mesh.vertex_count()));
  sizes.boundary_vertices = builder.neutral()[size_t(avatar.seam.part) + 1].mesh.vertex_count() -
                            avatar.parts[size_t(avatar.seam.part)].vertex_count();
  std::vector<SparseMorphTarget> out;
  for (size_t d = 0; d < model.descriptors.size(); ++d) {
    PDEFACE_RETURN_IF_ERROR(builder.target(RigTargetPlan(model.descriptors[d].name, {{int(d), 1.0}}), out));
    std::vector<uint32_t> listed;
    for (const SparseMorphTarget& t : out) listed.push_back(t.present ? uint32_t(std::max<size_t>(t.vertices.size(), 1)) : 0);
    sizes.listed.push_back(std::move(listed));
  }
  for (const bool arkit : {false, true}) {
    for (auto& [name, gaze] : all_gaze_targets(arkit)) {
      RigTargetPlan t;
      t.name = name;
      t.gaze = gaze;
      PDEFACE_RETURN_IF_ERROR(builder.target(t, out));
      std::vector<uint32_t> listed;
      for (const SparseMorphTarget& x : out) listed.push_back(x.present ? uint32_t(std::max<size_t>(x.vertices.size(), 1)) : 0);
      sizes.gaze_listed.emplace_back(gaze, std::move(listed));
    }
  }
  return sizes;
}

namespace {

size_t pad4(size_t n) { return (n + 3) / 4 * 4; }

// The plain bytes of one part's target listing k of n vertices (gltf_writer's choice).
size_t target_bytes(size_t k, size_t n, bool normals) {
  if (k == 0) return 0;
  const size_t per = normals ? 24 : 12, index = n <= 65535 ? 2 : 4;
  if (k * (index + per) < n * per) return pad4(k * index) + k * per;
  return n * per;
}

}  // namespace

size_t avatar_rig_buffer_bound(const FaceModel& model, const AvatarModel& avatar, const AvatarRigSizes& sizes,
                               const Resolution& resolution, const RigPlan& plan, bool normals, bool* sizes_exact) {
  const bool exact = sizes.resolution.u_per_patch == resolution.u_per_patch &&
                     sizes.resolution.v_samples == resolution.v_samples;
  if (sizes_exact) *sizes_exact = exact;
  const size_t parts = sizes.part_vertices.size();
  // The parts at `resolution`: the face's grid, the head with its copies (under 2 x (rows + cols)).
  const GridSize grid = grid_size(model, resolution);
  const size_t face_n = grid.vertices();
  const size_t copies = exact ? sizes.boundary_vertices : 2 * (grid.rows + grid.cols);
  const size_t head = size_t(avatar.seam.part) + 1;
  std::vector<size_t> n(parts);
  for (size_t p = 0; p < parts; ++p) {
    n[p] = p == 0 ? face_n : p == head ? avatar.parts[p - 1].vertex_count() + copies : sizes.part_vertices[p];
  }
  size_t bytes = 0;
  for (size_t p = 0; p < parts; ++p) {
    // POSITION, NORMAL, TEXCOORD_0, 16- or 32-bit indices (a part has at most 2 triangles a vertex
    // and a strip's pair per copy).
    const size_t tris = p == 0 ? 2 * face_n : p == head ? avatar.parts[p - 1].indices.size() / 3 + 2 * copies + 2
                                                        : avatar.parts[p - 1].indices.size() / 3;
    bytes += n[p] * 32 + pad4(3 * tris * (n[p] <= 65535 ? 2 : 4));
  }
  for (const RigTargetPlan& t : plan.targets) {
    if (t.recipe.empty()) {
      // Gaze: as measured, or every vertex of the eyes' parts it turns and the face.
      const std::vector<uint32_t>* listed = nullptr;
      for (const auto& [gaze, l] : sizes.gaze_listed) {
        if (exact && gaze == t.gaze) listed = &l;
      }
      if (listed) {
        for (size_t p = 0; p < parts; ++p) bytes += target_bytes(std::min<size_t>((*listed)[p], n[p]), n[p], normals);
        continue;
      }
      bytes += target_bytes(n[0], n[0], normals);
      for (const AvatarEye& eye : avatar.eyes) {
        if (!t.gaze.eyes[eye.centre[0] >= 0 ? 0 : 1].zero()) bytes += target_bytes(n[size_t(eye.part) + 1], n[size_t(eye.part) + 1], normals);
      }
      continue;
    }
    for (size_t p = 0; p < parts; ++p) {
      size_t k = 0;
      for (const auto& [index, w] : t.recipe) {
        if (index >= 0 && size_t(index) < sizes.listed.size()) k += sizes.listed[size_t(index)][p];
      }
      if (!exact && p == 0) k = face_n;
      if (!exact && p == head && k > 0) k += copies;
      bytes += target_bytes(std::min(k, n[p]), n[p], normals);
    }
  }
  return bytes;
}

}  // namespace pdeface
