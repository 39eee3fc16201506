#include "cli/rig_commands.h"

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/cli_util.h"
#include "core/rig/animation.h"
#include "core/formats/avatar_io.h"
#include "core/rig/avatar_profile.h"
#include "core/rig/avatar_rig.h"
#include "core/request/face_mesh.h"
#include "core/formats/model_io.h"
#include "core/rig/rig.h"
#include "core/surface/tessellate.h"

namespace pdeface::cli {

namespace {

struct RigArgs {
  std::string model, out, format = "glb", names = "facs", compression = "none", part = "face", avatar;
  std::vector<std::string> aus;
  std::string profile;  // rig only: talkinghead, vrm or arkit (an avatar with the front-end's skeleton and names)
  bool morph_normals = false;  // with --profile: NORMAL morphs too (GET /v1/avatar's normals=true)
  bool no_normals = false;
  Resolution resolution;
  // animate only
  std::string request, preset, interpolation;
  double fps = -1;
};

RigArgs g_rig, g_animate;
CLI::App* g_rig_cmd = nullptr;
CLI::App* g_animate_cmd = nullptr;

void add_common(CLI::App* c, RigArgs& a) {
  c->add_option("--model", a.model, "Model file (.pdef or JSON)")->required();
  c->add_option("--names", a.names, "Target names: facs (AU12, L12) or arkit (mouthSmileLeft)")->capture_default_str();
  c->add_option("--compression", a.compression, "none or meshopt (EXT_meshopt_compression with KHR_mesh_quantization: positions and deltas within 0.01 mm)")->capture_default_str();
  c->add_option("--format", a.format, "glb or gltf")->capture_default_str();
  c->add_flag("--no-normals", a.no_normals, "Leave out the morph targets' NORMAL deltas");
  c->add_option("--u-per-patch", a.resolution.u_per_patch, "Grid rows per patch (1..64)")->capture_default_str();
  c->add_option("--v-samples", a.resolution.v_samples, "Grid columns (3..512)")->capture_default_str();
  c->add_option("--part", a.part, "face (the PDE face alone) or avatar (one mesh per part, each with its targets)")
      ->capture_default_str();
  c->add_option("--avatar", a.avatar, "Avatar companion file (default: the model file's .avatar)");
  c->add_option("--out", a.out, "Output file")->required();
}

// The model's avatar companion file (or --avatar), for --part avatar.
Expected<AvatarModel> load_avatar_for(const RigArgs& a, const FaceModel& model) {
  const std::string path = a.avatar.empty() ? avatar_path_for(a.model) : a.avatar;
  PDEFACE_ASSIGN_OR_RETURN(const std::string bytes, read_file(path, kMaxAvatarFileBytes));
  auto loaded = load_avatar(bytes);
  if (!loaded) return Status(loaded.status().code(), path + ": " + loaded.status().message(), "--avatar");
  PDEFACE_RETURN_IF_ERROR(check_avatar_matches(*loaded, model));
  return loaded;
}

// The extras GET /v1/rig and POST /v1/animate write, in their order: model, part (avatars),
// names, resolution, then the caller's.
nlohmann::ordered_json rig_info(const RigArgs& a, const FaceModel& model) {
  nlohmann::ordered_json info = {{"model", model.id}};
  if (a.part == "avatar" || !a.profile.empty()) info["part"] = "avatar";
  if (!a.profile.empty()) info["profile"] = a.profile;
  info["names"] = a.profile.empty() ? a.names : "arkit";
  info["resolution"] = {{"u_per_patch", a.resolution.u_per_patch}, {"v_samples", a.resolution.v_samples}};
  return info;
}

Status check_common(const RigArgs& a, TargetNaming* naming) {
  if (a.names != "facs" && a.names != "arkit") return invalid_argument("must be facs or arkit", "--names");
  if (a.compression != "none" && a.compression != "meshopt") {
    return invalid_argument("must be none or meshopt (Draco cannot carry morph targets)", "--compression");
  }
  if (a.format != "glb" && a.format != "gltf") return invalid_argument("must be glb or gltf", "--format");
  if (a.part != "face" && a.part != "avatar") return invalid_argument("must be face or avatar", "--part");
  *naming = a.names == "arkit" ? TargetNaming::kArkit : TargetNaming::kFacs;
  return Status::ok();
}

int write_rig(const RigArgs& a, const FaceModel& model, const RigPlan& plan, const WeightsAnimation* animation,
              nlohmann::ordered_json extras, const AvatarProfilePlan* profile = nullptr) {
  // At the default grid the server takes the targets from its basis (a sum of descriptor
  // fields), elsewhere it solves each target: so does the CLI, for the same floats.
  std::optional<FaceBasis> basis;
  if (a.resolution.u_per_patch == Resolution{}.u_per_patch && a.resolution.v_samples == Resolution{}.v_samples) {
    auto b = FaceBasis::create(model, a.resolution);
    if (!b) return fail(b.status());
    basis.emplace(std::move(b).value());
  }
  const FaceBasis* basis_ptr = basis ? &*basis : nullptr;
  if (a.part == "avatar" || profile) {
    auto avatar = load_avatar_for(a, model);
    if (!avatar) return fail(avatar.status());
    AvatarRigWriteOptions o;
    o.binary = a.format == "glb";
    o.meshopt = a.compression == "meshopt";
    o.quantize = o.meshopt && !profile;  // as the server: the profiles' skeletons hold the parts' nodes
    o.normals = !a.no_normals;
    o.extras = std::move(extras);
    if (profile) set_profile_hooks(model, *avatar, *profile, o);
    AvatarRigCounts counts;
    auto bytes = write_avatar_rig(model, *avatar, a.resolution, plan, o, animation, basis_ptr, &counts);
    if (!bytes) return fail(bytes.status());
    PDEFACE_CLI_TRY(write_file_atomic(a.out, *bytes));
    std::fprintf(stderr, "pdeface: wrote %s (%zu bytes, %zu vertices in %zu meshes, %zu targets)\n", a.out.c_str(),
                 bytes->size(), counts.vertices, counts.targets_per_part.size(), plan.targets.size());
    return 0;
  }
  auto rig = build_rig(model, a.resolution, plan, !a.no_normals, basis_ptr);
  if (!rig) return fail(rig.status());
  RigWriteOptions o;
  o.binary = a.format == "glb";
  o.meshopt = a.compression == "meshopt";
  o.quantize = o.meshopt;
  o.extras = std::move(extras);
  auto bytes = write_rig_gltf(*rig, o, animation);
  if (!bytes) return fail(bytes.status());
  PDEFACE_CLI_TRY(write_file_atomic(a.out, *bytes));
  std::fprintf(stderr, "pdeface: wrote %s (%zu bytes, %zu vertices, %zu targets)\n", a.out.c_str(), bytes->size(),
               rig->neutral.vertex_count(), rig->targets.size());
  return 0;
}

// Names the model lacks are skipped (as the server does, listed in X-Skipped-Aus): one note each.
void note_skipped(const std::vector<std::string>& skipped) {
  for (const std::string& s : skipped) {
    std::fprintf(stderr, "pdeface: note: the model has no %s; skipped\n", s.c_str());
  }
}

int run_rig(const RigArgs& a) {
  TargetNaming naming;
  PDEFACE_CLI_TRY(check_common(a, &naming));
  auto model = load_model_file(a.model);
  if (!model) return fail(model.status());
  PDEFACE_CLI_TRY(validate_resolution(a.resolution, *model));
  if (!a.profile.empty()) {
    if (!a.aus.empty()) return fail(invalid_argument("a profile has its own targets", "--au"));
    RigArgs p = a;
    p.no_normals = !a.morph_normals;  // as GET /v1/avatar, which leaves them out unless asked
    auto kind = parse_avatar_profile(a.profile, "--profile");
    if (!kind) return fail(kind.status());
    auto profile = plan_avatar_profile(*model, *kind);
    if (!profile) return fail(profile.status());
    note_skipped(profile->skipped);
    nlohmann::ordered_json info = rig_info(p, *model);
    info["skipped"] = profile->skipped;
    return write_rig(p, *model, profile->rig, nullptr, {{"pdeface", std::move(info)}}, &*profile);
  }
  auto plan = a.part == "avatar" ? plan_avatar_rig(*model, a.aus, naming) : plan_rig(*model, a.aus, naming);
  if (!plan) return fail(plan.status());
  note_skipped(plan->skipped);
  // The same extras, in the same order, as GET /v1/rig's.
  nlohmann::ordered_json info = rig_info(a, *model);
  info["unavailable"] = plan->unavailable;
  info["skipped"] = plan->skipped;
  nlohmann::ordered_json extras = {{"pdeface", std::move(info)}};
  return write_rig(a, *model, *plan, nullptr, std::move(extras));
}

int run_animate(const RigArgs& a) {
  TargetNaming naming;
  PDEFACE_CLI_TRY(check_common(a, &naming));
  if (a.request.empty() == a.preset.empty()) return fail(invalid_argument("give --request or --preset", "--request"));
  nlohmann::json body = nlohmann::json::object();
  if (!a.request.empty()) {
    auto text = read_file(a.request, size_t(1) << 20);
    if (!text) return fail(text.status());
    body = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
    if (body.is_discarded()) return fail(invalid_argument("is not valid JSON", a.request));
  } else {
    body["preset"] = a.preset;
  }
  if (!a.interpolation.empty()) body["interpolation"] = a.interpolation;
  if (a.fps >= 0) body["fps"] = a.fps;
  auto request = parse_animation_json(body);
  if (!request) return fail(request.status());
  auto model = load_model_file(a.model);
  if (!model) return fail(model.status());
  PDEFACE_CLI_TRY(validate_resolution(a.resolution, *model));
  auto resolved = resolve_animation(*model, *request, naming, a.part == "avatar");
  if (!resolved) return fail(resolved.status());
  note_skipped(resolved->skipped);
  const WeightsAnimation anim = weights_animation(*resolved, request->interpolation, request->fps);
  // The same extras, in the same order, as POST /v1/animate's.
  nlohmann::ordered_json info = rig_info(a, *model);
  info["interpolation"] = anim.cubic_spline ? "CUBICSPLINE" : "LINEAR";
  info["skipped"] = resolved->skipped;
  nlohmann::ordered_json extras = {{"pdeface", std::move(info)}};
  return write_rig(a, *model, animation_rig_plan(*resolved), &anim, std::move(extras));
}

}  // namespace

void add_rig_commands(CLI::App& app) {
  g_rig_cmd = app.add_subcommand("rig", "Write a glTF blendshape rig: the neutral face and one morph target per AU");
  add_common(g_rig_cmd, g_rig);
  g_rig_cmd->add_option("--au", g_rig.aus, "Target (AU12, L12, mouthSmileLeft, ...; repeatable; default: all)");
  g_rig_cmd->add_option("--profile", g_rig.profile,
                        "talkinghead, vrm or arkit: the avatar as that front-end loads it (skeleton, target names; "
                        "proto/avatar-profiles.md)");
  g_rig_cmd->add_flag("--morph-normals", g_rig.morph_normals, "With --profile: NORMAL morph targets too (left out by default)");

  g_animate_cmd = app.add_subcommand("animate", "Write a glTF rig with an animation of its morph-target weights");
  add_common(g_animate_cmd, g_animate);
  g_animate_cmd->add_option("--request", g_animate.request, "JSON file: {\"keyframes\": [...], ...} as POST /v1/animate");
  g_animate_cmd->add_option("--preset", g_animate.preset, "Keyframe preset: thesis or happy-disgust");
  g_animate_cmd->add_option("--interpolation", g_animate.interpolation, "linear or cubic (overrides the request)");
  g_animate_cmd->add_option("--fps", g_animate.fps, "Sample the curve at this rate and write LINEAR keys");
}

int run_rig_commands(CLI::App&) {
  if (g_rig_cmd && g_rig_cmd->parsed()) return run_rig(g_rig);
  if (g_animate_cmd && g_animate_cmd->parsed()) return run_animate(g_animate);
  return -1;
}

}  // namespace pdeface::cli
