// Checks that bytes are a well-formed glTF 2.0 binary (.glb) whose one mesh primitive is
// either plain accessors or KHR_draco_mesh_compression, and decodes the Draco bitstream with
// Google's draco::Decoder. The container is read by tests/support/glb_reader.h, the one GLB
// reader of the tests and the tools. Bytes come from the network: every offset and length is checked
// before use; a bad file gives an error message, never a crash.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace pdeface::loadtest {

struct GlbFacts {
  bool ok = false;
  std::string error;            // why not ok
  bool draco = false;           // KHR_draco_mesh_compression present (and decoded)
  size_t vertices = 0;          // decoded Draco points, or the POSITION accessor's count
  size_t triangles = 0;         // decoded Draco faces, or index count / 3
};

// Parses the container (magic, version 2, total length == bytes.size(), JSON chunk, BIN chunk)
// and, with Draco, decodes the mesh in full.
GlbFacts check_glb(std::string_view bytes);

// Number of "v " lines and "f " lines of an OBJ text; ok when both are non-zero.
GlbFacts check_obj(std::string_view text);

}  // namespace pdeface::loadtest
