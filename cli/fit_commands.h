// The `fit` and `report` subcommands (implemented in cli/fit_commands.cpp by the fit
// library's owners). Contract with cli/main.cpp:
//   add_fit_commands(app) registers both subcommands and their options before parsing;
//   run_fit_commands(app) after parsing runs whichever was given and returns its exit status
//   (0 ok, 2 bad argument or input, 1 other failure), or -1 when neither was given.
#pragma once

#include <CLI/CLI.hpp>

namespace pdeface::cli {

void add_fit_commands(CLI::App& app);
int run_fit_commands(CLI::App& app);

}  // namespace pdeface::cli
