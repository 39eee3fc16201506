#include "server/sha256.h"

#include <openssl/evp.h>
#include <openssl/sha.h>

namespace pdeface::server {

std::string sha256_hex(std::string_view bytes) {
  // Fetched once: OpenSSL 3's one-shot SHA256() looks the algorithm up on every call, and
  // every request's ETag is hashed here (it showed in profiles of cached replies).
  static EVP_MD* const kSha256 = EVP_MD_fetch(nullptr, "SHA256", nullptr);
  unsigned char digest[SHA256_DIGEST_LENGTH];
  if (!kSha256 || !EVP_Digest(bytes.data(), bytes.size(), digest, nullptr, kSha256, nullptr)) {
    SHA256(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), digest);
  }
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * SHA256_DIGEST_LENGTH);
  for (unsigned char c : digest) {
    out.push_back(kHex[c >> 4]);
    out.push_back(kHex[c & 15]);
  }
  return out;
}

}  // namespace pdeface::server
