// Bad input never takes the service down and never yields a mesh: every case below gets a
// 4xx in the one JSON error shape naming the field, and the server keeps serving.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "server/http_errors.h"
#include "server_test_support.h"

namespace pdeface::server::testing {
namespace {

using json = nlohmann::json;

struct Expect {
  int status;
  std::string code;
  json field;  // string or null
};

void expect_error(const httplib::Result& r, const Expect& e, const std::string& what) {
  ASSERT_TRUE(r) << what;
  EXPECT_EQ(r->status, e.status) << what << ": " << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json") << what;
  EXPECT_FALSE(r->has_header("ETag")) << what;
  EXPECT_FALSE(r->has_header("X-Vertex-Count")) << what;
  json body = json::parse(r->body, nullptr, false);
  ASSERT_FALSE(body.is_discarded()) << what << ": " << r->body;
  for (const std::string& err : schema_errors(openapi()["components"]["schemas"]["Error"], body)) {
    ADD_FAILURE() << what << ": " << err;
  }
  EXPECT_EQ(body["error"]["code"], e.code) << what << ": " << r->body;
  EXPECT_EQ(body["error"]["field"], e.field) << what << ": " << r->body;
  EXPECT_FALSE(body["error"]["message"].get<std::string>().empty());
}

TEST(ServerErrors, BadJsonBodies) {
  TestServer s;
  auto c = s.client();
  const std::pair<std::string, Expect> cases[] = {
      {R"({"aus": {"AU99": 0.5}})", {404, "not_found", "aus.AU99"}},
      {R"({"aus": {"XYZ": 0.5}})", {400, "invalid_argument", "aus.XYZ"}},
      {R"({"aus": {"AU12": 1.5}})", {400, "out_of_range", "aus.AU12"}},
      {R"({"aus": {"AU12": -0.1}})", {400, "out_of_range", "aus.AU12"}},
      {R"({"aus": {"AU12": "F"}})", {400, "invalid_argument", "aus.AU12"}},
      {R"({"aus": {"AU12": "0.5"}})", {400, "invalid_argument", "aus.AU12"}},
      {R"({"aus": {"AU12": null}})", {400, "invalid_argument", "aus.AU12"}},
      {R"({"aus": {"AU12": 1e999}})", {400, "invalid_argument", "body"}},  // not JSON (no infinities in JSON)
      {R"({"aus": [1, 2]})", {400, "invalid_argument", "aus"}},
      {R"({"model": "nope"})", {404, "not_found", "model"}},
      {R"({"model": 7})", {400, "invalid_argument", "model"}},
      {R"({"expression": "ecstatic"})", {404, "not_found", "expression"}},
      {R"({"expression": "happy", "expression_weight": 2})", {400, "out_of_range", "expression_weight"}},
      {R"({"resolution": {"u_per_patch": 65}})", {400, "out_of_range", "resolution.u_per_patch"}},
      {R"({"resolution": {"v_samples": 513}})", {400, "out_of_range", "resolution.v_samples"}},
      {R"({"resolution": {"v_samples": 2}})", {400, "out_of_range", "resolution.v_samples"}},
      {R"({"resolution": {"u_per_patch": 12.5}})", {400, "invalid_argument", "resolution.u_per_patch"}},
      {R"({"resolution": {"u_per_patch": 99999999999}})", {400, "out_of_range", "resolution.u_per_patch"}},
      {R"({"resolution": {"w": 3}})", {400, "invalid_argument", "resolution.w"}},
      {R"({"format": "stl"})", {400, "invalid_argument", "format"}},
      {R"({"compression": "zip"})", {400, "invalid_argument", "compression"}},
      {R"({"format": "obj", "compression": "draco"})", {400, "invalid_argument", "compression"}},
      {R"({"draco": {"position_bits": 21}})", {400, "out_of_range", "draco.position_bits"}},
      {R"({"draco": {"speed": 11}})", {400, "out_of_range", "draco.speed"}},
      {R"({"draco": {"normal_prediction": "parallelogram"}})", {400, "invalid_argument", "draco.normal_prediction"}},
      {R"({"draco": {"normal_prediction": 1}})", {400, "invalid_argument", "draco.normal_prediction"}},
      {R"({"draco": {"level": 3}})", {400, "invalid_argument", "draco.level"}},
      {R"({"colour": "red"})", {400, "invalid_argument", "colour"}},
      {R"({"aus": {"AU12": 0.5})", {400, "invalid_argument", "body"}},
      {R"([1, 2, 3])", {400, "invalid_argument", "body"}},
      {"", {400, "invalid_argument", "body"}},
      {"\xff\xfe not utf-8", {400, "invalid_argument", "body"}},
  };
  for (const auto& [body, e] : cases) {
    expect_error(c.Post("/v1/synthesize", body, "application/json"), e, body);
  }
  // Bad Draco options do not matter when nothing is compressed... but are still checked by
  // type; in range they are accepted.
  auto ok = c.Post("/v1/synthesize", R"({"compression": "none", "draco": {"speed": 3}})", "application/json");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
}

TEST(ServerErrors, ResolutionOverTheCap) {
  TestServer s;
  auto c = s.client();
  expect_error(c.Get("/v1/face?u_per_patch=65&v_samples=512"), {400, "out_of_range", "resolution.u_per_patch"},
               "u 65");
  expect_error(c.Get("/v1/face?u_per_patch=0"), {400, "out_of_range", "resolution.u_per_patch"}, "u 0");
}

TEST(ServerErrors, BadQueries) {
  TestServer s;
  auto c = s.client();
  const std::pair<std::string, Expect> cases[] = {
      {"aus=AU99:0.5", {404, "not_found", "aus.AU99"}},
      {"aus=AU12:nan", {400, "invalid_argument", "aus.AU12"}},
      {"aus=AU12:inf", {400, "invalid_argument", "aus.AU12"}},
      {"aus=AU12:1e400", {400, "invalid_argument", "aus.AU12"}},
      {"aus=AU12:0x1", {400, "invalid_argument", "aus.AU12"}},  // decimal only
      {"aus=AU12:%201", {400, "invalid_argument", "aus.AU12"}},
      {"aus=AU12:2", {400, "out_of_range", "aus.AU12"}},
      {"aus=AU12:0.5abc", {400, "invalid_argument", "aus.AU12"}},
      {"aus=AU12:", {400, "invalid_argument", "aus.AU12"}},
      {"aus=AU12:0.5,,AU4:0.2", {400, "invalid_argument", "aus"}},
      {"aus=AU12:0.5&aus=AU4:0.2", {400, "invalid_argument", "aus"}},
      {"aus=:0.5", {400, "invalid_argument", "aus."}},
      {"expression=ecstatic", {404, "not_found", "expression"}},
      {"expression=happy:1.5", {400, "out_of_range", "expression_weight"}},
      {"expression=happy:0.5&expression_weight=0.5", {400, "invalid_argument", "expression_weight"}},
      {"model=nope", {404, "not_found", "model"}},
      {"format=fbx", {400, "invalid_argument", "format"}},
      {"compression=lzma", {400, "invalid_argument", "compression"}},
      {"u_per_patch=abc", {400, "invalid_argument", "resolution.u_per_patch"}},
      {"v_samples=100000", {400, "out_of_range", "resolution.v_samples"}},
      {"v_samples=-3", {400, "out_of_range", "resolution.v_samples"}},
      {"draco_position_bits=0", {400, "out_of_range", "draco.position_bits"}},
      {"draco_speed=fast", {400, "invalid_argument", "draco.speed"}},
      {"draco_normal_prediction=Geometric", {400, "invalid_argument", "draco.normal_prediction"}},
      {"formt=obj", {400, "invalid_argument", "formt"}},
  };
  for (const auto& [query, e] : cases) expect_error(c.Get("/v1/face?" + query), e, query);
}

// The CLI's test (tests/cli_test.sh) reads the same cases: one weight grammar for both.
TEST(ServerErrors, WeightGrammarSharedWithTheCli) {
  std::ifstream in(PDEFACE_WEIGHT_CASES);
  ASSERT_TRUE(in) << PDEFACE_WEIGHT_CASES;
  TestServer s;
  auto c = s.client();
  int accepted = 0, refused = 0;
  for (std::string line; std::getline(in, line);) {
    const size_t tab = line.find('\t');
    if (line.empty() || line[0] == '#' || tab == std::string::npos) continue;
    const std::string verdict = line.substr(0, tab), weight = line.substr(tab + 1);
    std::string encoded;
    for (unsigned char ch : weight) {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", ch);
      encoded += std::isalnum(ch) || ch == '.' || ch == '-' ? std::string(1, char(ch)) : std::string(buf);
    }
    auto r = c.Get("/v1/face?format=obj&u_per_patch=1&v_samples=3&aus=AU12:" + encoded);
    ASSERT_TRUE(r) << weight;
    if (verdict == "accept") {
      EXPECT_EQ(r->status, 200) << "'" << weight << "': " << r->body;
      ++accepted;
    } else {
      ASSERT_EQ(verdict, "reject") << line;
      EXPECT_EQ(r->status, 400) << "'" << weight << "'";
      const json body = json::parse(r->body, nullptr, false);
      EXPECT_TRUE(body.is_object() && body.contains("error") && body["error"].value("field", "") == "aus.AU12")
          << "'" << weight << "': " << r->body;
      ++refused;
    }
  }
  EXPECT_GT(accepted, 5);
  EXPECT_GT(refused, 5);
}

// The names listed after "(expected " or "(it has " in an error message.
std::vector<std::string> listed(const httplib::Result& r, const std::string& intro) {
  std::vector<std::string> out;
  if (!r) return out;
  const std::string message = json::parse(r->body)["error"]["message"];
  const size_t start = message.find(intro);
  if (start == std::string::npos) return out;
  const size_t end = message.find(')', start);
  std::string list = message.substr(start + intro.size(), end - start - intro.size());
  for (size_t at = 0; at <= list.size();) {
    const size_t comma = std::min(list.find(", ", at), list.size());
    out.push_back(list.substr(at, comma - at));
    at = comma + 2;
  }
  return out;
}

// A mistyped name gets an error listing the names that would be taken, and each one listed is
// taken: the lists cannot drift from the parsers.
TEST(ServerErrors, UnknownNamesListWhatIsExpected) {
  TestServer s;
  auto c = s.client();
  const auto params = listed(c.Get("/v1/face?formt=obj"), "(expected ");
  ASSERT_GE(params.size(), 13u);
  for (const std::string& p : params) {
    auto r = c.Get("/v1/face?" + p + "=%01");  // a bad value: the error names the value's field
    ASSERT_TRUE(r) << p;
    EXPECT_EQ(json::parse(r->body)["error"]["message"].get<std::string>().find("unknown query parameter"),
              std::string::npos)
        << p << ": " << r->body;
  }
  const auto keys = listed(c.Post("/v1/synthesize", R"({"colour": 1})", "application/json"), "(expected ");
  ASSERT_GE(keys.size(), 8u);
  for (const std::string& k : keys) {
    auto r = c.Post("/v1/synthesize", json{{k, json::array({1})}}.dump(), "application/json");
    ASSERT_TRUE(r) << k;
    EXPECT_EQ(json::parse(r->body)["error"]["message"].get<std::string>().find("unknown key"), std::string::npos)
        << k << ": " << r->body;
  }
  const auto rig_params = listed(c.Get("/v1/rig?colour=red"), "(expected ");
  ASSERT_GE(rig_params.size(), 8u);
  for (const std::string& p : rig_params) {
    auto r = c.Get("/v1/rig?" + p + "=%01");
    ASSERT_TRUE(r) << p;
    EXPECT_EQ(r->body.find("unknown query parameter"), std::string::npos) << p << ": " << r->body;
  }
  const auto animate_keys =
      listed(c.Post("/v1/animate", R"({"preset": "thesis", "loop": true})", "application/json"), "(expected ");
  ASSERT_GE(animate_keys.size(), 4u);
  for (const std::string& k : animate_keys) {
    auto r = c.Post("/v1/animate", json{{k, json::array({1})}}.dump(), "application/json");
    ASSERT_TRUE(r) << k;
    EXPECT_EQ(r->body.find("unknown key"), std::string::npos) << k << ": " << r->body;
  }
  const auto expressions = listed(c.Get("/v1/face?expression=ecstatic"), "(expected ");
  ASSERT_GE(expressions.size(), 11u);
  for (const std::string& e : expressions) {
    auto r = c.Get("/v1/face?format=obj&u_per_patch=4&v_samples=8&expression=" + e);
    ASSERT_TRUE(r) << e;
    EXPECT_EQ(r->status, 200) << e << ": " << r->body;
  }
  // The AUs listed are the model's, in its order.
  const auto aus = listed(c.Get("/v1/face?aus=AU99:1"), "(it has ");
  json expected = json::array();
  const json model = json::parse(c.Get("/v1/models/analytic-head")->body);
  for (const auto& au : model["aus"]) expected.push_back(au["name"]);
  EXPECT_EQ(json(aus), expected);
  EXPECT_FALSE(aus.empty());
}

TEST(ServerErrors, BodyOverTheLimitAndUnknownRoutes) {
  TestServer s;
  auto c = s.client();
  std::string big = R"({"aus": {"AU12": 0.5}, "expression": ")" + std::string(70000, 'x') + "\"}";
  expect_error(c.Post("/v1/synthesize", big, "application/json"), {413, "payload_too_large", "body"}, "70 kB body");
  // Exactly at the limit is read (and then judged on its content).
  std::string at_limit = R"({"model": "analytic-head"})";
  at_limit += std::string(65536 - at_limit.size(), ' ');
  auto r = c.Post("/v1/synthesize", at_limit, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);

  expect_error(c.Get("/v2/face"), {404, "route_not_found", nullptr}, "GET /v2/face");
  expect_error(c.Get("/v1/models/"), {404, "route_not_found", nullptr}, "GET /v1/models/");
  // A known path with a method it does not take: 405, with the methods it does take.
  const std::pair<httplib::Result, std::string> wrong_method[] = {
      {c.Post("/v1/face", "{}", "application/json"), "GET, HEAD, OPTIONS"},
      {c.Delete("/v1/models"), "GET, HEAD, OPTIONS"},
      {c.Put("/v1/models/analytic-head", "{}", "application/json"), "GET, HEAD, OPTIONS"},
      {c.Get("/v1/synthesize"), "POST, OPTIONS"},
  };
  for (const auto& [reply, allow] : wrong_method) {
    expect_error(reply, {405, "method_not_allowed", "method"}, allow);
    EXPECT_EQ(reply->get_header_value("Allow"), allow);
  }
  expect_error(c.Post("/v2/face", "{}", "application/json"), {404, "route_not_found", nullptr}, "POST /v2/face");
  // Still serving.
  auto h = c.Get("/healthz");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
}

TEST(ServerErrors, InternalFaultIs500InTheShapeAndLogged) {
  TestServer::Config config;
  config.extra_routes.push_back({"GET", "/test/throw", "/test/throw", false,
                                 [](const RouteContext&, const httplib::Request&, httplib::Response&) {
                                   throw std::runtime_error("boom in a handler");
                                 }});
  config.extra_routes.push_back({"GET", "/test/throw-int", "/test/throw-int", false,
                                 [](const RouteContext&, const httplib::Request&, httplib::Response&) { throw 42; }});
  TestServer s(config);
  auto c = s.client();
  expect_error(c.Get("/test/throw"), {500, "internal", nullptr}, "throw");
  expect_error(c.Get("/test/throw-int"), {500, "internal", nullptr}, "throw int");
  EXPECT_NE(s.app_log().find("boom in a handler"), std::string::npos) << s.app_log();
  auto r = c.Get("/test/throw");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["error"]["message"], "internal error (logged)");  // no internals leak
  auto h = c.Get("/healthz");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
}

TEST(ServerErrors, MalformedHttpGetsTheShapeToo) {
  TestServer s;
  httplib::Client c = s.client();
  auto r = c.Get("/v1/face?aus=AU12:0.5&u_per_patch=" + std::string(9000, '1'));  // URI over httplib's 8 KiB
  ASSERT_TRUE(r);
  EXPECT_GE(r->status, 400);
  EXPECT_LT(r->status, 500);
  json body = json::parse(r->body, nullptr, false);
  ASSERT_FALSE(body.is_discarded()) << r->body;
  EXPECT_TRUE(schema_errors(openapi()["components"]["schemas"]["Error"], body).empty()) << r->body;
}

TEST(ServerErrors, StatusCodeMappingIsOnePlace) {
  EXPECT_EQ(http_status(StatusCode::kInvalidArgument), 400);
  EXPECT_EQ(http_status(StatusCode::kOutOfRange), 400);
  EXPECT_EQ(http_status(StatusCode::kNotFound), 404);
  EXPECT_EQ(http_status(StatusCode::kDataLoss), 500);
  EXPECT_EQ(http_status(StatusCode::kIoError), 500);
  EXPECT_EQ(http_status(StatusCode::kInternal), 500);
  EXPECT_EQ(json::parse(error_body(not_found("x", "aus.AU9"))),
            json::parse(R"({"error": {"code": "not_found", "message": "x", "field": "aus.AU9"}})"));
  EXPECT_TRUE(json::parse(error_body("internal", "y", ""))["error"]["field"].is_null());
}

}  // namespace
}  // namespace pdeface::server::testing
