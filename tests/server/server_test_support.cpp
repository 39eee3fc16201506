#include "server_test_support.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <regex>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "core/model/synthetic_models.h"

extern char** environ;

namespace pdeface::server::testing {

using json = nlohmann::json;

ModelRegistry test_registry() {
  static const FaceModel head = make_analytic_head_model();
  static const FaceModel vase = make_six_patch_model();
  ModelRegistry r;
  if (!r.add_model(head).is_ok() || !r.add_model(vase).is_ok()) throw std::runtime_error("test models invalid");
  return r;
}

namespace {

std::shared_ptr<spdlog::logger> make_logger(const std::string& name,
                                            std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink) {
  auto logger = std::make_shared<spdlog::logger>(name, sink);
  logger->set_pattern("%v");
  return logger;
}

}  // namespace

TestServer::TestServer(Config config)
    : access_out_(std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(100000)),
      app_out_(std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(10000)),
      service_options_(config.service) {
  access_ = make_logger("access", access_out_);
  app_ = make_logger("app", app_out_);
  config.http.bind = "127.0.0.1";
  config.http.port = 0;
  server_ = std::make_unique<HttpServer>(config.http, access_, app_, std::move(config.extra_routes));
  auto port = server_->bind();
  if (!port) throw std::runtime_error(port.status().to_string());
  port_ = *port;
  if (config.load_models) load_models();
  thread_ = std::thread([this] { server_->listen(); });
  // Connections made before the accept loop runs wait in the listen backlog: no sleep needed.
}

void TestServer::load_models() {
  auto s = FaceService::create(test_registry(), service_options_);
  if (!s) throw std::runtime_error(s.status().to_string());
  service_ = std::shared_ptr<FaceService>(std::move(s).value());
  server_->set_service(service_);
}

TestServer::~TestServer() {
  // stop() only acts once the accept loop runs; wait for it so the thread always ends.
  while (!server_->is_running()) std::this_thread::yield();
  server_->stop();
  thread_.join();
}

httplib::Client TestServer::client() const {
  httplib::Client c("127.0.0.1", port_);
  c.set_connection_timeout(10);
  c.set_read_timeout(60);
  c.set_write_timeout(60);
  return c;
}

std::vector<std::string> TestServer::access_lines() const {
  std::vector<std::string> lines = access_out_->last_formatted();
  for (std::string& l : lines) {
    while (!l.empty() && (l.back() == '\n' || l.back() == '\r')) l.pop_back();
  }
  return lines;
}

std::string TestServer::app_log() const {
  std::string out;
  for (const std::string& l : app_out_->last_formatted()) out += l;
  return out;
}

// ---- YAML (Debian's yaml-cpp) ------------------------------------------------------------

namespace {

// A plain (unquoted) scalar as YAML 1.2's core schema types it; quoted ones stay strings.
json yaml_scalar(const YAML::Node& n) {
  const std::string& v = n.Scalar();
  if (n.Tag() == "!") return v;  // quoted
  if (v == "null" || v == "~" || v.empty()) return nullptr;
  if (v == "true") return true;
  if (v == "false") return false;
  if (std::regex_match(v, std::regex("[-+]?[0-9]+"))) return std::stoll(v);
  if (std::regex_match(v, std::regex("[-+]?([0-9]*\\.[0-9]+|[0-9]+\\.?)([eE][-+]?[0-9]+)?"))) return std::stod(v);
  return v;
}

json yaml_json(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map: {
      json out = json::object();
      for (const auto& kv : n) out[kv.first.as<std::string>()] = yaml_json(kv.second);
      return out;
    }
    case YAML::NodeType::Sequence: {
      json out = json::array();
      for (const auto& item : n) out.push_back(yaml_json(item));
      return out;
    }
    case YAML::NodeType::Scalar:
      return yaml_scalar(n);
    default:
      return nullptr;
  }
}

}  // namespace

json parse_yaml(const std::string& text) {
  try {
    return yaml_json(YAML::Load(text));
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(std::string("YAML: ") + e.what());
  }
}

const json& openapi() {
  static const json doc = [] {
    std::ifstream in(PDEFACE_OPENAPI_PATH);
    if (!in) throw std::runtime_error("cannot read " PDEFACE_OPENAPI_PATH);
    std::stringstream ss;
    ss << in.rdbuf();
    return parse_yaml(ss.str());
  }();
  return doc;
}

namespace {

const json& resolve(const json& schema) {
  if (schema.is_object() && schema.contains("$ref")) {
    const std::string ref = schema["$ref"];
    const std::string prefix = "#/components/schemas/";
    if (ref.rfind(prefix, 0) != 0) throw std::runtime_error("unsupported $ref " + ref);
    return resolve(openapi()["components"]["schemas"].at(ref.substr(prefix.size())));
  }
  return schema;
}

// tests/server/schema_check.py (Debian's python3-jsonschema) as a child process, started
// once and asked one JSON line at a time: a process per check would cost ~0.2 s each.
class SchemaChecker {
 public:
  SchemaChecker() {
    std::signal(SIGPIPE, SIG_IGN);  // a checker that died is reported, not a SIGPIPE
    int in[2], out[2];
    if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0) throw std::runtime_error("schema checker: pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, in[0], 0);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    const char* argv[] = {PDEFACE_TEST_PYTHON, PDEFACE_SCHEMA_CHECK, PDEFACE_OPENAPI_PATH, nullptr};
    const int rc = ::posix_spawn(&pid_, argv[0], &actions, nullptr, const_cast<char* const*>(argv), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(in[0]);
    ::close(out[1]);
    if (rc != 0) throw std::runtime_error(std::string("schema checker: cannot start ") + argv[0]);
    to_ = ::fdopen(in[1], "w");
    from_ = ::fdopen(out[0], "r");
  }
  ~SchemaChecker() {
    std::fclose(to_);  // end of input: the checker exits
    std::fclose(from_);
    ::waitpid(pid_, nullptr, 0);
  }

  std::vector<std::string> check(const json& schema, const json& value) {
    const std::lock_guard<std::mutex> lock(mutex_);
    const std::string line = json{{"schema", schema}, {"value", value}}.dump() + "\n";
    char* reply = nullptr;
    size_t cap = 0;
    if (std::fwrite(line.data(), 1, line.size(), to_) != line.size() || std::fflush(to_) != 0 ||
        ::getline(&reply, &cap, from_) < 0) {
      std::free(reply);
      throw std::runtime_error("schema checker " PDEFACE_SCHEMA_CHECK
                               " did not answer (is python3-jsonschema installed?)");
    }
    const json errors = json::parse(reply);
    std::free(reply);
    return errors.get<std::vector<std::string>>();
  }

 private:
  pid_t pid_ = -1;
  std::FILE* to_ = nullptr;
  std::FILE* from_ = nullptr;
  std::mutex mutex_;
};

}  // namespace

json response_schema(const std::string& path, const std::string& method, int status) {
  const json& doc = openapi();
  return resolve(doc.at("paths").at(path).at(method).at("responses").at(std::to_string(status)).at("content").at(
      "application/json").at("schema"));
}

std::vector<std::string> schema_errors(const json& schema, const json& value) {
  static SchemaChecker checker;
  return checker.check(schema, value);
}

Glb read_glb(const std::string& bytes) {
  auto f = test::read_gltf(bytes);
  if (!f) throw std::runtime_error(f.status().to_string());
  return std::move(f).value();
}

}  // namespace pdeface::server::testing
