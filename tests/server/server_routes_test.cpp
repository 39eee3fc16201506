// Every route of API v1 on a real server: status, headers, and the body checked against the
// route's schema in proto/openapi.yaml.
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include <gtest/gtest.h>

#include "core/formats/model_io.h"
#include "server/sha256.h"
#include "server_test_support.h"

namespace pdeface::server::testing {
namespace {

using json = nlohmann::json;

json check_json_route(httplib::Client& c, const std::string& target, const std::string& openapi_path, int status = 200) {
  auto r = c.Get(target);
  EXPECT_TRUE(r) << target;
  if (!r) return nullptr;
  EXPECT_EQ(r->status, status) << target << ": " << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json") << target;
  json body = json::parse(r->body);
  for (const std::string& e : schema_errors(response_schema(openapi_path, "get", status), body)) {
    ADD_FAILURE() << target << " does not match its schema: " << e;
  }
  return body;
}

TEST(ServerRoutes, EveryRouteIsInTheOpenApiDocument) {
  std::set<std::string> documented;
  for (const auto& [path, _] : openapi()["paths"].items()) documented.insert(path);
  for (const Route& r : default_routes()) {
    EXPECT_TRUE(documented.count(r.name)) << r.name << " is served but not in proto/openapi.yaml";
    std::string method = r.method;
    for (char& ch : method) ch = char(std::tolower(ch));
    EXPECT_TRUE(openapi()["paths"][r.name].contains(method)) << r.method << " " << r.name;
  }
  EXPECT_EQ(documented.size(), default_routes().size());
}

TEST(ServerRoutes, HealthAndReadiness) {
  TestServer::Config config;
  config.load_models = false;
  TestServer s(config);
  auto c = s.client();
  check_json_route(c, "/healthz", "/healthz");
  // Before the models are in: not ready, and the /v1 routes say so in the error shape.
  json not_ready = check_json_route(c, "/readyz", "/readyz", 503);
  EXPECT_EQ(not_ready["error"]["code"], "not_ready");
  auto models = c.Get("/v1/models");
  ASSERT_TRUE(models);
  EXPECT_EQ(models->status, 503);
  EXPECT_TRUE(schema_errors(openapi()["components"]["schemas"]["Error"], json::parse(models->body)).empty());
  s.load_models();
  json ready = check_json_route(c, "/readyz", "/readyz");
  EXPECT_EQ(ready["models"], json::array({"analytic-head", "six-patch"}));
  check_json_route(c, "/healthz", "/healthz");
}

TEST(ServerRoutes, ModelsAndOneModel) {
  TestServer s;
  auto c = s.client();
  json list = check_json_route(c, "/v1/models", "/v1/models");
  EXPECT_EQ(list["default"], "analytic-head");
  ASSERT_EQ(list["models"].size(), 2u);
  EXPECT_TRUE(list["models"][0]["default"].get<bool>());
  EXPECT_FALSE(list["models"][1]["default"].get<bool>());
  json head = check_json_route(c, "/v1/models/analytic-head", "/v1/models/{id}");
  EXPECT_EQ(head["curves"], 31);
  EXPECT_EQ(head["patches"], 10);
  EXPECT_EQ(head["closure"], "reflect");
  EXPECT_EQ(head, list["models"][0]);
  bool has_au12 = false;
  for (const auto& au : head["aus"]) {
    if (au["name"] == "AU12") {
      has_au12 = true;
      EXPECT_EQ(au["facs_name"], "Lip Corner Puller");
      EXPECT_FALSE(au["curves"].empty());
    }
  }
  EXPECT_TRUE(has_au12);
  json vase = check_json_route(c, "/v1/models/six-patch", "/v1/models/{id}");
  EXPECT_EQ(vase["closure"], "periodic");
  json missing = check_json_route(c, "/v1/models/nope", "/v1/models/{id}", 404);
  EXPECT_EQ(missing["error"]["code"], "not_found");
  EXPECT_EQ(missing["error"]["field"], "id");
}

TEST(ServerRoutes, ModelFileLoadsToTheNumbersServed) {
  TestServer s;
  auto c = s.client();
  for (const std::string id : {"analytic-head", "six-patch"}) {
    const std::string target = "/v1/models/" + id + "/file";
    auto r = c.Get(target);
    ASSERT_TRUE(r) << target;
    ASSERT_EQ(r->status, 200) << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/octet-stream");
    EXPECT_EQ(r->get_header_value("Cache-Control"), "public, no-cache");
    const std::string etag = r->get_header_value("ETag");
    EXPECT_EQ(etag, "\"" + sha256_hex(r->body) + "\"");
    // A synthetic model is served losslessly: the file loads to the very coefficients solved.
    auto loaded = load_pdef(r->body);
    ASSERT_TRUE(loaded) << loaded.status().to_string();
    auto found = s.service()->registry().find(id);
    ASSERT_TRUE(found) << id;
    const LoadedModel* served = found->get();
    EXPECT_EQ(loaded->neutral, served->model.neutral) << id;
    ASSERT_EQ(loaded->descriptors.size(), served->model.descriptors.size());
    for (size_t i = 0; i < loaded->descriptors.size(); ++i) {
      EXPECT_EQ(loaded->descriptors[i].name, served->model.descriptors[i].name);
      EXPECT_EQ(loaded->descriptors[i].delta, served->model.descriptors[i].delta);
    }
    auto again = c.Get(target, {{"If-None-Match", etag}});
    ASSERT_TRUE(again);
    EXPECT_EQ(again->status, 304);
    EXPECT_TRUE(again->body.empty());
    EXPECT_EQ(again->get_header_value("ETag"), etag);
  }
  auto missing = c.Get("/v1/models/nope/file");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  json body = json::parse(missing->body);
  EXPECT_EQ(body["error"]["code"], "not_found");
  EXPECT_EQ(body["error"]["field"], "id");
}

TEST(ServerRoutes, ModelFileOfAPdefIsTheFileItself) {
  const std::string path = std::string(PDEFACE_TEST_MODELS_DIR) + "/ict-thesis.pdef";
  auto bytes = read_file(path);
  ASSERT_TRUE(bytes) << path;
  ModelRegistry registry;
  ASSERT_TRUE(registry.add_file(path).is_ok());
  EXPECT_EQ(registry.default_model().pdef, *bytes);
  EXPECT_EQ(registry.default_model().pdef_etag, "\"" + sha256_hex(*bytes) + "\"");
}

TEST(ServerRoutes, ActionUnitsAndExpressions) {
  TestServer s;
  auto c = s.client();
  json aus = check_json_route(c, "/v1/aus", "/v1/aus");
  bool found = false;
  for (const auto& a : aus["aus"]) {
    if (a["au"] == "AU12") {
      found = true;
      EXPECT_EQ(a["facs_name"], "Lip Corner Puller");
      EXPECT_EQ(a["models"]["analytic-head"], json::array({"AU12", "L12", "R12"}));
      EXPECT_FALSE(a["models"].contains("six-patch"));
    }
  }
  EXPECT_TRUE(found);
  EXPECT_DOUBLE_EQ(aus["intensity_letters"]["C"].get<double>(), 0.6);

  json ex = check_json_route(c, "/v1/expressions", "/v1/expressions");
  std::set<std::string> names;
  for (const auto& e : ex["expressions"]) names.insert(e["name"]);
  for (const char* n : {"happy", "sad", "fear", "disgust", "happy-full", "sad-full", "disgust-full", "surprise",
                        "angry", "fear-full"}) {
    EXPECT_TRUE(names.count(n)) << n;
  }
  EXPECT_EQ(ex["expressions"][0]["name"], "happy");
  EXPECT_EQ(ex["expressions"][0]["models"]["analytic-head"]["available"], json::array({"AU6", "AU12"}));
  EXPECT_EQ(ex["expressions"][0]["models"]["six-patch"]["missing"], json::array({"AU6", "AU12"}));
}

TEST(ServerRoutes, StorageFigures) {
  TestServer s;
  auto c = s.client();
  json st = check_json_route(c, "/v1/storage", "/v1/storage");
  ASSERT_EQ(st["models"].size(), 2u);
  const json& head = st["models"][0];
  EXPECT_EQ(head["model"], "analytic-head");
  EXPECT_EQ(head["in_memory"]["neutral_bytes"], 31 * 18 * 8);  // 31 curves x 3K (K = 6) doubles
  size_t sum = 0;
  for (const auto& d : head["in_memory"]["descriptors"]) sum += d["bytes"].get<size_t>();
  EXPECT_EQ(head["in_memory"]["descriptors_bytes"], sum);
  EXPECT_EQ(head["in_memory"]["total_bytes"].get<size_t>(),
            head["in_memory"]["neutral_bytes"].get<size_t>() + head["in_memory"]["uv_bytes"].get<size_t>() + sum);
  // The same face three ways: OBJ text > plain glb > Draco glb, and the ratios follow.
  const json& f = head["face"];
  EXPECT_EQ(f["vertices"], 121 * 73);
  EXPECT_GT(f["obj_bytes"].get<size_t>(), f["glb_bytes"].get<size_t>());
  EXPECT_GT(f["glb_bytes"].get<size_t>(), f["draco_glb_bytes"].get<size_t>());
  EXPECT_NEAR(head["ratios"]["obj_per_draco_glb"].get<double>(),
              f["obj_bytes"].get<double>() / f["draco_glb_bytes"].get<double>(), 1e-9);
  // The figures agree with what the mesh routes send.
  auto glb = c.Get("/v1/face?expression=happy&compression=none");
  ASSERT_TRUE(glb);
  EXPECT_EQ(glb->body.size(), f["glb_bytes"].get<size_t>());
  auto obj = c.Get("/v1/face?expression=happy&format=obj");
  ASSERT_TRUE(obj);
  EXPECT_EQ(obj->body.size(), f["obj_bytes"].get<size_t>());
  EXPECT_EQ(st["thesis"]["neutral_bytes"], 93000);
}

TEST(ServerRoutes, MeshRoutesInEveryFormat) {
  TestServer s;
  auto c = s.client();
  struct Case {
    std::string query;
    std::string content_type;
  } cases[] = {
      {"format=glb&compression=draco", "model/gltf-binary"},
      {"format=glb&compression=none", "model/gltf-binary"},
      {"format=gltf&compression=draco", "model/gltf+json"},
      {"format=gltf&compression=none", "model/gltf+json"},
      {"format=obj", "text/plain; charset=utf-8"},
      {"", "model/gltf-binary"},  // defaults: glb, Draco
  };
  for (const Case& k : cases) {
    auto r = c.Get("/v1/face?aus=AU12:0.8,L12:C&" + k.query);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << k.query << ": " << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), k.content_type) << k.query;
    EXPECT_EQ(r->get_header_value("Content-Length"), std::to_string(r->body.size()));
    EXPECT_EQ(r->get_header_value("X-Vertex-Count"), std::to_string(121 * 73));
    EXPECT_EQ(r->get_header_value("X-Triangle-Count"), std::to_string(120 * 72 * 2));
    EXPECT_EQ(r->get_header_value("Cache-Control"), "public, no-cache");
    EXPECT_TRUE(std::regex_match(r->get_header_value("ETag"), std::regex("\"[0-9a-f]{32}\"")));
  }
  // The defaults are glb + Draco: the same bytes as asking for them.
  auto a = c.Get("/v1/face?aus=AU12:0.8,L12:C");
  auto b = c.Get("/v1/face?aus=AU12:0.8,L12:C&format=glb&compression=draco");
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(a->body == b->body);
  EXPECT_EQ(a->get_header_value("ETag"), b->get_header_value("ETag"));
  Glb g = read_glb(a->body);
  EXPECT_EQ(g.json["extensionsRequired"], json::array({"KHR_draco_mesh_compression"}));

  // POST /v1/synthesize gives the very same bytes as GET /v1/face.
  auto p = c.Post("/v1/synthesize", R"({"aus": {"AU12": 0.8, "L12": "C"}})", "application/json");
  ASSERT_TRUE(p);
  ASSERT_EQ(p->status, 200) << p->body;
  EXPECT_TRUE(p->body == a->body);
  EXPECT_EQ(p->get_header_value("ETag"), a->get_header_value("ETag"));

  // The second model by id; expression AUs it lacks are skipped and named in a header.
  auto v = c.Get("/v1/face?model=six-patch&expression=happy&format=obj");
  ASSERT_TRUE(v);
  ASSERT_EQ(v->status, 200) << v->body;
  EXPECT_EQ(v->get_header_value("X-Model"), "six-patch");
  EXPECT_EQ(v->get_header_value("X-Skipped-Aus"), "AU6,AU12");
  EXPECT_EQ(v->body.rfind("# pdeface: model six-patch", 0), 0u);
}

TEST(ServerRoutes, MetricsCountRequestsCacheAndBytes) {
  TestServer s;
  auto c = s.client();
  ASSERT_TRUE(c.Get("/healthz"));
  ASSERT_TRUE(c.Get("/v1/face?aus=AU12:0.5"));
  ASSERT_TRUE(c.Get("/v1/face?aus=AU12:0.5"));
  ASSERT_TRUE(c.Get("/no/such/route"));
  // The logger (which feeds the metrics) runs after the reply is sent: wait for its lines.
  while (s.access_lines().size() < 4) std::this_thread::yield();
  auto r = c.Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  const std::string& m = r->body;
  EXPECT_NE(m.find("pdeface_http_requests_total{route=\"/healthz\",status=\"200\"} 1\n"), std::string::npos) << m;
  EXPECT_NE(m.find("pdeface_http_requests_total{route=\"/v1/face\",status=\"200\"} 2\n"), std::string::npos);
  EXPECT_NE(m.find("pdeface_http_requests_total{route=\"unmatched\",status=\"404\"} 1\n"), std::string::npos);
  EXPECT_NE(m.find("pdeface_http_request_duration_seconds_bucket{route=\"/v1/face\",le=\"+Inf\"} 2\n"),
            std::string::npos);
  EXPECT_NE(m.find("pdeface_http_request_duration_seconds_count{route=\"/v1/face\"} 2\n"), std::string::npos);
  EXPECT_NE(m.find("pdeface_cache_hits_total 1\n"), std::string::npos);
  EXPECT_NE(m.find("pdeface_cache_misses_total 1\n"), std::string::npos);
  EXPECT_NE(m.find("pdeface_http_response_body_bytes_total{route=\"/v1/face\"}"), std::string::npos);
  EXPECT_NE(m.find("\npdeface_allocator_trims_total "), std::string::npos);
  // Every non-comment line is "name{labels} value" or "name value".
  std::istringstream in(m);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    EXPECT_TRUE(std::regex_match(line, std::regex(R"([a-z_]+(\{[a-z_]+="[^"]*"(,[a-z_]+="[^"]*")*\})? [0-9.e+-]+)")))
        << line;
  }
}

TEST(ServerRoutes, IndexOpenApiAndStaticWebRoot) {
  const std::string root = std::string(PDEFACE_TEST_TMP) + "/web";
  const std::string secret = std::string(PDEFACE_TEST_TMP) + "/secret.txt";
  std::filesystem::create_directories(root);
  { std::ofstream(root + "/index.html") << "<!doctype html><title>pdeface</title>"; }
  { std::ofstream(root + "/app.js") << "console.log('pdeface');"; }
  { std::ofstream(secret) << "do not serve"; }

  {  // Without a web root: / is a JSON index, /openapi.yaml the document.
    TestServer::Config config;
    config.http.openapi_text = "openapi: 3.1.0\n";
    TestServer s(config);
    auto c = s.client();
    json index = check_json_route(c, "/", "/");
    EXPECT_EQ(index["service"], "pdeface");
    auto y = c.Get("/openapi.yaml");
    ASSERT_TRUE(y);
    EXPECT_EQ(y->status, 200);
    EXPECT_EQ(y->body, "openapi: 3.1.0\n");
  }
  TestServer::Config config;
  config.http.web_root = root;
  TestServer s(config);
  auto c = s.client();
  auto page = c.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->body, "<!doctype html><title>pdeface</title>");
  EXPECT_EQ(page->get_header_value("Content-Type"), "text/html");
  auto js = c.Get("/app.js");
  ASSERT_TRUE(js);
  EXPECT_EQ(js->status, 200);
  EXPECT_EQ(js->get_header_value("Content-Type"), "text/javascript");
  // Path traversal is refused (raw and percent-encoded) and answered in the error shape.
  for (const char* evil : {"/../secret.txt", "/%2e%2e/secret.txt", "/..%2fsecret.txt", "/a/../../secret.txt"}) {
    auto r = c.Get(evil);
    ASSERT_TRUE(r) << evil;
    EXPECT_EQ(r->status, 404) << evil;
    EXPECT_EQ(r->body.find("do not serve"), std::string::npos) << evil;
    EXPECT_TRUE(schema_errors(openapi()["components"]["schemas"]["Error"], json::parse(r->body)).empty()) << evil;
  }
  // The API still answers beside the static files.
  auto h = c.Get("/healthz");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
}

TEST(ServerRoutes, CorsByAllowList) {
  TestServer::Config config;
  config.http.cors_origins = {"http://allowed.example"};
  TestServer s(config);
  auto c = s.client();
  auto ok = c.Get("/v1/models", {{"Origin", "http://allowed.example"}});
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->get_header_value("Access-Control-Allow-Origin"), "http://allowed.example");
  EXPECT_NE(ok->get_header_value("Access-Control-Expose-Headers").find("ETag"), std::string::npos);
  EXPECT_EQ(ok->get_header_value("Vary"), "Origin, Accept-Encoding");
  EXPECT_EQ(ok->get_header_value("Timing-Allow-Origin"), "http://allowed.example");
  auto other = c.Get("/v1/models", {{"Origin", "http://evil.example"}});
  ASSERT_TRUE(other);
  EXPECT_EQ(other->status, 200);
  EXPECT_FALSE(other->has_header("Access-Control-Allow-Origin"));

  auto preflight = c.Options("/v1/synthesize", {{"Origin", "http://allowed.example"},
                                                 {"Access-Control-Request-Method", "POST"}});
  ASSERT_TRUE(preflight);
  EXPECT_EQ(preflight->status, 204);
  EXPECT_EQ(preflight->get_header_value("Access-Control-Allow-Origin"), "http://allowed.example");
  EXPECT_NE(preflight->get_header_value("Access-Control-Allow-Methods").find("POST"), std::string::npos);
  EXPECT_NE(preflight->get_header_value("Access-Control-Allow-Headers").find("Content-Type"), std::string::npos);
  auto refused = c.Options("/v1/synthesize", {{"Origin", "http://evil.example"},
                                              {"Access-Control-Request-Method", "POST"}});
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 403);
  EXPECT_EQ(json::parse(refused->body)["error"]["code"], "cors_origin_not_allowed");
}

TEST(ServerRoutes, AccessLogIsCombinedLogFormat) {
  TestServer s;
  auto c = s.client();
  ASSERT_TRUE(c.Get("/v1/face?aus=AU12:0.5", {{"User-Agent", "pdeface-test \"quoted\""}, {"Referer", "http://r.example/"}}));
  while (s.access_lines().empty()) std::this_thread::yield();
  const std::string line = s.access_lines().back();
  const std::regex combined(
      R"(^127\.0\.0\.1 - - \[\d{2}/[A-Z][a-z]{2}/\d{4}:\d{2}:\d{2}:\d{2} \+0000\] "GET /v1/face\?aus=AU12:0\.5 HTTP/1\.1" 200 \d+ "http://r\.example/" "pdeface-test \\x22quoted\\x22"$)");
  EXPECT_TRUE(std::regex_match(line, combined)) << line;
}

}  // namespace
}  // namespace pdeface::server::testing
