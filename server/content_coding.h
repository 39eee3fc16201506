// Content codings the service applies itself (httplib compresses only text in res.body):
// gzip of rig replies, and reading a request's Accept-Encoding.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "core/base/status.h"

namespace pdeface::server {

// True when an Accept-Encoding header value accepts `coding` ("gzip"): listed by name or as
// "*", with a q-value above 0 (RFC 9110 12.5.3; "gzip;q=0" refuses it).
bool accepts_coding(std::string_view accept_encoding, std::string_view coding);

// `data` as a gzip member (RFC 1952) at zlib `level` (1..9); internal error if zlib fails.
// Memory: the output (grown in 64 KiB steps inside one reservation of at most `max_out`
// bytes, whose untouched pages stay unmapped) plus zlib's 256 KiB of state; when the output
// would exceed `max_out` it gives up with kOutOfRange (the caller sends the identity
// bytes instead), so a caller can reserve `max_out` + kGzipStateBytes and hold to it.
Expected<std::string> gzip_bytes(std::string_view data, int level = 6, size_t max_out = size_t(-1));

// zlib's deflate state at the default windowBits 15 and memLevel 8 (zconf.h: (1 << 17) +
// (1 << 17) bytes), with gzip_bytes' 64 KiB output step.
inline constexpr size_t kGzipStateBytes = (size_t(256) + 64) << 10;

// gzip a piece at a time, for a reply streamed with chunked transfer coding: memory is zlib's
// state (kGzipStateBytes) and the output of one piece, whatever the size of the whole.
class GzipWriter {
 public:
  explicit GzipWriter(int level = 6);
  ~GzipWriter();
  GzipWriter(const GzipWriter&) = delete;
  GzipWriter& operator=(const GzipWriter&) = delete;

  // Compresses `in` (the next piece of the data), replacing `*out` with the bytes it yields;
  // `last` ends the member (header, data, trailer). Internal error if zlib fails.
  Status write(std::string_view in, bool last, std::string* out);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace pdeface::server
