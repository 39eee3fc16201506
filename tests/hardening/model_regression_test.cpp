// Named regression tests for what fuzzing the model loaders and the requests found (fuzz/regressions/). Each
// test states the property that broke; the raw crash inputs are replayed too
// (fuzz_replay_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include "core/formats/avatar_io.h"
#include "core/export/gltf_writer.h"
#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"
#include "core/surface/tessellate.h"

namespace pdeface {
namespace {

// fuzz/regressions/model_json/format-not-a-string.json: {"format": []} threw
// nlohmann::type_error out of load_model_json (json::value() throws on a type mismatch),
// which would have terminated a server reloading such a file.
// What writing the avatar fuzz target (fuzz/avatar_targets.cpp: an avatar that loads must
// re-save and load back) showed of the .avatar format before any fuzzing ran: the loader read
// a stored delta of -32768 steps that the saver then refused (it allowed only |q| <= 32767),
// and a part could hold coordinates (|x| > 1e6) whose quantized minimum the loader refuses, so
// save_avatar wrote files load_avatar rejects. The int16 range is allowed both ways, and
// validate_avatar caps |coordinate| at kMaxAvatarCoordinate.
AvatarModel small_avatar_seed() {
  std::ifstream in(std::string(PDEFACE_FUZZ_DIR) + "/corpus/avatar/small.avatar", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto a = load_avatar(bytes);
  EXPECT_TRUE(a.has_value()) << a.status().to_string();
  return a.has_value() ? *a : AvatarModel{};
}

TEST(AvatarRegression, TheSmallestStoredDeltaSavesAgain) {
  AvatarModel a = small_avatar_seed();
  ASSERT_FALSE(a.shapes.empty());
  a.shapes[0].parts[0].deltas[1] = float(-32768 * kAvatarDeltaStep);
  auto saved = save_avatar(a);
  ASSERT_TRUE(saved.has_value()) << saved.status().to_string();
  auto again = load_avatar(*saved);
  ASSERT_TRUE(again.has_value()) << again.status().to_string();
  EXPECT_FLOAT_EQ(again->shapes[0].parts[0].deltas[1], float(-32768 * kAvatarDeltaStep));
  a.shapes[0].parts[0].deltas[1] = float(-32769 * kAvatarDeltaStep);
  EXPECT_FALSE(save_avatar(a).has_value());
}

TEST(AvatarRegression, CoordinatesTheFileCannotHoldAreRefusedBeforeSaving) {
  AvatarModel a = small_avatar_seed();
  ASSERT_FALSE(a.parts.empty());
  a.parts[0].positions[0] = 2e6f;
  EXPECT_EQ(validate_avatar(a).field(), "parts[0].positions");
  EXPECT_FALSE(save_avatar(a).has_value());
  a.parts[0].positions[0] = 0;
  a.parts[0].uvs[0] = -2e4f;
  EXPECT_EQ(validate_avatar(a).field(), "parts[0].uvs");
  a.parts[0].uvs[0] = float(kMaxAvatarCoordinate);
  auto saved = save_avatar(a);
  ASSERT_TRUE(saved.has_value()) << saved.status().to_string();
  EXPECT_TRUE(load_avatar(*saved).has_value());
}

// fuzz/regressions/avatar/step-underflows-to-zero: a part whose x coordinates differ by a few
// denormals (1e-45 m) loaded, and save_avatar's step, (max - min) / 65535 in float, was 0:
// 0 / 0 cast to uint16 (UBSan: -nan outside the range of unsigned short). Such an axis is
// stored flat.
TEST(AvatarRegression, AnExtentOfDenormalsSavesAsFlat) {
  AvatarModel a = small_avatar_seed();
  ASSERT_FALSE(a.parts.empty());
  std::vector<float>& p = a.parts[0].positions;
  for (size_t i = 0; i < p.size(); i += 3) p[i] = i ? 1e-45f : 0.0f;
  auto saved = save_avatar(a);
  ASSERT_TRUE(saved.has_value()) << saved.status().to_string();
  auto again = load_avatar(*saved);
  ASSERT_TRUE(again.has_value()) << again.status().to_string();
  for (size_t i = 0; i < p.size(); i += 3) EXPECT_LE(std::abs(again->parts[0].positions[i] - p[i]), 1e-40f);
}

TEST(ModelJsonRegression, FormatOfAnotherTypeIsAnErrorNotAThrow) {
  for (const char* text : {R"({"format": []})", R"({"format": 7})", R"({"format": null})", R"({"format": {}})"}) {
    SCOPED_TRACE(text);
    Expected<FaceModel> m = Status();
    ASSERT_NO_THROW(m = load_model_json(text));
    ASSERT_FALSE(m.has_value());
    EXPECT_EQ(m.status().field(), "format");
  }
}

// fuzz/regressions/model_json/coefficient-overflows-float.json: a finite but huge coefficient
// (3.4e118) passed validate_model and solved to infinite float positions, a mesh no glTF
// reader accepts. Models cap |coefficient| at kMaxCoefficientMagnitude.
TEST(ModelJsonRegression, HugeFiniteCoefficientsAreRejected) {
  FaceModel m = make_cylinder_model();
  m.neutral(2, 5) = 3.39934988878e+118;
  EXPECT_FALSE(validate_model(m).is_ok());
  EXPECT_EQ(validate_model(m).field(), "neutral");
  m.neutral(2, 5) = 0;
  m.descriptors.push_back({"AU12", {1}, Eigen::MatrixXd::Constant(1, m.neutral.cols(), -2e6)});
  EXPECT_EQ(validate_model(m).field(), "descriptors[0].AU12");
}

// The cap itself is safe: a model at the cap everywhere, with every descriptor at the
// largest summed weight, still solves to finite positions and normals.
TEST(ModelJsonRegression, ModelAtTheCoefficientCapSolvesToFiniteFloats) {
  FaceModel m = make_analytic_head_model(2, 13);
  m.neutral *= kMaxCoefficientMagnitude / m.neutral.cwiseAbs().maxCoeff();
  DescriptorWeights w;
  for (Descriptor& d : m.descriptors) {
    d.delta.setConstant(kMaxCoefficientMagnitude);
    w.emplace_back(int(w.size()), 2.0);
  }
  ASSERT_TRUE(validate_model(m).is_ok());
  auto s = solve_surface(m, compose(m, w), Resolution{2, 5});
  ASSERT_TRUE(s.has_value());
  const Mesh mesh = build_mesh(*s, m.metres_per_unit(), 2);
  for (float p : mesh.positions) ASSERT_TRUE(std::isfinite(p));
  for (float n : mesh.normals) ASSERT_TRUE(std::isfinite(n));
}

// fuzz/regressions/request/draco-30-bit-texcoords-oom.json: a request for 30-bit texture
// coordinates (then within the documented 1..30) made Draco's entropy coder allocate 3.4 GB
// for a 12-vertex face. Quantization is capped at kMaxDracoBits, and the cap itself
// encodes (the replay test runs the reproducer through the request path: a 400).
TEST(DracoRegression, QuantizationOverTheCapIsRefusedAndTheCapEncodes) {
  DracoOptions o;
  o.texcoord_bits = kMaxDracoBits + 1;
  EXPECT_EQ(validate_draco_options(o).field(), "draco.texcoord_bits");
  o.texcoord_bits = 30;
  EXPECT_EQ(validate_draco_options(o).field(), "draco.texcoord_bits");
  o = DracoOptions{};
  o.position_bits = o.normal_bits = o.texcoord_bits = kMaxDracoBits;
  ASSERT_TRUE(validate_draco_options(o).is_ok());
  const FaceModel m = make_analytic_head_model();
  auto s = solve_surface(m, m.neutral, {2, 6});
  ASSERT_TRUE(s.has_value());
  auto bytes = encode_draco(build_mesh(*s, m.metres_per_unit(), 2), o);
  ASSERT_TRUE(bytes.has_value()) << bytes.status().to_string();
  EXPECT_GT(bytes->size(), 0u);
}

// fuzz/regressions/request/draco-1-bit-normals.txt: draco_normal_bits=1 validated and then
// failed inside Draco ("Failed to encode point attributes"), a 500. It is a 400 naming the
// field, and 2 bits encode.
TEST(DracoRegression, OneBitNormalsAreRefusedTwoEncode) {
  DracoOptions o;
  o.normal_bits = 1;
  EXPECT_EQ(validate_draco_options(o).field(), "draco.normal_bits");
  o.normal_bits = 2;
  ASSERT_TRUE(validate_draco_options(o).is_ok());
  const FaceModel m = make_analytic_head_model();
  auto s = solve_surface(m, m.neutral, {2, 5});
  ASSERT_TRUE(s.has_value());
  EXPECT_TRUE(encode_draco(build_mesh(*s, m.metres_per_unit(), 2), o).has_value());
}

}  // namespace
}  // namespace pdeface
