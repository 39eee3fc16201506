#include "server/content_coding.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>

#include <zlib.h>

namespace pdeface::server {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

}  // namespace

bool accepts_coding(std::string_view header, std::string_view coding) {
  bool star = false, named = false, named_ok = false;
  while (!header.empty()) {
    const size_t comma = header.find(',');
    std::string_view item = header.substr(0, comma);
    header = comma == std::string_view::npos ? std::string_view() : header.substr(comma + 1);
    double q = 1;
    const size_t semi = item.find(';');
    if (semi != std::string_view::npos) {
      std::string_view param = trim(item.substr(semi + 1));
      if (param.size() > 2 && (param[0] == 'q' || param[0] == 'Q') && param[1] == '=') {
        const std::string value(param.substr(2, 8));
        q = std::strtod(value.c_str(), nullptr);
      }
      item = item.substr(0, semi);
    }
    item = trim(item);
    if (iequals(item, coding)) {
      named = true;
      named_ok = q > 0;
    } else if (item == "*") {
      star = q > 0;
    }
  }
  return named ? named_ok : star;
}

Expected<std::string> gzip_bytes(std::string_view data, int level, size_t max_out) {
  z_stream z{};
  // windowBits 15 + 16: a gzip header and trailer instead of zlib's.
  if (deflateInit2(&z, level, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
    return Status(StatusCode::kInternal, "zlib: deflateInit2 failed");
  }
  const size_t cap = std::min<size_t>(deflateBound(&z, uLong(data.size())), max_out);
  std::string out;
  out.reserve(cap);  // one allocation: the output is appended below it, never moved
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = uInt(data.size());
  constexpr size_t kStep = size_t(64) << 10;
  char step[kStep];
  int rc = Z_OK;
  while (rc == Z_OK) {
    z.next_out = reinterpret_cast<Bytef*>(step);
    z.avail_out = uInt(kStep);
    rc = deflate(&z, Z_FINISH);
    const size_t produced = kStep - z.avail_out;
    if (out.size() + produced > cap) {
      deflateEnd(&z);
      return Status(StatusCode::kOutOfRange, "gzip output over " + std::to_string(cap) + " bytes");
    }
    out.append(step, produced);
  }
  deflateEnd(&z);
  if (rc != Z_STREAM_END) return Status(StatusCode::kInternal, "zlib: deflate did not finish");
  // Small outputs are copied to their size (cheap); large ones keep their reservation, whose
  // pages past the end were never written.
  if (out.size() < (size_t(1) << 20)) out.shrink_to_fit();
  return out;
}

struct GzipWriter::State {
  z_stream z{};
  bool ok = false;
};

GzipWriter::GzipWriter(int level) : state_(std::make_unique<State>()) {
  state_->ok = deflateInit2(&state_->z, level, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) == Z_OK;
}

GzipWriter::~GzipWriter() {
  if (state_->ok) deflateEnd(&state_->z);
}

Status GzipWriter::write(std::string_view in, bool last, std::string* out) {
  out->clear();
  if (!state_->ok) return Status(StatusCode::kInternal, "zlib: deflateInit2 failed");
  z_stream& z = state_->z;
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = uInt(in.size());
  constexpr size_t kStep = size_t(64) << 10;
  char step[kStep];
  for (;;) {
    z.next_out = reinterpret_cast<Bytef*>(step);
    z.avail_out = uInt(kStep);
    const int rc = deflate(&z, last ? Z_FINISH : Z_NO_FLUSH);
    if (rc != Z_OK && rc != Z_STREAM_END && rc != Z_BUF_ERROR) {
      state_->ok = false;
      return Status(StatusCode::kInternal, "zlib: deflate failed");
    }
    out->append(step, kStep - z.avail_out);
    if (last ? rc == Z_STREAM_END : (z.avail_in == 0 && z.avail_out != 0)) break;
  }
  return Status();
}

}  // namespace pdeface::server
