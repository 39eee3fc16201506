// Fuzz entry point for the avatar companion-file loader (core/formats/avatar_io.h).
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>

#include "core/formats/avatar_io.h"
#include "core/base/byte_io.h"
#include "fuzz/fuzz_check.h"
#include "fuzz/fuzz_targets.h"

namespace pdeface::fuzz {

namespace {

// A .avatar file around a raw payload: the header of proto/avatar-format.md, the payload
// deflated, and the CRC-32 over the whole file with its own field zero.
std::string wrap_avatar_payload(std::string_view raw) {
  uLongf len = compressBound(uLong(raw.size()));
  std::string stored(len, '\0');
  if (compress2(reinterpret_cast<Bytef*>(stored.data()), &len, reinterpret_cast<const Bytef*>(raw.data()),
                uLong(raw.size()), 1) != Z_OK) {
    return {};
  }
  stored.resize(len);
  ByteWriter w;
  w.bytes("PDAV");
  w.u16(kAvatarVersion);
  w.u16(0);
  w.u32(uint32_t(stored.size()));
  w.u32(uint32_t(raw.size()));
  w.u32(0);
  w.bytes(stored);
  std::string f = std::move(w.data());
  const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(f.data()), uInt(f.size())));
  for (int i = 0; i < 4; ++i) f[16 + size_t(i)] = char((crc >> (8 * i)) & 0xff);
  return f;
}

bool same_deltas(const std::vector<AvatarPartDelta>& a, const std::vector<AvatarPartDelta>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].vertices != b[i].vertices || a[i].deltas != b[i].deltas) return false;
  }
  return true;
}

// Within one quantum (the part's extent on that axis / 65535, as the saver quantizes) plus
// float rounding of the stored minimum.
bool near_quantized(const std::vector<float>& a, const std::vector<float>& b, int dims) {
  if (a.size() != b.size()) return false;
  const size_t n = a.size() / size_t(dims);
  for (int d = 0; d < dims; ++d) {
    float lo = a[size_t(d)], hi = lo;
    for (size_t i = 0; i < n; ++i) {
      lo = std::min(lo, a[i * size_t(dims) + size_t(d)]);
      hi = std::max(hi, a[i * size_t(dims) + size_t(d)]);
    }
    const double tol = (double(hi) - double(lo)) / 65535.0 + 1e-6 * std::max(std::abs(double(lo)), std::abs(double(hi))) + 1e-30;
    for (size_t i = 0; i < n; ++i) {
      if (std::abs(double(a[i * size_t(dims) + size_t(d)]) - double(b[i * size_t(dims) + size_t(d)])) > tol) return false;
    }
  }
  return true;
}

bool same_avatar(const AvatarModel& a, const AvatarModel& b) {
  if (a.model_id != b.model_id || a.parts.size() != b.parts.size() || a.shapes.size() != b.shapes.size() ||
      a.descriptors.size() != b.descriptors.size() || a.eyes.size() != b.eyes.size()) {
    return false;
  }
  for (size_t i = 0; i < a.parts.size(); ++i) {
    const AvatarPart &x = a.parts[i], &y = b.parts[i];
    if (x.name != y.name || x.material != y.material || x.indices != y.indices) return false;
    if (!near_quantized(x.positions, y.positions, 3) || !near_quantized(x.uvs, y.uvs, 2)) return false;
  }
  for (size_t k = 0; k < a.shapes.size(); ++k) {
    if (a.shapes[k].name != b.shapes[k].name || !same_deltas(a.shapes[k].parts, b.shapes[k].parts)) return false;
  }
  for (size_t d = 0; d < a.descriptors.size(); ++d) {
    if (a.descriptors[d].name != b.descriptors[d].name || a.descriptors[d].terms != b.descriptors[d].terms) return false;
  }
  const AvatarSeam &s = a.seam, &t = b.seam;
  if (s.part != t.part || s.ring != t.ring || s.ring_t != t.ring_t || s.blend_vertices != t.blend_vertices ||
      s.blend_ring != t.blend_ring || s.blend_weight != t.blend_weight) {
    return false;
  }
  for (size_t e = 0; e < a.eyes.size(); ++e) {
    if (a.eyes[e].part != b.eyes[e].part || !std::equal(a.eyes[e].centre, a.eyes[e].centre + 3, b.eyes[e].centre)) {
      return false;
    }
  }
  return true;
}

}  // namespace

int avatar(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  std::string wrapped;
  if (bytes.substr(0, 4) != "PDAV") {
    wrapped = wrap_avatar_payload(bytes);
    bytes = wrapped;
  }
  auto a = load_avatar(bytes);
  if (!a) {
    PDEFACE_FUZZ_CHECK(!a.status().message().empty());
    PDEFACE_FUZZ_CHECK(a.status().field() == "avatar");
    return 0;
  }
  PDEFACE_FUZZ_CHECK(validate_avatar(*a).is_ok());
  PDEFACE_FUZZ_CHECK(a->vertex_count() <= kMaxAvatarVertices && a->triangle_count() <= kMaxAvatarTriangles);
  auto saved = save_avatar(*a);
  PDEFACE_FUZZ_CHECK(saved.has_value());
  auto again = load_avatar(*saved);
  PDEFACE_FUZZ_CHECK(again.has_value());
  PDEFACE_FUZZ_CHECK(same_avatar(*a, *again));
  return 0;
}

}  // namespace pdeface::fuzz
