#include "server_test_support.h"

#include <cstring>
#include <fstream>
#include <mutex>
#include <stdexcept>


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

// ---- YAML subset -------------------------------------------------------------------------

namespace {

struct Line {
  int indent;
  std::string text;
};

std::string strip_comment(const std::string& s) {
  char quote = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '\'' || c == '"') {
      quote = c;
    } else if (c == '#' && (i == 0 || s[i - 1] == ' ')) {
      return s.substr(0, i);
    }
  }
  return s;
}

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(' ');
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(' ');
  return s.substr(a, b - a + 1);
}

json scalar(const std::string& raw) {
  const std::string s = trim(raw);
  if (s.empty()) return nullptr;
  if (s.front() == '\'' || s.front() == '"') {
    if (s.size() < 2 || s.back() != s.front()) throw std::runtime_error("unterminated string: " + s);
    return s.substr(1, s.size() - 2);
  }
  if (s.front() == '[') {
    if (s.back() != ']') throw std::runtime_error("flow list must end on its line: " + s);
    json list = json::array();
    const std::string inner = s.substr(1, s.size() - 2);
    std::string item;
    char quote = 0;
    for (char c : inner) {
      if (quote) {
        if (c == quote) quote = 0;
        item.push_back(c);
      } else if (c == '\'' || c == '"') {
        quote = c;
        item.push_back(c);
      } else if (c == ',') {
        list.push_back(scalar(item));
        item.clear();
      } else {
        item.push_back(c);
      }
    }
    if (!trim(item).empty()) list.push_back(scalar(item));
    return list;
  }
  if (s == "true") return true;
  if (s == "false") return false;
  if (s == "null" || s == "~") return nullptr;
  char* end = nullptr;
  const long long i = std::strtoll(s.c_str(), &end, 10);
  if (*end == 0) return i;
  const double d = std::strtod(s.c_str(), &end);
  if (*end == 0 && s.find_first_of("0123456789") != std::string::npos && s.find('.') != std::string::npos) return d;
  return s;
}

// Position of the ':' that ends a key, or npos.
size_t key_colon(const std::string& s) {
  size_t i = 0;
  if (!s.empty() && (s[0] == '\'' || s[0] == '"')) {
    const size_t close = s.find(s[0], 1);
    if (close == std::string::npos) return std::string::npos;
    i = close + 1;
    return i < s.size() && s[i] == ':' ? i : std::string::npos;
  }
  if (!s.empty() && (s[0] == '[' || s[0] == '{')) return std::string::npos;
  for (; i < s.size(); ++i) {
    if (s[i] == ':' && (i + 1 == s.size() || s[i + 1] == ' ')) return i;
  }
  return std::string::npos;
}

bool is_item(const std::string& t) { return t == "-" || t.rfind("- ", 0) == 0; }

class YamlParser {
 public:
  explicit YamlParser(std::vector<Line> lines) : lines_(std::move(lines)) {}
  json parse() { return lines_.empty() ? json(nullptr) : block(lines_[0].indent); }

 private:
  json block(int indent) {
    return is_item(lines_[i_].text) ? seq(indent) : map(indent);
  }
  json value_after_key(int indent, const std::string& rest) {
    if (!trim(rest).empty()) return scalar(rest);
    if (i_ < lines_.size() && lines_[i_].indent > indent) return block(lines_[i_].indent);
    if (i_ < lines_.size() && lines_[i_].indent == indent && is_item(lines_[i_].text)) return seq(indent);
    return nullptr;
  }
  json map(int indent) {
    json m = json::object();
    while (i_ < lines_.size() && lines_[i_].indent == indent && !is_item(lines_[i_].text)) {
      const std::string t = lines_[i_].text;
      const size_t colon = key_colon(t);
      if (colon == std::string::npos) throw std::runtime_error("expected 'key: value': " + t);
      std::string key = scalar(t.substr(0, colon)).is_string() ? scalar(t.substr(0, colon)).get<std::string>()
                                                                : trim(t.substr(0, colon));
      ++i_;
      m[key] = value_after_key(indent, t.substr(colon + 1));
    }
    if (i_ < lines_.size() && lines_[i_].indent > indent) {
      throw std::runtime_error("unexpected indentation: " + lines_[i_].text);
    }
    return m;
  }
  json seq(int indent) {
    json s = json::array();
    while (i_ < lines_.size() && lines_[i_].indent == indent && is_item(lines_[i_].text)) {
      const std::string rest = lines_[i_].text == "-" ? "" : lines_[i_].text.substr(2);
      if (trim(rest).empty()) {
        ++i_;
        s.push_back(i_ < lines_.size() && lines_[i_].indent > indent ? block(lines_[i_].indent) : json(nullptr));
      } else if (key_colon(trim(rest)) != std::string::npos) {
        // "- key: value" starts a map whose keys sit at indent + 2.
        lines_[i_] = Line{indent + 2, trim(rest)};
        s.push_back(map(indent + 2));
      } else {
        s.push_back(scalar(rest));
        ++i_;
      }
    }
    return s;
  }
  std::vector<Line> lines_;
  size_t i_ = 0;
};

}  // namespace

json parse_yaml_subset(const std::string& text) {
  std::vector<Line> lines;
  std::istringstream in(text);
  for (std::string raw; std::getline(in, raw);) {
    if (raw.find('\t') != std::string::npos) throw std::runtime_error("tab in YAML: " + raw);
    const std::string s = strip_comment(raw);
    if (trim(s).empty()) continue;
    const int indent = int(s.find_first_not_of(' '));
    std::string t = s.substr(size_t(indent));
    while (!t.empty() && t.back() == ' ') t.pop_back();
    lines.push_back({indent, t});
  }
  return YamlParser(std::move(lines)).parse();
}

const json& openapi() {
  static const json doc = [] {
    std::ifstream in(PDEFACE_OPENAPI_PATH);
    if (!in) throw std::runtime_error("cannot read " PDEFACE_OPENAPI_PATH);
    std::stringstream ss;
    ss << in.rdbuf();
    return parse_yaml_subset(ss.str());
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

Glb read_glb(const std::string& b) {
  auto u32 = [&](size_t at) {
    if (at + 4 > b.size()) throw std::runtime_error("truncated glb");
    uint32_t v;
    std::memcpy(&v, b.data() + at, 4);
    return v;
  };
  if (b.size() < 20 || b.compare(0, 4, "glTF") != 0) throw std::runtime_error("not a glb");
  if (u32(4) != 2 || u32(8) != b.size()) throw std::runtime_error("glb header");
  const uint32_t json_len = u32(12);
  if (u32(16) != 0x4E4F534A) throw std::runtime_error("first chunk is not JSON");
  Glb g;
  g.json = json::parse(b.substr(20, json_len));
  const size_t bin_at = 20 + json_len;
  if (bin_at + 8 <= b.size()) {
    const uint32_t bin_len = u32(bin_at);
    if (u32(bin_at + 4) != 0x004E4942) throw std::runtime_error("second chunk is not BIN");
    g.bin = b.substr(bin_at + 8, bin_len);
  }
  return g;
}

}  // namespace pdeface::server::testing
