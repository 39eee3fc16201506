#include "core/export/obj_writer.h"

#include <charconv>
#include <sstream>

namespace pdeface {

namespace {

void append_float(std::string& out, float x) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof(buf), x);  // shortest round-trip form
  out.append(buf, res.ptr);
}

void append_uint(std::string& out, size_t x) {
  char buf[24];
  const auto res = std::to_chars(buf, buf + sizeof(buf), x);
  out.append(buf, res.ptr);
}

}  // namespace

std::string write_obj(const Mesh& mesh, const std::string& header) {
  std::string out;
  // Typical sizes (floats in their shortest form take about 11 characters; indices are counted
  // exactly): one allocation for most meshes instead of a doubling string, which at the
  // largest grids held twice the reply.
  size_t digits = 1;
  for (size_t v = mesh.vertex_count(); v >= 10; v /= 10) ++digits;
  out.reserve(header.size() + 64 + mesh.vertex_count() * 104 + mesh.triangle_count() * (2 + 3 * (3 + 3 * digits)));
  if (!header.empty()) {
    std::istringstream lines(header);
    std::string line;
    while (std::getline(lines, line)) out += "# " + line + "\n";
  }
  const size_t n = mesh.vertex_count();
  auto emit = [&](const char* tag, const std::vector<float>& data, int dims) {
    for (size_t i = 0; i < n; ++i) {
      out += tag;
      for (int d = 0; d < dims; ++d) {
        out += ' ';
        append_float(out, data[i * size_t(dims) + size_t(d)]);
      }
      out += '\n';
    }
  };
  emit("v", mesh.positions, 3);
  emit("vt", mesh.uvs, 2);
  emit("vn", mesh.normals, 3);
  for (size_t t = 0; t < mesh.triangle_count(); ++t) {
    out += 'f';
    for (int k = 0; k < 3; ++k) {
      const size_t idx = size_t(mesh.indices[t * 3 + size_t(k)]) + 1;
      out += ' ';
      append_uint(out, idx);
      out += '/';
      append_uint(out, idx);
      out += '/';
      append_uint(out, idx);
    }
    out += '\n';
  }
  return out;
}

}  // namespace pdeface
