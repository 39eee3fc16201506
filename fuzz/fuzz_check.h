// A property check for fuzz targets: prints what broke and aborts, which libFuzzer reports
// as a crash (and saves the input) and which fails the GoogleTest replay.
#pragma once

#include <cstdio>
#include <cstdlib>

#define PDEFACE_FUZZ_CHECK(cond)                                                        \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: fuzz property broken: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (0)
