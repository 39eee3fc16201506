// Security of the HTTP surface: loopback by default, the static web root refuses path
// traversal in every encoding, CORS by allow-list, and no request makes the server allocate
// past its documented caps (body limit, resolution caps, reply-cache bytes).
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "net_util.h"
#include "server/http_server.h"
#include "server_test_support.h"

namespace pdeface::server::testing {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr const char* kSecret = "TOP-SECRET-6f1d";

TEST(Security, BindsLoopbackUnlessTold) {
  EXPECT_EQ(ServerOptions{}.bind, "127.0.0.1");
  hardening::ServerProcess p({PDEFACE_SERVER_BINARY, "--port", "0", "--web-root", ""});
  ASSERT_TRUE(p.wait_for_log("listening on http://127.0.0.1:")) << p.log();
}

class StaticRoot : public ::testing::Test {
 protected:
  void SetUp() override {
    // One directory per test: ctest runs the tests of this fixture in parallel, and a
    // shared one would be removed by one test's SetUp under the other's server.
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    scratch_ = fs::path(PDEFACE_TEST_TMP) / (std::string("traversal-") + info->name());
    fs::remove_all(scratch_);
    base_ = scratch_ / "root";
    fs::create_directories(base_ / "web" / "sub");
    std::ofstream(base_ / "web" / "index.html") << "<h1>pdeface</h1>";
    std::ofstream(base_ / "web" / "sub" / "page.html") << "<p>sub</p>";
    // Beside the web root, and one level further up: what traversal would reach.
    std::ofstream(base_ / "secret.txt") << kSecret;
    std::ofstream(base_ / "web" / ".." / ".." / "secret.txt") << kSecret;
    TestServer::Config config;
    config.http.web_root = (base_ / "web").string();
    server_ = std::make_unique<TestServer>(config);
  }
  fs::path scratch_;
  fs::path base_;
  std::unique_ptr<TestServer> server_;
};

TEST_F(StaticRoot, ServesFilesInsideTheRoot) {
  auto r = raw_request(server_->port(), get_request("/index.html"));
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.body, "<h1>pdeface</h1>");
  EXPECT_EQ(raw_request(server_->port(), get_request("/sub/page.html")).status, 200);
}

TEST_F(StaticRoot, RefusesTraversalInEveryEncoding) {
  const std::vector<std::string> targets = {
      "/../secret.txt",
      "/sub/../../secret.txt",
      "/%2e%2e/secret.txt",
      "/%2E%2E/secret.txt",
      "/..%2fsecret.txt",
      "/..%2Fsecret.txt",
      "/%2e%2e%2fsecret.txt",
      "/sub/%2e%2e/%2e%2e/secret.txt",
      "/%2e%2e%5csecret.txt",
      "/..%5csecret.txt",
      "/..\\secret.txt",
      "/sub\\..\\..\\secret.txt",
      "/%252e%252e/secret.txt",
      "/%252e%252e%252fsecret.txt",
      "/..%252fsecret.txt",
      "/%c0%ae%c0%ae/secret.txt",
      "/.%2e/secret.txt",
      "/%2e./secret.txt",
      "/./../secret.txt",
      "//../secret.txt",
      "/sub/./../../secret.txt",
      "/%2e%2e/%2e%2e/secret.txt",
      "/..%00/secret.txt",
      "/%00../secret.txt",
      "/sub/..;/../secret.txt",
  };
  for (const std::string& t : targets) {
    SCOPED_TRACE(t);
    const auto r = raw_request(server_->port(), get_request(t));
    EXPECT_NE(r.status, 200);
    EXPECT_TRUE(r.status == 400 || r.status == 403 || r.status == 404) << r.status;
    EXPECT_EQ(r.body.find(kSecret), std::string::npos);
  }
}

TEST(Security, CorsOnlyForAllowedOrigins) {
  TestServer::Config config;
  config.http.cors_origins = {"https://avatars.example"};
  TestServer server(config);
  auto ok = raw_request(server.port(), get_request("/healthz", "Origin: https://avatars.example\r\n"));
  EXPECT_EQ(ok.status, 200);
  EXPECT_EQ(ok.headers["access-control-allow-origin"], "https://avatars.example");
  auto other = raw_request(server.port(), get_request("/healthz", "Origin: https://evil.example\r\n"));
  EXPECT_EQ(other.status, 200);
  EXPECT_EQ(other.headers.count("access-control-allow-origin"), 0u);
  auto preflight = raw_request(server.port(), "OPTIONS /v1/synthesize HTTP/1.1\r\nHost: x\r\nOrigin: https://evil.example\r\n"
                                              "Access-Control-Request-Method: POST\r\n\r\n");
  EXPECT_EQ(preflight.status, 403);
  EXPECT_EQ(preflight.headers.count("access-control-allow-origin"), 0u);
  // No allow-list: no origin is allowed.
  TestServer closed;
  auto none = raw_request(closed.port(), get_request("/healthz", "Origin: https://avatars.example\r\n"));
  EXPECT_EQ(none.headers.count("access-control-allow-origin"), 0u);
}

TEST(Caps, BodiesOverTheLimitAreRefusedBeforeTheyArrive) {
  TestServer server;
  const size_t limit = ServerOptions{}.max_body_bytes;
  // Claims 1 TB and sends a little: nothing is buffered (httplib discards what arrives up to
  // the read timeout), and the reply is 413 or, at worst, a closed connection.
  const int fd = hardening::connect_loopback(server.port());
  ASSERT_GE(fd, 0);
  ASSERT_TRUE(hardening::send_all(fd, "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                                      "Content-Length: 1000000000000\r\n\r\n" + std::string(limit * 4, ' ')));
  ::shutdown(fd, SHUT_WR);
  const auto huge = hardening::read_reply(fd, 30s);
  ::close(fd);
  EXPECT_TRUE(huge.status == 413 || huge.status == 0) << huge.status;
  // One byte over.
  const std::string body(limit + 1, ' ');
  auto over = raw_request(server.port(), "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                                         "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body);
  EXPECT_EQ(over.status, 413);
  EXPECT_EQ(nlohmann::json::parse(over.body)["error"]["field"], "body");
  // Chunked, over the limit in total.
  std::string chunked = "POST /v1/synthesize HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                        "Transfer-Encoding: chunked\r\n\r\n";
  for (size_t sent = 0; sent <= limit; sent += 4096) chunked += "1000\r\n" + std::string(4096, ' ') + "\r\n";
  chunked += "0\r\n\r\n";
  auto chunks = raw_request(server.port(), chunked);
  EXPECT_TRUE(chunks.status == 413 || chunks.status == 400) << chunks.status;  // httplib: 400 for chunked
  // Still serving.
  EXPECT_EQ(raw_request(server.port(), get_request("/healthz")).status, 200);
}

TEST(Caps, ResolutionsAndListsOverTheCapsAre400) {
  TestServer server;
  auto c = server.client();
  for (const char* q : {"/v1/face?u_per_patch=65", "/v1/face?v_samples=513", "/v1/face?u_per_patch=0",
                        "/v1/face?v_samples=2", "/v1/face?u_per_patch=2147483648", "/v1/face?v_samples=-1"}) {
    SCOPED_TRACE(q);
    auto r = c.Get(q);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400);
  }
  nlohmann::json aus = nlohmann::json::object();
  for (int i = 0; i < 200; ++i) aus["X" + std::to_string(i)] = 0.1;
  auto many = c.Post("/v1/synthesize", nlohmann::json{{"aus", aus}}.dump(), "application/json");
  ASSERT_TRUE(many);
  EXPECT_EQ(many->status, 400);
  // A very long request line is refused, not buffered without bound.
  auto long_uri = raw_request(server.port(), get_request("/v1/face?aus=" + std::string(100000, 'A')));
  EXPECT_GE(long_uri.status, 400);
  EXPECT_EQ(raw_request(server.port(), get_request("/healthz")).status, 200);
}

TEST(Caps, ReplyCacheStaysWithinItsBytes) {
  TestServer::Config config;
  config.service.reply_cache_bytes = 256u << 10;
  TestServer server(config);
  auto c = server.client();
  for (int i = 0; i < 40; ++i) {
    // Draco glb replies of some tens of KB each: forty of them overflow 256 KiB.
    const std::string q = "/v1/face?aus=AU12:" + std::to_string(0.01 * (i + 1)) + "&format=glb&compression=draco";
    auto r = c.Get(q);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200);
    const CacheStats s = server.service()->cache_stats();
    EXPECT_LE(s.bytes, s.capacity_bytes);
  }
  EXPECT_GT(server.service()->cache_stats().evictions, 0u);
}

}  // namespace
}  // namespace pdeface::server::testing
