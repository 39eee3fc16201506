// Fuzz entry point for the service's request parsers and validation
// (server/synthesis_request.h, FaceService::prepare and render).
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "core/model/synthetic_models.h"
#include "core/surface/tessellate.h"
#include "fuzz/fuzz_check.h"
#include "fuzz/fuzz_targets.h"
#include "server/face_service.h"
#include "server/model_registry.h"
#include "server/synthesis_request.h"

namespace pdeface::fuzz {

namespace {

using server::FaceService;

// One service for the whole run: a small head (2 modes, 13 samples a curve) with its AUs.
FaceService& service() {
  static FaceService* s = [] {
    server::ModelRegistry registry;
    PDEFACE_FUZZ_CHECK(registry.add_model(make_analytic_head_model(2, 13)).is_ok());
    server::ServiceOptions options;
    options.reply_cache_bytes = 1u << 20;
    options.basis_cache_bytes = 8u << 20;
    auto created = FaceService::create(std::move(registry), options);
    PDEFACE_FUZZ_CHECK(created.has_value());
    return std::move(created).value().release();
  }();
  return *s;
}

int hex(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// application/x-www-form-urlencoded decoding, as httplib does for query strings.
std::string decode(std::string_view s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && hex(s[i + 1]) >= 0 && hex(s[i + 2]) >= 0) {
      out.push_back(char(hex(s[i + 1]) * 16 + hex(s[i + 2])));
      i += 2;
    } else {
      out.push_back(s[i] == '+' ? ' ' : s[i]);
    }
  }
  return out;
}

std::multimap<std::string, std::string> parse_query(std::string_view q) {
  std::multimap<std::string, std::string> params;
  while (!q.empty()) {
    const size_t amp = q.find('&');
    const std::string_view pair = q.substr(0, amp);
    const size_t eq = pair.find('=');
    params.emplace(decode(pair.substr(0, eq)), eq == std::string_view::npos ? "" : decode(pair.substr(eq + 1)));
    if (amp == std::string_view::npos) break;
    q.remove_prefix(amp + 1);
  }
  return params;
}

}  // namespace

int request(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const bool json = !text.empty() && (text[0] == '{' || text[0] == ' ' || text[0] == '\n' || text[0] == '\t');
  auto req = json ? server::parse_synthesis_json(text) : server::parse_synthesis_query(parse_query(text));
  if (!req) {
    PDEFACE_FUZZ_CHECK(!req.status().message().empty());
    return 0;
  }
  FaceService& svc = service();
  auto prepared = svc.prepare(*req);
  if (!prepared) {
    PDEFACE_FUZZ_CHECK(!prepared.status().message().empty());
    return 0;
  }
  const Resolution& r = prepared->resolution;
  const int64_t rows = int64_t(prepared->model->model.patch_count()) * r.u_per_patch + 1;
  PDEFACE_FUZZ_CHECK(r.u_per_patch >= 1 && r.u_per_patch <= kMaxUPerPatch);
  PDEFACE_FUZZ_CHECK(r.v_samples >= 3 && r.v_samples <= kMaxVSamples);
  PDEFACE_FUZZ_CHECK(rows * r.v_samples <= kMaxGridVertices);
  PDEFACE_FUZZ_CHECK(!prepared->canonical.empty() && !prepared->etag.empty());
  for (const auto& [index, weight] : prepared->resolved.weights) {
    PDEFACE_FUZZ_CHECK(index >= 0 && size_t(index) < prepared->model->model.descriptors.size());
    PDEFACE_FUZZ_CHECK(std::isfinite(weight));
  }
  // Rendering costs a solve and an encode: only for small grids, to keep the fuzzer fast.
  if (rows * r.v_samples <= 1200) {
    auto reply = svc.render(*prepared);
    PDEFACE_FUZZ_CHECK(reply.has_value());
    PDEFACE_FUZZ_CHECK(!(*reply)->body.empty());
    PDEFACE_FUZZ_CHECK((*reply)->vertex_count == size_t(rows * r.v_samples));
    PDEFACE_FUZZ_CHECK((*reply)->etag == prepared->etag);
  }
  return 0;
}

}  // namespace pdeface::fuzz
