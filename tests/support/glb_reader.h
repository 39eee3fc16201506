// The one reader of the glTF files core/export/gltf_writer.cpp writes (.glb, or .gltf with its
// buffer in a data: URI), for the tests and the load test (clients/loadtest): the JSON, and
// the bytes of any buffer view, decoded with meshoptimizer's own decoders when the view uses
// EXT_meshopt_compression. Checks the GLB header and chunk types strictly. Independent of the
// writer's code paths.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include "core/base/status.h"

namespace pdeface::test {

struct GltfFile {
  nlohmann::json json;
  std::string bin;  // buffer 0 (GLB BIN chunk or the decoded data: URI)

  // The uncompressed bytes of buffer view `view`; an error when a decoder refuses the data.
  Expected<std::string> view_bytes(int view) const {
    const nlohmann::json& v = json.at("bufferViews").at(size_t(view));
    const size_t length = v.at("byteLength").get<size_t>();
    if (v.contains("extensions") && v["extensions"].contains("EXT_meshopt_compression")) {
      const nlohmann::json& e = v["extensions"]["EXT_meshopt_compression"];
      if (e.at("buffer").get<int>() != 0) return data_loss("compressed data not in buffer 0");
      const size_t offset = e.value("byteOffset", size_t(0)), clen = e.at("byteLength").get<size_t>();
      const size_t stride = e.at("byteStride").get<size_t>(), count = e.at("count").get<size_t>();
      if (offset + clen > bin.size() || stride * count != length) return data_loss("bad meshopt view");
      std::string out(length, '\0');
      const auto* src = reinterpret_cast<const unsigned char*>(bin.data() + offset);
      const std::string mode = e.at("mode").get<std::string>();
      int rc = -1;
      if (mode == "ATTRIBUTES") {
        rc = meshopt_decodeVertexBuffer(out.data(), count, stride, src, clen);
      } else if (mode == "TRIANGLES") {
        rc = meshopt_decodeIndexBuffer(out.data(), count, stride, src, clen);
      }
      if (rc != 0) return data_loss("meshopt decoder refused view " + std::to_string(view));
      const std::string filter = e.value("filter", std::string("NONE"));
      if (filter == "OCTAHEDRAL") {
        meshopt_decodeFilterOct(out.data(), count, stride);
      } else if (filter == "QUATERNION") {
        meshopt_decodeFilterQuat(out.data(), count, stride);
      } else if (filter == "EXPONENTIAL") {
        meshopt_decodeFilterExp(out.data(), count, stride);
      } else if (filter != "NONE") {
        return data_loss("unknown meshopt filter " + filter);
      }
      return out;
    }
    if (v.at("buffer").get<int>() != 0) return data_loss("plain view not in buffer 0");
    const size_t offset = v.value("byteOffset", size_t(0));
    if (offset + length > bin.size()) return data_loss("view past the buffer");
    return bin.substr(offset, length);
  }

  // Accessor `index` as floats (FLOAT) or widened indices (UNSIGNED_SHORT / UNSIGNED_INT), or
  // KHR_mesh_quantization's integers (BYTE, UNSIGNED_BYTE, SHORT, UNSIGNED_SHORT; as glTF maps
  // them to [-1, 1] / [0, 1] when normalized), elements byteStride apart when the view says.
  // An accessor without a bufferView is zeros; accessor.sparse replaces the listed elements.
  template <typename T>
  Expected<std::vector<T>> accessor(int index) const {
    const nlohmann::json& a = json.at("accessors").at(size_t(index));
    const int type = a.at("componentType").get<int>();
    const std::string t = a.at("type").get<std::string>();
    const size_t comps = t == "SCALAR" ? 1 : t == "VEC2" ? 2 : t == "VEC3" ? 3 : 4;
    const size_t n = a.at("count").get<size_t>() * comps;
    std::vector<T> out(n, T(0));
    if (a.contains("bufferView")) {
      auto bytes = view_bytes(a.at("bufferView").get<int>());
      if (!bytes) return bytes.status();
      const nlohmann::json& v = json.at("bufferViews").at(a.at("bufferView").get<size_t>());
      const size_t size = component_size(type);
      const size_t stride = v.value("byteStride", comps * size);
      const bool normalized = a.value("normalized", false);
      if (stride == comps * size && !normalized && (type == 5126 || type == 5123 || type == 5125)) {
        if (bytes->size() < n * size) return data_loss("short view");
        decode(*bytes, type, n, out.data());
      } else {
        const size_t count = n / comps;
        if (count && bytes->size() < (count - 1) * stride + comps * size) return data_loss("short view");
        for (size_t e = 0; e < count; ++e) {
          for (size_t c = 0; c < comps; ++c) out[e * comps + c] = T(component(bytes->data() + e * stride + c * size, type, normalized));
        }
      }
    }
    if (a.contains("sparse")) {
      const nlohmann::json& sp = a["sparse"];
      const size_t k = sp.at("count").get<size_t>();
      auto ib = view_bytes(sp.at("indices").at("bufferView").get<int>());
      if (!ib) return ib.status();
      auto vb = view_bytes(sp.at("values").at("bufferView").get<int>());
      if (!vb) return vb.status();
      const int itype = sp["indices"].at("componentType").get<int>();
      if (ib->size() < k * (itype == 5123 ? 2 : 4) || vb->size() < k * comps * 4) return data_loss("short sparse view");
      std::vector<uint32_t> idx(k);
      decode(*ib, itype, k, idx.data());
      std::vector<T> values(k * comps);
      decode(*vb, type, k * comps, values.data());
      for (size_t i = 0; i < k; ++i) {
        if (idx[i] * comps + comps > n || (i && idx[i] <= idx[i - 1])) return data_loss("bad sparse index");
        for (size_t c = 0; c < comps; ++c) out[idx[i] * comps + c] = values[i * comps + c];
      }
    }
    return out;
  }

  static size_t component_size(int type) { return type == 5120 || type == 5121 ? 1 : type == 5122 || type == 5123 ? 2 : 4; }
  static double component(const char* p, int type, bool normalized) {
    switch (type) {
      case 5120: { int8_t x; std::memcpy(&x, p, 1); return normalized ? std::max(x / 127.0, -1.0) : x; }
      case 5121: { uint8_t x; std::memcpy(&x, p, 1); return normalized ? x / 255.0 : x; }
      case 5122: { int16_t x; std::memcpy(&x, p, 2); return normalized ? std::max(x / 32767.0, -1.0) : x; }
      case 5123: { uint16_t x; std::memcpy(&x, p, 2); return normalized ? x / 65535.0 : x; }
      case 5125: { uint32_t x; std::memcpy(&x, p, 4); return x; }
      default: { float x; std::memcpy(&x, p, 4); return x; }
    }
  }

  template <typename T>
  static void decode(const std::string& bytes, int type, size_t n, T* out) {
    for (size_t i = 0; i < n; ++i) {
      if (type == 5126) {
        float f;
        std::memcpy(&f, bytes.data() + 4 * i, 4);
        out[i] = T(f);
      } else if (type == 5123) {
        uint16_t u;
        std::memcpy(&u, bytes.data() + 2 * i, 2);
        out[i] = T(u);
      } else {
        uint32_t u;
        std::memcpy(&u, bytes.data() + 4 * i, 4);
        out[i] = T(u);
      }
    }
  }
};

inline Expected<GltfFile> read_gltf(const std::string& bytes) {
  GltfFile f;
  auto u32 = [&bytes](size_t at) {
    uint32_t v = 0;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
  };
  if (bytes.size() >= 20 && bytes.compare(0, 4, "glTF") == 0) {
    if (u32(4) != 2) return data_loss("glb version is not 2");
    if (u32(8) != bytes.size()) return data_loss("glb length is not the file's");
    if (u32(16) != 0x4E4F534A) return data_loss("first chunk is not JSON");
    const uint32_t json_len = u32(12);
    if (20 + size_t(json_len) > bytes.size()) return data_loss("truncated JSON chunk");
    f.json = nlohmann::json::parse(bytes.substr(20, json_len), nullptr, false);
    const size_t bin_at = 20 + size_t(json_len);
    if (bin_at + 8 <= bytes.size()) {
      if (u32(bin_at + 4) != 0x004E4942) return data_loss("second chunk is not BIN");
      const uint32_t bin_len = u32(bin_at);
      if (bin_at + 8 + bin_len > bytes.size()) return data_loss("truncated BIN chunk");
      f.bin = bytes.substr(bin_at + 8, bin_len);
    }
  } else {
    f.json = nlohmann::json::parse(bytes, nullptr, false);
    if (f.json.is_discarded()) return data_loss("not JSON");
    const std::string uri = f.json.at("buffers").at(0).at("uri").get<std::string>();
    const std::string prefix = "data:application/octet-stream;base64,";
    if (uri.compare(0, prefix.size(), prefix) != 0) return data_loss("unexpected uri");
    static const std::string kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    uint32_t acc = 0;
    int bits = 0;
    for (size_t i = prefix.size(); i < uri.size() && uri[i] != '='; ++i) {
      acc = acc << 6 | uint32_t(kAlphabet.find(uri[i]));
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        f.bin.push_back(char((acc >> bits) & 0xff));
      }
    }
  }
  if (f.json.is_discarded()) return data_loss("bad JSON chunk");
  return f;
}

}  // namespace pdeface::test
