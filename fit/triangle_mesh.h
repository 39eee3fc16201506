// A triangle mesh as read from a scan: positions, optional texture coordinates per corner.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace pdeface::fit {

struct TriangleMesh {
  std::string name;                 // file the mesh came from (for messages)
  Eigen::MatrixX3d vertices;        // V x 3 positions, the file's unit until preprocessed
  Eigen::MatrixX3i triangles;       // T x 3 vertex indices (0-based), counter-clockwise from outside
  Eigen::MatrixX2d texcoords;       // W x 2 texture coordinates (may be empty)
  Eigen::MatrixX3i tex_triangles;   // T x 3 indices into texcoords, or -1 where a corner has none
  // OBJ `g` groups: the group of each triangle (index into group_names), or -1 before any `g`
  // record. Empty when the file names no groups.
  std::vector<int> triangle_group;
  std::vector<std::string> group_names;
  int vertex_count() const { return int(vertices.rows()); }
  int triangle_count() const { return int(triangles.rows()); }
  bool has_texcoords() const { return texcoords.rows() > 0 && tex_triangles.rows() == triangles.rows(); }
};

}  // namespace pdeface::fit
