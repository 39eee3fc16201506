// Shared helpers of the pdeface subcommands: one-line errors with exit status 2, strict
// number parsing.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/status.h"

namespace pdeface::cli {

inline int fail(const Status& s) {
  std::fprintf(stderr, "pdeface: error: %s\n", s.to_string().c_str());
  return 2;
}

// The whole string must be a finite decimal number.
inline bool parse_double(const std::string& s, double* out) {
  if (s.empty() || s.size() > 64) return false;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

}  // namespace pdeface::cli

#define PDEFACE_CLI_TRY(expr)                         \
  do {                                                \
    const ::pdeface::Status st_ = (expr);             \
    if (!st_.is_ok()) return ::pdeface::cli::fail(st_); \
  } while (0)
