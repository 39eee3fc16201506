// GET /v1/rig and POST /v1/animate on a real server, and ARKit names in /v1/synthesize and
// /v1/face: a rig read back from its glb at weights w equals /v1/synthesize with the same
// weights within 1e-6 m per vertex; meshopt decodes to the plain bytes; animations drive the
// morph-target weights; errors are the one shape naming the field.
#include <algorithm>
#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "server_test_support.h"
#include "tests/support/glb_reader.h"

namespace pdeface::server::testing {
namespace {

using json = nlohmann::json;

test::GltfFile file_of(const httplib::Result& r) {
  EXPECT_TRUE(r);
  auto f = test::read_gltf(r->body);
  EXPECT_TRUE(f.has_value());
  return *f;
}

std::vector<float> floats(const test::GltfFile& f, int accessor) {
  auto v = f.accessor<float>(accessor);
  EXPECT_TRUE(v.has_value()) << v.status().to_string();
  return v ? *v : std::vector<float>{};
}

void expect_error(const httplib::Result& r, int status, const std::string& field, const std::string& what) {
  ASSERT_TRUE(r) << what;
  EXPECT_EQ(r->status, status) << what << ": " << r->body;
  const json body = json::parse(r->body, nullptr, false);
  ASSERT_TRUE(body.is_object()) << what;
  EXPECT_EQ(body["error"]["field"], field) << what << ": " << r->body;
  EXPECT_TRUE(schema_errors(openapi()["components"]["schemas"]["Error"], body).empty()) << what;
}

// The rig's acceptance test, end to end through the HTTP API.
TEST(ServerRig, RigAtWeightsEqualsSynthesizeWithin1e6) {
  TestServer s;
  auto c = s.client();
  for (const std::string res : {"", "&u_per_patch=5&v_samples=31"}) {
    auto r = c.Get("/v1/rig?aus=AU1,AU4,AU12,L12,AU17,mouthSmileRight" + res);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "model/gltf-binary");
    EXPECT_EQ(r->get_header_value("X-Morph-Targets"), "6");
    const test::GltfFile f = file_of(r);
    const json& mesh = f.json["meshes"][0];
    ASSERT_EQ(mesh["extras"]["targetNames"], json::array({"AU1", "AU4", "AU12", "L12", "AU17", "R12"}));
    const json& prim = mesh["primitives"][0];
    const std::vector<float> base = floats(f, prim["attributes"]["POSITION"].get<int>());
    std::vector<std::vector<float>> deltas;
    for (const json& t : prim["targets"]) deltas.push_back(floats(f, t["POSITION"].get<int>()));

    const std::vector<double> w = {0.3, 0.7, 0.55, 0.2, 1.0, 0.45};
    json body = {{"aus", {{"AU1", w[0]}, {"AU4", w[1]}, {"AU12", w[2]}, {"L12", w[3]}, {"AU17", w[4]}, {"R12", w[5]}}},
                 {"compression", "none"}};
    if (!res.empty()) body["resolution"] = {{"u_per_patch", 5}, {"v_samples", 31}};
    auto face = c.Post("/v1/synthesize", body.dump(), "application/json");
    ASSERT_TRUE(face);
    ASSERT_EQ(face->status, 200) << face->body;
    const Glb g = read_glb(face->body);
    const json& acc = g.json["accessors"][g.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>()];
    const json& view = g.json["bufferViews"][acc["bufferView"].get<int>()];
    std::vector<float> expect(acc["count"].get<size_t>() * 3);
    std::memcpy(expect.data(), g.bin.data() + view.value("byteOffset", 0), expect.size() * 4);
    ASSERT_EQ(expect.size(), base.size());
    double worst = 0;
    for (size_t v = 0; v < base.size(); ++v) {
      double x = base[v];
      for (size_t t = 0; t < deltas.size(); ++t) x += w[t] * double(deltas[t][v]);
      worst = std::max(worst, std::abs(x - double(expect[v])));
    }
    EXPECT_LT(worst, 1e-6) << "resolution" << res;
  }
}

TEST(ServerRig, MeshoptArkitNamesEtagsAndCache) {
  TestServer s;
  auto c = s.client();
  auto plain = c.Get("/v1/rig?names=arkit");
  auto packed = c.Get("/v1/rig?names=arkit&compression=meshopt");
  ASSERT_TRUE(plain && packed);
  ASSERT_EQ(plain->status, 200) << plain->body;
  ASSERT_EQ(packed->status, 200) << packed->body;
  EXPECT_LT(packed->body.size() * 2, plain->body.size());
  const test::GltfFile a = file_of(plain), b = file_of(packed);
  // The ARKit shapes the analytic head makes, then its other descriptors under FACS names.
  EXPECT_EQ(a.json["meshes"][0]["extras"]["targetNames"],
            json::array({"mouthSmileLeft", "mouthSmileRight", "mouthShrugLower", "browInnerUp", "AU2", "AU4", "AU6",
                         "AU9", "AU12", "AU15"}));
  // meshopt is quantized (KHR_mesh_quantization): every position and every target's delta,
  // decoded and put back in metres by the node's transform, within 0.01 mm of the plain rig's.
  EXPECT_EQ(b.json["extensionsRequired"], json::array({"EXT_meshopt_compression", "KHR_mesh_quantization"}));
  const json& node = b.json["nodes"][0];
  const double step = node["scale"][0].get<double>();
  const json &pa = a.json["meshes"][0]["primitives"][0], &pb = b.json["meshes"][0]["primitives"][0];
  auto worst = [&](int ia, int ib, bool offset) {
    const std::vector<double> x = *a.accessor<double>(ia), y = *b.accessor<double>(ib);
    double w = 0;
    for (size_t i = 0; i < x.size(); ++i) {
      w = std::max(w, std::abs((offset ? node["translation"][i % 3].get<double>() : 0.0) + step * y[i] - x[i]));
    }
    return w;
  };
  EXPECT_LE(worst(pa["attributes"]["POSITION"].get<int>(), pb["attributes"]["POSITION"].get<int>(), true), 1.01e-5);
  ASSERT_EQ(pa["targets"].size(), pb["targets"].size());
  for (size_t t = 0; t < pa["targets"].size(); ++t) {
    EXPECT_LE(worst(pa["targets"][t]["POSITION"].get<int>(), pb["targets"][t]["POSITION"].get<int>(), false), 1.01e-5)
        << "target " << t;
  }
  EXPECT_EQ(*a.accessor<uint32_t>(pa["indices"].get<int>()), *b.accessor<uint32_t>(pb["indices"].get<int>()));
  // ETag names the bytes: a second request is a cache hit with the same bytes; If-None-Match 304.
  const std::string etag = plain->get_header_value("ETag");
  EXPECT_NE(etag, packed->get_header_value("ETag"));
  auto again = c.Get("/v1/rig?names=arkit");
  EXPECT_EQ(again->get_header_value("X-Cache"), "hit");
  EXPECT_EQ(again->body, plain->body);
  auto not_modified = c.Get("/v1/rig?names=arkit", {{"If-None-Match", etag}});
  EXPECT_EQ(not_modified->status, 304);
  // gltf and no normals.
  auto text = c.Get("/v1/rig?aus=AU12&format=gltf&normals=false&model=analytic-head");
  ASSERT_EQ(text->status, 200) << text->body;
  EXPECT_EQ(text->get_header_value("Content-Type"), "model/gltf+json");
  const json j = json::parse(text->body);
  EXPECT_FALSE(j["meshes"][0]["primitives"][0]["targets"][0].contains("NORMAL"));
}

TEST(ServerRig, RigErrorsNameTheField) {
  TestServer s;
  auto c = s.client();
  expect_error(c.Get("/v1/rig?aus=AU99"), 404, "aus.AU99", "unknown AU");
  // What the model lacks is skipped and listed, as on every route: jawOpen (no AU27 here).
  auto lacking = c.Get("/v1/rig?aus=AU12,jawOpen,AU23&u_per_patch=3&v_samples=13");
  ASSERT_TRUE(lacking);
  EXPECT_EQ(lacking->status, 200) << lacking->body;
  EXPECT_EQ(lacking->get_header_value("X-Skipped-Aus"), "jawOpen,AU23");
  EXPECT_EQ(lacking->get_header_value("X-Morph-Targets"), "1");
  expect_error(c.Get("/v1/rig?aus=AU12:0.5"), 400, "aus.AU12:0.5", "weights in a rig");
  expect_error(c.Get("/v1/rig?aus=AU12,AU12"), 400, "aus.AU12", "duplicate");
  expect_error(c.Get("/v1/rig?names=maya"), 400, "names", "names");
  expect_error(c.Get("/v1/rig?compression=draco"), 400, "compression", "draco");
  expect_error(c.Get("/v1/rig?format=obj"), 400, "format", "obj");
  expect_error(c.Get("/v1/rig?normals=yes"), 400, "normals", "normals");
  expect_error(c.Get("/v1/rig?u_per_patch=0"), 400, "resolution.u_per_patch", "resolution");
  expect_error(c.Get("/v1/rig?model=nope"), 404, "model", "model");
  expect_error(c.Get("/v1/rig?colour=red"), 400, "colour", "unknown parameter");
  expect_error(c.Get("/v1/rig?u_per_patch=64&v_samples=512"), 400, "aus", "over the byte cap");
}

TEST(ServerAnimate, HappyToDisgustDrivesTheWeights) {
  TestServer s;
  auto c = s.client();
  const std::string body = R"({"keyframes": [{"t": 0, "expression": "neutral"}, {"t": 0.8, "expression": "happy"},
                                  {"t": 1.6, "aus": {"AU9": 1, "AU17": 0.7}}], "interpolation": "linear"})";
  auto r = c.Post("/v1/animate", body, "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const test::GltfFile f = file_of(r);
  // In order of first use (happy's AUs, then the last key's, a JSON object's in name order).
  EXPECT_EQ(f.json["meshes"][0]["extras"]["targetNames"], json::array({"AU6", "AU12", "AU17", "AU9"}));
  const json& anim = f.json["animations"][0];
  EXPECT_EQ(anim["channels"][0]["target"]["path"], "weights");
  EXPECT_EQ(anim["channels"][0]["target"]["node"], 0);
  const json& sampler = anim["samplers"][0];
  EXPECT_EQ(sampler["interpolation"], "LINEAR");
  const std::vector<float> times = floats(f, sampler["input"].get<int>());
  const std::vector<float> values = floats(f, sampler["output"].get<int>());
  EXPECT_EQ(times, (std::vector<float>{0.0f, 0.8f, 1.6f}));
  // Key-major weights for AU6, AU12, AU17, AU9: neutral, happy, disgust; never all zero after 0.
  EXPECT_EQ(values, (std::vector<float>{0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0.7f, 1}));

  json cubic = json::parse(body);
  cubic["interpolation"] = "cubic";
  cubic["compression"] = "meshopt";
  cubic["names"] = "arkit";
  auto rc = c.Post("/v1/animate", cubic.dump(), "application/json");
  ASSERT_EQ(rc->status, 200) << rc->body;
  const test::GltfFile fc = file_of(rc);
  EXPECT_EQ(fc.json["animations"][0]["samplers"][0]["interpolation"], "CUBICSPLINE");
  EXPECT_EQ(floats(fc, fc.json["animations"][0]["samplers"][0]["output"].get<int>()).size(), 3u * 3u * 5u);
  // Under arkit AU12 is played by its two halves (the head has L12 and R12); AU6 and AU9,
  // bilateral only in the head, keep their FACS names.
  EXPECT_EQ(fc.json["meshes"][0]["extras"]["targetNames"],
            json::array({"AU6", "mouthSmileLeft", "mouthSmileRight", "mouthShrugLower", "AU9"}));

  auto preset = c.Post("/v1/animate", R"({"preset": "thesis", "fps": 24, "format": "gltf"})", "application/json");
  ASSERT_EQ(preset->status, 200) << preset->body;
  const json pj = json::parse(preset->body);
  EXPECT_EQ(pj["meshes"][0]["extras"]["targetNames"].size(), 8u);
  EXPECT_EQ(pj["accessors"][pj["animations"][0]["samplers"][0]["input"].get<int>()]["count"], 5 * 24 + 1);
  auto arkit = c.Post("/v1/animate", R"({"keyframes": [{"t": 0, "aus": {"mouthSmile_L": 1, "jawOpen": 0.5}},
                                                         {"t": 1, "aus": {"browInnerUp": 1}}]})", "application/json");
  ASSERT_EQ(arkit->status, 200) << arkit->body;
  EXPECT_EQ(arkit->get_header_value("X-Skipped-Aus"), "jawOpen");
}

TEST(ServerAnimate, ErrorsNameTheField) {
  TestServer s;
  auto c = s.client();
  auto post = [&](const std::string& b) { return c.Post("/v1/animate", b, "application/json"); };
  expect_error(post("{"), 400, "body", "not JSON");
  expect_error(post(R"({"keyframes": [{"t": 1, "expression": "happy"}, {"t": 0.5}]})"), 400, "keyframes[1].t", "order");
  expect_error(post(R"({"keyframes": [{"t": 0, "aus": {"AU99": 1}}]})"), 404, "keyframes[0].aus.AU99", "AU");
  expect_error(post(R"({"keyframes": [{"t": 0, "expression": "happy"}], "fps": 1000})"), 400, "fps", "fps");
  expect_error(post(R"({"keyframes": [{"t": 0}]})"), 400, "keyframes", "all neutral");
  expect_error(post(R"({"preset": "thesis", "compression": "draco"})"), 400, "compression", "draco");
  expect_error(post(R"({"preset": "thesis", "model": "nope"})"), 404, "model", "model");
  expect_error(post(R"({"preset": "thesis", "loop": true})"), 400, "loop", "unknown key");
  expect_error(post(R"({"preset": "thesis", "resolution": {"u_per_patch": 0}})"), 400, "resolution.u_per_patch",
               "resolution");
}

// ARKit names work where AUs do: the same face (same ETag, same bytes) as the FACS spelling.
TEST(ServerArkit, SynthesizeAndFaceAcceptArkitNames) {
  TestServer s;
  auto c = s.client();
  auto facs = c.Post("/v1/synthesize", R"({"aus": {"L12": 0.5, "AU1": 0.8}})", "application/json");
  auto arkit = c.Post("/v1/synthesize", R"({"aus": {"mouthSmileLeft": 0.5, "browInnerUp": 0.8}})", "application/json");
  auto query = c.Get("/v1/face?aus=mouthSmile_L:0.5,browInnerUp:0.8,tongueOut:1");
  ASSERT_TRUE(facs && arkit && query);
  ASSERT_EQ(arkit->status, 200) << arkit->body;
  ASSERT_EQ(query->status, 200) << query->body;
  EXPECT_EQ(arkit->get_header_value("ETag"), facs->get_header_value("ETag"));
  EXPECT_EQ(arkit->body, facs->body);
  EXPECT_EQ(query->body, facs->body);
  EXPECT_EQ(query->get_header_value("X-Skipped-Aus"), "tongueOut");
}

// The wire parsers take hostile input: every prefix and every one-byte mutation of a good
// body, and random query values, give a value or an error, never a crash (ASan/UBSan builds
// check the rest).
TEST(ServerRig, ParsersSurviveMutatedInput) {
  const std::string body = R"({"keyframes": [{"t": 0, "expression": "neutral"}, {"t": 0.8, "aus": {"AU12": 1,
      "mouthSmile_L": "C"}}], "interpolation": "cubic", "fps": 30, "model": "analytic-head", "names": "arkit",
      "compression": "meshopt", "normals": false, "resolution": {"u_per_patch": 3, "v_samples": 9}})";
  ASSERT_TRUE(parse_animate_json(body).has_value());
  for (size_t n = 0; n < body.size(); ++n) (void)parse_animate_json(body.substr(0, n));
  const char replacements[] = {'"', '{', '}', '[', ']', ',', ':', '-', '9', 'e', '\\', '\0', 'x'};
  for (size_t i = 0; i < body.size(); ++i) {
    for (char r : replacements) {
      std::string b = body;
      b[i] = r;
      (void)parse_animate_json(b);
    }
  }
  const std::string values[] = {"", ",", ",,", "AU12,", "x:1", std::string(300, 'A'), "-1", "99999999999", "1e3",
                                "true", "meshopt", "arkit", "%00"};
  for (const char* key : {"aus", "names", "format", "compression", "normals", "u_per_patch", "v_samples", "model"}) {
    for (const std::string& v : values) (void)parse_rig_query({{key, v}});
  }
}

TEST(ServerRig, IndexListsTheNewRoutes) {
  TestServer s;
  auto c = s.client();
  const json index = json::parse(c.Get("/")->body, nullptr, false);
  if (!index.is_object()) GTEST_SKIP() << "/ serves the web client here";
  const json routes = index["routes"];
  EXPECT_NE(std::find(routes.begin(), routes.end(), "/v1/rig"), routes.end());
  EXPECT_NE(std::find(routes.begin(), routes.end(), "/v1/animate"), routes.end());
}

}  // namespace
}  // namespace pdeface::server::testing
