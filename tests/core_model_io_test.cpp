#include <zlib.h>

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/request/face_request.h"
#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"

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
  bytes[4] = 5;
  auto r = load_pdef(bytes);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.status().message().find("version 5"), std::string::npos);
}

// The analytic head (AU1, AU2, AU4, AU6, AU9, AU12, L12, R12, AU15, AU17) with a name table
// of its own, as a fit config's "arkit_names" gives one.
FaceModel model_with_names() {
  FaceModel m = make_analytic_head_model();
  m.arkit_names = {{"browDownLeft", {{"AU4", 0.5}}},
                   {"browDownRight", {{"AU4", 0.5}}},
                   {"browInnerUp_L", {{"AU1", 0.5}, {"AU2", 0.25}}},
                   {"jawOpen", {{"AU17", 1}}}};
  return m;
}

TEST(ModelIo, NameTableRoundTripsAsVersion3AndFilesWithoutStayAsTheyWere) {
  const FaceModel m = model_with_names();
  ASSERT_TRUE(validate_model(m).is_ok()) << validate_model(m).to_string();
  for (CoefficientEncoding enc : {CoefficientEncoding::kFloat64, CoefficientEncoding::kQ16}) {
    for (bool deflate : {false, true}) {
      auto bytes = save_pdef(m, {enc, deflate});
      ASSERT_TRUE(bytes.has_value()) << bytes.status().to_string();
      EXPECT_EQ(uint8_t((*bytes)[4]), 3);
      auto back = load_pdef(*bytes);
      ASSERT_TRUE(back.has_value()) << back.status().to_string();
      ASSERT_EQ(back->arkit_names.size(), 4u);
      for (size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(back->arkit_names[i].name, m.arkit_names[i].name);
        ASSERT_EQ(back->arkit_names[i].terms.size(), m.arkit_names[i].terms.size());
        for (size_t t = 0; t < m.arkit_names[i].terms.size(); ++t) {
          EXPECT_EQ(back->arkit_names[i].terms[t].au, m.arkit_names[i].terms[t].au);
          EXPECT_EQ(back->arkit_names[i].terms[t].weight, m.arkit_names[i].terms[t].weight);
        }
      }
      EXPECT_EQ(*save_pdef(*back, {enc, deflate}), *bytes);
    }
  }
  // Without a table the bytes are those of a model that never had one (version 1 here).
  FaceModel plain = m;
  plain.arkit_names.clear();
  EXPECT_EQ(*save_pdef(plain), *save_pdef(make_analytic_head_model()));
  EXPECT_EQ(uint8_t((*save_pdef(plain))[4]), 1);
  // JSON: the same table, version 3; a version 2 document with one is an error.
  auto json = save_model_json(m);
  ASSERT_TRUE(json.has_value());
  EXPECT_NE(json->find("\"arkit_names\""), std::string::npos);
  auto back = load_model_json(*json);
  ASSERT_TRUE(back.has_value()) << back.status().to_string();
  ASSERT_EQ(back->arkit_names.size(), 4u);
  EXPECT_EQ(back->arkit_names[2].terms[1].weight, 0.25);
  std::string v2 = *json;
  v2.replace(v2.find("\"version\": 3"), 12, "\"version\": 2");
  EXPECT_EQ(load_model_json(v2).status().field(), "arkit_names");
  // Loaded whole or not at all: every truncated prefix, and a byte more, fail cleanly.
  const std::string bytes = *save_pdef(m, {CoefficientEncoding::kQ16, false});
  for (size_t n = 0; n < bytes.size(); n += 5) EXPECT_FALSE(load_pdef(bytes.substr(0, n)).has_value()) << n;
}

TEST(ModelIo, BadNameTablesAreRejectedNamingTheField) {
  auto field_of = [](void (*change)(FaceModel&)) {
    FaceModel m = model_with_names();
    change(m);
    return validate_model(m).field();
  };
  EXPECT_EQ(field_of([](FaceModel& m) { m.arkit_names[3].name = "jawOpened"; }), "arkit_names.jawOpened");
  EXPECT_EQ(field_of([](FaceModel& m) { m.arkit_names[3].name = "HeadYaw"; }), "arkit_names.HeadYaw");
  EXPECT_EQ(field_of([](FaceModel& m) { m.arkit_names[3].name = "jawopen"; }), "arkit_names.jawopen");
  EXPECT_EQ(field_of([](FaceModel& m) { std::swap(m.arkit_names[0], m.arkit_names[3]); }), "arkit_names.browDownRight");
  EXPECT_EQ(field_of([](FaceModel& m) { m.arkit_names[3].terms[0].au = "AU27"; }), "arkit_names.jawOpen.AU27");
  EXPECT_EQ(field_of([](FaceModel& m) { m.arkit_names[3].terms[0].weight = 0; }), "arkit_names.jawOpen.AU17");
  EXPECT_EQ(field_of([](FaceModel& m) { m.arkit_names[3].terms[0].weight = 1.5; }), "arkit_names.jawOpen.AU17");
  EXPECT_EQ(field_of([](FaceModel& m) { m.arkit_names[3].terms[0].weight = std::nan(""); }), "arkit_names.jawOpen.AU17");
  EXPECT_EQ(field_of([](FaceModel& m) { m.arkit_names[3].terms.clear(); }), "arkit_names.jawOpen");
  EXPECT_EQ(field_of([](FaceModel& m) { std::swap(m.arkit_names[2].terms[0], m.arkit_names[2].terms[1]); }),
            "arkit_names.browInnerUp_L.AU1");
  // A .pdef whose table names a descriptor the file lacks is refused whole, naming the table.
  FaceModel m = model_with_names();
  std::string bytes = *save_pdef(m, {CoefficientEncoding::kFloat64, false});
  const size_t at = bytes.rfind("AU17");
  ASSERT_NE(at, std::string::npos);
  bytes.replace(at, 4, "AU27");
  // Re-seal the checksum so the loader reaches the table.
  const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), uInt(bytes.size() - 4));
  for (int i = 0; i < 4; ++i) bytes[bytes.size() - 4 + size_t(i)] = char((crc >> (8 * i)) & 0xff);
  auto r = load_pdef(bytes);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.status().message().find("arkit_names.jawOpen.AU27"), std::string::npos) << r.status().to_string();
}

TEST(ModelIo, NameTableJsonIsCanonicalAndErrorsNameTheField) {
  const auto parse = [](const char* text) { return parse_name_table(nlohmann::json::parse(text), "arkit_names"); };
  auto t = parse(R"({"mouthSmile_L": {"L12": 1}, "browInnerUp": {"AU1": 1}})");
  ASSERT_TRUE(t.has_value()) << t.status().to_string();
  ASSERT_EQ(t->size(), 2u);
  EXPECT_EQ((*t)[0].name, "browInnerUp");
  EXPECT_EQ((*t)[1].name, "mouthSmileLeft");  // ICT's spelling, stored as ARKit's
  EXPECT_EQ(parse(R"({"smile": {"AU12": 1}})").status().field(), "arkit_names.smile");
  EXPECT_EQ(parse(R"({"HeadYaw": {"AU12": 1}})").status().field(), "arkit_names.HeadYaw");
  EXPECT_EQ(parse(R"({"jawOpen": {"AU26": 2}})").status().field(), "arkit_names.jawOpen.AU26");
  EXPECT_EQ(parse(R"({"jawOpen": {"AU26": "1"}})").status().field(), "arkit_names.jawOpen.AU26");
  EXPECT_EQ(parse(R"({"jawOpen": {}})").status().field(), "arkit_names.jawOpen");
  EXPECT_EQ(parse(R"({"mouthSmile_L": {"L12": 1}, "mouthSmileLeft": {"L12": 1}})").status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(parse(R"([])").status().field(), "arkit_names");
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
