#include "core/export/gltf_writer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <meshoptimizer.h>

namespace pdeface {

using ojson = nlohmann::ordered_json;

namespace {

constexpr int kFloat = 5126, kUint16 = 5123, kUint32 = 5125, kInt8 = 5120, kInt16 = 5122;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

void pad_to_4(std::string& s, char fill) {
  while (s.size() % 4 != 0) s.push_back(fill);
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

const char* normal_prediction_name(NormalPrediction p) {
  return p == NormalPrediction::kGeometric ? "geometric" : "difference";
}

std::optional<NormalPrediction> parse_normal_prediction(std::string_view name) {
  if (name == "geometric") return NormalPrediction::kGeometric;
  if (name == "difference") return NormalPrediction::kDifference;
  return std::nullopt;
}

Status validate_draco_options(const DracoOptions& o) {
  auto check = [](int bits, int lowest, const char* field) {
    if (bits >= lowest && bits <= kMaxDracoBits) return Status::ok();
    return out_of_range("must be an integer in " + std::to_string(lowest) + ".." + std::to_string(kMaxDracoBits),
                        field);
  };
  PDEFACE_RETURN_IF_ERROR(check(o.position_bits, 1, "draco.position_bits"));
  // Draco's octahedral normal coding needs two bits at least (one fails the encode).
  PDEFACE_RETURN_IF_ERROR(check(o.normal_bits, 2, "draco.normal_bits"));
  PDEFACE_RETURN_IF_ERROR(check(o.texcoord_bits, 1, "draco.texcoord_bits"));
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
  enc.SetAttributePredictionScheme(draco::GeometryAttribute::NORMAL,
                                   options.normal_prediction == NormalPrediction::kGeometric
                                       ? draco::MESH_PREDICTION_GEOMETRIC_NORMAL
                                       : draco::PREDICTION_DIFFERENCE);
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buffer;
  const draco::Status st = enc.EncodeMeshToBuffer(dm, &buffer);
  if (!st.ok()) return internal_error(std::string("Draco encoding failed: ") + st.error_msg());
  return std::string(buffer.data(), buffer.size());
}

namespace {

enum class MeshoptMode { kAttributes, kTriangles };

// Collects buffer views. Plain: one buffer (index 0) holding the data. Meshopt: buffer 0
// holds the compressed streams and buffer 1 is the placeholder the parent views point into
// (no data, marked as fallback), as EXT_meshopt_compression lays it out.
class ViewBuilder {
 public:
  explicit ViewBuilder(bool meshopt) : meshopt_(meshopt) {
    // The library keeps its bitstream versions in process-wide settings; pin the ones the
    // extension specifies (vertex 0, index 1) once.
    static std::once_flag pinned;
    if (meshopt) std::call_once(pinned, [] {
      meshopt_encodeVertexVersion(0);
      meshopt_encodeIndexVersion(1);
    });
  }

  // `bytes` of elements `stride` bytes each; `target` 0 for none; `vertex_stride` puts
  // byteStride on the parent view (vertex attributes only).
  // `filter` (meshopt only): the extension's filter the data were encoded with, or null.
  Expected<int> add(const void* data, size_t bytes, size_t stride, int target, MeshoptMode mode,
                    bool vertex_stride, const char* filter = nullptr) {
    if (!meshopt_) {
      ojson v{{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes}};
      if (target) v["target"] = target;
      bin_.append(static_cast<const char*>(data), bytes);
      pad_to_4(bin_, '\0');
      views_.push_back(v);
      return int(views_.size() - 1);
    }
    const size_t count = bytes / stride;
    std::string encoded;
    if (mode == MeshoptMode::kAttributes) {
      encoded.resize(meshopt_encodeVertexBufferBound(count, stride));
      encoded.resize(meshopt_encodeVertexBuffer(reinterpret_cast<unsigned char*>(encoded.data()), encoded.size(),
                                                data, count, stride));
      if (encoded.empty() || uint8_t(encoded[0]) != 0xa0) return internal_error("meshopt vertex encoding failed");
    } else {
      // The codec takes 32-bit indices whatever the stored width.
      std::vector<unsigned int> idx(count);
      for (size_t i = 0; i < count; ++i) {
        idx[i] = stride == 2 ? static_cast<const uint16_t*>(data)[i] : static_cast<const uint32_t*>(data)[i];
      }
      unsigned int max_index = 0;
      for (unsigned int i : idx) max_index = std::max(max_index, i);
      encoded.resize(meshopt_encodeIndexBufferBound(count, size_t(max_index) + 1));
      encoded.resize(meshopt_encodeIndexBuffer(reinterpret_cast<unsigned char*>(encoded.data()), encoded.size(),
                                               idx.data(), count));
      // The extension's triangle bitstream is version 1 (header 0xe1).
      if (encoded.empty() || uint8_t(encoded[0]) != 0xe1) return internal_error("meshopt index encoding failed");
    }
    ojson ext{{"buffer", 0},
              {"byteOffset", bin_.size()},
              {"byteLength", encoded.size()},
              {"byteStride", stride},
              {"mode", mode == MeshoptMode::kAttributes ? "ATTRIBUTES" : "TRIANGLES"},
              {"count", count}};
    if (filter) ext["filter"] = filter;
    bin_ += encoded;
    pad_to_4(bin_, '\0');
    ojson v{{"buffer", 1}, {"byteOffset", fallback_bytes_}, {"byteLength", bytes}};
    if (vertex_stride) v["byteStride"] = stride;
    if (target) v["target"] = target;
    v["extensions"] = {{"EXT_meshopt_compression", ext}};
    fallback_bytes_ += (bytes + 3) / 4 * 4;
    views_.push_back(v);
    return int(views_.size() - 1);
  }
  // Appends raw bytes as one view (for the Draco bitstream, plain only).
  int add_raw(const std::string& bytes) {
    views_.push_back({{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes.size()}});
    bin_ += bytes;
    pad_to_4(bin_, '\0');
    return int(views_.size() - 1);
  }
  ojson& views() { return views_; }
  std::string& bin() { return bin_; }
  void reserve(size_t bytes) { bin_.reserve(bytes); }
  size_t fallback_bytes() const { return fallback_bytes_; }

 private:
  bool meshopt_;
  ojson views_ = ojson::array();
  std::string bin_;
  size_t fallback_bytes_ = 0;
};

bool all_finite(const std::vector<float>& v) {
  return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
}

Status validate_extras(const GltfOptions& o, size_t vertices) {
  if (o.draco && o.meshopt) return invalid_argument("draco and meshopt cannot both be on", "compression");
  if (o.targets.empty()) {
    if (o.animation) return invalid_argument("an animation needs morph targets", "animation");
    if (!o.default_weights.empty()) return invalid_argument("weights need morph targets", "weights");
    return Status::ok();
  }
  if (o.draco) {
    return invalid_argument("KHR_draco_mesh_compression cannot carry morph targets; use meshopt or none",
                            "compression");
  }
  if (!o.extras.is_null() && !o.extras.is_object()) return invalid_argument("must be an object", "extras");
  const bool normals = !o.targets[0].normals.empty();
  for (size_t i = 0; i < o.targets.size(); ++i) {
    const MorphTarget& t = o.targets[i];
    const std::string field = "targets[" + std::to_string(i) + "]";
    if (t.positions.size() != vertices * 3) return invalid_argument("positions must hold 3 per vertex", field);
    if (normals != !t.normals.empty()) return invalid_argument("all targets or none must have normals", field);
    if (normals && t.normals.size() != vertices * 3) return invalid_argument("normals must hold 3 per vertex", field);
    if (!all_finite(t.positions) || !all_finite(t.normals)) return invalid_argument("non-finite delta", field);
  }
  if (!o.default_weights.empty() &&
      (o.default_weights.size() != o.targets.size() || !all_finite(o.default_weights))) {
    return invalid_argument("one finite weight per target", "weights");
  }
  if (o.animation) {
    const WeightsAnimation& a = *o.animation;
    if (a.times.empty()) return invalid_argument("at least one key", "animation.times");
    for (size_t i = 0; i < a.times.size(); ++i) {
      if (!std::isfinite(a.times[i]) || a.times[i] < 0 || (i > 0 && !(a.times[i] > a.times[i - 1]))) {
        return invalid_argument("times must be finite, >= 0 and strictly increasing", "animation.times");
      }
    }
    const size_t per_key = o.targets.size() * (a.cubic_spline ? 3 : 1);
    if (a.values.size() != a.times.size() * per_key || !all_finite(a.values)) {
      return invalid_argument("values must hold " + std::to_string(per_key) + " finite numbers per key",
                              "animation.values");
    }
  }
  return Status::ok();
}

}  // namespace

namespace {

size_t padded(size_t bytes) { return (bytes + 3) / 4 * 4; }

// The steps of write_gltf_impl, each returning what it made: the buffer views and accessors
// of the base mesh (the primitive), of the morph targets, of the animation; then the JSON
// document; then the file's bytes.

// One allocation for the plain buffer, whose size is known (no doubling while it grows), with
// room in front for the .glb header and JSON chunk, which are put there in place at the end.
void reserve_plain_buffer(ViewBuilder& vb, const Mesh& mesh, const GltfOptions& options) {
  if (options.meshopt) return;
  const size_t n = mesh.vertex_count();
  size_t bytes = 0;
  if (!options.draco) {
    bytes = 2 * padded(n * 12) + padded(n * 8) + padded(mesh.indices.size() * (n <= 65535 ? 2 : 4));
  } else if (options.draco_bitstream) {
    bytes = padded(options.draco_bitstream->size());
  }
  for (const MorphTarget& t : options.targets) bytes += padded(t.positions.size() * 4) + padded(t.normals.size() * 4);
  if (options.animation) bytes += padded(options.animation->times.size() * 4) + padded(options.animation->values.size() * 4);
  vb.reserve(bytes + 65536 + 256 * options.targets.size());
}

// A view of `bytes` for accessor `acc` (vertex attributes get a byteStride).
Status add_view(ViewBuilder& vb, ojson& acc, const void* data, size_t bytes, size_t stride, int target,
                MeshoptMode mode) {
  PDEFACE_ASSIGN_OR_RETURN(const int view, vb.add(data, bytes, stride, target, mode, target == kArrayBuffer));
  acc["bufferView"] = view;
  return Status::ok();
}

// The mesh's POSITION, NORMAL, TEXCOORD_0 and indices, appended to `accessors`: Draco-compressed
// (into `prim`'s KHR_draco_mesh_compression extension; `bitstream` when the caller has encoded it
// already, null: encoded here) or in plain views. The caller names the accessors in `prim`.
Status add_mesh_accessors(const Mesh& mesh, bool draco, const DracoOptions& draco_options,
                          const std::string* bitstream, ViewBuilder& vb, ojson& accessors, ojson& prim) {
  const size_t n = mesh.vertex_count();
  const bool small_indices = n <= 65535;
  ojson pos = accessor(kFloat, n, "VEC3");
  pos["min"] = min_max(mesh.positions, 3, false);
  pos["max"] = min_max(mesh.positions, 3, true);
  ojson nrm = accessor(kFloat, n, "VEC3");
  ojson tex = accessor(kFloat, n, "VEC2");
  ojson idx = accessor(small_indices ? kUint16 : kUint32, mesh.indices.size(), "SCALAR");
  if (draco) {
    int view;
    if (bitstream) {
      view = vb.add_raw(*bitstream);
    } else {
      PDEFACE_ASSIGN_OR_RETURN(const std::string encoded, encode_draco(mesh, draco_options));
      view = vb.add_raw(encoded);
    }
    // Draco attribute ids follow the order encode_draco adds them in.
    prim["extensions"] = {{"KHR_draco_mesh_compression",
                           {{"bufferView", view}, {"attributes", {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}}}}}};
  } else {
    const auto attr = MeshoptMode::kAttributes;
    PDEFACE_RETURN_IF_ERROR(add_view(vb, pos, mesh.positions.data(), mesh.positions.size() * 4, 12, kArrayBuffer, attr));
    PDEFACE_RETURN_IF_ERROR(add_view(vb, nrm, mesh.normals.data(), mesh.normals.size() * 4, 12, kArrayBuffer, attr));
    PDEFACE_RETURN_IF_ERROR(add_view(vb, tex, mesh.uvs.data(), mesh.uvs.size() * 4, 8, kArrayBuffer, attr));
    if (small_indices) {
      std::vector<uint16_t> i16(mesh.indices.begin(), mesh.indices.end());
      PDEFACE_RETURN_IF_ERROR(
          add_view(vb, idx, i16.data(), i16.size() * 2, 2, kElementArrayBuffer, MeshoptMode::kTriangles));
    } else {
      PDEFACE_RETURN_IF_ERROR(add_view(vb, idx, mesh.indices.data(), mesh.indices.size() * 4, 4, kElementArrayBuffer,
                                       MeshoptMode::kTriangles));
    }
  }
  accessors.push_back(pos);
  accessors.push_back(nrm);
  accessors.push_back(tex);
  accessors.push_back(idx);
  return Status::ok();
}

// The mesh of write_gltf (accessors 0-3); returns the primitive.
Expected<ojson> add_base_mesh(const Mesh& mesh, const GltfOptions& options, ViewBuilder& vb, ojson& accessors) {
  ojson prim{{"attributes", ojson::object()}, {"material", 0}, {"mode", 4}};
  PDEFACE_RETURN_IF_ERROR(add_mesh_accessors(mesh, options.draco, options.draco_options, options.draco_bitstream, vb, accessors, prim));
  prim["attributes"] = {{"POSITION", 0}, {"NORMAL", 1}, {"TEXCOORD_0", 2}};
  prim["indices"] = 3;
  return prim;
}

// A float VEC3 accessor of `values` (n vertices) with its min and max, its view added.
Expected<ojson> float_vec3_accessor(ViewBuilder& vb, const std::vector<float>& values, size_t n) {
  ojson a = accessor(kFloat, n, "VEC3");
  a["min"] = min_max(values, 3, false);
  a["max"] = min_max(values, 3, true);
  PDEFACE_RETURN_IF_ERROR(add_view(vb, a, values.data(), values.size() * 4, 12, kArrayBuffer, MeshoptMode::kAttributes));
  return a;
}

// Morph targets: POSITION (with min/max, as glTF requires) and optionally NORMAL deltas;
// returns primitive.targets. `consumed` (may be null): the same targets, whose arrays are
// freed once copied into the buffer.
Expected<ojson> add_morph_targets(size_t n, const GltfOptions& options, ViewBuilder& vb, ojson& accessors,
                                  std::vector<MorphTarget>* consumed) {
  ojson targets = ojson::array();
  for (size_t ti = 0; ti < options.targets.size(); ++ti) {
    const MorphTarget& t = options.targets[ti];
    PDEFACE_ASSIGN_OR_RETURN(ojson tp, float_vec3_accessor(vb, t.positions, n));
    ojson entry{{"POSITION", accessors.size()}};
    accessors.push_back(tp);
    if (!t.normals.empty()) {
      ojson tn = accessor(kFloat, n, "VEC3");
      PDEFACE_RETURN_IF_ERROR(
          add_view(vb, tn, t.normals.data(), t.normals.size() * 4, 12, kArrayBuffer, MeshoptMode::kAttributes));
      entry["NORMAL"] = accessors.size();
      accessors.push_back(tn);
    }
    targets.push_back(entry);
    if (consumed) {
      std::vector<float>().swap((*consumed)[ti].positions);
      std::vector<float>().swap((*consumed)[ti].normals);
    }
  }
  return targets;
}

// KHR_mesh_quantization's grid of positions and position deltas (GltfOptions::quantize):
// value = offset + step * q for the base, step * q for a delta, q a 16-bit integer.
// Half range of an avatar part's grid at least, metres (SceneOptions::quantize).
constexpr double kMinPartGridRangeM = 0.05;

struct PositionGrid {
  double offset[3] = {0, 0, 0};
  double step = 0;  // metres; 0: no grid fits (positions stay float)
};

// The step is 1/8191 (14 bits) of the larger of the base's half extent and the largest delta
// component, refined to 15 and 16 bits while half of it exceeds kQuantizedPositionErrorM.
// `min_range`: the least half range (metres) the grid covers.
PositionGrid position_grid(const std::vector<float>& positions, const std::vector<MorphTarget>& targets,
                           double min_range = 1e-6) {
  PositionGrid g;
  double lo[3], hi[3];
  for (int d = 0; d < 3; ++d) lo[d] = hi[d] = positions[size_t(d)];
  for (size_t i = 0; i < positions.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], double(positions[i]));
    hi[i % 3] = std::max(hi[i % 3], double(positions[i]));
  }
  double range = 0;
  for (int d = 0; d < 3; ++d) {
    g.offset[d] = 0.5 * (lo[d] + hi[d]);
    range = std::max(range, 0.5 * (hi[d] - lo[d]));
  }
  for (const MorphTarget& t : targets) {
    for (float v : t.positions) range = std::max(range, double(std::abs(v)));
  }
  range = std::max(range, min_range);
  for (int bits = 14; bits <= 16; ++bits) {
    g.step = range / double((1 << (bits - 1)) - 1);
    if (g.step / 2 <= kQuantizedPositionErrorM) return g;
  }
  g.step = 0;
  return g;
}

// 3 floats per element as 16-bit grid integers, 4 per element (the fourth 0: glTF strides are
// multiples of 4); `offset` false for deltas. Writes min and max (integers) into `acc`.
std::vector<int16_t> grid_values(const std::vector<float>& data, const PositionGrid& g, bool offset, ojson& acc) {
  const size_t n = data.size() / 3;
  std::vector<int16_t> q(4 * n, 0);
  int lo[3] = {32767, 32767, 32767}, hi[3] = {-32767, -32767, -32767};
  for (size_t v = 0; v < n; ++v) {
    for (int d = 0; d < 3; ++d) {
      const double x = (double(data[3 * v + size_t(d)]) - (offset ? g.offset[d] : 0.0)) / g.step;
      const int i = int(std::clamp(std::lround(x), -32767L, 32767L));
      q[4 * v + size_t(d)] = int16_t(i);
      lo[d] = std::min(lo[d], i);
      hi[d] = std::max(hi[d], i);
    }
  }
  if (n == 0) lo[0] = lo[1] = lo[2] = hi[0] = hi[1] = hi[2] = 0;
  acc["min"] = {lo[0], lo[1], lo[2]};
  acc["max"] = {hi[0], hi[1], hi[2]};
  return q;
}

// 3 floats per element as 8-bit normalized integers (clamped to [-1, 1]), 4 per element.
std::vector<int8_t> snorm8_values(const std::vector<float>& data) {
  const size_t n = data.size() / 3;
  std::vector<int8_t> q(4 * n, 0);
  for (size_t v = 0; v < n; ++v) {
    for (int d = 0; d < 3; ++d) {
      q[4 * v + size_t(d)] = int8_t(std::lround(std::clamp(double(data[3 * v + size_t(d)]), -1.0, 1.0) * 127.0));
    }
  }
  return q;
}

// The base mesh quantized (four accessors appended); returns the primitive (material 0).
Expected<ojson> add_quantized_base(const Mesh& mesh, const PositionGrid& g, ViewBuilder& vb, ojson& accessors) {
  const size_t n = mesh.vertex_count(), first = accessors.size();
  const auto attr = MeshoptMode::kAttributes;
  ojson pos;
  if (g.step > 0) {
    pos = accessor(kInt16, n, "VEC3");
    const std::vector<int16_t> q = grid_values(mesh.positions, g, true, pos);
    PDEFACE_ASSIGN_OR_RETURN(const int view, vb.add(q.data(), q.size() * 2, 8, kArrayBuffer, attr, true));
    pos["bufferView"] = view;
  } else {
    pos = accessor(kFloat, n, "VEC3");
    pos["min"] = min_max(mesh.positions, 3, false);
    pos["max"] = min_max(mesh.positions, 3, true);
    PDEFACE_RETURN_IF_ERROR(add_view(vb, pos, mesh.positions.data(), mesh.positions.size() * 4, 12, kArrayBuffer, attr));
  }
  ojson nrm = accessor(kInt8, n, "VEC3");
  nrm["normalized"] = true;
  {
    std::vector<float> four(4 * n, 0.0f);
    for (size_t v = 0; v < n; ++v) std::copy_n(&mesh.normals[3 * v], 3, &four[4 * v]);
    std::vector<int8_t> q(4 * n);
    meshopt_encodeFilterOct(q.data(), n, 4, 8, four.data());
    PDEFACE_ASSIGN_OR_RETURN(const int view, vb.add(q.data(), q.size(), 4, kArrayBuffer, attr, true, "OCTAHEDRAL"));
    nrm["bufferView"] = view;
  }
  ojson tex;
  if (std::all_of(mesh.uvs.begin(), mesh.uvs.end(), [](float u) { return u >= 0.0f && u <= 1.0f; })) {
    tex = accessor(kUint16, n, "VEC2");
    tex["normalized"] = true;
    std::vector<uint16_t> q(2 * n);
    for (size_t i = 0; i < 2 * n; ++i) {
      const unsigned u = unsigned(std::lround(double(mesh.uvs[i]) * 4095.0));  // 12 bits, replicated to 16
      q[i] = uint16_t(u << 4 | u >> 8);
    }
    PDEFACE_ASSIGN_OR_RETURN(const int view, vb.add(q.data(), q.size() * 2, 4, kArrayBuffer, attr, true));
    tex["bufferView"] = view;
  } else {
    tex = accessor(kFloat, n, "VEC2");
    PDEFACE_RETURN_IF_ERROR(add_view(vb, tex, mesh.uvs.data(), mesh.uvs.size() * 4, 8, kArrayBuffer, attr));
  }
  const bool small_indices = n <= 65535;
  ojson idx = accessor(small_indices ? kUint16 : kUint32, mesh.indices.size(), "SCALAR");
  if (small_indices) {
    std::vector<uint16_t> i16(mesh.indices.begin(), mesh.indices.end());
    PDEFACE_RETURN_IF_ERROR(add_view(vb, idx, i16.data(), i16.size() * 2, 2, kElementArrayBuffer, MeshoptMode::kTriangles));
  } else {
    PDEFACE_RETURN_IF_ERROR(add_view(vb, idx, mesh.indices.data(), mesh.indices.size() * 4, 4, kElementArrayBuffer,
                                     MeshoptMode::kTriangles));
  }
  for (ojson* a : {&pos, &nrm, &tex, &idx}) accessors.push_back(std::move(*a));
  return ojson{{"attributes", {{"POSITION", first}, {"NORMAL", first + 1}, {"TEXCOORD_0", first + 2}}},
               {"indices", first + 3},
               {"material", 0},
               {"mode", 4}};
}

// Morph targets quantized (dense); returns primitive.targets. `consumed` as add_morph_targets.
Expected<ojson> add_quantized_targets(size_t n, const GltfOptions& options, const PositionGrid& g, ViewBuilder& vb,
                                      ojson& accessors, std::vector<MorphTarget>* consumed) {
  ojson targets = ojson::array();
  for (size_t ti = 0; ti < options.targets.size(); ++ti) {
    const MorphTarget& t = options.targets[ti];
    ojson tp;
    if (g.step > 0) {
      tp = accessor(kInt16, n, "VEC3");
      const std::vector<int16_t> q = grid_values(t.positions, g, false, tp);
      PDEFACE_ASSIGN_OR_RETURN(const int view, vb.add(q.data(), q.size() * 2, 8, kArrayBuffer, MeshoptMode::kAttributes, true));
      tp["bufferView"] = view;
    } else {
      PDEFACE_ASSIGN_OR_RETURN(tp, float_vec3_accessor(vb, t.positions, n));
    }
    ojson entry{{"POSITION", accessors.size()}};
    accessors.push_back(tp);
    if (!t.normals.empty()) {
      ojson tn = accessor(kInt8, n, "VEC3");
      tn["normalized"] = true;
      const std::vector<int8_t> q = snorm8_values(t.normals);
      PDEFACE_ASSIGN_OR_RETURN(const int view, vb.add(q.data(), q.size(), 4, kArrayBuffer, MeshoptMode::kAttributes, true));
      tn["bufferView"] = view;
      entry["NORMAL"] = accessors.size();
      accessors.push_back(tn);
    }
    targets.push_back(entry);
    if (consumed) {
      std::vector<float>().swap((*consumed)[ti].positions);
      std::vector<float>().swap((*consumed)[ti].normals);
    }
  }
  return targets;
}

// The animation's key times as an accessor (with the min and max glTF requires of a sampler's
// input); returns its index.
Expected<size_t> add_key_times(const WeightsAnimation& a, ViewBuilder& vb, ojson& accessors) {
  ojson in = accessor(kFloat, a.times.size(), "SCALAR");
  in["min"] = {double(a.times.front())};
  in["max"] = {double(a.times.back())};
  PDEFACE_RETURN_IF_ERROR(add_view(vb, in, a.times.data(), a.times.size() * 4, 4, 0, MeshoptMode::kAttributes));
  accessors.push_back(in);
  return accessors.size() - 1;
}

// The weights animation's input and output accessors; returns the glTF animations array.
Expected<ojson> add_animation(const WeightsAnimation& a, ViewBuilder& vb, ojson& accessors) {
  PDEFACE_ASSIGN_OR_RETURN(const size_t in_index, add_key_times(a, vb, accessors));
  ojson out = accessor(kFloat, a.values.size(), "SCALAR");
  PDEFACE_RETURN_IF_ERROR(add_view(vb, out, a.values.data(), a.values.size() * 4, 4, 0, MeshoptMode::kAttributes));
  const size_t out_index = accessors.size();
  accessors.push_back(out);
  ojson animations = ojson::array();
  animations.push_back(
      {{"name", a.name},
       {"channels", {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}}},
       {"samplers",
        {{{"input", in_index}, {"output", out_index}, {"interpolation", a.cubic_spline ? "CUBICSPLINE" : "LINEAR"}}}}});
  return animations;
}

// The document's tail, shared by the face, rig and scene writers: animations (when any),
// accessors, views and buffers (the data embedded as base64 in .gltf; the meshopt fallback).
void add_data(ojson& gltf, ojson animations, ojson accessors, ViewBuilder& vb, bool binary, bool meshopt) {
  if (!animations.is_null()) gltf["animations"] = std::move(animations);
  gltf["accessors"] = std::move(accessors);
  gltf["bufferViews"] = vb.views();
  const std::string& bin = vb.bin();
  ojson buffers = ojson::array();
  if (!binary) {
    buffers.push_back({{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64_encode(bin)}});
  } else {
    buffers.push_back({{"byteLength", bin.size()}});
  }
  if (meshopt) {
    buffers.push_back({{"byteLength", vb.fallback_bytes()}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
  }
  gltf["buffers"] = buffers;
}

// The document's asset and its extensions, used and required (no uncompressed copy is
// stored, so loaders must support the compression they name).
ojson document_head(bool draco, bool meshopt, bool quantize) {
  ojson gltf;
  gltf["asset"] = {{"version", "2.0"}, {"generator", "pdeface"}};
  if (draco) {
    gltf["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    gltf["extensionsRequired"] = {"KHR_draco_mesh_compression"};
  } else if (meshopt && quantize) {
    gltf["extensionsUsed"] = {"EXT_meshopt_compression", "KHR_mesh_quantization"};
    gltf["extensionsRequired"] = {"EXT_meshopt_compression", "KHR_mesh_quantization"};
  } else if (meshopt) {
    gltf["extensionsUsed"] = {"EXT_meshopt_compression"};
    gltf["extensionsRequired"] = {"EXT_meshopt_compression"};
  }
  return gltf;
}

// A node of quantized positions: the grid's offset and step as its translation and scale.
void place_on_grid(ojson& node, const PositionGrid& grid) {
  if (grid.step <= 0) return;
  node["translation"] = {grid.offset[0], grid.offset[1], grid.offset[2]};
  node["scale"] = {grid.step, grid.step, grid.step};
}

// The glTF document around the primitive: asset, extensions, scene, node, mesh (weights and
// extras), material, animations, accessors, views and buffers.
// `grid` (may be null): the quantized positions' grid, put on the node.
ojson gltf_document(const GltfOptions& options, ojson prim, ojson animations, ojson accessors, ViewBuilder& vb,
                    const PositionGrid* grid) {
  ojson gltf = document_head(options.draco, options.meshopt, options.quantize);
  gltf["scene"] = 0;
  gltf["scenes"] = {{{"nodes", {0}}}};
  gltf["nodes"] = {{{"mesh", 0}, {"name", options.mesh_name}}};
  if (grid) place_on_grid(gltf["nodes"][0], *grid);
  ojson m{{"name", options.mesh_name}, {"primitives", {std::move(prim)}}};
  if (!options.targets.empty()) {
    ojson weights = ojson::array();
    for (size_t i = 0; i < options.targets.size(); ++i) {
      weights.push_back(options.default_weights.empty() ? 0.0 : double(options.default_weights[i]));
    }
    m["weights"] = weights;
    ojson extras = options.extras.is_null() ? ojson::object() : options.extras;
    ojson names = ojson::array();
    for (const MorphTarget& t : options.targets) names.push_back(t.name);
    extras["targetNames"] = names;
    m["extras"] = extras;
  } else if (!options.extras.is_null()) {
    m["extras"] = options.extras;
  }
  // Not `= {m}`: a braced list of one json is a one-element array under gcc but a copy of m
  // under clang (CWG 2137), which made "meshes" an object in the clang (sanitizer, fuzz) build.
  gltf["meshes"] = ojson::array({m});
  // Double-sided: the face is an open surface (its rim, and the eye and mouth openings, show
  // its inside), and viewers cull back faces of single-sided materials.
  gltf["materials"] = {{{"name", "skin"},
                        {"pbrMetallicRoughness",
                         {{"baseColorFactor", {0.8, 0.62, 0.52, 1.0}}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.6}}},
                        {"doubleSided", true}}};
  add_data(gltf, std::move(animations), std::move(accessors), vb, options.binary, options.meshopt);
  return gltf;
}

// The .glb file: header, JSON chunk, BIN chunk (taking `bin`'s storage).
std::string pack_glb(const ojson& gltf, std::string&& bin) {
  std::string json = gltf.dump();
  pad_to_4(json, ' ');
  std::string head;
  head.reserve(28 + json.size());
  head.append("glTF", 4);
  put_u32(head, 2);
  put_u32(head, uint32_t(12 + 8 + json.size() + 8 + bin.size()));
  put_u32(head, uint32_t(json.size()));
  head.append("JSON", 4);
  head += json;
  put_u32(head, uint32_t(bin.size()));
  head.append("BIN\0", 4);
  // In place when the buffer has the room (plain buffers reserved it): no second copy.
  bin.insert(0, head);
  return std::move(bin);
}

// `consumed`: the same targets as options.targets, whose arrays are freed once copied into
// the buffer (the rig's morph data then exists once, not twice, while it is written).
Expected<std::string> write_gltf_impl(const Mesh& mesh, const GltfOptions& options, std::vector<MorphTarget>* consumed) {
  const size_t n = mesh.vertex_count();
  if (n == 0 || mesh.triangle_count() == 0) return invalid_argument("the mesh is empty", "mesh");
  PDEFACE_RETURN_IF_ERROR(validate_extras(options, n));
  ViewBuilder vb(options.meshopt);
  reserve_plain_buffer(vb, mesh, options);
  ojson accessors = ojson::array();
  if (options.quantize && (!options.meshopt || options.draco)) {
    return invalid_argument("quantization is written with meshopt compression only", "compression");
  }
  std::optional<PositionGrid> grid;
  if (options.quantize) grid = position_grid(mesh.positions, options.targets);
  ojson prim;
  if (grid) {
    PDEFACE_ASSIGN_OR_RETURN(prim, add_quantized_base(mesh, *grid, vb, accessors));
  } else {
    PDEFACE_ASSIGN_OR_RETURN(prim, add_base_mesh(mesh, options, vb, accessors));
  }
  if (!options.targets.empty()) {
    if (grid) {
      PDEFACE_ASSIGN_OR_RETURN(prim["targets"], add_quantized_targets(n, options, *grid, vb, accessors, consumed));
    } else {
      PDEFACE_ASSIGN_OR_RETURN(prim["targets"], add_morph_targets(n, options, vb, accessors, consumed));
    }
  }
  ojson animations;
  if (options.animation) {
    PDEFACE_ASSIGN_OR_RETURN(animations, add_animation(*options.animation, vb, accessors));
  }
  const ojson gltf = gltf_document(options, std::move(prim), std::move(animations), std::move(accessors), vb,
                                   grid ? &*grid : nullptr);
  if (!options.binary) return gltf.dump();
  return pack_glb(gltf, std::move(vb.bin()));
}

}  // namespace

Expected<std::string> write_gltf(const Mesh& mesh, const GltfOptions& options) {
  return write_gltf_impl(mesh, options, nullptr);
}

Expected<std::string> write_gltf(const Mesh& mesh, GltfOptions&& options) {
  return write_gltf_impl(mesh, options, &options.targets);
}

SparseMorphTarget sparse_morph_target(const std::vector<float>& positions, const std::vector<float>& normals) {
  SparseMorphTarget t;
  t.present = true;
  const size_t n = positions.size() / 3;
  const bool with_normals = !normals.empty();
  for (size_t v = 0; v < n; ++v) {
    bool moves = positions[3 * v] != 0 || positions[3 * v + 1] != 0 || positions[3 * v + 2] != 0;
    if (with_normals) moves = moves || normals[3 * v] != 0 || normals[3 * v + 1] != 0 || normals[3 * v + 2] != 0;
    if (!moves) continue;
    t.vertices.push_back(uint32_t(v));
    t.positions.insert(t.positions.end(), positions.begin() + long(3 * v), positions.begin() + long(3 * v + 3));
    if (with_normals) t.normals.insert(t.normals.end(), normals.begin() + long(3 * v), normals.begin() + long(3 * v + 3));
  }
  return t;
}

namespace {

// min or max per axis of a sparse target's full array (zeros where it lists no vertex).
ojson sparse_min_max(const SparseMorphTarget& t, size_t n, bool want_max) {
  ojson out = min_max(t.positions, 3, want_max);
  if (t.vertices.size() < n) {
    for (auto& v : out) v = want_max ? std::max(v.get<double>(), 0.0) : std::min(v.get<double>(), 0.0);
  }
  if (t.vertices.empty()) out = {0.0, 0.0, 0.0};
  return out;
}

// A part's sparse target is well formed for a part of n vertices: 3 numbers per listed vertex,
// listed vertices ascending and in range, finite deltas.
Status check_scene_target(const SparseMorphTarget& t, size_t n) {
  const size_t k = t.vertices.size();
  if (t.positions.size() != 3 * k || (!t.normals.empty() && t.normals.size() != 3 * k)) {
    return invalid_argument("3 numbers per listed vertex", "targets");
  }
  for (size_t i = 0; i < k; ++i) {
    if (t.vertices[i] >= n || (i && t.vertices[i] <= t.vertices[i - 1])) {
      return invalid_argument("listed vertices must ascend and be in range", "targets");
    }
  }
  if (!all_finite(t.positions) || !all_finite(t.normals)) return invalid_argument("non-finite delta", "targets");
  return Status::ok();
}

Expected<ojson> add_scene_target(const SparseMorphTarget& t, size_t n, bool meshopt, ViewBuilder& vb, ojson& accessors);

// One part's target quantized on the part's grid (dense, or no bufferView when it lists no
// vertex); returns the targets entry.
Expected<ojson> add_quantized_scene_target(const SparseMorphTarget& t, size_t n, const PositionGrid& g, ViewBuilder& vb,
                                           ojson& accessors) {
  PDEFACE_RETURN_IF_ERROR(check_scene_target(t, n));
  const size_t k = t.vertices.size();
  const bool normals = !t.normals.empty();
  const double reach = 32767.0 * g.step;
  if (std::any_of(t.positions.begin(), t.positions.end(), [&](float d) { return std::abs(double(d)) > reach; })) {
    return add_scene_target(t, n, true, vb, accessors);
  }
  ojson tp = accessor(kInt16, n, "VEC3"), tn = accessor(kInt8, n, "VEC3");
  tn["normalized"] = true;
  if (k > 0) {
    std::vector<float> dense(3 * n, 0.0f);
    for (size_t i = 0; i < k; ++i) std::copy_n(&t.positions[3 * i], 3, &dense[3 * size_t(t.vertices[i])]);
    const std::vector<int16_t> qp = grid_values(dense, g, false, tp);
    PDEFACE_ASSIGN_OR_RETURN(const int pv, vb.add(qp.data(), qp.size() * 2, 8, kArrayBuffer, MeshoptMode::kAttributes, true));
    tp["bufferView"] = pv;
    if (normals) {
      std::fill(dense.begin(), dense.end(), 0.0f);
      for (size_t i = 0; i < k; ++i) std::copy_n(&t.normals[3 * i], 3, &dense[3 * size_t(t.vertices[i])]);
      const std::vector<int8_t> qn = snorm8_values(dense);
      PDEFACE_ASSIGN_OR_RETURN(const int nv, vb.add(qn.data(), qn.size(), 4, kArrayBuffer, MeshoptMode::kAttributes, true));
      tn["bufferView"] = nv;
    }
  } else {
    tp["min"] = {0, 0, 0};
    tp["max"] = {0, 0, 0};
  }
  ojson entry{{"POSITION", accessors.size()}};
  accessors.push_back(tp);
  if (normals) {
    entry["NORMAL"] = accessors.size();
    accessors.push_back(tn);
  }
  return entry;
}

// One part's target: POSITION (and NORMAL) accessors, sparse or dense; returns the targets entry.
Expected<ojson> add_scene_target(const SparseMorphTarget& t, size_t n, bool meshopt, ViewBuilder& vb,
                                 ojson& accessors) {
  PDEFACE_RETURN_IF_ERROR(check_scene_target(t, n));
  const size_t k = t.vertices.size();
  const bool normals = !t.normals.empty();
  // Meshopt's attribute codec takes strides that are multiples of 4: 32-bit indices there.
  const bool small = !meshopt && n <= 65535;
  const size_t index_bytes = small ? 2 : 4;
  const size_t per = normals ? 24 : 12;
  const bool sparse = k * (index_bytes + per) < n * per;
  ojson tp = accessor(kFloat, n, "VEC3");
  tp["min"] = sparse_min_max(t, n, false);
  tp["max"] = sparse_min_max(t, n, true);
  ojson tn = accessor(kFloat, n, "VEC3");
  if (sparse && k > 0) {
    int index_view;
    if (small) {
      std::vector<uint16_t> i16(t.vertices.begin(), t.vertices.end());
      PDEFACE_ASSIGN_OR_RETURN(index_view, vb.add(i16.data(), i16.size() * 2, 2, 0, MeshoptMode::kAttributes, false));
    } else {
      PDEFACE_ASSIGN_OR_RETURN(index_view,
                               vb.add(t.vertices.data(), k * 4, 4, 0, MeshoptMode::kAttributes, false));
    }
    const int type = small ? kUint16 : kUint32;
    PDEFACE_ASSIGN_OR_RETURN(const int pv, vb.add(t.positions.data(), k * 12, 12, 0, MeshoptMode::kAttributes, false));
    tp["sparse"] = {{"count", k}, {"indices", {{"bufferView", index_view}, {"componentType", type}}},
                    {"values", {{"bufferView", pv}}}};
    if (normals) {
      PDEFACE_ASSIGN_OR_RETURN(const int nv, vb.add(t.normals.data(), k * 12, 12, 0, MeshoptMode::kAttributes, false));
      tn["sparse"] = {{"count", k}, {"indices", {{"bufferView", index_view}, {"componentType", type}}},
                      {"values", {{"bufferView", nv}}}};
    }
  } else if (k > 0) {
    std::vector<float> dense(3 * n, 0.0f);
    for (size_t i = 0; i < k; ++i) std::copy_n(&t.positions[3 * i], 3, &dense[3 * size_t(t.vertices[i])]);
    PDEFACE_RETURN_IF_ERROR(add_view(vb, tp, dense.data(), dense.size() * 4, 12, kArrayBuffer, MeshoptMode::kAttributes));
    if (normals) {
      std::fill(dense.begin(), dense.end(), 0.0f);
      for (size_t i = 0; i < k; ++i) std::copy_n(&t.normals[3 * i], 3, &dense[3 * size_t(t.vertices[i])]);
      PDEFACE_RETURN_IF_ERROR(add_view(vb, tn, dense.data(), dense.size() * 4, 12, kArrayBuffer, MeshoptMode::kAttributes));
    }
  }
  // k == 0: accessors without a bufferView, all zeros.
  ojson entry{{"POSITION", accessors.size()}};
  accessors.push_back(tp);
  if (normals) {
    entry["NORMAL"] = accessors.size();
    accessors.push_back(tn);
  }
  return entry;
}

}  // namespace

namespace {

// The scene's weights animation (morphs.animation, not null): one channel per part with
// targets (`part_target_index`: each part's targets), each its own sampler over its columns.
Expected<ojson> add_scene_animation(const SceneMorphs& morphs, const std::vector<std::vector<size_t>>& part_target_index,
                                    ViewBuilder& vb, ojson& accessors) {
  const WeightsAnimation& a = *morphs.animation;
  const size_t count = morphs.names.size(), blocks = a.cubic_spline ? 3 : 1;
  if (a.times.empty() || a.values.size() != a.times.size() * blocks * count || !all_finite(a.values)) {
    return invalid_argument("values must hold one number per key, target (and tangent)", "animation.values");
  }
  for (size_t i = 0; i < a.times.size(); ++i) {
    if (!std::isfinite(a.times[i]) || a.times[i] < 0 || (i > 0 && !(a.times[i] > a.times[i - 1]))) {
      return invalid_argument("times must be finite, >= 0 and strictly increasing", "animation.times");
    }
  }
  PDEFACE_ASSIGN_OR_RETURN(const size_t in_index, add_key_times(a, vb, accessors));
  ojson channels = ojson::array(), samplers = ojson::array();
  for (size_t pi = 0; pi < part_target_index.size(); ++pi) {
    const std::vector<size_t>& cols = part_target_index[pi];
    if (cols.empty()) continue;
    std::vector<float> values;
    values.reserve(a.times.size() * blocks * cols.size());
    for (size_t key = 0; key < a.times.size(); ++key) {
      for (size_t b = 0; b < blocks; ++b) {
        for (size_t c : cols) values.push_back(a.values[(key * blocks + b) * count + c]);
      }
    }
    ojson out = accessor(kFloat, values.size(), "SCALAR");
    PDEFACE_RETURN_IF_ERROR(add_view(vb, out, values.data(), values.size() * 4, 4, 0, MeshoptMode::kAttributes));
    channels.push_back({{"sampler", samplers.size()}, {"target", {{"node", pi}, {"path", "weights"}}}});
    samplers.push_back(
        {{"input", in_index}, {"output", accessors.size()}, {"interpolation", a.cubic_spline ? "CUBICSPLINE" : "LINEAR"}});
    accessors.push_back(out);
  }
  return ojson::array({ojson{{"name", a.name}, {"channels", channels}, {"samplers", samplers}}});
}

}  // namespace

Expected<std::string> write_gltf_scene(const std::vector<ScenePart>& parts, const std::vector<SceneMaterial>& materials,
                                       const SceneOptions& options, const SceneMorphs* morphs,
                                       std::vector<size_t>* targets_per_part) {
  if (parts.empty()) return invalid_argument("no parts", "parts");
  if (materials.empty()) return invalid_argument("no materials", "materials");
  if (options.draco && (morphs || options.meshopt)) {
    return invalid_argument("KHR_draco_mesh_compression cannot carry morph targets (use none or meshopt)",
                            "compression");
  }
  if (options.draco) PDEFACE_RETURN_IF_ERROR(validate_draco_options(options.draco_options));
  if (options.quantize && !options.meshopt) {
    return invalid_argument("quantization is written with meshopt compression only", "compression");
  }
  ViewBuilder vb(options.meshopt);
  std::vector<PositionGrid> grids(parts.size());
  // One reservation (pages the writer does not reach are never touched): no copy while it grows.
  if (morphs && morphs->reserve_bytes) vb.reserve(morphs->reserve_bytes);
  ojson accessors = ojson::array(), meshes = ojson::array(), nodes = ojson::array(), root = ojson::array();
  std::vector<ojson> prims;
  for (size_t pi = 0; pi < parts.size(); ++pi) {
    const ScenePart& part = parts[pi];
    const std::string field = "parts[" + std::to_string(pi) + "]";
    if (!part.mesh || part.mesh->vertex_count() == 0 || part.mesh->triangle_count() == 0) {
      return invalid_argument("empty mesh", field);
    }
    const Mesh& mesh = *part.mesh;
    const size_t n = mesh.vertex_count();
    if (mesh.normals.size() != 3 * n || mesh.uvs.size() != 2 * n) return invalid_argument("attribute sizes", field);
    if (!all_finite(mesh.positions) || !all_finite(mesh.normals) || !all_finite(mesh.uvs)) {
      return invalid_argument("non-finite attribute", field);
    }
    if (part.material < 0 || size_t(part.material) >= materials.size()) return invalid_argument("no such material", field);
    if (morphs && !part.extras.is_null() && !part.extras.is_object()) return invalid_argument("extras must be an object", field);
    if (options.quantize) {
      // The part's extent sets its grid (its targets come later, one at a time), covering
      // kMinPartGridRangeM at least: a small part (a tooth row, an iris) moves further than
      // its size. A target that still leaves the grid is written in floats.
      grids[pi] = position_grid(mesh.positions, {}, kMinPartGridRangeM);
      PDEFACE_ASSIGN_OR_RETURN(ojson prim, add_quantized_base(mesh, grids[pi], vb, accessors));
      prim["material"] = part.material;
      prims.push_back(std::move(prim));
      continue;
    }
    const size_t first = accessors.size();
    ojson prim{{"attributes", {{"POSITION", first}, {"NORMAL", first + 1}, {"TEXCOORD_0", first + 2}}},
               {"indices", first + 3},
               {"material", part.material},
               {"mode", 4}};
    PDEFACE_RETURN_IF_ERROR(add_mesh_accessors(mesh, options.draco, options.draco_options, nullptr, vb, accessors, prim));
    prims.push_back(std::move(prim));
  }
  // Morph targets, one at a time across the parts: per part its targets' entries and indices.
  std::vector<ojson> part_targets(parts.size(), ojson::array());
  std::vector<std::vector<size_t>> part_target_index(parts.size());
  if (morphs) {
    if (!morphs->source) return invalid_argument("no target source", "targets");
    for (size_t t = 0; t < morphs->names.size(); ++t) {
      std::vector<SparseMorphTarget> deltas(parts.size());
      PDEFACE_RETURN_IF_ERROR(morphs->source(t, deltas));
      if (deltas.size() != parts.size()) return invalid_argument("one entry per part", "targets");
      for (size_t pi = 0; pi < parts.size(); ++pi) {
        SparseMorphTarget& d = deltas[pi];
        if (!d.present) continue;
        if (d.normals.empty() == morphs->normals && !d.vertices.empty()) {
          return invalid_argument("every target has normals or none has", "targets");
        }
        const size_t n = parts[pi].mesh->vertex_count();
        ojson entry;
        if (options.quantize && grids[pi].step > 0) {
          PDEFACE_ASSIGN_OR_RETURN(entry, add_quantized_scene_target(d, n, grids[pi], vb, accessors));
        } else {
          PDEFACE_ASSIGN_OR_RETURN(entry, add_scene_target(d, n, options.meshopt, vb, accessors));
        }
        part_targets[pi].push_back(std::move(entry));
        part_target_index[pi].push_back(t);
        d = SparseMorphTarget();  // written: free it before the next part's
      }
    }
  }
  ojson animations;
  if (morphs && morphs->animation) {
    PDEFACE_ASSIGN_OR_RETURN(animations, add_scene_animation(*morphs, part_target_index, vb, accessors));
  }
  for (size_t pi = 0; pi < parts.size(); ++pi) {
    const ScenePart& part = parts[pi];
    ojson prim = std::move(prims[pi]);
    const bool with_targets = !part_targets[pi].empty();
    if (with_targets) prim["targets"] = std::move(part_targets[pi]);
    ojson m{{"name", part.name}, {"primitives", ojson::array({prim})}};
    if (with_targets) {
      ojson weights = ojson::array(), names = ojson::array();
      for (size_t t : part_target_index[pi]) {
        weights.push_back(0.0);
        names.push_back(morphs->names[t]);
      }
      m["weights"] = weights;
      ojson extras = part.extras.is_null() ? ojson::object() : part.extras;
      extras["targetNames"] = names;
      m["extras"] = extras;
    } else if (!part.extras.is_null()) {
      m["extras"] = part.extras;
    }
    meshes.push_back(m);
    nodes.push_back({{"mesh", pi}, {"name", part.name}});
    place_on_grid(nodes.back(), grids[pi]);
    root.push_back(pi);
    if (targets_per_part) targets_per_part->push_back(part_target_index[pi].size());
  }
  ojson gltf = document_head(options.draco, options.meshopt, options.quantize);
  gltf["scene"] = 0;
  gltf["scenes"] = ojson::array({ojson{{"nodes", root}}});
  gltf["nodes"] = std::move(nodes);
  gltf["meshes"] = std::move(meshes);
  ojson mats = ojson::array();
  for (const SceneMaterial& mt : materials) {
    ojson color = ojson::array();
    for (float c : mt.base_color) color.push_back(double(c));
    ojson j{{"name", mt.name},
            {"pbrMetallicRoughness",
             {{"baseColorFactor", color}, {"metallicFactor", double(mt.metallic)}, {"roughnessFactor", double(mt.roughness)}}}};
    if (mt.double_sided) j["doubleSided"] = true;
    mats.push_back(j);
  }
  gltf["materials"] = std::move(mats);
  if (options.edit_document) PDEFACE_RETURN_IF_ERROR(options.edit_document(gltf));
  add_data(gltf, std::move(animations), std::move(accessors), vb, options.binary, options.meshopt);
  if (!options.binary) return gltf.dump();
  return pack_glb(gltf, std::move(vb.bin()));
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
