// libFuzzer main for one entry point of fuzz_targets.h, chosen at compile time with
// -DPDEFACE_FUZZ_ENTRY=<name> (fuzz/CMakeLists.txt builds one executable per entry).
#include "fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return pdeface::fuzz::PDEFACE_FUZZ_ENTRY(data, size);
}
