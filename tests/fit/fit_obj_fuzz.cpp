// libFuzzer entry for the OBJ reader (build with clang and -DPDEFACE_FUZZ=ON):
//   every input must parse or fail with a Status, never crash, hang or read out of bounds.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fit/obj_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  pdeface::fit::ObjLimits limits;
  limits.max_vertices = 1 << 16;
  limits.max_triangles = 1 << 17;
  auto mesh = pdeface::fit::parse_obj(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.obj", limits);
  (void)mesh;
  return 0;
}
