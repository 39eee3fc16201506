// Shared by the server tests: a real HttpServer on an ephemeral loopback port with the
// synthetic models, an OpenAPI reader (yaml-cpp), the replies' JSON Schema check
// (python3-jsonschema) and a GLB reader. Compiled once, into
// pdeface_server_test_support (with server_process.cpp), for tests/server and tests/hardening.
#pragma once

#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <spdlog/logger.h>
#include <spdlog/sinks/ringbuffer_sink.h>

#include "server/face_service.h"
#include "server/http.h"
#include "server/http_server.h"
#include "tests/support/glb_reader.h"

namespace pdeface::server::testing {

// The models every test server serves: the analytic head (default) and the six-patch vase.
ModelRegistry test_registry();

class TestServer {
 public:
  struct Config {
    ServiceOptions service;
    ServerOptions http;
    std::vector<Route> extra_routes;
    bool load_models = true;  // false: start without a service (readyz 503)
  };
  TestServer() : TestServer(Config{}) {}
  explicit TestServer(Config config);
  ~TestServer();

  httplib::Client client() const;
  int port() const { return port_; }
  HttpServer& http() { return *server_; }
  std::shared_ptr<FaceService> service() const { return service_; }
  // Makes the service available (for servers started with load_models = false).
  void load_models();
  // Access-log lines written so far.
  std::vector<std::string> access_lines() const;
  std::string app_log() const;

 private:
  std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> access_out_, app_out_;
  std::shared_ptr<spdlog::logger> access_, app_;
  std::unique_ptr<HttpServer> server_;
  std::shared_ptr<FaceService> service_;
  ServiceOptions service_options_;
  std::thread thread_;
  int port_ = 0;
};

// YAML (Debian's yaml-cpp) as JSON: plain scalars typed as YAML 1.2's core schema does (null,
// true / false, integers, floats), quoted ones strings. Throws std::runtime_error on bad YAML.
nlohmann::json parse_yaml(const std::string& text);
// proto/openapi.yaml of the source tree, parsed (once).
const nlohmann::json& openapi();
// The JSON schema of `path`'s `method` reply with `status` (application/json), resolved.
nlohmann::json response_schema(const std::string& path, const std::string& method, int status);
// Checks `value` against `schema` with Debian's python3-jsonschema (Draft 2020-12, $refs into
// proto/openapi.yaml; tests/server/schema_check.py, one child process for all checks).
// Empty: valid; else one "message at $/json/path" per error. Throws when the checker is gone.
std::vector<std::string> schema_errors(const nlohmann::json& schema, const nlohmann::json& value);

// The JSON chunk and the BIN chunk of a .glb (tests/support/glb_reader.h, the tests' one
// reader); throws on a malformed file.
using Glb = test::GltfFile;
Glb read_glb(const std::string& bytes);

}  // namespace pdeface::server::testing
