// SHA-256 as lowercase hex (model file checksums, ETags). Thin wrapper over OpenSSL.
#pragma once

#include <string>
#include <string_view>

namespace pdeface::server {

// 64 hex digits.
std::string sha256_hex(std::string_view bytes);

}  // namespace pdeface::server
