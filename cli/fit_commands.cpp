// `pdeface fit` and `pdeface report` (issue 3): thin wrappers over pdeface_fit.
#include "cli/fit_commands.h"

#include <chrono>
#include <cstdio>
#include <string>
#include <string_view>

#include "cli/cli_util.h"
#include "core/model_io.h"
#include "fit/fit_config.h"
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

FitArgs g_fit;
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

}  // namespace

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
}

int run_fit_commands(CLI::App& /*app*/) {
  if (g_fit_cmd && g_fit_cmd->parsed()) return run_fit(g_fit);
  if (g_report_cmd && g_report_cmd->parsed()) return run_report(g_report);
  return -1;
}

}  // namespace pdeface::cli
