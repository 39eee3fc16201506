#include "core/gltf_writer.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

namespace pdeface {

using ojson = nlohmann::ordered_json;

namespace {

constexpr int kFloat = 5126, kUint16 = 5123, kUint32 = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

void pad_to_4(std::string& s, char fill) {
  while (s.size() % 4 != 0) s.push_back(fill);
}

template <typename T>
void append_raw(std::string& s, const T* data, size_t count) {
  s.append(reinterpret_cast<const char*>(data), count * sizeof(T));
}

void put_u32(std::string& s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s.push_back(char((v >> (8 * i)) & 0xff));
}

ojson min_max(const std::vector<float>& data, int dims, bool want_max) {
  ojson out = ojson::array();
  for (int d = 0; d < dims; ++d) {
    float m = want_max ? -std::numeric_limits<float>::infinity() : std::numeric_limits<float>::infinity();
    for (size_t i = size_t(d); i < data.size(); i += size_t(dims)) m = want_max ? std::max(m, data[i]) : std::min(m, data[i]);
    out.push_back(double(m));
  }
  return out;
}

ojson accessor(int component_type, size_t count, const char* type) {
  return ojson{{"componentType", component_type}, {"count", count}, {"type", type}};
}

}  // namespace

Status validate_draco_options(const DracoOptions& o) {
  auto bits_ok = [](int b) { return b >= 1 && b <= 30; };
  if (!bits_ok(o.position_bits)) return out_of_range("must be an integer in 1..30", "draco.position_bits");
  if (!bits_ok(o.normal_bits)) return out_of_range("must be an integer in 1..30", "draco.normal_bits");
  if (!bits_ok(o.texcoord_bits)) return out_of_range("must be an integer in 1..30", "draco.texcoord_bits");
  if (o.speed < 0 || o.speed > 10) return out_of_range("must be an integer in 0..10", "draco.speed");
  return Status::ok();
}

Expected<std::string> encode_draco(const Mesh& mesh, const DracoOptions& options) {
  PDEFACE_RETURN_IF_ERROR(validate_draco_options(options));
  const size_t n = mesh.vertex_count();
  draco::Mesh dm;
  dm.set_num_points(static_cast<uint32_t>(n));
  auto add = [&](draco::GeometryAttribute::Type type, const std::vector<float>& data, int dims) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, static_cast<uint8_t>(dims), draco::DT_FLOAT32, false, sizeof(float) * size_t(dims), 0);
    const int id = dm.AddAttribute(ga, /*identity_mapping=*/true, static_cast<uint32_t>(n));
    draco::PointAttribute* pa = dm.attribute(id);
    pa->buffer()->Write(0, data.data(), data.size() * sizeof(float));
    pa->set_unique_id(static_cast<uint32_t>(id));
    return id;
  };
  add(draco::GeometryAttribute::POSITION, mesh.positions, 3);
  add(draco::GeometryAttribute::NORMAL, mesh.normals, 3);
  add(draco::GeometryAttribute::TEX_COORD, mesh.uvs, 2);
  dm.SetNumFaces(mesh.triangle_count());
  for (size_t t = 0; t < mesh.triangle_count(); ++t) {
    draco::Mesh::Face f;
    for (int k = 0; k < 3; ++k) f[k] = draco::PointIndex(mesh.indices[t * 3 + size_t(k)]);
    dm.SetFace(draco::FaceIndex(static_cast<uint32_t>(t)), f);
  }
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, options.position_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, options.normal_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, options.texcoord_bits);
  enc.SetSpeedOptions(options.speed, options.speed);
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buffer;
  const draco::Status st = enc.EncodeMeshToBuffer(dm, &buffer);
  if (!st.ok()) return internal_error(std::string("Draco encoding failed: ") + st.error_msg());
  return std::string(buffer.data(), buffer.size());
}

Expected<std::string> write_gltf(const Mesh& mesh, const GltfOptions& options) {
  const size_t n = mesh.vertex_count();
  if (n == 0 || mesh.triangle_count() == 0) return invalid_argument("the mesh is empty", "mesh");
  const bool small_indices = n <= 65535;

  std::string bin;
  ojson accessors = ojson::array(), views = ojson::array();
  ojson prim{{"attributes", ojson::object()}, {"material", 0}, {"mode", 4}};

  ojson pos = accessor(kFloat, n, "VEC3");
  pos["min"] = min_max(mesh.positions, 3, false);
  pos["max"] = min_max(mesh.positions, 3, true);
  ojson nrm = accessor(kFloat, n, "VEC3");
  ojson tex = accessor(kFloat, n, "VEC2");
  ojson idx = accessor(small_indices ? kUint16 : kUint32, mesh.indices.size(), "SCALAR");

  if (options.draco) {
    auto encoded = encode_draco(mesh, options.draco_options);
    if (!encoded) return encoded.status();
    bin = std::move(encoded).value();
    views.push_back({{"buffer", 0}, {"byteOffset", 0}, {"byteLength", bin.size()}});
    pad_to_4(bin, '\0');
    // Draco attribute ids follow the order encode_draco adds them in.
    prim["extensions"] = {{"KHR_draco_mesh_compression",
                           {{"bufferView", 0}, {"attributes", {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}}}}}};
  } else {
    auto add_view = [&](const void* data, size_t bytes, int target) {
      ojson v{{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}, {"target", target}};
      bin.append(static_cast<const char*>(data), bytes);
      pad_to_4(bin, '\0');
      views.push_back(v);
      return int(views.size() - 1);
    };
    pos["bufferView"] = add_view(mesh.positions.data(), mesh.positions.size() * 4, kArrayBuffer);
    nrm["bufferView"] = add_view(mesh.normals.data(), mesh.normals.size() * 4, kArrayBuffer);
    tex["bufferView"] = add_view(mesh.uvs.data(), mesh.uvs.size() * 4, kArrayBuffer);
    if (small_indices) {
      std::vector<uint16_t> i16(mesh.indices.begin(), mesh.indices.end());
      idx["bufferView"] = add_view(i16.data(), i16.size() * 2, kElementArrayBuffer);
    } else {
      idx["bufferView"] = add_view(mesh.indices.data(), mesh.indices.size() * 4, kElementArrayBuffer);
    }
  }
  accessors.push_back(pos);
  accessors.push_back(nrm);
  accessors.push_back(tex);
  accessors.push_back(idx);
  prim["attributes"] = {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}};
  prim["indices"] = 3;

  ojson gltf;
  gltf["asset"] = {{"version", "2.0"}, {"generator", "pdeface"}};
  if (options.draco) {
    gltf["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    gltf["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  }
  gltf["scene"] = 0;
  gltf["scenes"] = {{{"nodes", {0}}}};
  gltf["nodes"] = {{{"mesh", 0}, {"name", options.mesh_name}}};
  ojson m{{"name", options.mesh_name}, {"primitives", {prim}}};
  if (!options.extras.is_null()) m["extras"] = options.extras;
  gltf["meshes"] = {m};
  gltf["materials"] = {{{"name", "skin"},
                        {"pbrMetallicRoughness",
                         {{"baseColorFactor", {0.8, 0.62, 0.52, 1.0}}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.6}}}}};
  gltf["accessors"] = accessors;
  gltf["bufferViews"] = views;

  if (!options.binary) {
    gltf["buffers"] = {{{"byteLength", bin.size()},
                        {"uri", "data:application/octet-stream;base64," + base64_encode(bin)}}};
    return gltf.dump();
  }
  gltf["buffers"] = {{{"byteLength", bin.size()}}};
  std::string json = gltf.dump();
  pad_to_4(json, ' ');
  std::string out;
  out.reserve(28 + json.size() + bin.size());
  out.append("glTF", 4);
  put_u32(out, 2);
  put_u32(out, uint32_t(12 + 8 + json.size() + 8 + bin.size()));
  put_u32(out, uint32_t(json.size()));
  out.append("JSON", 4);
  out += json;
  put_u32(out, uint32_t(bin.size()));
  out.append("BIN\0", 4);
  out += bin;
  return out;
}

std::string base64_encode(std::string_view in) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8 | uint8_t(in[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(kAlphabet[(v >> s) & 63]);
  }
  if (i < in.size()) {
    uint32_t v = uint32_t(uint8_t(in[i])) << 16;
    if (i + 1 < in.size()) v |= uint32_t(uint8_t(in[i + 1])) << 8;
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < in.size() ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

}  // namespace pdeface
