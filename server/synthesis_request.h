// A mesh request in service terms (no HTTP), and its parsing from the two wire forms: the
// POST /v1/synthesize JSON body and the GET /v1/face query string. Parsing is strict: an
// unknown key, a wrong type, a non-finite number or an unknown format is an error naming
// the field; weights and numbers follow core/request/wire_values.h (one grammar with the CLI);
// names and ranges of AUs, expressions and resolutions are checked by core.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "core/request/face_mesh.h"
#include "core/request/face_request.h"
#include "core/export/gltf_writer.h"
#include "core/base/status.h"
#include "core/surface/tessellate.h"

namespace pdeface::server {

// MeshFormat, mesh_format_name: core/request/face_mesh.h (the CLI's formats too).

// Limits of the wire forms (documented in proto/openapi.yaml).
inline constexpr size_t kMaxRequestAus = 128;       // entries in "aus"
inline constexpr size_t kMaxModelIdBytes = 64;

struct SynthesisRequest {
  std::string model;                     // empty: the server's default model
  FaceRequest face;                      // AUs as written, expression and its weight
  std::optional<Resolution> resolution;  // absent: the default (12 x 73)
  MeshFormat format = MeshFormat::kGlb;
  bool draco = true;                     // KHR_draco_mesh_compression (glb / gltf only)
  DracoOptions draco_options;            // defaults of core/export/gltf_writer.h
  MeshPart part = MeshPart::kFace;       // "part": face (default) or avatar (glb / gltf only)
};

// POST /v1/synthesize body: a JSON object (see proto/openapi.yaml SynthesizeRequest).
Expected<SynthesisRequest> parse_synthesis_json(std::string_view body);

// GET /v1/face query parameters: aus=AU12:0.8,L6:0.4,AU4:C  expression=happy[:0.6]
// expression_weight=  format=  compression=  part=face|avatar  model=  u_per_patch=  v_samples=
// draco_position_bits=  draco_normal_bits=  draco_texcoord_bits=  draco_speed=
// draco_normal_prediction=geometric|difference
// Each parameter at most once.
Expected<SynthesisRequest> parse_synthesis_query(const std::multimap<std::string, std::string>& params);

}  // namespace pdeface::server
