// The `rig` and `animate` subcommands: a glTF blendshape rig of a model (one morph target per
// action unit) and a glTF animation of its weights. Contract with cli/main.cpp:
//   add_rig_commands(app) registers both before parsing; run_rig_commands(app) after parsing
//   runs whichever was given and returns its exit status (0 ok, 2 bad argument or input),
//   or -1 when neither was given.
#pragma once

#include <CLI/CLI.hpp>

namespace pdeface::cli {

void add_rig_commands(CLI::App& app);
int run_rig_commands(CLI::App& app);

}  // namespace pdeface::cli
