#include "fit/preprocess.h"

#include <Eigen/Geometry>

namespace pdeface::fit {

Eigen::MatrixX3d ModelFrame::apply(const Eigen::MatrixX3d& points) const {
  Eigen::MatrixX3d out = points * linear.transpose();
  out.rowwise() += offset.transpose();
  return out;
}

Status validate_mesh(const TriangleMesh& mesh) {
  if (mesh.vertex_count() == 0) return invalid_argument("mesh has no vertices", mesh.name);
  if (mesh.triangle_count() == 0) return invalid_argument("mesh has no faces", mesh.name);
  for (int i = 0; i < mesh.vertex_count(); ++i) {
    if (!mesh.vertices.row(i).allFinite()) {
      return invalid_argument("vertex " + std::to_string(i) + " is not finite (NaN or infinity)", mesh.name);
    }
  }
  if (mesh.triangles.minCoeff() < 0 || mesh.triangles.maxCoeff() >= mesh.vertex_count()) {
    return invalid_argument("a triangle index is out of range", mesh.name);
  }
  return Status::ok();
}

Expected<ModelFrame> neutral_frame(const TriangleMesh& neutral, const FitConfig& config) {
  ModelFrame frame;
  Eigen::Matrix3d remap = Eigen::Matrix3d::Zero();
  for (int k = 0; k < 3; ++k) remap(k, config.axis_source[size_t(k)]) = config.axis_sign[size_t(k)];
  frame.linear = config.metres_per_unit * remap;
  auto vertex = [&](int i) -> Eigen::Vector3d { return frame.linear * neutral.vertices.row(i).transpose(); };
  const int n = neutral.vertex_count();
  if (config.nose_tip >= n) {
    return out_of_range("nose tip vertex " + std::to_string(config.nose_tip) + " is not in the neutral mesh (" +
                            std::to_string(n) + " vertices)",
                        "landmarks.nose_tip");
  }
  if (!config.level_vertices.empty()) {
    for (int i : config.level_vertices) {
      if (i >= n) return out_of_range("vertex " + std::to_string(i) + " is not in the neutral mesh", "landmarks.level");
    }
    // x from the right landmark to the left one; y from bottom to top, made orthogonal to x.
    Eigen::Vector3d x = vertex(config.level_vertices[1]) - vertex(config.level_vertices[0]);
    Eigen::Vector3d y = vertex(config.level_vertices[3]) - vertex(config.level_vertices[2]);
    if (x.norm() < 1e-9 || y.norm() < 1e-9) return invalid_argument("level landmarks coincide", "landmarks.level");
    x.normalize();
    y = (y - y.dot(x) * x);
    if (y.norm() < 1e-9) return invalid_argument("level landmarks are collinear", "landmarks.level");
    y.normalize();
    Eigen::Matrix3d r;
    r.row(0) = x.transpose();
    r.row(1) = y.transpose();
    r.row(2) = x.cross(y).transpose();
    frame.linear = r * frame.linear;
  }
  frame.offset = -(frame.linear * neutral.vertices.row(config.nose_tip).transpose());
  return frame;
}

}  // namespace pdeface::fit
