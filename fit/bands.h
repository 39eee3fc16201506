// The report's band measures (fit/face_metrics.h) over a model's poses: the one-ring ratio of
// every descriptor at weights 0.5 and 1 and every preset over its own neutral, beside the
// scan's own ratio for the same pose; and the smooth-skin roughness of the neutral, every
// descriptor at weight 1 and every preset against the scan of the same pose. Measured on the
// service's default mesh (Resolution{}), the mesh a viewer of the page gets.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/model/face_model.h"
#include "core/base/status.h"
#include "fit/fit_model.h"

namespace pdeface::fit {

struct BandInputs {
  const FaceModel* model = nullptr;
  const SourceData* src = nullptr;
  std::vector<Eigen::Vector2d> hull;  // front-view hull of the inner face, projection parameters
  Eigen::MatrixX3i face_tris;         // the scan's face triangles
  std::vector<int> inner;             // the scan's inner-face vertices
  std::vector<int> visible;           // those seen from the front
};

struct Bands {
  nlohmann::ordered_json json;
  double worst_one_ring = 0, worst_smooth = 0;  // the goals' figures (NaN when nothing measured)
  std::string worst_one_ring_name, worst_smooth_name;
  double scan_worst_one_ring = 0;  // the scan's own worst one-ring ratio over the same poses
};

Expected<Bands> measure_bands(const BandInputs& in);

// report.md's section on the bands, from report.json's "bands".
std::string bands_markdown(const nlohmann::ordered_json& bands);

}  // namespace pdeface::fit
