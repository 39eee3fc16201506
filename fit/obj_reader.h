// Wavefront OBJ reader for scans (plain or gzip-compressed). The input is treated as hostile:
// sizes are capped, every number must be finite, every index in range, and errors name the
// file and the line ("face.obj:12: vertex index 9 out of range 1..8").
//
// Reads `v x y z`, `vt u v`, and `f` records with any of the forms a, a/b, a/b/c, a//c
// (1-based or negative relative indices); polygons are split into triangle fans. `g NAME`
// records put the faces after them in group NAME (TriangleMesh::triangle_group; a group named
// again later is the same group). Other records (vn, o, s, usemtl, mtllib, comments) are ignored.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "core/base/status.h"
#include "fit/triangle_mesh.h"

namespace pdeface::fit {

struct ObjLimits {
  size_t max_bytes = size_t(512) << 20;  // text after decompression
  int max_vertices = 4'000'000;
  int max_triangles = 8'000'000;
  int max_polygon_corners = 64;
  size_t max_line_bytes = 4096;
};

// Parses OBJ text. `name` is used in messages. Fails on a mesh without vertices or faces.
Expected<TriangleMesh> parse_obj(std::string_view text, const std::string& name, const ObjLimits& limits = {});

// Reads a file; content starting with the gzip magic (1f 8b) is inflated first.
Expected<TriangleMesh> read_obj_file(const std::string& path, const ObjLimits& limits = {});

// A sparse shape of `base` (MakeHuman / FACSHuman `.target`): lines `vertex_index dx dy dz` in
// the base's units, 0-based, `#` comments; the result is base + deltas (same triangles). Errors
// name the file and line; an index beyond the base is an error. Lines are at most
// limits.max_line_bytes.
Expected<TriangleMesh> parse_target(std::string_view text, const std::string& name, const TriangleMesh& base,
                                    const ObjLimits& limits = {});
Expected<TriangleMesh> read_target_file(const std::string& path, const TriangleMesh& base, const ObjLimits& limits = {});

// Reads a whole file, inflating gzip content, at most max_bytes after inflation.
Expected<std::string> read_maybe_gzip(const std::string& path, size_t max_bytes);

}  // namespace pdeface::fit
