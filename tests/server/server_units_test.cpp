// The pieces without a socket: request parsing, the LRU cache, ETag matching, the YAML
// reader the schema tests rely on.
#include <sys/select.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <spdlog/logger.h>

#include "server/access_log.h"
#include "server/lru_cache.h"
#include "server/routes.h"
#include "core/request/wire_values.h"
#include "server/synthesis_request.h"
#include "server_test_support.h"

namespace pdeface::server::testing {
namespace {

TEST(ServerUnits, QueryAndJsonFormsParseToTheSameRequest) {
  auto q = parse_synthesis_query({{"aus", "AU12:0.8,L6:0.4,AU4:C,AU1"},
                                  {"expression", "happy:0.6"},
                                  {"format", "gltf"},
                                  {"compression", "none"},
                                  {"u_per_patch", "5"},
                                  {"v_samples", "31"},
                                  {"draco_speed", "3"}});
  ASSERT_TRUE(q.has_value()) << q.status().to_string();
  auto j = parse_synthesis_json(R"({"aus": {"AU12": 0.8, "L6": 0.4, "AU4": "C", "AU1": 1},
      "expression": "happy", "expression_weight": 0.6, "format": "gltf", "compression": "none",
      "resolution": {"u_per_patch": 5, "v_samples": 31}, "draco": {"speed": 3}})");
  ASSERT_TRUE(j.has_value()) << j.status().to_string();
  for (const SynthesisRequest* r : {&*q, &*j}) {
    ASSERT_EQ(r->face.aus.size(), 4u);
    // In the order written (the first bad one is the one reported).
    const char* names[] = {"AU12", "L6", "AU4", "AU1"};
    const double weights[] = {0.8, 0.4, 0.6, 1.0};
    for (size_t i = 0; i < 4; ++i) {
      EXPECT_EQ(r->face.aus[i].first, names[i]);
      EXPECT_NEAR(r->face.aus[i].second, weights[i], 1e-12);
    }
    EXPECT_EQ(r->face.expression, "happy");
    EXPECT_DOUBLE_EQ(r->face.expression_weight, 0.6);
    EXPECT_EQ(r->format, MeshFormat::kGltf);
    EXPECT_FALSE(r->draco);
    ASSERT_TRUE(r->resolution.has_value());
    EXPECT_EQ(r->resolution->u_per_patch, 5);
    EXPECT_EQ(r->resolution->v_samples, 31);
    EXPECT_EQ(r->draco_options.speed, 3);
  }
  auto d = parse_synthesis_json("{}");
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->format, MeshFormat::kGlb);
  EXPECT_TRUE(d->draco);
  EXPECT_FALSE(d->resolution.has_value());
}

TEST(ServerUnits, WeightsAreFiniteDecimalsOrIntensityLetters) {
  EXPECT_DOUBLE_EQ(*parse_weight("0.25", "f"), 0.25);
  EXPECT_DOUBLE_EQ(*parse_weight("1e-1", "f"), 0.1);
  EXPECT_DOUBLE_EQ(*parse_weight("E", "f"), 1.0);
  EXPECT_DOUBLE_EQ(*parse_weight("a", "f"), 0.2);
  for (const char* bad : {"", "nan", "inf", "-inf", "1e999", "0x1", " 1", "1 ", "F", "AB", "1,5"}) {
    auto w = parse_weight(bad, "aus.AU1");
    EXPECT_FALSE(w.has_value()) << bad;
    if (!w) {
      EXPECT_EQ(w.status().field(), "aus.AU1");
    }
  }
}

TEST(ServerUnits, JsonParserSurvivesEveryTruncatedPrefix) {
  const std::string body = R"({"model": "analytic-head", "aus": {"AU12": 0.8, "L12": "C"}, "expression": "happy",
      "expression_weight": 0.5, "resolution": {"u_per_patch": 4, "v_samples": 21}, "format": "obj",
      "compression": "none", "draco": {"position_bits": 12}})";
  ASSERT_TRUE(parse_synthesis_json(body).has_value());
  for (size_t n = 0; n < body.size(); ++n) {
    auto r = parse_synthesis_json(body.substr(0, n));
    EXPECT_FALSE(r.has_value()) << n;
  }
}

// What a reader of the access log's file sees: whole lines only, once the buffer would
// overflow, on flush, and on destruction; a line longer than the buffer goes out alone.
TEST(ServerUnits, BufferedLineSinkWritesWholeLines) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  auto drain = [&] {
    std::string out;
    char buf[4096];
    for (;;) {
      // Non-blocking read of what is in the pipe now.
      fd_set set;
      FD_ZERO(&set);
      FD_SET(fds[0], &set);
      timeval zero{0, 0};
      if (select(fds[0] + 1, &set, nullptr, nullptr, &zero) <= 0) return out;
      const ssize_t n = read(fds[0], buf, sizeof buf);
      if (n <= 0) return out;
      out.append(buf, size_t(n));
    }
  };
  {
    auto sink = std::make_shared<BufferedLineSink>(fds[1], 100);
    spdlog::logger log("test", sink);
    log.set_pattern("%v");
    const std::string line29(28, 'a');  // 29 bytes with the newline
    for (int i = 0; i < 3; ++i) log.info(line29);
    EXPECT_EQ(drain(), "");  // 87 bytes buffered
    log.info(line29);        // would make 116: the three whole lines go first
    EXPECT_EQ(drain(), line29 + "\n" + line29 + "\n" + line29 + "\n");
    log.flush();
    EXPECT_EQ(drain(), line29 + "\n");
    log.info("short");
    const std::string long_line(150, 'b');
    log.info(long_line);  // over the buffer: "short" first, then the long line alone
    EXPECT_EQ(drain(), "short\n" + long_line + "\n");
    log.info("last");
    EXPECT_EQ(drain(), "");
  }
  EXPECT_EQ(drain(), "last\n");  // the sink flushed on destruction
  close(fds[0]);
  close(fds[1]);
}

TEST(ServerUnits, LruCacheEvictsLeastRecentlyUsedWithinItsBytes) {
  LruCache<std::string> cache(100);
  auto v = std::make_shared<const std::string>("x");
  cache.put("a", v, 39);  // 40 with the key
  cache.put("b", v, 39);
  EXPECT_TRUE(cache.get("a"));  // a is now the most recent
  cache.put("c", v, 39);        // evicts b
  EXPECT_TRUE(cache.get("a"));
  EXPECT_FALSE(cache.get("b"));
  EXPECT_TRUE(cache.get("c"));
  EXPECT_EQ(cache.used_bytes(), 80u);
  cache.put("huge", v, 1000);  // larger than the budget: not stored, nothing evicted
  EXPECT_FALSE(cache.get("huge"));
  EXPECT_EQ(cache.size(), 2u);
  LruCache<std::string> off(0);
  off.put("a", v, 1);
  EXPECT_FALSE(off.get("a"));
}

TEST(ServerUnits, EtagMatching) {
  const std::string e = "\"abc\"";
  EXPECT_TRUE(etag_matches("\"abc\"", e));
  EXPECT_TRUE(etag_matches("W/\"abc\"", e));
  EXPECT_TRUE(etag_matches("\"x\", \"abc\"", e));
  EXPECT_TRUE(etag_matches("*", e));
  EXPECT_FALSE(etag_matches("", e));
  EXPECT_FALSE(etag_matches("\"abcd\"", e));
  EXPECT_FALSE(etag_matches("abc", e));
  EXPECT_FALSE(etag_matches("\"ab", e));
}

TEST(ServerUnits, YamlReader) {
  auto j = parse_yaml(
      "a: 1\nb:\n  c: 'x: y'  # comment\n  d: [p, 'q', 3]\nlist:\n  - name: n\n    in: path\n  - plain\n"
      "'200':\n  e: true\nf: 'null'\ng: null\n");
  EXPECT_EQ(j["a"], 1);
  EXPECT_EQ(j["b"]["c"], "x: y");
  EXPECT_EQ(j["b"]["d"], nlohmann::json::array({"p", "q", 3}));
  EXPECT_EQ(j["list"][0]["name"], "n");
  EXPECT_EQ(j["list"][0]["in"], "path");
  EXPECT_EQ(j["list"][1], "plain");
  EXPECT_EQ(j["200"]["e"], true);
  EXPECT_EQ(j["f"], "null");
  EXPECT_TRUE(j["g"].is_null());
  EXPECT_EQ(openapi()["openapi"], "3.1.0");
  EXPECT_TRUE(openapi()["components"]["schemas"].contains("Error"));
}

// The schema check (python3-jsonschema) passes a good Error body and names what is wrong in a
// bad one: the checks of the replies can fail.
TEST(ServerUnits, SchemaCheckFindsWhatIsWrong) {
  const nlohmann::json& error = openapi()["components"]["schemas"]["Error"];
  const auto good = nlohmann::json::parse(R"({"error": {"code": "bad_request", "message": "m", "field": null}})");
  EXPECT_TRUE(schema_errors(error, good).empty());
  auto wrong_type = good;
  wrong_type["error"]["message"] = 3;
  const auto errors = schema_errors(error, wrong_type);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("error/message"), std::string::npos) << errors[0];
  EXPECT_FALSE(schema_errors(error, nlohmann::json::object()).empty());
  EXPECT_FALSE(schema_errors(error, nlohmann::json::array()).empty());
  // A $ref inside the schema is resolved into proto/openapi.yaml.
  const auto ref = nlohmann::json{{"$ref", "#/components/schemas/Error"}};
  EXPECT_TRUE(schema_errors(ref, good).empty());
  EXPECT_FALSE(schema_errors(ref, wrong_type).empty());
}

}  // namespace
}  // namespace pdeface::server::testing
