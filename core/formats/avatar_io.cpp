#include "core/formats/avatar_io.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <zlib.h>

#include "core/base/byte_io.h"

namespace pdeface {

namespace {

constexpr char kMagic[4] = {'P', 'D', 'A', 'V'};
constexpr size_t kHeaderBytes = 20;  // magic, version, flags, stored, raw, crc

Status corrupt(const std::string& what) { return data_loss("corrupt avatar file: " + what, "avatar"); }

// Per axis of a dims-wide array: minimum, step over 65535 levels, then all of axis 0's
// quantized values, then axis 1's ... (axis-major: deflate finds more runs).
void put_quantized(ByteWriter& w, const std::vector<float>& v, int dims) {
  const size_t n = v.size() / size_t(dims);
  std::vector<float> lo(static_cast<size_t>(dims)), step(static_cast<size_t>(dims));
  for (int d = 0; d < dims; ++d) {
    float mn = std::numeric_limits<float>::infinity(), mx = -mn;
    for (size_t i = 0; i < n; ++i) {
      mn = std::min(mn, v[i * size_t(dims) + size_t(d)]);
      mx = std::max(mx, v[i * size_t(dims) + size_t(d)]);
    }
    lo[size_t(d)] = mn;
    // A step that underflows to zero (an extent of a few denormals) would divide 0 by 0:
    // such an axis is stored as flat, every value its minimum (off by less than 1e-40).
    const float st = float((double(mx) - double(mn)) / 65535.0);
    step[size_t(d)] = mx > mn && st > 0 ? st : 1.0f;
    w.f32(lo[size_t(d)]);
    w.f32(step[size_t(d)]);
  }
  for (int d = 0; d < dims; ++d) {
    for (size_t i = 0; i < n; ++i) {
      const double q = std::round((double(v[i * size_t(dims) + size_t(d)]) - lo[size_t(d)]) / step[size_t(d)]);
      w.u16(uint16_t(std::clamp(q, 0.0, 65535.0)));
    }
  }
}

bool get_quantized(ByteReader& r, std::vector<float>& v, size_t n, int dims) {
  std::vector<double> lo(static_cast<size_t>(dims)), step(static_cast<size_t>(dims));
  for (int d = 0; d < dims; ++d) {
    lo[size_t(d)] = r.f32();
    step[size_t(d)] = r.f32();
    if (!std::isfinite(lo[size_t(d)]) || !std::isfinite(step[size_t(d)]) || !(step[size_t(d)] > 0) ||
        std::abs(lo[size_t(d)]) > 1e6 || step[size_t(d)] > 1e3) {
      return false;
    }
  }
  if (!r.count_fits(n * size_t(dims), 2, kMaxAvatarVertices * 3)) return false;
  v.assign(n * size_t(dims), 0.0f);
  for (int d = 0; d < dims; ++d) {
    for (size_t i = 0; i < n; ++i) v[i * size_t(dims) + size_t(d)] = float(lo[size_t(d)] + r.u16() * step[size_t(d)]);
  }
  return r.ok();
}

void put_ascending(ByteWriter& w, const std::vector<uint32_t>& v) {
  w.varint(uint32_t(v.size()));
  uint32_t prev = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    w.varint(i ? v[i] - prev : v[i]);
    prev = v[i];
  }
}

bool get_ascending(ByteReader& r, std::vector<uint32_t>& v, size_t cap) {
  const uint32_t n = r.varint();
  if (!r.count_fits(n, 1, cap)) return false;
  v.resize(n);
  uint64_t prev = 0;
  for (uint32_t i = 0; i < n; ++i) {
    const uint64_t x = uint64_t(r.varint()) + (i ? prev : 0);
    if (x > std::numeric_limits<uint32_t>::max()) return false;
    v[i] = uint32_t(x);
    prev = x;
  }
  return r.ok();
}

}  // namespace

std::string avatar_path_for(const std::string& model_path) {
  const size_t slash = model_path.find_last_of('/');
  const size_t dot = model_path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return model_path + ".avatar";
  return model_path.substr(0, dot) + ".avatar";
}

Expected<std::string> save_avatar(const AvatarModel& a) {
  PDEFACE_RETURN_IF_ERROR(validate_avatar(a));
  ByteWriter p;
  p.str8(a.model_id);
  p.u8(uint8_t(a.parts.size()));
  for (const AvatarPart& part : a.parts) {
    p.str8(part.name);
    p.u8(uint8_t(part.material));
    p.u32(uint32_t(part.vertex_count()));
    p.u32(uint32_t(part.indices.size() / 3));
    put_quantized(p, part.positions, 3);
    put_quantized(p, part.uvs, 2);
    int64_t prev = 0;
    for (uint32_t i : part.indices) {
      p.zigzag(int64_t(i) - prev);
      prev = i;
    }
  }
  auto put_deltas = [&](const std::vector<AvatarPartDelta>& parts, const std::string& field) -> Status {
    for (const AvatarPartDelta& pd : parts) {
      put_ascending(p, pd.vertices);
      for (int c = 0; c < 3; ++c) {
        for (size_t k = 0; k < pd.vertices.size(); ++k) {
          const double q = std::round(pd.deltas[3 * k + size_t(c)] / kAvatarDeltaStep);
          if (q < -32768 || q > 32767) return out_of_range("a delta over 1.6 m", field);
          p.u16(uint16_t(int16_t(q)));
        }
      }
    }
    return Status::ok();
  };
  p.u16(uint16_t(a.shapes.size()));
  for (const AvatarShape& sh : a.shapes) {
    p.str8(sh.name);
    PDEFACE_RETURN_IF_ERROR(put_deltas(sh.parts, "shapes." + sh.name));
  }
  p.u16(uint16_t(a.descriptors.size()));
  for (const AvatarDescriptor& d : a.descriptors) {
    p.str8(d.name);
    p.u8(uint8_t(d.terms.size()));
    for (const auto& [shape, w] : d.terms) {
      p.u16(uint16_t(shape));
      p.f32(w);
    }
  }
  const AvatarSeam& s = a.seam;
  p.u8(uint8_t(s.part));
  p.varint(uint32_t(s.ring.size()));
  int64_t prev = 0;
  for (uint32_t v : s.ring) {
    p.zigzag(int64_t(v) - prev);
    prev = v;
  }
  uint32_t prev_t = 0;
  for (size_t k = 0; k < s.ring_t.size(); ++k) {
    // t in [0, 4) as a multiple of 2^-16; strictly ascending after rounding.
    const uint32_t q = uint32_t(std::lround(double(s.ring_t[k]) * 65536.0));
    if (q >= 4u * 65536u || (k && q <= prev_t)) return invalid_argument("ring t too close to quantize", "seam.ring_t");
    p.varint(k ? q - prev_t : q);
    prev_t = q;
  }
  p.varint(uint32_t(s.blend_vertices.size()));
  prev = 0;
  for (size_t k = 0; k < s.blend_vertices.size(); ++k) {
    p.zigzag(int64_t(s.blend_vertices[k]) - prev);
    prev = s.blend_vertices[k];
  }
  for (uint32_t r : s.blend_ring) p.varint(r);
  for (float w : s.blend_weight) p.u8(uint8_t(std::clamp(std::lround(double(w) * 255.0) - 1, 0L, 254L)));
  p.u8(uint8_t(a.eyes.size()));
  for (const AvatarEye& e : a.eyes) {
    p.u8(uint8_t(e.part));
    for (float c : e.centre) p.f32(c);
  }

  const std::string& raw = p.data();
  if (raw.size() > kMaxAvatarFileBytes) return out_of_range("avatar is larger than the format's cap", "avatar");
  uLongf len = compressBound(uLong(raw.size()));
  std::string stored(len, '\0');
  if (compress2(reinterpret_cast<Bytef*>(stored.data()), &len, reinterpret_cast<const Bytef*>(raw.data()),
                uLong(raw.size()), 9) != Z_OK) {
    return internal_error("zlib compression failed");
  }
  stored.resize(len);
  ByteWriter out;
  out.data().append(kMagic, 4);
  out.u16(kAvatarVersion);
  out.u16(0);
  out.u32(uint32_t(stored.size()));
  out.u32(uint32_t(raw.size()));
  out.u32(0);  // CRC placeholder, over the whole file with this field zero
  out.data() += stored;
  const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(out.data().data()), uInt(out.data().size())));
  std::string bytes = std::move(out.data());
  for (int i = 0; i < 4; ++i) bytes[16 + size_t(i)] = char((crc >> (8 * i)) & 0xff);
  return bytes;
}

Expected<AvatarModel> load_avatar(std::string_view bytes) {
  if (bytes.size() < kHeaderBytes) return corrupt("truncated (shorter than the header)");
  if (bytes.size() > kMaxAvatarFileBytes) return out_of_range("avatar file is larger than 64 MiB", "avatar");
  if (std::memcmp(bytes.data(), kMagic, 4) != 0) return corrupt("not an avatar file (bad magic)");
  ByteReader h(bytes.substr(4, kHeaderBytes - 4));
  const uint16_t version = h.u16(), flags = h.u16();
  const uint32_t stored_len = h.u32(), raw_len = h.u32(), want_crc = h.u32();
  if (version != kAvatarVersion) {
    return data_loss("unsupported avatar version " + std::to_string(version) + " (this build reads version 1)",
                     "avatar");
  }
  if (flags != 0) return corrupt("unknown flags");
  if (size_t(stored_len) != bytes.size() - kHeaderBytes) return corrupt("truncated or padded");
  if (raw_len > kMaxAvatarFileBytes) return corrupt("payload size over the cap");
  std::string zeroed(bytes);
  std::memset(zeroed.data() + 16, 0, 4);
  if (uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(zeroed.data()), uInt(zeroed.size()))) != want_crc) {
    return corrupt("checksum mismatch");
  }
  std::string raw(raw_len, '\0');
  uLongf len = raw_len;
  if (uncompress(reinterpret_cast<Bytef*>(raw.data()), &len,
                 reinterpret_cast<const Bytef*>(bytes.data() + kHeaderBytes), uLong(stored_len)) != Z_OK ||
      len != raw_len) {
    return corrupt("payload does not inflate to its stated size");
  }

  ByteReader r(raw);
  AvatarModel a;
  a.model_id = r.str8();
  const uint8_t parts = r.u8();
  if (!r.ok() || parts == 0 || parts > kMaxAvatarParts) return corrupt("part count");
  size_t total_vertices = 0, total_triangles = 0;
  for (uint8_t i = 0; i < parts; ++i) {
    AvatarPart part;
    part.name = r.str8();
    part.material = AvatarMaterial(r.u8());
    const uint32_t nv = r.u32(), nt = r.u32();
    total_vertices += nv;
    total_triangles += nt;
    if (!r.ok() || total_vertices > kMaxAvatarVertices || total_triangles > kMaxAvatarTriangles) {
      return corrupt("vertex or triangle count of part " + std::to_string(i));
    }
    if (!get_quantized(r, part.positions, nv, 3) || !get_quantized(r, part.uvs, nv, 2)) {
      return corrupt("positions or uvs of part " + std::to_string(i));
    }
    if (!r.count_fits(size_t(nt) * 3, 1, kMaxAvatarTriangles * 3)) return corrupt("indices of part " + std::to_string(i));
    part.indices.resize(size_t(nt) * 3);
    int64_t prev = 0;
    for (uint32_t& x : part.indices) {
      prev += r.zigzag();
      if (prev < 0 || prev >= int64_t(nv)) return corrupt("index out of range in part " + std::to_string(i));
      x = uint32_t(prev);
    }
    a.parts.push_back(std::move(part));
  }
  const uint16_t shapes = r.u16();
  if (!r.count_fits(shapes, 1 + parts, kMaxDescriptors)) return corrupt("shape count");
  for (uint16_t k = 0; k < shapes; ++k) {
    AvatarShape sh;
    sh.name = r.str8();
    for (uint8_t i = 0; i < parts; ++i) {
      AvatarPartDelta pd;
      if (!get_ascending(r, pd.vertices, a.parts[i].vertex_count()) || !r.count_fits(pd.vertices.size() * 3, 2, SIZE_MAX)) {
        return corrupt("deltas of shape " + std::to_string(k));
      }
      pd.deltas.resize(pd.vertices.size() * 3);
      for (int c = 0; c < 3; ++c) {
        for (size_t j = 0; j < pd.vertices.size(); ++j) {
          pd.deltas[3 * j + size_t(c)] = float(int16_t(r.u16()) * kAvatarDeltaStep);
        }
      }
      sh.parts.push_back(std::move(pd));
    }
    a.shapes.push_back(std::move(sh));
  }
  const uint16_t descriptors = r.u16();
  if (!r.count_fits(descriptors, 2, kMaxDescriptors)) return corrupt("descriptor count");
  for (uint16_t d = 0; d < descriptors; ++d) {
    AvatarDescriptor ds;
    ds.name = r.str8();
    const uint8_t terms = r.u8();
    if (!r.count_fits(terms, 6, 16)) return corrupt("terms of descriptor " + std::to_string(d));
    for (uint8_t k = 0; k < terms; ++k) {
      const uint16_t shape = r.u16();
      const float w = r.f32();
      ds.terms.push_back({shape, w});
    }
    a.descriptors.push_back(std::move(ds));
  }
  AvatarSeam& s = a.seam;
  s.part = r.u8();
  const uint32_t ring = r.varint();
  if (!r.count_fits(ring, 2, kMaxAvatarVertices)) return corrupt("seam ring");
  s.ring.resize(ring);
  int64_t prev = 0;
  for (uint32_t& v : s.ring) {
    prev += r.zigzag();
    if (prev < 0 || prev > int64_t(kMaxAvatarVertices)) return corrupt("seam ring vertex");
    v = uint32_t(prev);
  }
  s.ring_t.resize(ring);
  uint64_t qt = 0;
  for (size_t k = 0; k < ring; ++k) {
    qt += r.varint();
    if (qt >= 4u * 65536u) return corrupt("seam ring t");
    s.ring_t[k] = float(double(qt) / 65536.0);
  }
  const uint32_t blend = r.varint();
  if (!r.count_fits(blend, 3, kMaxAvatarVertices)) return corrupt("seam blend");
  s.blend_vertices.resize(blend);
  prev = 0;
  for (uint32_t& v : s.blend_vertices) {
    prev += r.zigzag();
    if (prev < 0 || prev > int64_t(kMaxAvatarVertices)) return corrupt("seam blend vertex");
    v = uint32_t(prev);
  }
  s.blend_ring.resize(blend);
  for (uint32_t& v : s.blend_ring) v = r.varint();
  s.blend_weight.resize(blend);
  for (float& w : s.blend_weight) w = float((r.u8() + 1) / 255.0);
  const uint8_t eyes = r.u8();
  for (uint8_t e = 0; e < eyes && r.ok(); ++e) {
    AvatarEye eye;
    eye.part = r.u8();
    for (float& c : eye.centre) c = r.f32();
    a.eyes.push_back(eye);
  }
  if (!r.ok()) return corrupt("truncated payload");
  if (r.remaining() != 0) return corrupt("trailing bytes in the payload");
  if (Status st = validate_avatar(a); !st.is_ok()) return corrupt(st.field() + ": " + st.message());
  return a;
}

}  // namespace pdeface
