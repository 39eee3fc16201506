// `pdeface fit` and `pdeface report` (issue 3): thin wrappers over pdeface_fit.
#include "cli/fit_commands.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

#include "cli/cli_util.h"
#include "core/model_io.h"
#include "core/avatar_io.h"
#include "core/face_mesh.h"
#include "core/face_request.h"
#include "fit/avatar_build.h"
#include "fit/fit_config.h"
#include "fit/render.h"
#include "fit/fit_model.h"
#include "fit/report.h"

namespace pdeface::cli {
namespace {

struct FitArgs {
  std::string config, out, data_dir;
  bool quiet = false;
};
struct ReportArgs {
  std::string model, config, out, data_dir;
  bool quiet = false;
};

struct AvatarArgs {
  std::string config, avatar_config, model, out, data_dir, renders;
  bool quiet = false;
};

FitArgs g_fit;
AvatarArgs g_avatar;
CLI::App* g_avatar_cmd = nullptr;
ReportArgs g_report;
CLI::App* g_fit_cmd = nullptr;
CLI::App* g_report_cmd = nullptr;

fit::ProgressFn progress(bool quiet) {
  if (quiet) return {};
  const auto start = std::chrono::steady_clock::now();
  return [start](std::string_view text) {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::fprintf(stderr, "[%6.1fs] %.*s\n", s, int(text.size()), text.data());
  };
}

int run_fit(const FitArgs& a) {
  Expected<fit::FitConfig> config = fit::load_fit_config(a.config, a.data_dir);
  if (!config) return fail(config.status());
  const fit::ProgressFn say = progress(a.quiet);
  Expected<fit::SourceData> source = fit::load_source(*config, say);
  if (!source) return fail(source.status());
  Expected<FaceModel> model = fit::fit_face_model(*config, *source, nullptr, say);
  if (!model) return fail(model.status());
  Expected<std::string> bytes = save_pdef(*model);
  if (!bytes) return fail(bytes.status());
  PDEFACE_CLI_TRY(write_file_atomic(a.out, *bytes));
  if (say) {
    say("wrote " + a.out + " (" + std::to_string(bytes->size()) + " bytes, " + std::to_string(model->descriptors.size()) +
        " descriptors, a = " + std::to_string(model->smoothing) + ")");
  }
  return 0;
}

int run_report(const ReportArgs& a) {
  Expected<fit::FitConfig> config = fit::load_fit_config(a.config, a.data_dir);
  if (!config) return fail(config.status());
  const fit::ProgressFn say = progress(a.quiet);
  PDEFACE_CLI_TRY(fit::write_report(*config, a.model, a.out, say));
  if (say) say("wrote " + a.out + "/report.json and report.md");
  return 0;
}

// Front and three-quarter renders of the avatar (parts coloured by material through the
// heat map: skin grey, eyes blue, irises cyan, pupils green, teeth yellow, mouth interior red),
// framing the whole head or, zoomed, the face part alone.
Status render_avatar(const FaceModel& model, const AvatarModel& avatar, const std::string& expression,
                     const std::vector<std::pair<std::string, double>>& aus, const std::string& path,
                     bool zoomed = false) {
  FaceRequest req;
  req.expression = expression;
  req.aus = aus;
  PDEFACE_ASSIGN_OR_RETURN(const ResolvedRequest r, resolve_face(model, req));
  const Resolution res;
  PDEFACE_ASSIGN_OR_RETURN(const SurfaceSamples samples, solve_face(model, r.weights, res));
  const Mesh face = build_mesh(samples, model.metres_per_unit(), res.u_per_patch);
  PDEFACE_ASSIGN_OR_RETURN(const std::vector<AvatarMeshPart> parts, assemble_avatar(model, avatar, face, r.weights));
  size_t nv = 0, nt = 0;
  for (const AvatarMeshPart& p : parts) nv += p.mesh.vertex_count(), nt += p.mesh.triangle_count();
  fit::RenderMesh rm;
  rm.positions.resize(Eigen::Index(nv), 3);
  rm.normals.resize(Eigen::Index(nv), 3);
  rm.triangles.resize(Eigen::Index(nt), 3);
  rm.scalars.assign(nv, 0.0);
  size_t v0 = 0, t0 = 0;
  for (const AvatarMeshPart& p : parts) {
    const double colour[] = {std::nan(""), 0.0, 0.72, 0.95, 0.3, 0.5};
    for (size_t i = 0; i < p.mesh.vertex_count(); ++i) {
      for (int c = 0; c < 3; ++c) {
        rm.positions(Eigen::Index(v0 + i), c) = p.mesh.positions[3 * i + size_t(c)];
        rm.normals(Eigen::Index(v0 + i), c) = p.mesh.normals[3 * i + size_t(c)];
      }
      rm.scalars[v0 + i] = colour[int(p.material)];
    }
    for (size_t t = 0; t < p.mesh.triangle_count(); ++t) {
      for (int c = 0; c < 3; ++c) rm.triangles(Eigen::Index(t0 + t), c) = int(v0 + p.mesh.indices[3 * t + size_t(c)]);
    }
    v0 += p.mesh.vertex_count();
    t0 += p.mesh.triangle_count();
  }
  const auto framed = rm.positions.topRows(zoomed ? Eigen::Index(parts[0].mesh.vertex_count()) : rm.positions.rows());
  const Eigen::Vector3d lo = framed.colwise().minCoeff().transpose(), hi = framed.colwise().maxCoeff().transpose();
  PDEFACE_ASSIGN_OR_RETURN(const fit::Image front, fit::render(rm, fit::framing_view(lo, hi, 0), {}, 1.0));
  PDEFACE_ASSIGN_OR_RETURN(const fit::Image three, fit::render(rm, fit::framing_view(lo, hi, 35), {}, 1.0));
  PDEFACE_ASSIGN_OR_RETURN(const fit::Image both, fit::side_by_side(front, three));
  PDEFACE_ASSIGN_OR_RETURN(const std::string png, fit::encode_png(both));
  return write_file_atomic(path, png);
}

int run_avatar(const AvatarArgs& a) {
  Expected<fit::FitConfig> config = fit::load_fit_config(a.config, a.data_dir);
  if (!config) return fail(config.status());
  Expected<fit::AvatarConfig> ac = fit::load_avatar_config(a.avatar_config);
  if (!ac) return fail(ac.status());
  Expected<FaceModel> model = load_model_file(a.model);
  if (!model) return fail(model.status());
  const fit::ProgressFn say = progress(a.quiet);
  Expected<fit::SourceData> source = fit::load_source(*config, say);
  if (!source) return fail(source.status());
  Expected<AvatarModel> avatar = fit::build_avatar(*config, *source, *model, *ac);
  if (!avatar) return fail(avatar.status());
  Expected<std::string> bytes = save_avatar(*avatar);
  if (!bytes) return fail(bytes.status());
  // What is written is what loads: the renders below use the file's own (quantized) numbers.
  Expected<AvatarModel> loaded = load_avatar(*bytes);
  if (!loaded) return fail(loaded.status());
  PDEFACE_CLI_TRY(write_file_atomic(a.out, *bytes));
  if (say) {
    say("wrote " + a.out + " (" + std::to_string(bytes->size()) + " bytes, " + std::to_string(loaded->parts.size()) +
        " parts, " + std::to_string(loaded->vertex_count()) + " vertices, " + std::to_string(loaded->descriptors.size()) +
        " descriptors, seam ring " + std::to_string(loaded->seam.ring.size()) + ")");
  }
  if (!a.renders.empty()) {
    PDEFACE_CLI_TRY(render_avatar(*model, *loaded, "", {}, a.renders + "/avatar-neutral.png"));
    PDEFACE_CLI_TRY(render_avatar(*model, *loaded, "", {{"AU27", 1.0}}, a.renders + "/avatar-AU27.png"));
    PDEFACE_CLI_TRY(render_avatar(*model, *loaded, "happy", {}, a.renders + "/avatar-happy.png"));
    for (const char* e : {"", "happy", "surprise"}) {
      const std::string name = *e ? e : "neutral";
      PDEFACE_CLI_TRY(render_avatar(*model, *loaded, e, {}, a.renders + "/avatar-face-" + name + ".png", true));
    }
    PDEFACE_CLI_TRY(render_avatar(*model, *loaded, "", {{"AU45", 1.0}}, a.renders + "/avatar-face-AU45.png", true));
    if (say) say("wrote " + a.renders + "/avatar-{neutral,AU27,happy}.png, avatar-face-{neutral,happy,surprise,AU45}.png");
  }
  return 0;
}

}  // namespace

void add_avatar_command(CLI::App& app);

void add_fit_commands(CLI::App& app) {
  g_fit_cmd = app.add_subcommand("fit", "Fit a PDE face model from a neutral mesh and action-unit meshes");
  g_fit_cmd->add_option("--config", g_fit.config, "Fit config (JSON)")->required();
  g_fit_cmd->add_option("--out", g_fit.out, "Model file to write (.pdef)")->required();
  g_fit_cmd->add_option("--data-dir", g_fit.data_dir, "Folder of the meshes (overrides the config's data_dir)");
  g_fit_cmd->add_flag("--quiet", g_fit.quiet, "No progress on stderr");

  g_report_cmd = app.add_subcommand("report", "Measure a model against its source meshes");
  g_report_cmd->add_option("--model", g_report.model, "Model file (.pdef or JSON)")->required();
  g_report_cmd->add_option("--config", g_report.config, "The fit config the model was made with")->required();
  g_report_cmd->add_option("--out", g_report.out, "Folder for report.json, report.md and the SVG plots")->required();
  g_report_cmd->add_option("--data-dir", g_report.data_dir, "Folder of the meshes (overrides the config's data_dir)");
  g_report_cmd->add_flag("--quiet", g_report.quiet, "No progress on stderr");
  add_avatar_command(app);
}

void add_avatar_command(CLI::App& app) {
  g_avatar_cmd = app.add_subcommand("avatar", "Build a model's avatar companion file (head, eyes, teeth, mouth) from its scan");
  g_avatar_cmd->add_option("--config", g_avatar.config, "The fit config the model was made with")->required();
  g_avatar_cmd->add_option("--avatar-config", g_avatar.avatar_config, "Avatar parts (JSON, e.g. models/ict.avatar.json)")
      ->required();
  g_avatar_cmd->add_option("--model", g_avatar.model, "The fitted model (.pdef)")->required();
  g_avatar_cmd->add_option("--out", g_avatar.out, "Avatar file to write (.avatar)")->required();
  g_avatar_cmd->add_option("--data-dir", g_avatar.data_dir, "Folder of the meshes (overrides the config's data_dir)");
  g_avatar_cmd->add_option("--renders", g_avatar.renders, "Folder for avatar-{neutral,AU27,happy}.png and, zoomed on the face, avatar-face-{neutral,happy,surprise,AU45}.png (front, three-quarter)");
  g_avatar_cmd->add_flag("--quiet", g_avatar.quiet, "No progress on stderr");
}

int run_fit_commands(CLI::App& /*app*/) {
  if (g_avatar_cmd && g_avatar_cmd->parsed()) return run_avatar(g_avatar);
  if (g_fit_cmd && g_fit_cmd->parsed()) return run_fit(g_fit);
  if (g_report_cmd && g_report_cmd->parsed()) return run_report(g_report);
  return -1;
}

}  // namespace pdeface::cli
