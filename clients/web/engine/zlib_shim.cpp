// zlib's crc32 and uncompress for the WebAssembly build (zlib/zlib.h says why).
#include "zlib.h"

#include <emscripten/emscripten.h>

#include <array>
#include <cstdint>

namespace {

// CRC-32 (ISO-HDLC: reflected polynomial 0xEDB88320), zlib's crc32.
std::array<uint32_t, 256> crc_table() {
  std::array<uint32_t, 256> t{};
  for (uint32_t n = 0; n < 256; ++n) {
    uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[n] = c;
  }
  return t;
}

}  // namespace

// Inflates a zlib stream with the module's `inflate` (pako.inflate, given by the page): the
// output must fit dest's capacity. Returns Z_OK, Z_DATA_ERROR (not a valid zlib stream, or
// no inflater was given) or Z_BUF_ERROR (longer than the capacity).
EM_JS(int, pdeface_js_inflate, (const uint8_t* src, uint32_t src_len, uint8_t* dest, uint32_t dest_cap, uint32_t* out_len), {
  if (typeof Module['inflate'] !== 'function') return -3;
  var out;
  try {
    out = Module['inflate'](HEAPU8.slice(src, src + src_len));
  } catch (e) {
    return -3;
  }
  if (!(out instanceof Uint8Array)) return -3;
  if (out.length > dest_cap) return -5;
  HEAPU8.set(out, dest);
  HEAPU32[out_len >> 2] = out.length;
  return 0;
});

extern "C" {

uLong crc32(uLong crc, const Bytef* buf, uInt len) {
  static const std::array<uint32_t, 256> table = crc_table();
  uint32_t c = ~uint32_t(crc);
  for (uInt i = 0; i < len; ++i) c = table[(c ^ buf[i]) & 0xFF] ^ (c >> 8);
  return ~c;
}

int uncompress(Bytef* dest, uLongf* dest_len, const Bytef* source, uLong source_len) {
  uint32_t n = 0;
  const int rc = pdeface_js_inflate(source, uint32_t(source_len), dest, uint32_t(*dest_len), &n);
  if (rc == Z_OK) *dest_len = n;
  return rc;
}

uLong compressBound(uLong source_len) { return source_len + (source_len >> 12) + (source_len >> 14) + 64; }

int compress2(Bytef*, uLongf*, const Bytef*, uLong, int) { return Z_STREAM_ERROR; }

}  // extern "C"
