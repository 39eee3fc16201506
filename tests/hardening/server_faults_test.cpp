// Faults, with the real pdeface-server binary: a corrupt or truncated model at start-up is
// fatal with a clear message; SIGHUP and POST /admin/reload swap the models whole or keep the
// old ones; requests in flight during a reload all succeed; SIGTERM then exits 0.
#include <signal.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"
#include "net_util.h"
#include "server/http.h"
#include "server/model_reload.h"
#include "server_test_support.h"

namespace pdeface::hardening {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

std::string tmp_path(const std::string& name) {
  fs::create_directories(PDEFACE_TEST_TMP);
  return std::string(PDEFACE_TEST_TMP) + "/" + name;
}

// The analytic head saved under `id` (ids show which file is being served).
std::string head_pdef(const std::string& id) {
  FaceModel m = make_analytic_head_model(3, 19);
  m.id = id;
  auto bytes = save_pdef(m);
  EXPECT_TRUE(bytes.has_value());
  return bytes ? *bytes : std::string();
}

void write(const std::string& path, const std::string& bytes) { ASSERT_TRUE(write_file_atomic(path, bytes).is_ok()); }

std::vector<std::string> served_ids(int port) {
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(10);
  auto r = c.Get("/v1/models");
  if (!r || r->status != 200) {
    ADD_FAILURE() << "GET /v1/models: " << (r ? std::to_string(r->status) + " " + r->body : httplib::to_string(r.error()));
    return {};
  }
  std::vector<std::string> ids;
  const nlohmann::json doc = nlohmann::json::parse(r->body);  // a named value: range-for over a temporary's member dangles
  for (const auto& m : doc["models"]) ids.push_back(m["id"].get<std::string>());
  return ids;
}

std::vector<std::string> server_args(const std::string& model) {
  return {PDEFACE_SERVER_BINARY, "--port", "0", "--model", model, "--web-root", "", "--threads", "2"};
}

TEST(Faults, CorruptOrTruncatedModelAtStartUpExitsNonZeroNamingTheFile) {
  const std::string good = head_pdef("head");
  std::string flipped = good;
  flipped[flipped.size() / 2] = char(flipped[flipped.size() / 2] ^ 0x40);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"truncated.pdef", good.substr(0, good.size() / 2)},
      {"flipped.pdef", flipped},
      {"empty.pdef", ""},
      {"garbage.json", "{\"format\": \"pdeface-model\", \"version\": 1, \"id\": "},
  };
  for (const auto& [name, bytes] : cases) {
    SCOPED_TRACE(name);
    const std::string path = tmp_path(name);
    write(path, bytes);
    ServerProcess p(server_args(path));
    const int code = p.wait_exit();
    EXPECT_EQ(code, 2) << p.log();
    EXPECT_NE(p.log().find("cannot load model"), std::string::npos) << p.log();
    EXPECT_NE(p.log().find(path), std::string::npos) << "message does not name the file: " << p.log();
  }
  ServerProcess missing(server_args(tmp_path("does-not-exist.pdef")));
  EXPECT_EQ(missing.wait_exit(), 2) << missing.log();
  EXPECT_NE(missing.log().find("does-not-exist.pdef"), std::string::npos) << missing.log();
}

TEST(Faults, SighupSwapsModelsWholeOrKeepsTheOldOnesAndSigtermExitsZero) {
  const std::string path = tmp_path("reload.pdef");
  write(path, head_pdef("head-v1"));
  ServerProcess p(server_args(path));
  const int port = p.port();
  ASSERT_GT(port, 0) << p.log();
  ASSERT_TRUE(p.wait_for_log("ready:")) << p.log();
  EXPECT_EQ(served_ids(port), std::vector<std::string>{"head-v1"});

  // Requests keep flowing through every reload below; none may fail.
  std::atomic<bool> stop{false};
  std::atomic<int> ok{0}, failed{0};
  std::thread load([&] {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(30);
    while (!stop) {
      auto r = c.Get("/v1/face?aus=AU12:0.6&format=obj&u_per_patch=2&v_samples=9");
      (r && r->status == 200 ? ok : failed)++;
    }
  });

  write(path, head_pdef("head-v2"));
  ASSERT_EQ(p.signal(SIGHUP), 0);
  ASSERT_TRUE(p.wait_for_log("SIGHUP: reloaded models: head-v2")) << p.log();
  EXPECT_EQ(served_ids(port), std::vector<std::string>{"head-v2"});

  // A truncated file: the reload fails, the old models stay.
  const std::string v3 = head_pdef("head-v3");
  write(path, v3.substr(0, v3.size() - 7));
  ASSERT_EQ(p.signal(SIGHUP), 0);
  ASSERT_TRUE(p.wait_for_log("reload failed, still serving the previous models")) << p.log();
  EXPECT_EQ(served_ids(port), std::vector<std::string>{"head-v2"});
  // A missing file too.
  fs::remove(path);
  ASSERT_EQ(p.signal(SIGHUP), 0);
  ASSERT_TRUE(p.wait_for_log("reload failed, still serving the previous models")) << p.log();
  EXPECT_EQ(served_ids(port), std::vector<std::string>{"head-v2"});

  std::this_thread::sleep_for(100ms);
  stop = true;
  load.join();
  EXPECT_GT(ok.load(), 0);
  EXPECT_EQ(failed.load(), 0);

  ASSERT_EQ(p.signal(SIGTERM), 0);
  EXPECT_EQ(p.wait_exit(), 0) << p.log();
}

TEST(Faults, AdminReloadNeedsTheTokenAndKeepsOldModelsOnError) {
  const std::string path = tmp_path("admin.pdef");
  write(path, head_pdef("admin-v1"));
  // The token comes from the environment (arguments show in ps).
  ServerProcess p(server_args(path), {"PDEFACE_ADMIN_TOKEN=s3cret-token"});
  const int port = p.port();
  ASSERT_GT(port, 0) << p.log();
  ASSERT_TRUE(p.wait_for_log("ready:")) << p.log();
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(30);

  auto none = c.Post("/admin/reload", "", "application/json");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(nlohmann::json::parse(none->body)["error"]["code"], "unauthorized");
  auto wrong = c.Post("/admin/reload", {{"Authorization", "Bearer s3cret-tokem"}}, "", "application/json");
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 401);
  auto basic = c.Post("/admin/reload", {{"Authorization", "Basic s3cret-token"}}, "", "application/json");
  ASSERT_TRUE(basic);
  EXPECT_EQ(basic->status, 401);

  const httplib::Headers auth = {{"Authorization", "Bearer s3cret-token"}};
  write(path, head_pdef("admin-v2"));
  auto good = c.Post("/admin/reload", auth, "", "application/json");
  ASSERT_TRUE(good);
  EXPECT_EQ(good->status, 200) << good->body;
  EXPECT_EQ(nlohmann::json::parse(good->body)["models"], nlohmann::json::array({"admin-v2"}));
  EXPECT_EQ(served_ids(port), std::vector<std::string>{"admin-v2"});

  write(path, "PDEF not really");
  auto bad = c.Post("/admin/reload", auth, "", "application/json");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 500);
  EXPECT_EQ(nlohmann::json::parse(bad->body)["error"]["code"], "reload_failed");
  EXPECT_EQ(served_ids(port), std::vector<std::string>{"admin-v2"});

  ASSERT_EQ(p.signal(SIGTERM), 0);
  EXPECT_EQ(p.wait_exit(), 0) << p.log();
}

TEST(Faults, AdminRoutesDoNotExistWithoutAToken) {
  server::testing::TestServer::Config config;
  config.extra_routes = server::admin_routes("", nullptr);
  EXPECT_TRUE(config.extra_routes.empty());
  server::testing::TestServer server(config);
  auto c = server.client();
  auto r = c.Post("/admin/reload", {{"Authorization", "Bearer "}}, "", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
}

TEST(Faults, ConstantTimeEqualComparesWholeStrings) {
  EXPECT_TRUE(server::constant_time_equal("abc", "abc"));
  EXPECT_FALSE(server::constant_time_equal("abc", "abd"));
  EXPECT_FALSE(server::constant_time_equal("abc", "abcd"));
  EXPECT_FALSE(server::constant_time_equal("", "a"));
}

}  // namespace
}  // namespace pdeface::hardening
