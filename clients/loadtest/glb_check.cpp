#include "clients/loadtest/glb_check.h"

#include <Eigen/Geometry>  // draco headers after Eigen, as in core
#include <draco/compression/decode.h>
#include <nlohmann/json.hpp>

#include "tests/support/glb_reader.h"

namespace pdeface::loadtest {
namespace {

GlbFacts fail(std::string msg) {
  GlbFacts f;
  f.error = std::move(msg);
  return f;
}

}  // namespace

GlbFacts check_glb(std::string_view b) {
  // The container is read by the tests' one GLB reader (strict header and chunk checks); a
  // .gltf text, which it also reads, is not a glb reply.
  if (b.size() < 20) return fail("glb shorter than its headers (" + std::to_string(b.size()) + " bytes)");
  if (b.substr(0, 4) != "glTF") return fail("glb magic is not glTF");
  auto file = test::read_gltf(std::string(b));
  if (!file) return fail(file.status().message());
  const nlohmann::json& j = file->json;
  const std::string& bin = file->bin;
  if (!j.is_object()) return fail("glb JSON chunk is not an object");
  try {
    const auto& prim = j.at("meshes").at(0).at("primitives").at(0);
    GlbFacts f;
    if (prim.contains("extensions") && prim["extensions"].contains("KHR_draco_mesh_compression")) {
      const auto& ext = prim["extensions"]["KHR_draco_mesh_compression"];
      const auto& view = j.at("bufferViews").at(ext.at("bufferView").get<size_t>());
      const size_t off = view.value("byteOffset", size_t(0)), len = view.at("byteLength").get<size_t>();
      if (off > bin.size() || len > bin.size() - off) return fail("Draco bufferView outside the BIN chunk");
      draco::DecoderBuffer buffer;
      buffer.Init(bin.data() + off, len);
      draco::Decoder decoder;
      auto mesh = decoder.DecodeMeshFromBuffer(&buffer);
      if (!mesh.ok()) return fail("Draco decode failed: " + mesh.status().error_msg_string());
      const auto& m = *mesh.value();
      if (m.GetNamedAttribute(draco::GeometryAttribute::POSITION) == nullptr) return fail("Draco mesh has no POSITION");
      f.draco = true;
      f.vertices = m.num_points();
      f.triangles = m.num_faces();
    } else {
      const auto& acc = j.at("accessors");
      f.vertices = acc.at(prim.at("attributes").at("POSITION").get<size_t>()).at("count").get<size_t>();
      f.triangles = acc.at(prim.at("indices").get<size_t>()).at("count").get<size_t>() / 3;
      size_t need = 0;
      for (const auto& v : j.at("bufferViews")) need = std::max(need, v.value("byteOffset", size_t(0)) + v.at("byteLength").get<size_t>());
      if (need > bin.size()) return fail("bufferViews outside the BIN chunk");
    }
    if (f.vertices == 0 || f.triangles == 0) return fail("mesh is empty");
    f.ok = true;
    return f;
  } catch (const nlohmann::json::exception& e) {
    return fail(std::string("glb JSON lacks a mesh: ") + e.what());
  }
}

GlbFacts check_obj(std::string_view text) {
  GlbFacts f;
  size_t line = 0;
  while (line < text.size()) {
    size_t end = text.find('\n', line);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view l = text.substr(line, end - line);
    if (l.size() > 2 && l[0] == 'v' && l[1] == ' ') ++f.vertices;
    if (l.size() > 2 && l[0] == 'f' && l[1] == ' ') ++f.triangles;
    line = end + 1;
  }
  if (f.vertices == 0 || f.triangles == 0) return fail("OBJ has no vertices or faces");
  f.ok = true;
  return f;
}

}  // namespace pdeface::loadtest
