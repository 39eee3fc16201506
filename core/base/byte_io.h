// Little-endian bytes of the binary model formats: the .pdef model file (core/formats/model_io.cpp,
// proto/model-format.md) and the .avatar companion file (core/formats/avatar_io.cpp,
// proto/avatar-format.md). ByteWriter appends; ByteReader never reads past its input: a read
// that does not fit sets !ok() and returns 0 (or an empty string), and every later read fails
// too, so a parser reads a whole record and checks ok() once.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

namespace pdeface {

class ByteWriter {
 public:
  void u8(uint8_t v) { s_.push_back(char(v)); }
  void u16(uint16_t v) { put_le(v, 2); }
  void u32(uint32_t v) { put_le(v, 4); }
  void f32(float f) {
    uint32_t v;
    std::memcpy(&v, &f, 4);
    put_le(v, 4);
  }
  void f64(double d) {
    uint64_t v;
    std::memcpy(&v, &d, 8);
    put_le(v, 8);
  }
  // LEB128: 7 bits a byte, low first.
  void varint(uint32_t v) {
    while (v >= 0x80) {
      u8(uint8_t(v | 0x80));
      v >>= 7;
    }
    u8(uint8_t(v));
  }
  // A signed difference as a varint: 0, -1, 1, -2, ... -> 0, 1, 2, 3, ...
  void zigzag(int64_t d) { varint(uint32_t(d < 0 ? ((-d) << 1) - 1 : d << 1)); }
  // Strings with a u8 (.avatar) or u16 (.pdef) length; the caller keeps them within it.
  void str8(const std::string& t) {
    u8(uint8_t(t.size()));
    s_ += t;
  }
  void str16(const std::string& t) {
    u16(uint16_t(t.size()));
    s_ += t;
  }
  void bytes(std::string_view t) { s_ += t; }
  std::string& data() { return s_; }

 private:
  void put_le(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) s_.push_back(char((v >> (8 * i)) & 0xff));
  }
  std::string s_;
};

class ByteReader {
 public:
  explicit ByteReader(std::string_view s) : s_(s) {}
  bool ok() const { return ok_; }
  void fail() { ok_ = false; }
  size_t remaining() const { return s_.size() - pos_; }
  bool need(size_t n) {
    if (!ok_ || remaining() < n) ok_ = false;
    return ok_;
  }
  uint8_t u8() { return need(1) ? uint8_t(s_[pos_++]) : 0; }
  uint16_t u16() { return uint16_t(get_le(2)); }
  uint32_t u32() { return uint32_t(get_le(4)); }
  float f32() {
    const uint32_t v = u32();
    float f;
    std::memcpy(&f, &v, 4);
    return f;
  }
  double f64() {
    const uint64_t v = get_le(8);
    double d;
    std::memcpy(&d, &v, 8);
    return d;
  }
  // At most 5 bytes; a value past 32 bits fails.
  uint32_t varint() {
    uint32_t v = 0;
    for (int shift = 0; shift < 35; shift += 7) {
      const uint8_t b = u8();
      if (!ok_) return 0;
      if (shift == 28 && b > 0x0f) break;
      v |= uint32_t(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
    }
    ok_ = false;
    return 0;
  }
  int64_t zigzag() {
    const uint32_t v = varint();
    return (v & 1) ? -int64_t((v + uint64_t(1)) >> 1) : int64_t(v >> 1);
  }
  std::string str8() { return take_string(u8(), 255); }
  // Fails when the stored length exceeds max_len.
  std::string str16(size_t max_len) { return take_string(u16(), max_len); }
  std::string_view take(size_t n) {
    if (!need(n)) return {};
    std::string_view out = s_.substr(pos_, n);
    pos_ += n;
    return out;
  }
  // A count that must fit in what is left, at `min_bytes` each, and under `cap`.
  bool count_fits(size_t count, size_t min_bytes, size_t cap) {
    if (count > cap || count * min_bytes > remaining()) ok_ = false;
    return ok_;
  }

 private:
  uint64_t get_le(int n) {
    if (!need(size_t(n))) return 0;
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= uint64_t(uint8_t(s_[pos_ + size_t(i)])) << (8 * i);
    pos_ += size_t(n);
    return v;
  }
  std::string take_string(size_t n, size_t max_len) {
    if (!ok_ || n > max_len || !need(n)) {
      ok_ = false;
      return {};
    }
    return std::string(take(n));
  }
  std::string_view s_;
  size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace pdeface
