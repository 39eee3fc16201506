// pdeface-loadtest: drives a running pdeface-server with a mix of repeated and unique AU
// combinations over POST /v1/synthesize and GET /v1/face, checks every reply (status,
// Content-Type, Content-Length, a well-formed glb whose Draco mesh decodes, the same bytes
// for the same request), prints latency percentiles, requests per second and bytes per
// reply, then checks the storage claims of GET /v1/storage against meshes it fetches itself.
// Exit status: 0 all replies good and every claim holds, 1 a reply or a claim failed,
// 2 bad arguments or the server unreachable.
//
//   pdeface-loadtest [--host 127.0.0.1] [--port 8080] [--threads 4] [--requests 2000]
//                    [--duration SECONDS] [--repeat-fraction 0.8] [--distinct 16]
//                    [--post-fraction 0.5] [--model ID] [--seed 1] [--no-keep-alive]
//                    [--no-load] [--no-claims] [--targets-advisory] [--wait SECONDS] [--quiet]
// --duration, when given, runs for that long instead of a request count. Progress goes to
// stderr twice a second (one line per update when stderr is not a terminal).
// Claims are checked for every model the server serves. They come in two kinds: consistency
// (what /v1/storage says equals the bytes actually sent; Draco < glb < OBJ) always counts;
// the storage targets (whole model as stored <= 1 % of its faces as uncompressed glb, neutral as
// stored <= 2 % of one face) count too unless --targets-advisory, which prints a miss without
// failing on it.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "clients/loadtest/glb_check.h"

namespace pdeface::loadtest {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

struct Options {
  std::string host = "127.0.0.1";
  int port = 8080;
  int threads = 4;
  long requests = 2000;
  double duration_s = 0;  // > 0: run for this long instead
  double repeat_fraction = 0.8;
  int distinct = 16;
  double post_fraction = 0.5;
  std::string model;  // empty: the server's default
  unsigned seed = 1;
  bool keep_alive = true;
  bool load = true;
  bool claims = true;
  bool targets_advisory = false;
  double wait_s = 10;
  bool quiet = false;
};

[[noreturn]] void usage(const std::string& msg) {
  std::fprintf(stderr, "pdeface-loadtest: %s\n(see the comment at the top of clients/loadtest/main.cpp)\n", msg.c_str());
  std::exit(2);
}

Options parse_args(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) usage("missing value after " + a);
      return argv[++i];
    };
    auto number = [&](double lo, double hi) {
      const std::string v = next();
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !std::isfinite(d) || d < lo || d > hi)
        usage(a + " wants a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + v);
      return d;
    };
    if (a == "--host") o.host = next();
    else if (a == "--port") o.port = int(number(1, 65535));
    else if (a == "--threads") o.threads = int(number(1, 256));
    else if (a == "--requests") o.requests = long(number(0, 1e9));
    else if (a == "--duration") o.duration_s = number(0, 86400);
    else if (a == "--repeat-fraction") o.repeat_fraction = number(0, 1);
    else if (a == "--distinct") o.distinct = int(number(1, 100000));
    else if (a == "--post-fraction") o.post_fraction = number(0, 1);
    else if (a == "--model") o.model = next();
    else if (a == "--seed") o.seed = unsigned(number(0, 4e9));
    else if (a == "--no-keep-alive") o.keep_alive = false;
    else if (a == "--no-load") o.load = false;
    else if (a == "--no-claims") o.claims = false;
    else if (a == "--targets-advisory") o.targets_advisory = true;
    else if (a == "--wait") o.wait_s = number(0, 3600);
    else if (a == "--quiet") o.quiet = true;
    else usage("unknown argument " + a);
  }
  return o;
}

std::unique_ptr<httplib::Client> make_client(const Options& o) {
  auto c = std::make_unique<httplib::Client>(o.host, o.port);
  c->set_keep_alive(o.keep_alive);
  c->set_tcp_nodelay(true);  // else Nagle holds a POST's body behind its headers for a delayed ACK
  c->set_connection_timeout(5, 0);
  c->set_read_timeout(60, 0);
  return c;
}

std::string header_or(const httplib::Result& r, const char* name, const std::string& fallback = "") {
  return r->has_header(name) ? r->get_header_value(name) : fallback;
}

// --- the request mix ------------------------------------------------------------------------

// One face request: AU name -> weight text (three decimals, so the text is the canonical form).
struct Combo {
  std::vector<std::pair<std::string, std::string>> aus;
  std::string key() const {
    std::string k;
    for (const auto& [n, w] : aus) k += n + ":" + w + ",";
    return k;
  }
};

std::string weight_text(int thousandths) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%d.%03d", thousandths / 1000, thousandths % 1000);
  return buf;
}

// Repeated combinations: a fixed pool of `distinct` combos of one to three AUs at weights
// 0.25..1.0. Unique ones: two AUs whose weights (0.050..0.949 each, 810,000 pairs) come from
// the request number, so no two unique requests in a run are the same.
Combo repeated_combo(const std::vector<std::string>& au, int id) {
  std::mt19937 rng(0x9e3779b9u + unsigned(id));
  Combo c;
  const int n = 1 + int(rng() % 3);
  std::set<std::string> used;
  for (int k = 0; k < n; ++k) {
    const std::string& name = au[rng() % au.size()];
    if (!used.insert(name).second) continue;
    c.aus.emplace_back(name, weight_text(250 * int(1 + rng() % 4)));
  }
  std::sort(c.aus.begin(), c.aus.end());
  return c;
}

Combo unique_combo(const std::vector<std::string>& au, long serial) {
  Combo c;
  const std::string& a = au[size_t(serial) % au.size()];
  const std::string& b = au[(size_t(serial) + 1 + size_t(serial / 7) % (au.size() - 1)) % au.size()];
  const long pair = serial % 810000;
  c.aus.emplace_back(a, weight_text(50 + int(pair % 900)));
  if (b != a) c.aus.emplace_back(b, weight_text(50 + int(pair / 900)));
  std::sort(c.aus.begin(), c.aus.end());
  return c;
}

std::string face_path(const Combo& c, const std::string& model, const std::string& format, const std::string& compression) {
  std::string aus;
  for (const auto& [n, w] : c.aus) aus += (aus.empty() ? "" : ",") + n + ":" + w;
  std::string p = "/v1/face?format=" + format + "&compression=" + compression;
  if (!aus.empty()) p += "&aus=" + aus;
  if (!model.empty()) p += "&model=" + model;
  return p;
}

std::string synth_body(const Combo& c, const std::string& model) {
  json aus = json::object();
  for (const auto& [n, w] : c.aus) aus[n] = std::stod(w);
  json b{{"aus", aus}, {"format", "glb"}, {"compression", "draco"}};
  if (!model.empty()) b["model"] = model;
  return b.dump();
}

// --- checking replies -------------------------------------------------------------------------

struct Sample {
  double ms;
  size_t bytes;
  bool repeated;
  double encode_ms;  // the server's Draco encode of this reply (Server-Timing draco;dur), or < 0
};

// "draco;dur=7.7" in a Server-Timing header: the milliseconds, or -1 without it.
double server_timing_ms(const std::string& header, const std::string& name) {
  const std::string key = name + ";dur=";
  for (size_t at = header.find(key); at != std::string::npos; at = header.find(key, at + 1)) {
    if (at == 0 || header[at - 1] == ' ' || header[at - 1] == ',') return std::atof(header.c_str() + at + key.size());
  }
  return -1;
}

class Checker {
 public:
  // Returns an empty string when the reply is good.
  std::string check(const httplib::Result& r, const std::string& key) {
    if (!r) return "no reply: " + httplib::to_string(r.error());
    if (r->status != 200) return "status " + std::to_string(r->status) + ": " + r->body.substr(0, 200);
    const std::string ct = header_or(r, "Content-Type");
    if (ct.rfind("model/gltf-binary", 0) != 0) return "Content-Type '" + ct + "', want model/gltf-binary";
    const std::string cl = header_or(r, "Content-Length");
    if (cl != std::to_string(r->body.size())) return "Content-Length '" + cl + "' but body has " + std::to_string(r->body.size()) + " bytes";
    const size_t h = std::hash<std::string>{}(r->body);
    {
      std::lock_guard lock(mu_);
      auto [it, fresh] = body_of_key_.emplace(key, h);
      if (!fresh && it->second != h) return "same request, different bytes (" + key + ")";
      if (verified_.count(h)) return "";
    }
    const GlbFacts f = check_glb(r->body);
    if (!f.ok) return f.error;
    if (!f.draco) return "reply is not Draco-compressed";
    for (const char* name : {"X-Vertex-Count", "X-Pdeface-Vertices", "X-Vertices"}) {
      if (r->has_header(name) && r->get_header_value(name) != std::to_string(f.vertices))
        return std::string(name) + " " + r->get_header_value(name) + " but Draco decodes " + std::to_string(f.vertices) + " points";
    }
    std::lock_guard lock(mu_);
    verified_.insert(h);
    decoded_++;
    return "";
  }
  size_t decoded() const { return decoded_; }

 private:
  std::mutex mu_;
  std::map<std::string, size_t> body_of_key_;
  std::set<size_t> verified_;
  size_t decoded_ = 0;
};

struct Percentiles {
  double p50 = 0, p90 = 0, p99 = 0, max = 0;
};
Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, size_t(q * double(v.size())))]; };
  p.p50 = at(0.50);
  p.p90 = at(0.90);
  p.p99 = at(0.99);
  p.max = v.back();
  return p;
}

// --- the load phase ---------------------------------------------------------------------------

int run_load(const Options& o, const std::vector<std::string>& aus) {
  std::atomic<long> next{0}, done{0}, errors{0};
  std::atomic<bool> stop{false};
  std::vector<std::vector<Sample>> samples(size_t(o.threads));
  std::mutex err_mu;
  std::map<std::string, long> error_kinds;
  Checker checker;
  std::vector<Combo> pool;
  for (int i = 0; i < o.distinct; ++i) pool.push_back(repeated_combo(aus, i));

  const auto t0 = Clock::now();
  const auto deadline = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.duration_s));
  auto worker = [&](int tid) {
    auto client = make_client(o);
    std::mt19937_64 rng(o.seed * 1000003ull + unsigned(tid));
    std::uniform_real_distribution<double> uni(0, 1);
    while (!stop.load()) {
      const long i = next.fetch_add(1);
      if (o.duration_s > 0 ? Clock::now() >= deadline : i >= o.requests) break;
      const bool repeated = uni(rng) < o.repeat_fraction;
      const Combo c = repeated ? pool[size_t(rng() % pool.size())] : unique_combo(aus, i);
      const bool post = uni(rng) < o.post_fraction;
      const auto a = Clock::now();
      httplib::Result r = post ? client->Post("/v1/synthesize", synth_body(c, o.model), "application/json")
                               : client->Get(face_path(c, o.model, "glb", "draco"));
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - a).count();
      const std::string err = checker.check(r, c.key());
      if (!err.empty()) {
        errors++;
        std::lock_guard lock(err_mu);
        if (error_kinds[err.substr(0, 120)]++ == 0)
          std::fprintf(stderr, "\nloadtest: %s %s: %s\n", post ? "POST /v1/synthesize" : "GET /v1/face", c.key().c_str(), err.c_str());
        if (!r) client = make_client(o);  // a dropped connection: start a new one
      } else {
        samples[size_t(tid)].push_back(
            {ms, r->body.size(), repeated, server_timing_ms(r->get_header_value("Server-Timing"), "draco")});
      }
      done++;
    }
  };

  std::mutex pm;
  std::condition_variable pcv;
  bool finished = false;
  std::thread progress([&] {
    const bool tty = isatty(2);
    std::unique_lock lock(pm);
    while (!pcv.wait_for(lock, std::chrono::milliseconds(500), [&] { return finished; })) {
      if (o.quiet) continue;
      const double s = std::chrono::duration<double>(Clock::now() - t0).count();
      const long d = done.load();
      const std::string total = o.duration_s > 0 ? std::to_string(int(o.duration_s)) + " s" : std::to_string(o.requests);
      std::fprintf(stderr, "%sloadtest: %ld requests of %s, %.1f s, %.0f req/s, %ld errors%s", tty ? "\r" : "", d, total.c_str(), s,
                   double(d) / std::max(s, 1e-9), errors.load(), tty ? "   " : "\n");
    }
    if (tty && !o.quiet) std::fprintf(stderr, "\n");
  });

  std::vector<std::thread> ts;
  for (int t = 0; t < o.threads; ++t) ts.emplace_back(worker, t);
  for (auto& t : ts) t.join();
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  {
    std::lock_guard lock(pm);
    finished = true;
  }
  pcv.notify_all();
  progress.join();

  std::vector<double> all, rep, uniq;
  std::vector<double> built_ms, built_encode_ms, built_ratio;  // replies built for the request
  size_t bytes_all = 0, bytes_rep = 0, bytes_uniq = 0;
  for (const auto& v : samples)
    for (const Sample& s : v) {
      if (!s.repeated && s.encode_ms > 0) {
        built_ms.push_back(s.ms);
        built_encode_ms.push_back(s.encode_ms);
        built_ratio.push_back(s.ms / s.encode_ms);
      }
      all.push_back(s.ms);
      bytes_all += s.bytes;
      (s.repeated ? rep : uniq).push_back(s.ms);
      (s.repeated ? bytes_rep : bytes_uniq) += s.bytes;
    }
  const long n = done.load();
  std::printf("load: %ld requests in %.2f s with %d threads (%s), %.0f%% repeated from %d combinations, %.0f%% POST\n", n, secs,
              o.threads, o.keep_alive ? "keep-alive" : "a connection per request", 100 * o.repeat_fraction, o.distinct,
              100 * o.post_fraction);
  std::printf("load: %.1f requests/s, %ld errors, %zu distinct bodies decoded with draco::Decoder\n", double(n) / secs, errors.load(),
              checker.decoded());
  auto line = [](const char* what, const std::vector<double>& v, size_t bytes) {
    if (v.empty()) return;
    const Percentiles p = percentiles(v);
    std::printf("latency %-9s n=%-7zu p50 %.3f ms  p90 %.3f ms  p99 %.3f ms  max %.3f ms  %.0f bytes/reply\n", what, v.size(), p.p50,
                p.p90, p.p99, p.max, double(bytes) / double(v.size()));
  };
  line("all", all, bytes_all);
  line("repeated", rep, bytes_rep);
  line("unique", uniq, bytes_uniq);
  // Machine-readable summary (bench/side_by_side.sh reads these).
  const Percentiles pa = percentiles(all), pu = percentiles(uniq), pr = percentiles(rep);
  std::printf("result rps %.1f\nresult errors %ld\nresult p50_ms %.4f\nresult p90_ms %.4f\nresult p99_ms %.4f\n", double(n) / secs,
              errors.load(), pa.p50, pa.p90, pa.p99);
  std::printf("result unique_p50_ms %.4f\nresult repeated_p50_ms %.4f\nresult bytes_per_reply %.0f\n", pu.p50, pr.p50,
              all.empty() ? 0.0 : double(bytes_all) / double(all.size()));
  if (!built_ms.empty()) {
    // Each unique reply the server built says how long its Draco encode took (Server-Timing):
    // the latency against the encode of that very mesh, measured at the same moment.
    const double lat = percentiles(built_ms).p50, enc = percentiles(built_encode_ms).p50;
    std::printf("latency built     n=%-7zu p50 %.3f ms against the server's own Draco encode p50 %.3f ms: %.3f x "
                "(median of per-request ratios %.3f x)\n",
                built_ms.size(), lat, enc, lat / enc, percentiles(built_ratio).p50);
    std::printf("result built_p50_ms %.4f\nresult built_encode_p50_ms %.4f\nresult built_p50_over_encode %.4f\n"
                "result built_ratio_p50 %.4f\n",
                lat, enc, lat / enc, percentiles(built_ratio).p50);
  }
  if (!error_kinds.empty()) {
    std::printf("errors by kind:\n");
    for (const auto& [k, c] : error_kinds) std::printf("  %ld x %s\n", c, k.c_str());
  }
  return errors.load() == 0 && n > 0 ? 0 : 1;
}

// --- the storage claims -----------------------------------------------------------------------

struct Claim {
  std::string what;
  double value, limit;  // holds when 0 < value <= limit
  bool target;          // a storage target (advisory with --targets-advisory), else consistency
};

std::string with_commas(double v) {
  std::string s = std::to_string(static_cast<long long>(std::llround(v)));
  for (int i = int(s.size()) - 3; i > 0; i -= 3) s.insert(size_t(i), ",");
  return s;
}

// The storage claims. The model's bytes come from /v1/storage (in_memory.neutral_bytes and
// total_bytes, proto/openapi.yaml Storage); the faces they stand for (the neutral and every AU
// at weight 1, the default resolution) are fetched here as uncompressed glb and summed, so
// the denominators are bytes actually sent, not the server's own arithmetic. /v1/storage's
// figures for its sample face must equal the replies for that face.
int run_claims(const Options& o, const std::string& model_id) {
  auto client = make_client(o);
  std::vector<std::string> aus;
  double neutral_stored = 0;  // the neutral's quantized coefficients as the .pdef stores them
  {
    auto r = client->Get("/v1/models/" + model_id);
    const json facts = r && r->status == 200 ? json::parse(r->body, nullptr, false) : json();
    if (facts.is_object() && facts.contains("bytes") && facts["bytes"].is_object())
      neutral_stored = facts["bytes"].value("neutral_q16", 0.0);
    if (facts.is_object() && facts.contains("aus"))
      for (const auto& a : facts["aus"])
        if (a.is_object() && a.contains("name")) aus.push_back(a["name"].get<std::string>());
    if (aus.empty()) {
      std::printf("claims: FAIL GET /v1/models/%s lists no AUs\n", model_id.c_str());
      return 1;
    }
  }
  int failures = 0;
  auto fetch = [&](const std::string& path, const std::string& format, bool draco, std::string* body) -> bool {
    auto r = client->Get(path);
    const char* want = format == "obj" ? "text/plain" : "model/gltf-binary";
    if (!r || r->status != 200 || header_or(r, "Content-Type").rfind(want, 0) != 0) {
      std::printf("claims: FAIL GET %s: %s\n", path.c_str(),
                  r ? ("status " + std::to_string(r->status) + ", " + header_or(r, "Content-Type")).c_str()
                    : httplib::to_string(r.error()).c_str());
      failures++;
      return false;
    }
    const GlbFacts f = format == "obj" ? check_obj(r->body) : check_glb(r->body);
    if (!f.ok || draco != f.draco) {
      std::printf("claims: FAIL GET %s does not check: %s\n", path.c_str(), f.ok ? "wrong compression" : f.error.c_str());
      failures++;
      return false;
    }
    *body = std::move(r->body);
    return true;
  };

  auto r = client->Get("/v1/storage");
  const json storage = r && r->status == 200 ? json::parse(r->body, nullptr, false) : json();
  json st;
  if (storage.is_object() && storage.contains("models") && storage["models"].is_array())
    for (const auto& m : storage["models"])
      if (m.is_object() && m.value("model", std::string()) == model_id) st = m;
  if (!st.is_object()) {
    std::printf("claims: FAIL GET /v1/storage has no entry for model %s: %s\n", model_id.c_str(),
                r ? r->body.substr(0, 300).c_str() : httplib::to_string(r.error()).c_str());
    return 1;
  }
  const json& mem = st.value("in_memory", json::object());
  const double total = mem.value("total_bytes", 0.0), neutral_bytes = mem.value("neutral_bytes", 0.0);
  const double parts = mem.value("neutral_bytes", 0.0) + mem.value("uv_bytes", 0.0) + mem.value("descriptors_bytes", 0.0);
  double per_descriptor = 0;
  if (mem.contains("descriptors") && mem["descriptors"].is_array())
    for (const auto& d : mem["descriptors"]) per_descriptor += d.value("bytes", 0.0);
  const double pdef_bytes = st.value("pdef_file_bytes", 0.0);
  std::printf("claims: model %s (%zu AUs): in memory %s B (neutral %s, uv %s, descriptors %s), .pdef file %s B\n", model_id.c_str(),
              aus.size(), with_commas(total).c_str(), with_commas(neutral_bytes).c_str(), with_commas(mem.value("uv_bytes", 0.0)).c_str(),
              with_commas(mem.value("descriptors_bytes", 0.0)).c_str(), with_commas(pdef_bytes).c_str());
  if (parts != total || per_descriptor != mem.value("descriptors_bytes", 0.0)) {
    std::printf("claims: FAIL /v1/storage in_memory parts (%s, descriptors listed %s) do not add up to total_bytes %s\n",
                with_commas(parts).c_str(), with_commas(per_descriptor).c_str(), with_commas(total).c_str());
    failures++;
  }

  // The faces the model stands for, as uncompressed glb.
  const std::string m = "&model=" + model_id;
  std::string neutral_plain, body;
  fetch("/v1/face?format=glb&compression=none" + m, "glb", false, &neutral_plain);
  double faces_bytes = double(neutral_plain.size());
  for (const std::string& a : aus)
    if (fetch("/v1/face?format=glb&compression=none&aus=" + a + ":1" + m, "glb", false, &body)) faces_bytes += double(body.size());

  // /v1/storage's sample face, in the three encodings.
  const json& face = st.value("face", json::object());
  char ew[32];
  std::snprintf(ew, sizeof ew, "%g", face.value("expression_weight", 1.0));
  std::string q = m;
  if (!face.value("expression", std::string()).empty()) q += "&expression=" + face.value("expression", std::string()) + ":" + ew;
  if (face.contains("resolution") && face["resolution"].is_object())
    for (const char* k : {"u_per_patch", "v_samples"})
      if (face["resolution"].contains(k)) q += std::string("&") + k + "=" + std::to_string(face["resolution"][k].get<int>());
  std::string obj, plain, draco;
  fetch("/v1/face?format=obj&compression=none" + q, "obj", false, &obj);
  fetch("/v1/face?format=glb&compression=none" + q, "glb", false, &plain);
  fetch("/v1/face?format=glb&compression=draco" + q, "glb", true, &draco);
  auto same = [&](const char* key, size_t got) {
    const double said = face.value(key, -1.0);
    const bool ok = said == double(got);
    std::printf("claims: %s /v1/storage face.%s = %s bytes, the reply had %s\n", ok ? "ok    " : "FAIL  ", key, with_commas(said).c_str(),
                with_commas(double(got)).c_str());
    failures += !ok;
  };
  same("obj_bytes", obj.size());
  same("glb_bytes", plain.size());
  same("draco_glb_bytes", draco.size());

  auto ratio = [](double a, size_t b) { return a / double(std::max<size_t>(b, 1)); };
  // The targets are storage claims (the thesis's 93 KB is a file size), so they take the model
  // as stored: the .pdef file, and the neutral's 16-bit coefficients inside it (before deflate).
  // What the server holds in memory, as doubles, is printed beside them for comparison.
  const std::vector<Claim> claims{
      {"whole model as stored (.pdef " + with_commas(pdef_bytes) + " B: neutral, uv, " + std::to_string(aus.size()) +
           " descriptors) / the " + std::to_string(aus.size() + 1) + " faces (neutral, each AU at 1) as uncompressed glb (" +
           with_commas(faces_bytes) + " B)",
       pdef_bytes / faces_bytes, 0.01, true},
      {"neutral part as stored (" + with_commas(neutral_stored) + " B of 16-bit coefficients) / one uncompressed neutral face glb (" +
           with_commas(double(neutral_plain.size())) + " B)",
       ratio(neutral_stored, neutral_plain.size()), 0.02, true},
      {"Draco glb reply (" + with_commas(double(draco.size())) + " B) / uncompressed glb (" + with_commas(double(plain.size())) + " B)",
       ratio(double(draco.size()), plain.size()), 1.0, false},
      {"uncompressed glb / OBJ text (" + with_commas(double(obj.size())) + " B)", ratio(double(plain.size()), obj.size()), 1.0, false},
  };
  for (const Claim& c : claims) {
    const bool ok = c.value <= c.limit && c.value > 0;
    const bool counts = !c.target || !o.targets_advisory;
    std::printf("claims: %s %s: %.3f%% (limit %.0f%%)\n", ok ? "ok    " : counts ? "FAIL  " : "MISSED", c.what.c_str(), 100 * c.value,
                100 * c.limit);
    failures += !ok && counts;
  }
  // For comparison, not a claim: the model as the server holds it in memory (doubles).
  std::printf("claims: info whole model in memory (%s B) / the faces as uncompressed glb: %.3f%%\n", with_commas(total).c_str(),
              100 * total / faces_bytes);
  std::printf("claims: info neutral in memory (%s B) / one uncompressed neutral face glb: %.3f%%\n",
              with_commas(neutral_bytes).c_str(), 100 * ratio(neutral_bytes, neutral_plain.size()));
  std::printf("result model %s\n", model_id.c_str());
  std::printf("result model_bytes %.0f\nresult neutral_bytes %.0f\nresult faces_uncompressed_bytes %.0f\n", total, neutral_bytes, faces_bytes);
  std::printf("result neutral_glb_bytes %zu\nresult face_obj_bytes %zu\nresult face_glb_bytes %zu\nresult face_draco_glb_bytes %zu\n",
              neutral_plain.size(), obj.size(), plain.size(), draco.size());
  std::printf("result model_per_faces %.6f\nresult neutral_per_face %.6f\nresult claims_failed %d\n", pdef_bytes / faces_bytes,
              ratio(neutral_stored, neutral_plain.size()), failures);
  std::printf("result model_in_memory_per_faces %.6f\nresult neutral_in_memory_per_face %.6f\n", total / faces_bytes,
              ratio(neutral_bytes, neutral_plain.size()));
  return failures == 0 ? 0 : 1;
}

int run(const Options& o) {
  auto client = make_client(o);
  const auto t0 = Clock::now();
  while (true) {  // wait until the server is ready
    auto r = client->Get("/readyz");
    if (r && r->status == 200) break;
    if (std::chrono::duration<double>(Clock::now() - t0).count() > o.wait_s) {
      std::fprintf(stderr, "pdeface-loadtest: %s:%d not ready after %.0f s\n", o.host.c_str(), o.port, o.wait_s);
      return 2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::string id = o.model;
  if (id.empty()) {
    auto r = client->Get("/v1/models");
    const json j = r && r->status == 200 ? json::parse(r->body, nullptr, false) : json();
    const json& list = j.is_object() && j.contains("models") ? j["models"] : j;
    if (j.is_object() && j.contains("default") && j["default"].is_string()) id = j["default"];
    else if (list.is_array() && !list.empty() && list[0].contains("id")) id = list[0]["id"];
    if (id.empty()) {
      std::fprintf(stderr, "pdeface-loadtest: GET /v1/models gave no model id\n");
      return 2;
    }
  }
  auto r = client->Get("/v1/models/" + id);
  const json facts = r && r->status == 200 ? json::parse(r->body, nullptr, false) : json();
  std::vector<std::string> aus;
  if (facts.is_object() && facts.contains("aus"))
    for (const auto& a : facts["aus"]) aus.push_back(a.is_string() ? a.get<std::string>() : a.value("name", std::string()));
  aus.erase(std::remove(aus.begin(), aus.end(), std::string()), aus.end());
  if (aus.empty()) {
    std::fprintf(stderr, "pdeface-loadtest: GET /v1/models/%s lists no AUs\n", id.c_str());
    return 2;
  }
  std::printf("server %s:%d, model %s with %zu AUs\n", o.host.c_str(), o.port, id.c_str(), aus.size());
  std::fflush(stdout);
  int rc = 0;
  if (o.load) rc |= run_load(o, aus);
  std::fflush(stdout);
  if (o.claims) {
    std::vector<std::string> ids;
    if (!o.model.empty()) {
      ids.push_back(o.model);
    } else {
      auto lr = client->Get("/v1/models");
      const json j = lr && lr->status == 200 ? json::parse(lr->body, nullptr, false) : json();
      if (j.is_object() && j.contains("models"))
        for (const auto& m : j["models"])
          if (m.is_object() && m.contains("id")) ids.push_back(m["id"].get<std::string>());
    }
    for (const std::string& m : ids) rc |= run_claims(o, m);
  }
  std::printf("%s\n", rc == 0 ? "PASS" : "FAIL");
  return rc;
}

}  // namespace
}  // namespace pdeface::loadtest

int main(int argc, char** argv) {
  return pdeface::loadtest::run(pdeface::loadtest::parse_args(argc, argv));
}
