// Fuzz entry point for the OBJ reader (fit/obj_reader.h).
#include <string>
#include <string_view>

#include "fit/obj_reader.h"
#include "fuzz/fuzz_check.h"
#include "fuzz/fuzz_targets.h"

namespace pdeface::fuzz {

int obj(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // Small caps, so the fuzzer reaches them with small inputs.
  fit::ObjLimits limits;
  limits.max_bytes = 1 << 20;
  limits.max_vertices = 2000;
  limits.max_triangles = 4000;
  limits.max_polygon_corners = 8;
  limits.max_line_bytes = 256;
  auto mesh = fit::parse_obj(text, "fuzz.obj", limits);
  if (!mesh) {
    PDEFACE_FUZZ_CHECK(mesh.status().to_string().find("fuzz.obj") != std::string::npos);
    return 0;
  }
  const int v = mesh->vertex_count(), t = mesh->triangle_count();
  PDEFACE_FUZZ_CHECK(v > 0 && t > 0 && v <= limits.max_vertices && t <= limits.max_triangles);
  PDEFACE_FUZZ_CHECK(mesh->vertices.allFinite());
  PDEFACE_FUZZ_CHECK(mesh->triangles.minCoeff() >= 0 && mesh->triangles.maxCoeff() < v);
  if (mesh->tex_triangles.rows() > 0) {
    PDEFACE_FUZZ_CHECK(mesh->tex_triangles.rows() == t);
    PDEFACE_FUZZ_CHECK(mesh->tex_triangles.minCoeff() >= -1);
    PDEFACE_FUZZ_CHECK(mesh->tex_triangles.maxCoeff() < Eigen::Index(mesh->texcoords.rows()));
  }
  if (mesh->texcoords.rows() > 0) PDEFACE_FUZZ_CHECK(mesh->texcoords.allFinite());
  return 0;
}

}  // namespace pdeface::fuzz
