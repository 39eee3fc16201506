// Pre-processing (thesis 4.3.1): scale to metres, remap axes so the face looks toward +z with
// y up, optionally level the face on four landmarks, and move the nose tip to the origin.
#pragma once

#include <Eigen/Core>

#include "core/base/status.h"
#include "fit/fit_config.h"
#include "fit/triangle_mesh.h"

namespace pdeface::fit {

// p_model = linear * p_source + offset (metres).
struct ModelFrame {
  Eigen::Matrix3d linear = Eigen::Matrix3d::Identity();
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  Eigen::MatrixX3d apply(const Eigen::MatrixX3d& points) const;
};

// Derives the frame from the neutral mesh (source units) and the config's units, axes and
// landmarks. Fails when a landmark index is out of range.
Expected<ModelFrame> neutral_frame(const TriangleMesh& neutral, const FitConfig& config);

// Checks that every vertex is finite, every triangle index in range and the mesh has faces.
Status validate_mesh(const TriangleMesh& mesh);

}  // namespace pdeface::fit
