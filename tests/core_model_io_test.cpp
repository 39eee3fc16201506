#include <gtest/gtest.h>

#include "core/face_request.h"
#include "core/model_io.h"
#include "core/synthetic_models.h"

namespace pdeface {
namespace {

void expect_same_model(const FaceModel& a, const FaceModel& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.licence, b.licence);
  EXPECT_EQ(a.modes, b.modes);
  EXPECT_EQ(a.closure, b.closure);
  EXPECT_EQ(a.smoothing, b.smoothing);
  EXPECT_EQ(a.neutral, b.neutral);
  EXPECT_EQ(a.uv, b.uv);
  ASSERT_EQ(a.descriptors.size(), b.descriptors.size());
  for (size_t i = 0; i < a.descriptors.size(); ++i) {
    EXPECT_EQ(a.descriptors[i].name, b.descriptors[i].name);
    EXPECT_EQ(a.descriptors[i].rows, b.descriptors[i].rows);
    EXPECT_EQ(a.descriptors[i].delta, b.descriptors[i].delta);
  }
}

FaceModel model_with_uv() {
  FaceModel m = make_analytic_head_model();
  m.uv = Eigen::MatrixXd::Random(m.curve_count(), 2 * m.coefficient_count());
  return m;
}

TEST(ModelIo, Float64RoundTripIsBitExact) {
  const FaceModel m = model_with_uv();
  for (bool deflate : {false, true}) {
    auto bytes = save_pdef(m, {CoefficientEncoding::kFloat64, deflate});
    ASSERT_TRUE(bytes.has_value());
    auto back = load_pdef(*bytes);
    ASSERT_TRUE(back.has_value()) << back.status().to_string();
    expect_same_model(m, *back);
    EXPECT_EQ(*save_pdef(*back, {CoefficientEncoding::kFloat64, deflate}), *bytes);
  }
}

TEST(ModelIo, Q16RoundTripIsBitExactAfterOneQuantization) {
  const FaceModel m = model_with_uv();
  auto bytes = save_pdef(m);
  auto once = load_pdef(*bytes);
  ASSERT_TRUE(once.has_value()) << once.status().to_string();
  auto again = save_pdef(*once);
  EXPECT_EQ(*again, *bytes);
  expect_same_model(*once, *load_pdef(*again));
  // Quantization error is below 2^-15 of each matrix's largest value.
  const double max_abs = m.neutral.cwiseAbs().maxCoeff();
  EXPECT_LT((once->neutral - m.neutral).cwiseAbs().maxCoeff(), max_abs / 32767.0);
}

TEST(ModelIo, JsonRoundTripIsExact) {
  const FaceModel m = model_with_uv();
  auto text = save_model_json(m);
  ASSERT_TRUE(text.has_value());
  auto back = load_model_json(*text);
  ASSERT_TRUE(back.has_value()) << back.status().to_string();
  expect_same_model(m, *back);
}

TEST(ModelIo, EveryTruncatedPrefixFailsCleanly) {
  for (bool deflate : {false, true}) {
    const std::string bytes = *save_pdef(model_with_uv(), {CoefficientEncoding::kQ16, deflate});
    for (size_t n = 0; n < bytes.size(); ++n) {
      auto r = load_pdef(std::string_view(bytes.data(), n));
      ASSERT_FALSE(r.has_value()) << "prefix " << n;
      EXPECT_FALSE(r.status().message().empty());
    }
  }
  const std::string text = *save_model_json(make_analytic_head_model());
  for (size_t n = 0; n < text.size(); n += 97) EXPECT_FALSE(load_model_json(text.substr(0, n)).has_value());
}

TEST(ModelIo, EveryFlippedByteFailsCleanly) {
  const std::string bytes = *save_pdef(make_analytic_head_model());
  for (size_t i = 0; i < bytes.size(); ++i) {
    std::string bad = bytes;
    bad[i] = char(bad[i] ^ 0x5a);
    EXPECT_FALSE(load_pdef(bad).has_value()) << "byte " << i;
  }
}

TEST(ModelIo, OpeningsRoundTripAsVersion2AndV1StaysV1) {
  const FaceModel plain = make_analytic_head_model();
  auto v1 = save_pdef(plain);
  ASSERT_TRUE(v1.has_value());
  EXPECT_EQ(uint8_t((*v1)[4]), 1) << "a model without openings is still written as version 1";
  const FaceModel m = make_opening_model();
  for (CoefficientEncoding enc : {CoefficientEncoding::kFloat64, CoefficientEncoding::kQ16}) {
    PdefWriteOptions o;
    o.encoding = enc;
    auto bytes = save_pdef(m, o);
    ASSERT_TRUE(bytes.has_value()) << bytes.status().to_string();
    EXPECT_EQ(uint8_t((*bytes)[4]), 2);
    auto back = load_pdef(*bytes);
    ASSERT_TRUE(back.has_value()) << back.status().to_string();
    ASSERT_EQ(back->splits.size(), 1u);
    EXPECT_EQ(back->splits[0].curve, 15);
    ASSERT_EQ(back->splits[0].openings.size(), 1u);
    EXPECT_EQ(back->splits[0].openings[0].name, "mouth");
    EXPECT_EQ(back->splits[0].openings[0].v_begin, 1.0);
    EXPECT_EQ(back->splits[0].openings[0].v_end, 2.1);
    EXPECT_EQ(back->curve_count(), m.curve_count());
    EXPECT_EQ(back->patch_count(), m.patch_count());
  }
  auto json = save_model_json(m);
  ASSERT_TRUE(json.has_value());
  auto back = load_model_json(*json);
  ASSERT_TRUE(back.has_value()) << back.status().to_string();
  ASSERT_EQ(back->splits.size(), 1u);
  EXPECT_EQ(back->splits[0].openings[0].v_end, 2.1);
  // Every truncated prefix of a v2 file fails cleanly.
  auto bytes = save_pdef(m);
  ASSERT_TRUE(bytes.has_value());
  for (size_t n = 0; n < bytes->size(); n += 7) EXPECT_FALSE(load_pdef(bytes->substr(0, n)).has_value()) << n;
}

TEST(ModelIo, BadSplitsAreRejectedNamingTheField) {
  FaceModel m = make_opening_model();
  m.splits[0].curve = 14;  // not a shared curve
  EXPECT_EQ(validate_model(m).field(), "splits[0].curve");
  m = make_opening_model();
  m.splits[0].openings[0].v_end = 4.0;  // beyond pi
  EXPECT_EQ(validate_model(m).field(), "splits[0].openings[0]");
  m = make_opening_model();
  m.splits.push_back(m.splits[0]);  // a second split without its lower row
  EXPECT_FALSE(validate_model(m).is_ok());
}

TEST(ModelIo, NewerVersionIsAClearError) {
  std::string bytes = *save_pdef(make_analytic_head_model());
  bytes[4] = 3;
  auto r = load_pdef(bytes);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.status().message().find("version 3"), std::string::npos);
}

TEST(ModelIo, JsonWithNonFiniteOrMisshapenNumbersIsRejected) {
  FaceModel m = make_analytic_head_model();
  std::string text = *save_model_json(m);
  const size_t p = text.find("\"smoothing\":");
  std::string bad = text;
  bad.replace(p, 13, "\"smoothing\":\"x\",");
  EXPECT_FALSE(load_model_json(bad).has_value());
  m.neutral(3, 4) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(save_pdef(m).has_value());
  EXPECT_EQ(validate_model(m).field(), "neutral");
}

TEST(ModelIo, WriteFileAtomicReplacesWhole) {
  const std::string path = testing::TempDir() + "/pdeface_atomic.pdef";
  ASSERT_TRUE(write_file_atomic(path, "first").is_ok());
  ASSERT_TRUE(write_file_atomic(path, "second version").is_ok());
  EXPECT_EQ(*read_file(path), "second version");
  EXPECT_FALSE(write_file_atomic("/nonexistent-dir/x.pdef", "x").is_ok());
}

TEST(FaceRequest, ResolvesNamesLettersAndExpressions) {
  const FaceModel m = make_analytic_head_model();
  FaceRequest req;
  req.aus = {{"12", 0.5}, {"au12", 0.25}, {"L12", 0.4}};
  req.expression = "happy";
  req.expression_weight = 0.5;
  auto r = resolve_request(m, req);
  ASSERT_TRUE(r.has_value()) << r.status().to_string();
  EXPECT_DOUBLE_EQ(r->named.at("AU12"), 0.5 + 0.25 + 0.5);
  EXPECT_DOUBLE_EQ(r->named.at("AU6"), 0.5);
  EXPECT_DOUBLE_EQ(r->named.at("L12"), 0.4);
  req = {};
  req.aus = {{"AU99", 1.0}};
  EXPECT_EQ(resolve_request(m, req).status().field(), "aus.AU99");
  req.aus = {{"AU12", std::nan("")}};
  EXPECT_EQ(resolve_request(m, req).status().field(), "aus.AU12");
  req.aus = {{"AU12", 1.5}};
  EXPECT_EQ(resolve_request(m, req).status().code(), StatusCode::kOutOfRange);
  req.aus = {{"smile", 1.0}};
  EXPECT_EQ(resolve_request(m, req).status().code(), StatusCode::kInvalidArgument);
  req = {};
  req.expression = "angry";  // AU23, AU24, AU25, AU26 are not in the synthetic head
  r = resolve_request(m, req);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->skipped.empty());
}

}  // namespace
}  // namespace pdeface
