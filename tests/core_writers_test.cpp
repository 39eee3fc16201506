#include <draco/compression/decode.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_ENABLE_DRACO  // tinygltf decodes KHR_draco_mesh_compression with Draco itself
#include <tiny_gltf.h>

#include "core/export/gltf_writer.h"
#include "core/export/obj_writer.h"
#include "core/model/synthetic_models.h"

namespace pdeface {
namespace {

Mesh head_mesh(const Resolution& res) {
  const FaceModel m = make_analytic_head_model();
  auto s = solve_surface(m, compose(m, {{5, 1.0}}), res);
  return build_mesh(*s, m.metres_per_unit(), res.u_per_patch);
}

// The vertex of `mesh` nearest to x (Draco reorders points): its index and squared distance.
std::pair<size_t, double> nearest_vertex(const Mesh& mesh, const float x[3]) {
  size_t best_i = 0;
  double best = 1e30;
  for (size_t i = 0; i < mesh.vertex_count(); ++i) {
    double d2 = 0;
    for (int d = 0; d < 3; ++d) d2 += std::pow(double(x[d]) - mesh.positions[3 * i + size_t(d)], 2);
    if (d2 < best) best = d2, best_i = i;
  }
  return {best_i, best};
}

nlohmann::json glb_json(const std::string& glb) {
  uint32_t len;
  std::memcpy(&len, glb.data() + 12, 4);
  return nlohmann::json::parse(glb.substr(20, len));
}

TEST(GltfWriter, DracoRoundTripWithDracosDecoder) {
  const Mesh mesh = head_mesh({4, 21});
  for (int bits : {11, 14, 16}) {
    DracoOptions o;
    o.position_bits = bits;
    auto encoded = encode_draco(mesh, o);
    ASSERT_TRUE(encoded.has_value());
    draco::DecoderBuffer buf;
    buf.Init(encoded->data(), encoded->size());
    draco::Decoder dec;
    auto decoded = dec.DecodeMeshFromBuffer(&buf);
    ASSERT_TRUE(decoded.ok()) << decoded.status().error_msg();
    const draco::Mesh& dm = *decoded.value();
    ASSERT_EQ(dm.num_points(), mesh.vertex_count());
    ASSERT_EQ(dm.num_faces(), mesh.triangle_count());
    // Quantization step: the bounding box's largest side over 2^bits - 1.
    float lo[3] = {1e9f, 1e9f, 1e9f}, hi[3] = {-1e9f, -1e9f, -1e9f};
    for (size_t i = 0; i < mesh.vertex_count(); ++i) {
      for (int d = 0; d < 3; ++d) {
        lo[d] = std::min(lo[d], mesh.positions[3 * i + size_t(d)]);
        hi[d] = std::max(hi[d], mesh.positions[3 * i + size_t(d)]);
      }
    }
    const double range = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
    const double step = range / ((1 << bits) - 1);
    const draco::PointAttribute* pos = dm.GetNamedAttribute(draco::GeometryAttribute::POSITION);
    ASSERT_NE(pos, nullptr);
    // Draco reorders points; every decoded point must lie within one step of an original.
    for (uint32_t p = 0; p < dm.num_points(); ++p) {
      float x[3];
      pos->GetMappedValue(draco::PointIndex(p), x);
      ASSERT_LE(std::sqrt(nearest_vertex(mesh, x).second), step * std::sqrt(3.0)) << "bits " << bits;
    }
  }
}

// Both normal predictions, at Draco's slowest, its own default, ours and its fastest speed:
// every decoded normal is within the 10-bit quantization of the original's (the prediction only
// changes how the correction is coded, never the value), and geometric prediction, the default,
// is the smaller bitstream on a smooth face.
TEST(GltfWriter, NormalPredictionsDecodeToTheSameNormals) {
  const Mesh mesh = head_mesh({6, 41});
  for (int speed : {0, 3, 7, 10}) {
    size_t bytes[2] = {0, 0};
    for (NormalPrediction np : {NormalPrediction::kGeometric, NormalPrediction::kDifference}) {
      DracoOptions o;
      o.speed = speed;
      o.normal_prediction = np;
      const std::string what = std::string(normal_prediction_name(np)) + " speed " + std::to_string(speed);
      auto encoded = encode_draco(mesh, o);
      ASSERT_TRUE(encoded.has_value()) << what << ": " << encoded.status().to_string();
      bytes[np == NormalPrediction::kGeometric ? 0 : 1] = encoded->size();
      draco::DecoderBuffer buf;
      buf.Init(encoded->data(), encoded->size());
      draco::Decoder dec;
      auto decoded = dec.DecodeMeshFromBuffer(&buf);
      ASSERT_TRUE(decoded.ok()) << what << ": " << decoded.status().error_msg();
      const draco::Mesh& dm = *decoded.value();
      ASSERT_EQ(dm.num_points(), mesh.vertex_count()) << what;
      const draco::PointAttribute* pos = dm.GetNamedAttribute(draco::GeometryAttribute::POSITION);
      const draco::PointAttribute* nrm = dm.GetNamedAttribute(draco::GeometryAttribute::NORMAL);
      ASSERT_TRUE(pos && nrm) << what;
      double worst_deg = 0;
      for (uint32_t p = 0; p < dm.num_points(); ++p) {
        float x[3], n[3];
        pos->GetMappedValue(draco::PointIndex(p), x);
        nrm->GetMappedValue(draco::PointIndex(p), n);
        const size_t best_i = nearest_vertex(mesh, x).first;
        double dot = 0, len = 0;
        for (int d = 0; d < 3; ++d) {
          dot += double(n[d]) * mesh.normals[3 * best_i + size_t(d)];
          len += double(n[d]) * n[d];
        }
        worst_deg = std::max(worst_deg, std::acos(std::clamp(dot / std::sqrt(len), -1.0, 1.0)) * 180 / M_PI);
      }
      // 10-bit octahedral coding: steps of about 0.18 degrees; half a degree allows the odd
      // vertex whose position lies within a quantization step of a neighbour's.
      EXPECT_LT(worst_deg, 0.5) << what;
    }
    EXPECT_LT(bytes[0], bytes[1]) << "speed " << speed << ": geometric " << bytes[0] << " B, difference " << bytes[1] << " B";
  }
}

TEST(GltfWriter, AGivenBitstreamGivesTheSameBytes) {
  const Mesh mesh = head_mesh({5, 25});
  GltfOptions o;
  auto own = write_gltf(mesh, o);
  ASSERT_TRUE(own.has_value());
  const std::string bitstream = encode_draco(mesh, o.draco_options).value();
  o.draco_bitstream = &bitstream;
  auto given = write_gltf(mesh, o);
  ASSERT_TRUE(given.has_value());
  EXPECT_TRUE(*own == *given);
}

TEST(GltfWriter, TinyGltfReadsBackEveryVariant) {
  const Mesh mesh = head_mesh({5, 25});
  for (bool binary : {true, false}) {
    for (bool draco : {false, true}) {
      GltfOptions o;
      o.binary = binary;
      o.draco = draco;
      o.extras = {{"pdeface", {{"aus", {{"AU12", 1.0}}}}}};
      auto out = write_gltf(mesh, o);
      ASSERT_TRUE(out.has_value());
      tinygltf::TinyGLTF loader;
      tinygltf::Model model;
      std::string err, warn;
      const bool ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn,
                                                           reinterpret_cast<const unsigned char*>(out->data()),
                                                           unsigned(out->size()))
                             : loader.LoadASCIIFromString(&model, &err, &warn, out->data(), unsigned(out->size()), "");
      ASSERT_TRUE(ok) << "binary=" << binary << " draco=" << draco << ": " << err << warn;
      ASSERT_EQ(model.meshes.size(), 1u);
      const auto& prim = model.meshes[0].primitives[0];
      const auto& pos = model.accessors[size_t(prim.attributes.at("POSITION"))];
      EXPECT_EQ(pos.count, mesh.vertex_count());
      EXPECT_EQ(model.accessors[size_t(prim.indices)].count, mesh.indices.size());
      EXPECT_TRUE(model.meshes[0].extras.Has("pdeface"));
      if (draco) {
        EXPECT_EQ(model.extensionsRequired, std::vector<std::string>{"KHR_draco_mesh_compression"});
        EXPECT_TRUE(prim.extensions.count("KHR_draco_mesh_compression"));
      } else {
        // Plain buffers hold the exact float data.
        const auto& view = model.bufferViews[size_t(pos.bufferView)];
        const auto& buffer = model.buffers[size_t(view.buffer)];
        EXPECT_EQ(std::memcmp(buffer.data.data() + view.byteOffset, mesh.positions.data(), mesh.positions.size() * 4), 0);
      }
    }
  }
}

TEST(GltfWriter, OutputIsDeterministicAndDracoIsSmaller) {
  const Mesh mesh = head_mesh({12, 73});
  GltfOptions plain;
  plain.draco = false;
  GltfOptions draco;
  auto a = write_gltf(mesh, draco), b = write_gltf(mesh, draco), c = write_gltf(mesh, plain);
  EXPECT_EQ(*a, *b);
  EXPECT_LT(a->size() * 4, c->size());
  const auto j = glb_json(*a);
  EXPECT_EQ(j["asset"]["version"], "2.0");
}

TEST(GltfWriter, RejectsBadDracoOptions) {
  const Mesh mesh = head_mesh({2, 9});
  GltfOptions o;
  o.draco_options.position_bits = kMaxDracoBits + 1;
  auto r = write_gltf(mesh, o);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.status().field(), "draco.position_bits");
  o.draco_options.position_bits = 14;
  o.draco_options.speed = 11;
  EXPECT_EQ(write_gltf(mesh, o).status().field(), "draco.speed");
}

TEST(ObjWriter, WritesEveryVertexAndFace) {
  const Mesh mesh = head_mesh({3, 11});
  const std::string obj = write_obj(mesh, "test");
  size_t v = 0, f = 0, vn = 0, vt = 0;
  for (size_t i = 0; i < obj.size();) {
    const size_t e = obj.find('\n', i);
    const std::string_view line(obj.data() + i, e - i);
    if (line.starts_with("v ")) ++v;
    if (line.starts_with("vn ")) ++vn;
    if (line.starts_with("vt ")) ++vt;
    if (line.starts_with("f ")) ++f;
    i = e + 1;
  }
  EXPECT_EQ(v, mesh.vertex_count());
  EXPECT_EQ(vn, mesh.vertex_count());
  EXPECT_EQ(vt, mesh.vertex_count());
  EXPECT_EQ(f, mesh.triangle_count());
  EXPECT_TRUE(obj.starts_with("# test\n"));
}

}  // namespace
}  // namespace pdeface
