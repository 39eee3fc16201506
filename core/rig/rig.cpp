#include "core/rig/rig.h"

#include <algorithm>
#include <set>

#include "core/model/action_units.h"
#include "core/model/arkit.h"
#include "core/model/model_names.h"

namespace pdeface {

namespace {

// The recipe of an ARKit shape in this model, or empty when the model cannot make it.
DescriptorWeights arkit_recipe(const FaceModel& model, const ArkitShape& shape) {
  DescriptorWeights recipe;
  for (const AuTerm& t : shape.terms) {
    const int index = model.descriptor_index(t.au);
    if (index < 0) return {};
    recipe.emplace_back(index, t.weight);
  }
  return recipe;
}

}  // namespace

std::vector<RigTargetPlan> descriptor_targets(const FaceModel& model, int index, TargetNaming naming) {
  const std::string& name = model.descriptors[size_t(index)].name;
  if (naming == TargetNaming::kFacs) return {{name, {{index, 1.0}}}};
  if (std::string arkit = model_arkit_name_for_au(model, name); !arkit.empty()) return {{arkit, {{index, 1.0}}}};
  if (name.size() > 2 && name.compare(0, 2, "AU") == 0) {
    // A bilateral AU that ARKit has as two one-sided shapes (AU12: mouthSmileLeft and
    // mouthSmileRight): those two, made of the model's L and R descriptors.
    const std::string number = name.substr(2);
    const std::string left = model_arkit_name_for_au(model, "L" + number),
                      right = model_arkit_name_for_au(model, "R" + number);
    const int li = model.descriptor_index("L" + number), ri = model.descriptor_index("R" + number);
    if (!left.empty() && !right.empty() && li >= 0 && ri >= 0) return {{left, {{li, 1.0}}}, {right, {{ri, 1.0}}}};
    // An AU that ARKit splits into parts of itself (AU28: mouthRollLower and mouthRollUpper,
    // half of it each; in makehuman-facs's table the bilateral AU4 as browDownLeft and
    // browDownRight): those parts, which add up to the AU.
    std::vector<RigTargetPlan> parts;
    double total = 0;
    for (const ArkitShape& shape : model_name_table(model)) {
      if (shape.terms.size() != 1 || shape.terms[0].au != name || !is_arkit52_name(shape.name)) continue;
      parts.push_back({shape.name, {{index, shape.terms[0].weight}}});
      total += shape.terms[0].weight;
    }
    if (parts.size() > 1 && total == 1.0) return parts;
  }
  return {{name, {{index, 1.0}}}};
}

Expected<NamePlan> plan_name(const FaceModel& model, const std::string& raw, TargetNaming naming) {
  const std::string field = "aus." + raw.substr(0, 64);
  NamePlan out;
  // A descriptor named exactly so (fitted models may use keys of their own).
  if (const int index = model.descriptor_index(raw); index >= 0) {
    out.targets = descriptor_targets(model, index, naming);
    return out;
  }
  if (const ArkitShape* shape = find_model_shape(model, raw)) {
    DescriptorWeights recipe = arkit_recipe(model, *shape);
    if (recipe.empty()) {  // no AU in the model's table (eyeLookUpLeft, HeadYaw), or one the model lacks
      out.skipped = shape->name;
      return out;
    }
    std::string name = shape->name;
    if (naming == TargetNaming::kFacs && shape->terms.size() == 1 && shape->terms[0].weight == 1.0) {
      name = shape->terms[0].au;
    }
    out.targets.push_back({name, recipe});
    return out;
  }
  auto canonical = canonical_au_name(raw, field);
  if (!canonical) return canonical.status();
  const int index = model.descriptor_index(*canonical);
  if (index < 0) {
    // As resolve_request: an AU of the FACS catalogue the model lacks is skipped, AU99 is no name.
    if (!find_facs(au_number(*canonical))) return not_found(model.no_such_descriptor(*canonical), field);
    out.skipped = *canonical;
    return out;
  }
  out.targets = descriptor_targets(model, index, naming);
  return out;
}

Expected<RigPlan> plan_rig(const FaceModel& model, const std::vector<std::string>& requested, TargetNaming naming) {
  RigPlan plan;
  if (requested.size() > kMaxRigTargets) {
    return out_of_range("at most " + std::to_string(kMaxRigTargets) + " targets per rig", "aus");
  }
  if (requested.empty()) {
    if (naming == TargetNaming::kFacs) {
      for (size_t i = 0; i < model.descriptors.size(); ++i) {
        plan.targets.push_back({model.descriptors[i].name, {{int(i), 1.0}}});
      }
    } else {
      std::vector<bool> used(model.descriptors.size(), false);
      for (const ArkitShape& shape : arkit_shapes()) {
        DescriptorWeights recipe = arkit_recipe(model, *find_model_shape(model, shape.name));
        if (recipe.empty()) {
          plan.unavailable.push_back(shape.name);
          plan.skipped.push_back(shape.name);
        } else {
          for (const auto& [index, w] : recipe) used[size_t(index)] = true;
          plan.targets.push_back({shape.name, recipe});
        }
      }
      // No descriptor is dropped: one that no ARKit-52 shape uses (AU26 in ICT's models,
      // AU23 in makehuman-facs, the bilateral AU12 beside mouthSmileLeft/Right) keeps a target
      // under its FACS name, unless an ARKit target already has that name.
      for (size_t i = 0; i < model.descriptors.size(); ++i) {
        const std::string& name = model.descriptors[i].name;
        if (used[i] || is_arkit52_name(name)) continue;
        plan.targets.push_back({name, {{int(i), 1.0}}});
      }
    }
    if (plan.targets.size() > kMaxRigTargets) {
      return out_of_range("the model has more than " + std::to_string(kMaxRigTargets) + " targets; list them in aus",
                          "aus");
    }
    return plan;
  }
  std::set<std::string> seen;
  for (const std::string& raw : requested) {
    auto one = plan_name(model, raw, naming);
    if (!one) return one.status();
    if (!one->skipped.empty()) {
      if (std::find(plan.skipped.begin(), plan.skipped.end(), one->skipped) == plan.skipped.end()) {
        plan.skipped.push_back(one->skipped);
      }
      continue;
    }
    PDEFACE_RETURN_IF_ERROR(append_targets(plan, one->targets, seen, raw, kMaxRigTargets));
  }
  return plan;
}

Status append_targets(RigPlan& plan, std::vector<RigTargetPlan>& targets, std::set<std::string>& seen,
                      const std::string& raw, size_t cap) {
  for (RigTargetPlan& t : targets) {
    if (!seen.insert(t.name).second) {
      return invalid_argument("target " + t.name + " is listed twice", "aus." + raw.substr(0, 64));
    }
    if (plan.targets.size() >= cap) {
      return out_of_range("at most " + std::to_string(cap) + " targets per rig", "aus");
    }
    plan.targets.push_back(std::move(t));
  }
  return Status::ok();
}

namespace {

// a += w * b for every field of the samples (all linear in the coefficients).
void add_scaled(SurfaceSamples& a, double w, const SurfaceSamples& b) {
  a.position += w * b.position;
  a.tangent_u += w * b.tangent_u;
  a.tangent_v += w * b.tangent_v;
  a.tangent_u_above += w * b.tangent_u_above;
}

}  // namespace

Status check_rig_size(const FaceModel& model, const Resolution& resolution, size_t targets, bool normals) {
  const size_t vertices = grid_size(model, resolution).vertices();
  const size_t per_target = vertices * 3 * sizeof(float) * (normals ? 2 : 1);
  if (targets > kMaxRigTargets) {
    return out_of_range("at most " + std::to_string(kMaxRigTargets) + " targets per rig", "aus");
  }
  if (targets * per_target > kMaxRigDeltaBytes) {
    return out_of_range("the rig's morph targets would exceed " + std::to_string(kMaxRigDeltaBytes >> 20) +
                            " MiB; ask for fewer targets or a coarser resolution",
                        "aus");
  }
  return Status::ok();
}

Expected<RigTargetSolver> RigTargetSolver::create(const FaceModel& model, const Resolution& resolution, bool normals,
                                                  const FaceBasis* basis) {
  PDEFACE_RETURN_IF_ERROR(validate_resolution(resolution, model));
  if (basis && (basis->resolution().u_per_patch != resolution.u_per_patch ||
                basis->resolution().v_samples != resolution.v_samples)) {
    return invalid_argument("the basis is for another resolution", "resolution");
  }
  RigTargetSolver s;
  s.model_ = &model;
  s.resolution_ = resolution;
  s.normals_ = normals;
  s.basis_ = basis;
  if (basis) {
    s.neutral_ = basis->neutral();
  } else {
    auto n = solve_surface(model, model.neutral, resolution);
    if (!n) return n.status();
    s.neutral_ = std::move(n).value();
    // Descriptor fields carry no uv: texture coordinates do not move with expressions.
    s.delta_model_ = model;
    s.delta_model_.uv.resize(0, 0);
    s.delta_model_.descriptors.clear();
  }
  s.neutral_mesh_ = build_mesh(s.neutral_, model.metres_per_unit(), resolution.u_per_patch, &s.neutral_closure_);
  return s;
}

Expected<MorphTarget> RigTargetSolver::solve(const std::string& name, const DescriptorWeights& recipe) const {
  const FaceModel& model = *model_;
  const double mpu = model.metres_per_unit();
  const int upp = resolution_.u_per_patch;
  const size_t grid = size_t(neutral_.rows) * size_t(neutral_.cols), vertices = neutral_mesh_.vertex_count();
  MorphTarget target;
  target.name = name;
  SurfaceSamples moved;
  Eigen::MatrixX3d delta;
  const bool has_splits = !neutral_.splits.empty();
  if (basis_) {
    delta = Eigen::MatrixX3d::Zero(Eigen::Index(grid), 3);
    for (const auto& [index, w] : recipe) delta += w * basis_->position_delta(index);
    if (normals_ || has_splits) moved = basis_->evaluate(recipe);
  } else {
    Eigen::MatrixXd coeffs = Eigen::MatrixXd::Zero(model.neutral.rows(), model.neutral.cols());
    for (const auto& [index, w] : recipe) {
      const Descriptor& d = model.descriptors[size_t(index)];
      for (size_t r = 0; r < d.rows.size(); ++r) coeffs.row(d.rows[r]) += w * d.delta.row(Eigen::Index(r));
    }
    auto field = solve_surface(delta_model_, coeffs, resolution_);
    if (!field) return field.status();
    delta = field->position;
    if (normals_ || has_splits) {
      moved = neutral_;
      add_scaled(moved, 1.0, *field);
    }
  }
  // Welded margins move by the mean of their two samples' motion, as build_mesh places them.
  if (vertices != grid) delta = vertex_field(neutral_mesh_, delta);
  target.positions.resize(vertices * 3);
  for (size_t i = 0; i < vertices; ++i) {
    for (int d = 0; d < 3; ++d) target.positions[i * 3 + size_t(d)] = float(delta(Eigen::Index(i), d) * mpu);
  }
  Mesh moved_mesh;
  if (normals_ || has_splits) {
    std::vector<float> closure;
    moved_mesh = build_mesh(moved, mpu, upp, &closure);
    for (size_t i = 0; i < closure.size() && i < target.positions.size(); ++i) {
      if (closure[i] != neutral_closure_[i]) target.positions[i] += closure[i] - neutral_closure_[i];
    }
  }
  if (normals_) {
    // build_mesh orients each surface on its own; keep the neutral's orientation.
    const float sign = moved_mesh.indices[1] == neutral_mesh_.indices[1] ? 1.0f : -1.0f;
    target.normals.resize(vertices * 3);
    for (size_t i = 0; i < vertices * 3; ++i) target.normals[i] = sign * moved_mesh.normals[i] - neutral_mesh_.normals[i];
  }
  return target;
}

Expected<Rig> build_rig(const FaceModel& model, const Resolution& resolution, const RigPlan& plan, bool normals,
                        const FaceBasis* basis) {
  PDEFACE_RETURN_IF_ERROR(validate_resolution(resolution, model));
  PDEFACE_RETURN_IF_ERROR(check_rig_size(model, resolution, plan.targets.size(), normals));
  for (const RigTargetPlan& t : plan.targets) {
    for (const auto& [index, w] : t.recipe) {
      if (index < 0 || size_t(index) >= model.descriptors.size()) {
        return invalid_argument("descriptor index out of range", "targets." + t.name);
      }
    }
  }
  PDEFACE_ASSIGN_OR_RETURN(const RigTargetSolver solver, RigTargetSolver::create(model, resolution, normals, basis));
  Rig rig;
  rig.neutral = solver.neutral();
  for (const RigTargetPlan& t : plan.targets) {
    PDEFACE_ASSIGN_OR_RETURN(MorphTarget target, solver.solve(t.name, t.recipe));
    rig.targets.push_back(std::move(target));
  }
  return rig;
}

namespace {
GltfOptions rig_gltf_options(const RigWriteOptions& options, const WeightsAnimation* animation) {
  GltfOptions o;
  o.binary = options.binary;
  o.draco = false;
  o.meshopt = options.meshopt;
  o.quantize = options.quantize;
  o.mesh_name = options.mesh_name;
  o.extras = options.extras;
  if (animation) o.animation = *animation;
  return o;
}
}  // namespace

Expected<std::string> write_rig_gltf(const Rig& rig, const RigWriteOptions& options,
                                     const WeightsAnimation* animation) {
  GltfOptions o = rig_gltf_options(options, animation);
  o.targets = rig.targets;
  return write_gltf(rig.neutral, std::move(o));
}

Expected<std::string> write_rig_gltf(Rig&& rig, const RigWriteOptions& options, const WeightsAnimation* animation) {
  GltfOptions o = rig_gltf_options(options, animation);
  o.targets = std::move(rig.targets);
  return write_gltf(rig.neutral, std::move(o));
}

}  // namespace pdeface
