// pdeface: the offline command-line tool. Subcommands synth and inspect (here), rig and
// animate (rig_commands.cpp), fit and report (fit_commands.cpp). Every bad argument prints
// one line naming the problem and exits with status 2.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/cli_util.h"
#include "cli/fit_commands.h"
#include "cli/rig_commands.h"
#include "core/model/action_units.h"
#include "core/formats/avatar_io.h"
#include "core/request/face_request.h"
#include "core/request/face_mesh.h"
#include "core/export/gltf_writer.h"
#include "core/model/model_facts.h"
#include "core/formats/model_io.h"
#include "core/export/obj_writer.h"
#include "core/surface/tessellate.h"
#include "core/request/wire_values.h"

namespace pdeface::cli {

namespace {

struct SynthArgs {
  std::string model, format = "glb", out, expression, part = "face", avatar;
  std::vector<std::string> aus;
  bool no_draco = false;
  Resolution resolution;
  DracoOptions draco;
};

int run_synth(const SynthArgs& a) {
  auto model = load_model_file(a.model);
  if (!model) return fail(model.status());
  FaceRequest req;
  // The weights' grammar is the server's (core/request/wire_values.h): NAME=W here, NAME:W in a query.
  for (const std::string& spec : a.aus) {
    auto entry = parse_weighted_name(spec, '=', "--au ");
    if (!entry) return fail(entry.status());
    req.aus.push_back(std::move(entry).value());
  }
  if (!a.expression.empty()) {
    const size_t eq = a.expression.find('=');
    req.expression = a.expression.substr(0, eq);
    if (eq != std::string::npos) {
      auto w = parse_weight(std::string_view(a.expression).substr(eq + 1), "--expression");
      if (!w) return fail(w.status());
      req.expression_weight = *w;
    }
  }
  // The server's steps (core/request/face_mesh.h): resolve, solve, mesh, encode; the same bytes.
  // An avatar takes its gaze (AU61-AU64, eyeLook*) out first: the eyes turn, the face does not.
  Gaze gaze;
  if (a.part == "avatar") {
    auto rest = take_gaze(req, &gaze);
    if (!rest) return fail(rest.status());
    req = std::move(rest).value();
  }
  auto resolved = resolve_face(*model, req);
  if (!resolved) return fail(resolved.status());
  for (const std::string& s : resolved->skipped) {
    std::fprintf(stderr, "pdeface: note: the model has no %s; skipped\n", s.c_str());
  }
  auto format = parse_mesh_format(a.format, "--format");
  if (!format) return fail(format.status());
  PDEFACE_CLI_TRY(validate_resolution(a.resolution, *model));
  FaceEncoding encoding;
  encoding.format = *format;
  encoding.draco = !a.no_draco && *format != MeshFormat::kObj;
  encoding.draco_options = a.draco;
  if (encoding.draco) PDEFACE_CLI_TRY(validate_draco_options(a.draco));
  auto part = parse_mesh_part(a.part, "--part");
  if (!part) return fail(part.status());
  if (*part == MeshPart::kAvatar && *format == MeshFormat::kObj) {
    return fail(invalid_argument("the avatar is glb or gltf only", "--part"));
  }
  AvatarModel avatar;
  if (*part == MeshPart::kAvatar) {
    // The model's companion file (core/formats/avatar_io.h), or --avatar.
    const std::string path = a.avatar.empty() ? avatar_path_for(a.model) : a.avatar;
    auto bytes = read_file(path, kMaxAvatarFileBytes);
    if (!bytes) return fail(bytes.status());
    auto loaded = load_avatar(*bytes);
    if (!loaded) return fail(Status(loaded.status().code(), path + ": " + loaded.status().message(), "--avatar"));
    PDEFACE_CLI_TRY(check_avatar_matches(*loaded, *model));
    avatar = std::move(loaded).value();
  }
  auto samples = solve_face(*model, resolved->weights, a.resolution);
  if (!samples) return fail(samples.status());
  const Mesh mesh = build_mesh(*samples, model->metres_per_unit(), a.resolution.u_per_patch);
  size_t vertices = mesh.vertex_count(), triangles = mesh.triangle_count();
  auto encoded = *part == MeshPart::kAvatar
                     ? encode_avatar(*model, avatar, mesh, resolved->weights, resolved->named, a.resolution, encoding,
                                     &vertices, &triangles, &gaze)
                     : encode_face(*model, mesh, resolved->named, a.resolution, encoding);
  if (!encoded) return fail(encoded.status());
  const std::string& bytes = *encoded;
  PDEFACE_CLI_TRY(write_file_atomic(a.out, bytes));
  std::fprintf(stderr, "pdeface: wrote %s (%zu bytes, %zu vertices, %zu triangles)\n", a.out.c_str(), bytes.size(),
               vertices, triangles);
  return 0;
}

int run_inspect(const std::string& path) {
  auto bytes = read_file(path);
  if (!bytes) return fail(bytes.status());
  auto model = load_model_file(path);
  if (!model) return fail(model.status());
  std::cout << model_facts(*model, bytes->size()).dump(2) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pdeface: facial expressions from PDE boundary curves"};
  app.require_subcommand(1);

  SynthArgs synth;
  CLI::App* s = app.add_subcommand("synth", "Solve a face with action units and write a mesh");
  s->add_option("--model", synth.model, "Model file (.pdef or JSON)")->required();
  s->add_option("--au", synth.aus, "Action unit and weight, e.g. AU12=0.8, L6=0.4, AU4=C (repeatable)");
  s->add_option("--expression", synth.expression, "Named expression with optional weight, e.g. happy=0.6");
  s->add_option("--format", synth.format, "glb, gltf or obj")->capture_default_str();
  s->add_option("--part", synth.part, "face (the PDE face alone) or avatar (with head, eyes, teeth, mouth)")
      ->capture_default_str();
  s->add_option("--avatar", synth.avatar, "Avatar companion file (default: the model file's .avatar)");
  s->add_flag("--no-draco", synth.no_draco, "Write glTF without KHR_draco_mesh_compression");
  s->add_option("--u-per-patch", synth.resolution.u_per_patch, "Grid rows per patch (1..64)")->capture_default_str();
  s->add_option("--v-samples", synth.resolution.v_samples, "Grid columns (3..512)")->capture_default_str();
  s->add_option("--draco-position-bits", synth.draco.position_bits)->capture_default_str();
  s->add_option("--draco-normal-bits", synth.draco.normal_bits)->capture_default_str();
  s->add_option("--draco-texcoord-bits", synth.draco.texcoord_bits)->capture_default_str();
  s->add_option("--draco-speed", synth.draco.speed, "0 (smallest) .. 10 (fastest)")->capture_default_str();
  s->add_option("--draco-normal-prediction", synth.draco.normal_prediction, "geometric or difference")
      ->transform(CLI::CheckedTransformer(std::map<std::string, pdeface::NormalPrediction>{
          {"geometric", pdeface::NormalPrediction::kGeometric},
          {"difference", pdeface::NormalPrediction::kDifference}}))
      ->default_str("geometric");
  s->add_option("--out", synth.out, "Output file")->required();

  std::string inspect_path;
  CLI::App* in = app.add_subcommand("inspect", "Print a model's facts as JSON");
  in->add_option("model", inspect_path, "Model file")->required();

  add_rig_commands(app);
  add_fit_commands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "pdeface: error: %s\n", e.what());
    return 2;
  }
  if (s->parsed()) return run_synth(synth);
  if (in->parsed()) return run_inspect(inspect_path);
  if (const int status = run_rig_commands(app); status >= 0) return status;
  if (const int status = run_fit_commands(app); status >= 0) return status;
  return 2;
}

}  // namespace pdeface::cli

int main(int argc, char** argv) { return pdeface::cli::main(argc, argv); }
