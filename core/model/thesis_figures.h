// The figures the thesis states that the project measures itself against, in one place:
// GET /v1/storage prints them beside the served models' own (server/storage_report.h).
#pragma once

#include <cstddef>

namespace pdeface {

// Storage (bytes, decimal as the thesis writes them): a neutral PDE face is stored in about
// 93 KB (its 31 boundary curves' Fourier coefficients), against 3-5 MB per scanned mesh.
struct ThesisStorageFigures {
  size_t neutral_bytes;
  size_t mesh_bytes_min;
  size_t mesh_bytes_max;
  const char* note;
};
inline constexpr ThesisStorageFigures kThesisStorage = {
    93000, 3000000, 5000000, "the thesis stores a neutral PDE face in about 93 KB against 3-5 MB per scanned mesh"};

}  // namespace pdeface
