// Named regression tests for what fuzzing the model loaders and the requests found (fuzz/regressions/). Each
// test states the property that broke; the raw crash inputs are replayed too
// (fuzz_replay_test.cpp).
#include <gtest/gtest.h>

#include <string>

#include "core/gltf_writer.h"
#include "core/model_io.h"
#include "core/synthetic_models.h"
#include "core/tessellate.h"

namespace pdeface {
namespace {

// fuzz/regressions/model_json/format-not-a-string.json: {"format": []} threw
// nlohmann::type_error out of load_model_json (json::value() throws on a type mismatch),
// which would have terminated a server reloading such a file.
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
// reader accepts. Models now cap |coefficient| at kMaxCoefficientMagnitude.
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
// for a 12-vertex face. Quantization is now capped at kMaxDracoBits, and the cap itself
// encodes (the replay test runs the reproducer through the request path: now a 400).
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

}  // namespace
}  // namespace pdeface
