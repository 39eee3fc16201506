// Content codings the service applies itself (httplib compresses only text in res.body):
// gzip of rig replies, and reading a request's Accept-Encoding.
#pragma once

#include <string>
#include <string_view>

#include "core/status.h"

namespace pdeface::server {

// True when an Accept-Encoding header value accepts `coding` ("gzip"): listed by name or as
// "*", with a q-value above 0 (RFC 9110 12.5.3; "gzip;q=0" refuses it).
bool accepts_coding(std::string_view accept_encoding, std::string_view coding);

// `data` as a gzip member (RFC 1952) at zlib `level` (1..9); internal error if zlib fails.
Expected<std::string> gzip_bytes(std::string_view data, int level = 6);

}  // namespace pdeface::server
