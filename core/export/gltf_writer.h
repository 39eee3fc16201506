// glTF 2.0 writers: binary .glb or .gltf JSON (buffer as a data: URI), plain or compressed with
// KHR_draco_mesh_compression or EXT_meshopt_compression (either then listed in
// extensionsRequired). Optionally with morph targets (blendshapes) and one animation of their
// weights. Positions in metres.
// Output bytes are a deterministic function of the mesh and the options (ETags rely on it).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/base/status.h"
#include "core/surface/tessellate.h"

namespace pdeface {

// Largest quantization any attribute may ask for. Draco's entropy coder allocates symbol
// histograms of about 2^(bits+1) entries: at 30 bits (Draco's own limit) that is gigabytes for
// any mesh (the request fuzzer found it: 3.4 GB for a 12-vertex face with 30-bit texcoords);
// at 20 bits about 8 MB, and 20 bits is already 0.3 um steps over a face.
inline constexpr int kMaxDracoBits = 20;

// How Draco predicts each normal before coding the correction.
enum class NormalPrediction {
  kGeometric,   // from the decoded positions around the vertex (MESH_PREDICTION_GEOMETRIC_NORMAL)
  kDifference,  // from the previous normal in traversal order (Draco's choice at speed >= 4)
};

// Draco settings. Defaults (measured in docs/BENCHMARKS.md, `pdeface_encode_probe`): 14-bit
// positions keep the quantization step of a 0.25 m face near 15 um (below 0.02 mm), 10-bit
// normals (under 0.2 degrees), 12-bit texture coordinates (1/4096 of the texture), speed 7 for
// encoding and decoding with geometric normal prediction. Draco itself picks geometric normal
// prediction only at speed < 4, where everything else gets slower too; asked for at speed 7 it
// makes the 13,213-vertex bundled face 15 % smaller than speed 7's own choice (50.6 KB against
// 59.8 KB) and 6 % smaller than speed 3 (53.9 KB), for about 1.5 x the encode time of speed 7
// and less than speed 3's. Speeds 5..7 give the same bytes; 8..10 switch positions to a weaker
// predictor and grow the output by half (bench/core_bench.cpp BM_DracoEncode).
// The largest error quantize (GltfOptions, SceneOptions) gives a position or a position delta:
// half the grid step at most, metres.
inline constexpr double kQuantizedPositionErrorM = 1e-5;

struct DracoOptions {
  int position_bits = 14;  // 1..kMaxDracoBits
  int normal_bits = 10;    // 2..kMaxDracoBits
  int texcoord_bits = 12;  // 1..kMaxDracoBits
  int speed = 7;           // 0 .. 10 (fastest); see above
  NormalPrediction normal_prediction = NormalPrediction::kGeometric;
};
// "geometric" / "difference", and back.
const char* normal_prediction_name(NormalPrediction p);
std::optional<NormalPrediction> parse_normal_prediction(std::string_view name);
Status validate_draco_options(const DracoOptions& options);

// One morph target of the mesh: per-vertex changes added to the base at weight 1.
struct MorphTarget {
  std::string name;              // listed in mesh.extras.targetNames (three.js, Blender read it)
  std::vector<float> positions;  // 3 per vertex, metres; required
  std::vector<float> normals;    // empty, or 3 per vertex: change of the unit normal at weight 1
};

// An animation of the morph-target weights (one channel, path "weights", on the mesh's node).
struct WeightsAnimation {
  std::string name = "pdeface";
  std::vector<float> times;  // seconds, finite, >= 0, strictly increasing; at least 1
  // Key-major. LINEAR: times.size() x targets. CUBICSPLINE: times.size() x 3 x targets, per key
  // the in-tangents, the values, the out-tangents (glTF's layout; tangents in weight/second).
  std::vector<float> values;
  bool cubic_spline = false;
};

struct GltfOptions {
  bool binary = true;  // .glb; false: .gltf JSON with an embedded base64 buffer
  bool draco = true;   // KHR_draco_mesh_compression; cannot carry morph targets or animations
  DracoOptions draco_options;
  // With draco: the mesh's bitstream from encode_draco(mesh, draco_options), when the caller
  // has encoded it already (to time the encode apart); null: write_gltf encodes it.
  const std::string* draco_bitstream = nullptr;
  // EXT_meshopt_compression on every buffer view (lossless: the float data decode bit-exact),
  // required, no uncompressed fallback. Exclusive with draco.
  bool meshopt = false;
  // With meshopt and no Draco: KHR_mesh_quantization (then required too), the attributes as
  // glTF-Transform's `meshopt` (level high) stores them. Positions and position deltas: 16-bit
  // integers on one grid (the node's translation and scale put them back in metres) whose
  // step s is 1/8191 of the larger of the base's half extent and the largest delta component,
  // refined (15, 16 bits) while s/2 > 0.01 mm: each position and each delta is within
  // kQuantizedPositionErrorM (0.01 mm) of its float, a mesh at one target's weight 1 within
  // 0.02 mm. Normals: octahedral, 8 bits (meshopt's OCTAHEDRAL filter); normal deltas 8-bit
  // normalized (clamped to [-1, 1]); texture coordinates 12 bits in 16-bit normalized
  // integers (float when outside [0, 1]); targets written dense.
  bool quantize = false;
  std::string mesh_name = "pdeface";
  // Put in mesh.extras (for example {"pdeface": {"model": ..., "aus": {...}}}); null for none.
  // With morph targets it must be null or an object; "targetNames" is added to it.
  nlohmann::ordered_json extras;
  std::vector<MorphTarget> targets;    // all with normals or all without
  std::vector<float> default_weights;  // mesh.weights: empty (all 0) or one per target
  std::optional<WeightsAnimation> animation;  // needs targets
};

Expected<std::string> write_gltf(const Mesh& mesh, const GltfOptions& options);
// The same bytes; frees each morph target's arrays once they are in the buffer (a rig's
// morph data is then held once while it is written, not twice).
Expected<std::string> write_gltf(const Mesh& mesh, GltfOptions&& options);

// A scene of several meshes (the avatar: face, head, eyes, teeth, ...): one node and one mesh
// of one primitive per part, each with its material, Draco-compressed per primitive or plain.
// No morph targets. Output bytes are deterministic.
struct SceneMaterial {
  std::string name;
  float base_color[4] = {0.8f, 0.62f, 0.52f, 1.0f};  // linear RGBA
  float metallic = 0.0f, roughness = 0.6f;
  bool double_sided = false;
};
struct ScenePart {
  std::string name;
  const Mesh* mesh = nullptr;  // positions (m), normals, uvs, indices; not owned
  int material = 0;            // index into the materials
  nlohmann::ordered_json extras;  // mesh.extras, or null
};
struct SceneOptions {
  bool binary = true;
  bool draco = true;
  DracoOptions draco_options;
  bool meshopt = false;  // EXT_meshopt_compression on every view (exclusive with draco)
  // With meshopt: KHR_mesh_quantization as GltfOptions::quantize, each part on a grid of its
  // own extent (its node's translation and scale), targets dense. The edit must then leave
  // the parts' nodes' transforms alone.
  bool quantize = false;
  // A last edit of the document before its accessors and buffers are added (nodes, scenes,
  // extensions, asset): node i is part i's, nodes appended after them are free. Null: none.
  std::function<Status(nlohmann::ordered_json& document)> edit_document;
};

// A morph target of one mesh of a scene, listing only the vertices it moves. Written as a glTF
// sparse accessor (no bufferView: zeros but at the listed vertices) when that is smaller than
// the dense array (fewer than about 3/4 of the vertices listed), dense otherwise; the same
// floats either way.
struct SparseMorphTarget {
  bool present = false;            // the mesh has this target (even if it lists no vertex)
  std::vector<uint32_t> vertices;  // ascending, each < the mesh's vertex count
  std::vector<float> positions;    // 3 per listed vertex, metres
  std::vector<float> normals;      // empty, or 3 per listed vertex
};
// The listed form of dense deltas (3 floats per vertex; `normals` empty or as many): the
// vertices whose position or normal delta is not exactly 0. present = true.
SparseMorphTarget sparse_morph_target(const std::vector<float>& positions, const std::vector<float>& normals);

// Morph targets of a scene's meshes, made one target at a time (so that only the buffer and one
// target's deltas are held while writing, never every target at once).
struct SceneMorphs {
  std::vector<std::string> names;  // the targets, in order; each mesh's targetNames is its subset
  bool normals = true;             // every present target has normals (or none has)
  // Fills out[part] (parts.size() entries, given default) with target t's deltas on each part
  // that has it (present); a part left not present does not get the target.
  std::function<Status(size_t t, std::vector<SparseMorphTarget>& out)> source;
  // One channel per mesh with targets, path "weights", each its own sampler: `animation`'s
  // values are over all targets (layout as WeightsAnimation), each channel gets its mesh's
  // columns in its targets' order. Null: none.
  const WeightsAnimation* animation = nullptr;
  size_t reserve_bytes = 0;  // plain buffer bytes expected (one allocation), a hint
};

// Without `morphs` the bytes are those of the scene alone. With `morphs`: no Draco
// (invalid_argument naming "compression"); mesh.weights and extras.targetNames on each mesh
// with targets (extras must then be null or an object). Counts of targets per part in
// *targets_per_part (may be null).
Expected<std::string> write_gltf_scene(const std::vector<ScenePart>& parts, const std::vector<SceneMaterial>& materials,
                                       const SceneOptions& options, const SceneMorphs* morphs = nullptr,
                                       std::vector<size_t>* targets_per_part = nullptr);

// Draco bitstream of the mesh alone (POSITION, NORMAL, TEX_COORD_0 and the triangles), for
// the writer above and for measuring encode cost in benchmarks.
Expected<std::string> encode_draco(const Mesh& mesh, const DracoOptions& options);

// RFC 4648 base64 (used for data: URIs).
std::string base64_encode(std::string_view bytes);

}  // namespace pdeface
