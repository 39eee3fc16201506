#include "server_test_support.h"

#include <cstring>
#include <fstream>
#include <mutex>
#include <regex>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "core/synthetic_models.h"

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

bool type_matches(const std::string& type, const json& v) {
  if (type == "object") return v.is_object();
  if (type == "array") return v.is_array();
  if (type == "string") return v.is_string();
  if (type == "integer") return v.is_number_integer();
  if (type == "number") return v.is_number();
  if (type == "boolean") return v.is_boolean();
  if (type == "null") return v.is_null();
  throw std::runtime_error("unknown schema type " + type);
}

void check(const json& schema_in, const json& v, const std::string& path, std::vector<std::string>& errors) {
  const json& schema = resolve(schema_in);
  if (schema.contains("type")) {
    bool ok = false;
    if (schema["type"].is_array()) {
      for (const auto& t : schema["type"]) ok = ok || type_matches(t.get<std::string>(), v);
    } else {
      ok = type_matches(schema["type"].get<std::string>(), v);
    }
    if (!ok) {
      errors.push_back(path + ": expected type " + schema["type"].dump() + ", got " + v.dump().substr(0, 80));
      return;
    }
  }
  if (schema.contains("enum")) {
    bool found = false;
    for (const auto& e : schema["enum"]) found = found || e == v;
    if (!found) errors.push_back(path + ": " + v.dump() + " not in enum " + schema["enum"].dump());
  }
  if (v.is_number()) {
    if (schema.contains("minimum") && v.get<double>() < schema["minimum"].get<double>()) {
      errors.push_back(path + ": below minimum");
    }
    if (schema.contains("maximum") && v.get<double>() > schema["maximum"].get<double>()) {
      errors.push_back(path + ": above maximum");
    }
  }
  if (v.is_object()) {
    if (schema.contains("required")) {
      for (const auto& k : schema["required"]) {
        if (!v.contains(k.get<std::string>())) errors.push_back(path + ": missing required key " + k.get<std::string>());
      }
    }
    const json props = schema.value("properties", json::object());
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (props.contains(it.key())) {
        check(props[it.key()], it.value(), path + "." + it.key(), errors);
      } else if (schema.contains("additionalProperties")) {
        const json& ap = schema["additionalProperties"];
        if (ap.is_boolean() && !ap.get<bool>()) {
          errors.push_back(path + ": unexpected key " + it.key());
        } else if (ap.is_object()) {
          check(ap, it.value(), path + "." + it.key(), errors);
        }
      }
    }
  }
  if (v.is_array() && schema.contains("items")) {
    for (size_t i = 0; i < v.size(); ++i) check(schema["items"], v[i], path + "[" + std::to_string(i) + "]", errors);
  }
}

}  // namespace

json response_schema(const std::string& path, const std::string& method, int status) {
  const json& doc = openapi();
  return resolve(doc.at("paths").at(path).at(method).at("responses").at(std::to_string(status)).at("content").at(
      "application/json").at("schema"));
}

std::vector<std::string> schema_errors(const json& schema, const json& value) {
  std::vector<std::string> errors;
  check(schema, value, "$", errors);
  return errors;
}

Glb read_glb(const std::string& bytes) {
  auto f = test::read_gltf(bytes);
  if (!f) throw std::runtime_error(f.status().to_string());
  return std::move(f).value();
}

}  // namespace pdeface::server::testing
