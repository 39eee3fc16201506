// `pdeface fit` and `pdeface report`: thin wrappers over pdeface_fit.
#include "cli/fit_commands.h"

#include <algorithm>
#include <chrono>
#include <zlib.h>
#include <filesystem>
#include <fstream>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

#include "cli/cli_util.h"
#include "core/formats/model_io.h"
#include "core/formats/avatar_io.h"
#include "core/export/avatar_scene.h"
#include "core/request/face_mesh.h"
#include "core/request/face_request.h"
#include "fit/avatar_build.h"
#include "fit/fit_config.h"
#include "fit/render.h"
#include "fit/fit_model.h"
#include "fit/obj_reader.h"
#include "fit/people.h"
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

struct PeopleArgs {
  std::string base, modifiers, out, shapes;
  std::uint64_t seed = 1;
  int count = 14;
  double min_weight = 0.3, max_weight = 1.0;
};

FitArgs g_fit;
PeopleArgs g_people;
CLI::App* g_people_cmd = nullptr;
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
  if (say && config->layout.resolved) {
    char b[256];
    std::snprintf(b, sizeof b, "layout: face scale x %.3f, y %.3f, z %.3f; curves from y %.1f to %.1f mm", config->layout.scale[0],
                  config->layout.scale[1], config->layout.scale[2], config->top * 1000, config->bottom * 1000);
    say(b);
  }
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

// The colour each avatar material is drawn in: the skin in the report's grey, the other parts
// in the page's materials (avatar_materials, linear RGB) as a screen shows them (sRGB).
Eigen::Vector3d avatar_render_colour(AvatarMaterial m) {
  if (m == AvatarMaterial::kSkin) return fit::Light{}.base;
  const SceneMaterial mat = avatar_materials()[size_t(m)];
  Eigen::Vector3d c;
  for (int k = 0; k < 3; ++k) {
    const double l = std::clamp(double(mat.base_color[k]), 0.0, 1.0);
    c(k) = l <= 0.0031308 ? 12.92 * l : 1.055 * std::pow(l, 1 / 2.4) - 0.055;
  }
  return c;
}

// Front and three-quarter renders of the avatar (the skin grey, the sclera, irises, pupils,
// teeth and mouth interior in the page's colours, with the report's highlight), framing the
// whole head or, zoomed, the face part alone.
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
  rm.colours.resize(Eigen::Index(nv), 3);
  size_t v0 = 0, t0 = 0;
  for (const AvatarMeshPart& p : parts) {
    const Eigen::Vector3d colour = avatar_render_colour(p.material);
    for (size_t i = 0; i < p.mesh.vertex_count(); ++i) {
      for (int c = 0; c < 3; ++c) {
        rm.positions(Eigen::Index(v0 + i), c) = p.mesh.positions[3 * i + size_t(c)];
        rm.normals(Eigen::Index(v0 + i), c) = p.mesh.normals[3 * i + size_t(c)];
      }
      rm.colours.row(Eigen::Index(v0 + i)) = colour.transpose();
    }
    for (size_t t = 0; t < p.mesh.triangle_count(); ++t) {
      for (int c = 0; c < 3; ++c) rm.triangles(Eigen::Index(t0 + t), c) = int(v0 + p.mesh.indices[3 * t + size_t(c)]);
    }
    v0 += p.mesh.vertex_count();
    t0 += p.mesh.triangle_count();
  }
  const auto framed = rm.positions.topRows(zoomed ? Eigen::Index(parts[0].mesh.vertex_count()) : rm.positions.rows());
  const Eigen::Vector3d lo = framed.colwise().minCoeff().transpose(), hi = framed.colwise().maxCoeff().transpose();
  fit::Light light;
  light.specular = 0.18;
  light.shininess = 24;
  PDEFACE_ASSIGN_OR_RETURN(const fit::Image front, fit::render(rm, fit::framing_view(lo, hi, 0), light));
  PDEFACE_ASSIGN_OR_RETURN(const fit::Image three, fit::render(rm, fit::framing_view(lo, hi, 35), light));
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
    // The jaw drop: FACS AU27 (mouth stretch, ICT) or AU26 (jaw drop, FACSHuman).
    const std::string jaw = model->find_descriptor("AU27") || !model->find_descriptor("AU26") ? "AU27" : "AU26";
    PDEFACE_CLI_TRY(render_avatar(*model, *loaded, "", {{jaw, 1.0}}, a.renders + "/avatar-" + jaw + ".png"));
    PDEFACE_CLI_TRY(render_avatar(*model, *loaded, "happy", {}, a.renders + "/avatar-happy.png"));
    for (const char* e : {"", "happy", "surprise"}) {
      const std::string name = *e ? e : "neutral";
      PDEFACE_CLI_TRY(render_avatar(*model, *loaded, e, {}, a.renders + "/avatar-face-" + name + ".png", true));
    }
    PDEFACE_CLI_TRY(render_avatar(*model, *loaded, "", {{"AU45", 1.0}}, a.renders + "/avatar-face-AU45.png", true));
    if (say) say("wrote " + a.renders + "/avatar-{neutral," + jaw + ",happy}.png, avatar-face-{neutral,happy,surprise,AU45}.png");
  }
  return 0;
}


// Writes one person: OUT/base.obj.gz (gzip), OUT/person.json (the recipe), and links to every
// entry of --shapes (the FACSHuman folders) so a config's shape_dirs resolve in OUT.
int run_people(const PeopleArgs& a) {
  namespace fs = std::filesystem;
  if (!(a.min_weight <= a.max_weight)) return fail(invalid_argument("must not exceed --max-weight", "--min-weight"));
  if (a.count < 1 || a.count > 200) return fail(out_of_range("must be in 1..200", "--count"));
  Expected<std::vector<std::string>> names = fit::modifier_names(a.modifiers);
  if (!names) return fail(names.status());
  const fit::PersonRecipe recipe = fit::random_person(*names, a.seed, a.count, a.min_weight, a.max_weight);
  Expected<std::string> base = fit::read_maybe_gzip(a.base, size_t(512) << 20);
  if (!base) return fail(base.status());
  Expected<std::string> text = fit::make_person(*base, a.base, a.modifiers, recipe);
  if (!text) return fail(text.status());
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) return fail(io_error("cannot create the folder: " + ec.message(), a.out));
  const std::string obj = a.out + "/base.obj.gz";
  gzFile gz = gzopen(obj.c_str(), "wb6");
  if (!gz) return fail(io_error("cannot write", obj));
  const bool wrote = gzwrite(gz, text->data(), unsigned(text->size())) == int(text->size());
  if (gzclose(gz) != Z_OK || !wrote) return fail(io_error("cannot write", obj));
  std::string json = "{\n  \"seed\": " + std::to_string(a.seed) + ",\n  \"modifiers\": {";
  for (size_t i = 0; i < recipe.modifiers.size(); ++i) {
    char w[32];
    std::snprintf(w, sizeof w, "%.4f", recipe.modifiers[i].second);
    json += std::string(i ? "," : "") + "\n    \"" + recipe.modifiers[i].first + "\": " + w;
  }
  json += "\n  }\n}\n";
  std::ofstream(a.out + "/person.json") << json;
  if (!a.shapes.empty()) {
    for (const auto& e : fs::directory_iterator(a.shapes, ec)) {
      const fs::path link = fs::path(a.out) / e.path().filename();
      if (e.path().filename() == "base.obj.gz" || fs::exists(fs::symlink_status(link))) continue;
      fs::create_symlink(fs::absolute(e.path()), link, ec);
      if (ec) return fail(io_error("cannot link: " + ec.message(), link.string()));
    }
    if (ec) return fail(not_found("cannot list the folder: " + ec.message(), a.shapes));
  }
  std::printf("%s", json.c_str());
  return 0;
}

// Options the fit, report and avatar commands share, each written once.
void add_data_dir_option(CLI::App* cmd, std::string& data_dir) {
  cmd->add_option("--data-dir", data_dir, "Folder of the meshes (overrides the config's data_dir)");
}

void add_quiet_flag(CLI::App* cmd, bool& quiet) { cmd->add_flag("--quiet", quiet, "No progress on stderr"); }

void add_made_with_config_option(CLI::App* cmd, std::string& config) {
  cmd->add_option("--config", config, "The fit config the model was made with")->required();
}

}  // namespace

void add_avatar_command(CLI::App& app);
void add_people_command(CLI::App& app);

void add_fit_commands(CLI::App& app) {
  g_fit_cmd = app.add_subcommand("fit", "Fit a PDE face model from a neutral mesh and action-unit meshes");
  g_fit_cmd->add_option("--config", g_fit.config, "Fit config (JSON)")->required();
  g_fit_cmd->add_option("--out", g_fit.out, "Model file to write (.pdef)")->required();
  add_data_dir_option(g_fit_cmd, g_fit.data_dir);
  add_quiet_flag(g_fit_cmd, g_fit.quiet);

  g_report_cmd = app.add_subcommand("report", "Measure a model against its source meshes");
  g_report_cmd->add_option("--model", g_report.model, "Model file (.pdef or JSON)")->required();
  add_made_with_config_option(g_report_cmd, g_report.config);
  g_report_cmd->add_option("--out", g_report.out, "Folder for report.json, report.md and the SVG plots")->required();
  add_data_dir_option(g_report_cmd, g_report.data_dir);
  add_quiet_flag(g_report_cmd, g_report.quiet);
  add_avatar_command(app);
  add_people_command(app);
}

void add_people_command(CLI::App& app) {
  g_people_cmd = app.add_subcommand("people", "Make a new person of a base mesh's topology from weighted modifier targets");
  g_people_cmd->add_option("--base", g_people.base, "Base mesh (OBJ, plain or gzip)")->required();
  g_people_cmd->add_option("--modifiers", g_people.modifiers, "Folder of modifier .target files")->required();
  g_people_cmd->add_option("--seed", g_people.seed, "Seed: picks the modifiers and their weights");
  g_people_cmd->add_option("--count", g_people.count, "Modifiers a person takes (at most one of each opposing pair)");
  g_people_cmd->add_option("--min-weight", g_people.min_weight, "Smallest weight");
  g_people_cmd->add_option("--max-weight", g_people.max_weight, "Largest weight");
  g_people_cmd->add_option("--shapes", g_people.shapes, "Folder whose entries (e.g. FACSHuman/) are linked beside the person");
  g_people_cmd->add_option("--out", g_people.out, "Folder to write base.obj.gz and person.json")->required();
}

void add_avatar_command(CLI::App& app) {
  g_avatar_cmd = app.add_subcommand("avatar", "Build a model's avatar companion file (head, eyes, teeth, mouth) from its scan");
  add_made_with_config_option(g_avatar_cmd, g_avatar.config);
  g_avatar_cmd->add_option("--avatar-config", g_avatar.avatar_config, "Avatar parts (JSON, e.g. models/ict.avatar.json)")
      ->required();
  g_avatar_cmd->add_option("--model", g_avatar.model, "The fitted model (.pdef)")->required();
  g_avatar_cmd->add_option("--out", g_avatar.out, "Avatar file to write (.avatar)")->required();
  add_data_dir_option(g_avatar_cmd, g_avatar.data_dir);
  g_avatar_cmd->add_option("--renders", g_avatar.renders, "Folder for avatar-{neutral,AU27 or AU26,happy}.png and, zoomed on the face, avatar-face-{neutral,happy,surprise,AU45}.png (front, three-quarter)");
  add_quiet_flag(g_avatar_cmd, g_avatar.quiet);
}

int run_fit_commands(CLI::App& /*app*/) {
  if (g_avatar_cmd && g_avatar_cmd->parsed()) return run_avatar(g_avatar);
  if (g_fit_cmd && g_fit_cmd->parsed()) return run_fit(g_fit);
  if (g_people_cmd && g_people_cmd->parsed()) return run_people(g_people);
  if (g_report_cmd && g_report_cmd->parsed()) return run_report(g_report);
  return -1;
}

}  // namespace pdeface::cli
