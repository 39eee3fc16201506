// `pdeface report`: measures a model against the source meshes named by its fit config and
// writes report.json, report.md and cut-plane SVG plots into a folder.
//
// Measurements (all distances in mm, all at the config's evaluation resolution):
//   - neutral and every descriptor at weight 1: RMS / 95th percentile / max distance from the
//     covered source vertices (fit/surface_distance.h) to the PDE surface, and the reverse;
//   - coverage: share of the inner face (front-view hull of landmarks.inner_face) within
//     coverage_mm of the PDE surface;
//   - AU motion error: for source vertices an AU moves more than motion_min_mm, the PDE's
//     displacement at the vertex's closest neutral surface point against the true displacement,
//     |d_pde - d_true| / |d_true| (median per AU);
//   - texture: distance between the PDE's UV and the source UV at the same points;
//   - curves each descriptor touches beside the thesis's Table 5-5 (docs/method.md section 5);
//   - bytes of the model, the neutral, the UV curves and each descriptor, and of the sources;
//   - cut-plane comparisons (thesis figure 4-11): 20 points along a front-view line.
//   - as a viewer sees it (fit/face_metrics.h), over every inner-face vertex: normal error
//     (median, p95, heat map), source -> PDE with occluded vertices apart, PDE -> source over
//     every PDE vertex (p99, max) for the neutral, each AU, expression and preset; folded
//     triangles for every descriptor at 0.25, 0.5, 1 and each expression and preset;
//   - PNG renders (fit/render.h): scan beside PDE face, one camera and light, front and
//     three-quarter: neutral, every preset, AU27 and AU45 when the model has them.
// report.goals (fit/README.md) are checked; a missed goal's row says by how much.
#pragma once

#include <string>

#include "core/base/status.h"
#include "fit/fit_config.h"
#include "fit/fit_model.h"

namespace pdeface::fit {

Status write_report(const FitConfig& config, const std::string& model_path, const std::string& out_dir,
                    const ProgressFn& progress = {});

}  // namespace pdeface::fit
