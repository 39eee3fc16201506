// Shared helpers of the pdeface subcommands: one-line errors with exit status 2 (values are
// parsed by core/request/wire_values.h, as the server parses them).
#pragma once

#include <cstdio>
#include <string>

#include "core/base/status.h"

namespace pdeface::cli {

inline int fail(const Status& s) {
  std::fprintf(stderr, "pdeface: error: %s\n", s.to_string().c_str());
  return 2;
}

}  // namespace pdeface::cli

#define PDEFACE_CLI_TRY(expr)                         \
  do {                                                \
    const ::pdeface::Status st_ = (expr);             \
    if (!st_.is_ok()) return ::pdeface::cli::fail(st_); \
  } while (0)
