// Mesh replies are the right mesh: a Draco glb decodes (Draco's own decoder) to the direct
// solve's vertex count with positions within the quantization step; an uncompressed reply
// equals the direct solve to float precision; ETags name the canonical request.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <regex>
#include <set>
#include <thread>

#include <draco/compression/decode.h>
#include <gtest/gtest.h>

#include "core/request/face_request.h"
#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"
#include "core/surface/tessellate.h"
#include "server_test_support.h"

namespace pdeface::server::testing {
namespace {

using json = nlohmann::json;

// The direct solve of a request: core's compose + solve_surface + build_mesh, no server.
Mesh direct_mesh(const FaceModel& model, const FaceRequest& req, const Resolution& res) {
  auto resolved = resolve_request(model, req);
  EXPECT_TRUE(resolved.has_value());
  auto samples = solve_surface(model, compose(model, resolved->weights), res);
  EXPECT_TRUE(samples.has_value());
  return build_mesh(*samples, model.metres_per_unit(), res.u_per_patch);
}

std::vector<float> glb_positions(const Glb& g) {
  const json& prim = g.json["meshes"][0]["primitives"][0];
  const json& acc = g.json["accessors"][prim["attributes"]["POSITION"].get<int>()];
  const json& view = g.json["bufferViews"][acc["bufferView"].get<int>()];
  const size_t offset = view.value("byteOffset", 0) + acc.value("byteOffset", 0);
  std::vector<float> out(acc["count"].get<size_t>() * 3);
  std::memcpy(out.data(), g.bin.data() + offset, out.size() * sizeof(float));
  return out;
}

TEST(ServerMesh, DracoGlbDecodesToTheDirectSolveWithinQuantization) {
  TestServer s;
  auto c = s.client();
  const int bits = 14;
  auto r = c.Post("/v1/synthesize",
                  R"({"aus": {"AU12": 0.8, "L12": "C", "AU4": 0.3}, "expression": "happy", "expression_weight": 0.5,
                      "format": "glb", "compression": "draco", "draco": {"position_bits": 14}})",
                  "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  Glb g = read_glb(r->body);
  const json& draco_ext = g.json["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"];
  const json& view = g.json["bufferViews"][draco_ext["bufferView"].get<int>()];
  const std::string bytes = g.bin.substr(view.value("byteOffset", 0), view["byteLength"].get<size_t>());

  draco::DecoderBuffer buf;
  buf.Init(bytes.data(), bytes.size());
  draco::Decoder dec;
  auto decoded = dec.DecodeMeshFromBuffer(&buf);
  ASSERT_TRUE(decoded.ok()) << decoded.status().error_msg();
  const draco::Mesh& dm = *decoded.value();

  FaceRequest req;
  req.aus = {{"AU12", 0.8}, {"L12", 0.6}, {"AU4", 0.3}};
  req.expression = "happy";
  req.expression_weight = 0.5;
  const Mesh direct = direct_mesh(make_analytic_head_model(), req, Resolution{});
  ASSERT_EQ(dm.num_points(), direct.vertex_count());
  ASSERT_EQ(dm.num_faces(), direct.triangle_count());
  EXPECT_EQ(r->get_header_value("X-Vertex-Count"), std::to_string(direct.vertex_count()));

  float lo[3] = {1e9f, 1e9f, 1e9f}, hi[3] = {-1e9f, -1e9f, -1e9f};
  for (size_t i = 0; i < direct.vertex_count(); ++i) {
    for (int d = 0; d < 3; ++d) {
      lo[d] = std::min(lo[d], direct.positions[3 * i + size_t(d)]);
      hi[d] = std::max(hi[d], direct.positions[3 * i + size_t(d)]);
    }
  }
  const double step = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}) / ((1 << bits) - 1);
  const draco::PointAttribute* pos = dm.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  ASSERT_NE(pos, nullptr);
  // Draco reorders points: each decoded point lies within one step (per axis) of a vertex of
  // the direct solve, and each direct vertex is matched once.
  std::vector<bool> used(direct.vertex_count(), false);
  size_t matched = 0;
  for (uint32_t p = 0; p < dm.num_points(); ++p) {
    float x[3];
    pos->GetMappedValue(draco::PointIndex(p), x);
    double best = 1e9;
    size_t best_i = 0;
    for (size_t i = 0; i < direct.vertex_count(); ++i) {
      double d2 = 0;
      for (int d = 0; d < 3; ++d) d2 += std::pow(double(x[d]) - direct.positions[3 * i + size_t(d)], 2);
      if (d2 < best && !used[i]) {
        best = d2;
        best_i = i;
      }
    }
    ASSERT_LE(std::sqrt(best), step * std::sqrt(3.0)) << "point " << p;
    used[best_i] = true;
    ++matched;
  }
  EXPECT_EQ(matched, direct.vertex_count());
}

TEST(ServerMesh, UncompressedRepliesEqualTheDirectSolve) {
  TestServer s;
  auto c = s.client();
  FaceRequest req;
  req.aus = {{"AU12", 1.0}, {"R12", 0.4}};
  // The default resolution (fast path built at start-up) and another one (built on demand).
  for (const Resolution res : {Resolution{}, Resolution{5, 31}}) {
    const std::string q = "/v1/face?aus=AU12:1,R12:0.4&compression=none&u_per_patch=" +
                          std::to_string(res.u_per_patch) + "&v_samples=" + std::to_string(res.v_samples);
    auto r = c.Get(q);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    const std::vector<float> got = glb_positions(read_glb(r->body));
    const Mesh direct = direct_mesh(make_analytic_head_model(), req, res);
    ASSERT_EQ(got.size(), direct.positions.size());
    double worst = 0;
    for (size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(double(got[i]) - direct.positions[i]));
    EXPECT_LT(worst, 1e-6) << q;  // metres: float rounding of a 0.25 m face
  }
}

TEST(ServerMesh, ModelLoadedFromAFileServesTheSameMesh) {
  const std::string path = std::string(PDEFACE_TEST_TMP) + "/head.json";
  std::filesystem::create_directories(PDEFACE_TEST_TMP);
  auto text = save_model_json(make_analytic_head_model());
  ASSERT_TRUE(text.has_value());
  ASSERT_TRUE(write_file_atomic(path, *text).is_ok());
  ModelRegistry registry;
  ASSERT_TRUE(registry.add_file(path).is_ok());
  EXPECT_FALSE(registry.default_model().synthetic);
  EXPECT_EQ(registry.default_model().file_bytes, text->size());
  auto service = FaceService::create(std::move(registry));
  ASSERT_TRUE(service.has_value());
  SynthesisRequest req;
  req.face.aus = {{"AU12", 0.5}};
  req.format = MeshFormat::kObj;
  auto from_file = (*service)->synthesize(req);
  ASSERT_TRUE(from_file.has_value());
  auto in_memory = FaceService::create(test_registry());
  ASSERT_TRUE(in_memory.has_value());
  auto expected = (*in_memory)->synthesize(req);
  ASSERT_TRUE(expected.has_value());
  EXPECT_TRUE((*from_file)->body == (*expected)->body);  // JSON numbers round-trip exactly
  EXPECT_NE((*from_file)->etag, (*expected)->etag);  // another checksum: another ETag
}

TEST(ServerMesh, EtagsAndConditionalRequests) {
  TestServer s;
  auto c = s.client();
  auto first = c.Get("/v1/face?aus=AU12:0.8");
  ASSERT_TRUE(first);
  const std::string etag = first->get_header_value("ETag");
  EXPECT_EQ(first->get_header_value("X-Cache"), "miss");
  {
    // Server-Timing on the miss: the surface, the Draco encode alone and the whole build, each
    // a positive number of milliseconds, the parts within the whole.
    std::smatch m;
    const std::string timing = first->get_header_value("Server-Timing");
    ASSERT_TRUE(std::regex_match(timing, m, std::regex(R"(solve;dur=([0-9.]+), draco;dur=([0-9.]+), build;dur=([0-9.]+))")))
        << timing;
    const double solve = std::stod(m[1]), draco = std::stod(m[2]), build = std::stod(m[3]);
    EXPECT_GT(solve, 0);
    EXPECT_GT(draco, 0);
    EXPECT_LE(solve + draco, build + 0.002) << timing;  // printed to 1 us
  }
  // Spellings of the same canonical request share the ETag and the bytes.
  const DracoOptions d;
  const std::string defaults = "&draco_position_bits=" + std::to_string(d.position_bits) +
                               "&draco_normal_bits=" + std::to_string(d.normal_bits) +
                               "&draco_texcoord_bits=" + std::to_string(d.texcoord_bits) +
                               "&draco_speed=" + std::to_string(d.speed) + "&draco_normal_prediction=geometric";
  for (const std::string& same : {std::string("/v1/face?aus=12:0.8"), std::string("/v1/face?aus=au12:0.8&format=glb"),
                                  std::string("/v1/face?aus=AU12:0.8,AU4:0"),
                                  std::string("/v1/face?aus=AU12:0.8&model=analytic-head&compression=draco&u_per_patch=12&v_samples=73"),
                                  "/v1/face?aus=AU12:0.8" + defaults}) {
    auto r = c.Get(same);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->get_header_value("ETag"), etag) << same;
    EXPECT_TRUE(r->body == first->body) << same;
    EXPECT_EQ(r->get_header_value("X-Cache"), "hit") << same;
    EXPECT_EQ(r->get_header_value("Server-Timing"), "cache;desc=\"hit\"") << same;
  }
  // Anything that changes the bytes changes the ETag.
  std::set<std::string> etags{etag};
  for (const char* other : {"/v1/face?aus=AU12:0.7", "/v1/face?aus=L12:0.8", "/v1/face?aus=AU12:0.8&format=gltf",
                            "/v1/face?aus=AU12:0.8&compression=none", "/v1/face?aus=AU12:0.8&format=obj",
                            "/v1/face?aus=AU12:0.8&v_samples=72", "/v1/face?aus=AU12:0.8&draco_position_bits=13",
                            "/v1/face?aus=AU12:0.8&draco_speed=0", "/v1/face?aus=AU12:0.8&draco_normal_prediction=difference",
                            "/v1/face?aus=AU12:0.8&model=six-patch&aus="}) {
    auto r = c.Get(other);
    ASSERT_TRUE(r);
    if (r->status != 200) continue;  // six-patch has no AU12: covered in the error tests
    EXPECT_TRUE(etags.insert(r->get_header_value("ETag")).second) << other;
  }
  // If-None-Match: the same ETag gives 304 without a body; lists, W/ and * too.
  for (const std::string& inm : {etag, "\"x\", " + etag, "W/" + etag, std::string("*")}) {
    auto r = c.Get("/v1/face?aus=AU12:0.8", {{"If-None-Match", inm}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 304) << inm;
    EXPECT_TRUE(r->body.empty());
    EXPECT_EQ(r->get_header_value("ETag"), etag);
    EXPECT_EQ(r->get_header_value("Cache-Control"), "public, no-cache");
  }
  auto stale = c.Get("/v1/face?aus=AU12:0.8", {{"If-None-Match", "\"0123\""}});
  ASSERT_TRUE(stale);
  EXPECT_EQ(stale->status, 200);
  EXPECT_TRUE(stale->body == first->body);
  // A POST with a matching If-None-Match fails its precondition (RFC 9110 13.1.2): 412.
  auto post = c.Post("/v1/synthesize", {{"If-None-Match", etag}}, R"({"aus": {"AU12": 0.8}})", "application/json");
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 412);
}

// HEAD and Range on mesh replies, fresh and cached, glb and glTF: a HEAD names the length
// of the GET without sending it; a single range is the slice of the GET's bytes, a range
// past the end is 416. Cached glb/glTF replies are sent from the cache without a copy, so
// this pins what httplib does with both kinds of body.
TEST(ServerMesh, HeadAndRangeMatchTheFullReply) {
  TestServer s;
  auto c = s.client();
  for (const char* path : {"/v1/face?aus=AU12:0.6", "/v1/face?aus=AU12:0.6&format=gltf&compression=none",
                           "/v1/face?aus=AU12:0.6&format=obj"}) {
    auto full = c.Get(path);
    ASSERT_TRUE(full);
    ASSERT_EQ(full->status, 200) << path;
    const std::string& bytes = full->body;
    ASSERT_GT(bytes.size(), 200u);
    EXPECT_EQ(full->get_header_value("Content-Length"), std::to_string(bytes.size())) << path;
    for (int round = 0; round < 2; ++round) {  // the second round: all cache hits
      auto head = c.Head(path);
      ASSERT_TRUE(head);
      EXPECT_EQ(head->status, 200) << path;
      EXPECT_TRUE(head->body.empty());
      EXPECT_EQ(head->get_header_value("Content-Length"), std::to_string(bytes.size())) << path;
      EXPECT_EQ(head->get_header_value("Content-Type"), full->get_header_value("Content-Type"));
      EXPECT_EQ(head->get_header_value("ETag"), full->get_header_value("ETag"));
      EXPECT_EQ(head->get_header_value("X-Cache"), "hit");

      auto again = c.Get(path);
      ASSERT_TRUE(again);
      EXPECT_TRUE(again->body == bytes) << path;
      EXPECT_EQ(again->get_header_value("Content-Length"), std::to_string(bytes.size()));

      auto part = c.Get(path, {{"Range", "bytes=10-109"}});
      ASSERT_TRUE(part);
      EXPECT_EQ(part->status, 206) << path;
      EXPECT_TRUE(part->body == bytes.substr(10, 100)) << path;
      EXPECT_EQ(part->get_header_value("Content-Range"), "bytes 10-109/" + std::to_string(bytes.size())) << path;
      EXPECT_EQ(part->get_header_value("Content-Length"), "100");
      auto tail = c.Get(path, {{"Range", "bytes=-50"}});
      ASSERT_TRUE(tail);
      EXPECT_TRUE(tail->body == bytes.substr(bytes.size() - 50)) << path;
      auto past = c.Get(path, {{"Range", "bytes=" + std::to_string(bytes.size() + 10) + "-"}});
      ASSERT_TRUE(past);
      EXPECT_EQ(past->status, 416) << path;
    }
  }
  // The access log counts the bytes of a cached reply sent without a copy.
  auto cached = c.Get("/v1/face?aus=AU12:0.6");
  ASSERT_TRUE(cached);
  EXPECT_EQ(cached->get_header_value("X-Cache"), "hit");
  const size_t requests = 3 * (1 + 2 * 5) + 1;
  while (s.access_lines().size() < requests) std::this_thread::yield();
  // Lines of requests on different connections may land in either order: look at them all.
  const std::string want = "\"GET /v1/face?aus=AU12:0.6 HTTP/1.1\" 200 " + std::to_string(cached->body.size()) + " ";
  const std::vector<std::string> lines = s.access_lines();
  EXPECT_TRUE(std::any_of(lines.begin(), lines.end(), [&](const std::string& l) { return l.find(want) != std::string::npos; }))
      << "no access-log line with " << want;
}

// GET /v1/face remembers prepared requests by target: a repeat is the same reply, and a new
// service (a reload) never answers from the old one's models.
TEST(ServerMesh, RepeatedTargetsAnswerFromTheCurrentService) {
  TestServer s;
  auto c = s.client();
  const std::string target = "/v1/face?aus=AU12:0.5,AU6:0.25";
  auto first = c.Get(target);
  ASSERT_TRUE(first);
  ASSERT_EQ(first->status, 200);
  for (int i = 0; i < 3; ++i) {
    auto again = c.Get(target);
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 200);
    EXPECT_EQ(again->get_header_value("ETag"), first->get_header_value("ETag"));
    EXPECT_EQ(again->get_header_value("X-Cache"), "hit");
    EXPECT_TRUE(again->body == first->body);
    auto not_modified = c.Get(target, {{"If-None-Match", first->get_header_value("ETag")}});
    ASSERT_TRUE(not_modified);
    EXPECT_EQ(not_modified->status, 304);
  }
  // The six-patch vase alone: it has no AU12, so the same target skips it (and says so).
  ModelRegistry vase_only;
  ASSERT_TRUE(vase_only.add_model(make_six_patch_model()).is_ok());
  auto vase = FaceService::create(std::move(vase_only));
  ASSERT_TRUE(vase);
  s.http().set_service(std::shared_ptr<FaceService>(std::move(vase).value()));
  auto after = c.Get(target);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 200);
  EXPECT_EQ(after->get_header_value("X-Skipped-Aus"), "AU12,AU6");
  EXPECT_EQ(after->get_header_value("X-Model"), "six-patch");
}

TEST(ServerMesh, CompressedObjRepliesHaveAWeakEtag) {
  TestServer s;
  auto c = s.client();
  auto plain = c.Get("/v1/face?aus=AU12:0.8&format=obj", {{"Accept-Encoding", "identity"}});
  ASSERT_TRUE(plain);
  const std::string strong = plain->get_header_value("ETag");
  EXPECT_EQ(strong.rfind("\"", 0), 0u);
  EXPECT_FALSE(plain->has_header("Content-Encoding"));
  auto gz = c.Get("/v1/face?aus=AU12:0.8&format=obj", {{"Accept-Encoding", "gzip"}});
  ASSERT_TRUE(gz);
  EXPECT_EQ(gz->get_header_value("Content-Encoding"), "gzip");
  EXPECT_EQ(gz->get_header_value("ETag"), "W/" + strong);
  EXPECT_TRUE(gz->body == plain->body);  // the client inflated it
  bool varies = false;
  for (size_t i = 0; i < gz->get_header_value_count("Vary"); ++i) {
    varies = varies || gz->get_header_value("Vary", i) == "Accept-Encoding";
  }
  EXPECT_TRUE(varies);
  auto again = c.Get("/v1/face?aus=AU12:0.8&format=obj", {{"Accept-Encoding", "gzip"}, {"If-None-Match", "W/" + strong}});
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 304);
  // glb is never compressed by the server: its ETag stays strong.
  auto glb = c.Get("/v1/face?aus=AU12:0.8", {{"Accept-Encoding", "gzip"}});
  ASSERT_TRUE(glb);
  EXPECT_FALSE(glb->has_header("Content-Encoding"));
  EXPECT_EQ(glb->get_header_value("ETag").rfind("\"", 0), 0u);
}

TEST(ServerMesh, ReplyCacheIsBoundedInBytesAndRepliesDoNotDependOnIt) {
  TestServer::Config small;
  small.service.reply_cache_bytes = 100 << 10;  // 100 KiB: a few Draco replies
  TestServer s(small);
  TestServer::Config none;
  none.service.reply_cache_bytes = 0;
  TestServer n(none);
  auto c = s.client();
  auto cn = n.client();
  for (int round = 0; round < 2; ++round) {
    for (int i = 0; i <= 10; ++i) {
      const std::string q = "/v1/face?aus=AU12:" + std::to_string(i / 10.0);
      auto a = c.Get(q);
      auto b = cn.Get(q);
      ASSERT_TRUE(a && b);
      EXPECT_TRUE(a->body == b->body) << q;
      EXPECT_EQ(b->get_header_value("X-Cache"), "miss");
    }
  }
  const CacheStats st = s.service()->cache_stats();
  EXPECT_LE(st.bytes, size_t(100 << 10));
  EXPECT_GT(st.evictions, 0u);
  EXPECT_EQ(st.hits + st.misses, 22u);
  EXPECT_EQ(n.service()->cache_stats().entries, 0u);
}

}  // namespace
}  // namespace pdeface::server::testing
