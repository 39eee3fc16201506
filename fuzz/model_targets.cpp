// Fuzz entry points for the model-file loaders (core/formats/model_io.h).
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <string>
#include <string_view>

#include "core/formats/model_io.h"
#include "core/surface/tessellate.h"
#include "fuzz/fuzz_check.h"
#include "fuzz/fuzz_targets.h"

namespace pdeface::fuzz {

namespace {

void put_u16(std::string& s, uint16_t v) {
  s.push_back(char(v & 0xff));
  s.push_back(char(v >> 8));
}
void put_u32(std::string& s, uint32_t v) {
  put_u16(s, uint16_t(v & 0xffff));
  put_u16(s, uint16_t(v >> 16));
}

// A .pdef file around an uncompressed payload, with a correct header and checksum
// (proto/model-format.md).
std::string wrap_payload(std::string_view payload, uint16_t version) {
  std::string f = "PDEF";
  put_u16(f, version);
  put_u16(f, 0);  // flags: not deflated
  put_u32(f, uint32_t(payload.size()));
  put_u32(f, uint32_t(payload.size()));
  f.append(payload);
  put_u32(f, uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(f.data()), uInt(f.size()))));
  return f;
}

bool same_model(const FaceModel& a, const FaceModel& b) {
  if (a.id != b.id || a.name != b.name || a.units != b.units || a.source != b.source || a.licence != b.licence ||
      a.modes != b.modes || a.closure != b.closure || a.smoothing != b.smoothing || a.neutral != b.neutral ||
      a.uv.size() != b.uv.size() || a.descriptors.size() != b.descriptors.size()) {
    return false;
  }
  if (a.uv.size() != 0 && a.uv != b.uv) return false;
  if (a.arkit_names.size() != b.arkit_names.size()) return false;
  for (size_t i = 0; i < a.arkit_names.size(); ++i) {
    const ArkitShape &x = a.arkit_names[i], &y = b.arkit_names[i];
    if (x.name != y.name || x.terms.size() != y.terms.size()) return false;
    for (size_t t = 0; t < x.terms.size(); ++t) {
      if (x.terms[t].au != y.terms[t].au || x.terms[t].weight != y.terms[t].weight) return false;
    }
  }
  for (size_t i = 0; i < a.descriptors.size(); ++i) {
    const Descriptor &x = a.descriptors[i], &y = b.descriptors[i];
    if (x.name != y.name || x.rows != y.rows || x.delta.rows() != y.delta.rows() || x.delta.cols() != y.delta.cols())
      return false;
    if (x.delta.size() != 0 && x.delta != y.delta) return false;
  }
  return true;
}

// What every loaded model promises the server: it solves, at the smallest grid, to finite
// positions and unit normals, neutral and with every descriptor at the largest summed weight.
void check_solves(const FaceModel& m) {
  const Resolution res{1, 3};
  DescriptorWeights all;
  for (size_t i = 0; i < m.descriptors.size(); ++i) all.emplace_back(int(i), 2.0);
  for (const DescriptorWeights& w : {DescriptorWeights{}, all}) {
    auto samples = solve_surface(m, compose(m, w), res);
    PDEFACE_FUZZ_CHECK(samples.has_value());
    const Mesh mesh = build_mesh(*samples, m.metres_per_unit(), res.u_per_patch);
    for (float p : mesh.positions) PDEFACE_FUZZ_CHECK(std::isfinite(p));
    for (float n : mesh.normals) PDEFACE_FUZZ_CHECK(std::isfinite(n));
  }
}

// A model a loader accepted: valid, the same model after `save` then `load`, and it solves.
template <typename Save, typename Load>
void check_round_trip(const FaceModel& m, Save save, Load load) {
  PDEFACE_FUZZ_CHECK(validate_model(m).is_ok());
  auto saved = save(m);
  PDEFACE_FUZZ_CHECK(saved.has_value());
  auto again = load(*saved);
  PDEFACE_FUZZ_CHECK(again.has_value());
  PDEFACE_FUZZ_CHECK(same_model(m, *again));
  check_solves(m);
}

}  // namespace

int model_pdef(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  std::string wrapped;
  const bool bare = bytes.substr(0, 4) != "PDEF";
  if (bare) {
    wrapped = wrap_payload(bytes, kPdefVersion);
    bytes = wrapped;
  }
  auto m = load_pdef(bytes);
  if (!m && bare) {
    // A bare payload with a name table after its descriptors is a version 3 one.
    wrapped = wrap_payload(std::string_view(reinterpret_cast<const char*>(data), size), kPdefVersion3);
    m = load_pdef(wrapped);
  }
  if (!m) {
    PDEFACE_FUZZ_CHECK(!m.status().message().empty());
    return 0;
  }
  check_round_trip(*m, [](const FaceModel& x) { return save_pdef(x, {CoefficientEncoding::kFloat64, /*deflate=*/false}); },
                   [](const std::string& s) { return load_pdef(s); });
  return 0;
}

int model_json(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto m = load_model_json(text);
  if (!m) {
    PDEFACE_FUZZ_CHECK(!m.status().message().empty());
    return 0;
  }
  check_round_trip(*m, [](const FaceModel& x) { return save_model_json(x); },
                   [](const std::string& s) { return load_model_json(s); });
  return 0;
}

}  // namespace pdeface::fuzz
