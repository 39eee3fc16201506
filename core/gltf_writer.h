// glTF 2.0 writers: binary .glb or .gltf JSON (buffer as a data: URI), plain or compressed with
// KHR_draco_mesh_compression (then listed in extensionsRequired). Positions in metres.
// Output bytes are a deterministic function of the mesh and the options (ETags rely on it).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "core/status.h"
#include "core/tessellate.h"

namespace pdeface {

// Draco settings. Defaults (measured in docs/BENCHMARKS.md): 14-bit positions keep the
// quantization step of a 0.25 m face near 15 um (below 0.02 mm), 10-bit normals (under
// 0.2 degrees), 12-bit texture coordinates (1/4096 of the texture), speed 7 for both
// encoding and decoding: on the default 8,833-vertex face it gives the same bytes as speed
// 5 (Draco's command-line default) in about two thirds of the time, while 8..10 switch to a
// weaker predictor and grow the output by half (bench/core_bench.cpp BM_DracoEncode).
struct DracoOptions {
  int position_bits = 14;  // 1..30
  int normal_bits = 10;    // 1..30
  int texcoord_bits = 12;  // 1..30
  int speed = 7;           // 0 .. 10 (fastest); see above
};
Status validate_draco_options(const DracoOptions& options);

struct GltfOptions {
  bool binary = true;  // .glb; false: .gltf JSON with an embedded base64 buffer
  bool draco = true;   // KHR_draco_mesh_compression
  DracoOptions draco_options;
  std::string mesh_name = "pdeface";
  // Put in mesh.extras (for example {"pdeface": {"model": ..., "aus": {...}}}); null for none.
  nlohmann::ordered_json extras;
};

Expected<std::string> write_gltf(const Mesh& mesh, const GltfOptions& options);

// Draco bitstream of the mesh alone (POSITION, NORMAL, TEX_COORD_0 and the triangles), for
// the writer above and for measuring encode cost in benchmarks.
Expected<std::string> encode_draco(const Mesh& mesh, const DracoOptions& options);

// RFC 4648 base64 (used for data: URIs).
std::string base64_encode(std::string_view bytes);

}  // namespace pdeface
