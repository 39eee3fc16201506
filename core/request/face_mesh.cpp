#include "core/request/face_mesh.h"

#include <chrono>

#include "core/export/avatar_scene.h"
#include "core/export/obj_writer.h"
#include "core/request/wire_values.h"

namespace pdeface {

namespace {

using ojson = nlohmann::ordered_json;

ojson openings_json(const std::vector<MeshOpening>& openings) {
  ojson out = ojson::array();
  for (const MeshOpening& o : openings) {
    out.push_back({{"name", o.name}, {"curve", o.curve}, {"upper_row", o.upper_row},
                   {"columns", {o.first_column, o.last_column}}});
  }
  return out;
}

}  // namespace

const char* mesh_format_name(MeshFormat f) {
  switch (f) {
    case MeshFormat::kGlb: return "glb";
    case MeshFormat::kGltf: return "gltf";
    case MeshFormat::kObj: return "obj";
  }
  return "glb";
}

Expected<MeshFormat> parse_mesh_format(std::string_view s, const std::string& field) {
  if (s == "glb") return MeshFormat::kGlb;
  if (s == "gltf") return MeshFormat::kGltf;
  if (s == "obj") return MeshFormat::kObj;
  return invalid_argument("unknown format '" + clip_name(s) + "' (expected glb, gltf or obj)", field);
}

const char* mesh_content_type(MeshFormat f) {
  switch (f) {
    case MeshFormat::kGlb: return "model/gltf-binary";
    case MeshFormat::kGltf: return "model/gltf+json";
    case MeshFormat::kObj: return "text/plain; charset=utf-8";
  }
  return "application/octet-stream";
}

size_t encode_work_bound(size_t vertices, MeshFormat format, bool draco) {
  size_t per_vertex = 400;                                          // Draco: the encoder's buffers
  if (format == MeshFormat::kObj) per_vertex = 380;                 // text, reserved once
  else if (format == MeshFormat::kGltf) per_vertex = draco ? 420 : 320;  // base64 as well
  else if (!draco) per_vertex = 230;
  return (size_t(2) << 20) + vertices * per_vertex;
}

size_t encoded_bytes_bound(size_t vertices, MeshFormat format, bool draco) {
  if (format == MeshFormat::kObj) return 4096 + vertices * 230;
  if (draco) return 65536 + vertices * 16;
  return 65536 + vertices * (format == MeshFormat::kGltf ? 66 : 48);
}

Expected<SurfaceSamples> solve_face(const FaceModel& model, const DescriptorWeights& weights,
                                    const Resolution& resolution, const FaceBasis* basis) {
  if (basis) return basis->evaluate(weights);
  return solve_surface(model, compose(model, weights), resolution);
}

Expected<std::string> encode_face(const FaceModel& model, const Mesh& mesh,
                                  const std::map<std::string, double>& named, const Resolution& resolution,
                                  const FaceEncoding& encoding) {
  if (encoding.format == MeshFormat::kObj) {
    std::string header = "pdeface: model " + model.id + ", resolution " + std::to_string(resolution.u_per_patch) +
                         "x" + std::to_string(resolution.v_samples) + ", weights";
    header += weights_text(named, " ", '=', "");
    if (named.empty()) header += " none (neutral)";
    return write_obj(mesh, header);
  }
  GltfOptions o;
  o.binary = encoding.format == MeshFormat::kGlb;
  o.draco = encoding.draco;
  o.draco_options = encoding.draco_options;
  std::string bitstream;
  if (encoding.draco) {
    // Encoded here rather than inside write_gltf, so that its time is measured on its own.
    const auto started = std::chrono::steady_clock::now();
    PDEFACE_ASSIGN_OR_RETURN(bitstream, encode_draco(mesh, encoding.draco_options));
    if (encoding.draco_ms) {
      *encoding.draco_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
    }
    o.draco_bitstream = &bitstream;
  }
  o.extras = {{"pdeface",
               {{"model", model.id},
                {"aus", weights_json(named)},
                {"resolution", {{"u_per_patch", resolution.u_per_patch}, {"v_samples", resolution.v_samples}}}}}};
  if (!model.splits.empty()) o.extras["pdeface"]["openings"] = openings_json(mesh.openings);
  return write_gltf(mesh, o);
}

const char* mesh_part_name(MeshPart p) { return p == MeshPart::kAvatar ? "avatar" : "face"; }

Expected<MeshPart> parse_mesh_part(std::string_view s, const std::string& field) {
  if (s == "face") return MeshPart::kFace;
  if (s == "avatar") return MeshPart::kAvatar;
  return invalid_argument("unknown part '" + clip_name(s) + "' (expected face or avatar)", field);
}

Expected<std::string> encode_avatar(const FaceModel& model, const AvatarModel& avatar, const Mesh& mesh, const DescriptorWeights& weights,
                                    const std::map<std::string, double>& named, const Resolution& resolution,
                                    const FaceEncoding& encoding, size_t* vertices, size_t* triangles,
                                    const Gaze* gaze) {
  if (encoding.format == MeshFormat::kObj) return invalid_argument("the avatar is glb or gltf only", "part");
  PDEFACE_ASSIGN_OR_RETURN(const std::vector<AvatarMeshPart> parts, assemble_avatar(model, avatar, mesh, weights, gaze));
  const std::vector<SceneMaterial> materials = avatar_materials();
  size_t nv = 0, nt = 0;
  std::vector<ScenePart> scene = avatar_scene(parts, &nv, &nt);
  ojson extras = {{"model", model.id},
                  {"part", "avatar"},
                  {"aus", weights_json(named)},
                  {"resolution", {{"u_per_patch", resolution.u_per_patch}, {"v_samples", resolution.v_samples}}}};
  if (!model.splits.empty()) extras["openings"] = openings_json(mesh.openings);
  if (gaze && !gaze->zero()) {
    ojson eyes = ojson::object();
    const char* side[2] = {"left_eye", "right_eye"};
    for (int e = 0; e < 2; ++e) {
      const EyeGaze& g = gaze->eyes[e];
      ojson one = ojson::object();
      if (g.left != 0) one["AU61"] = g.left;
      if (g.right != 0) one["AU62"] = g.right;
      if (g.up != 0) one["AU63"] = g.up;
      if (g.down != 0) one["AU64"] = g.down;
      if (!one.empty()) eyes[side[e]] = one;
    }
    extras["gaze"] = eyes;
  }
  scene[0].extras = {{"pdeface", extras}};
  SceneOptions o;
  o.binary = encoding.format == MeshFormat::kGlb;
  o.draco = encoding.draco;
  o.draco_options = encoding.draco_options;
  if (vertices) *vertices = nv;
  if (triangles) *triangles = nt;
  return write_gltf_scene(scene, materials, o);
}

}  // namespace pdeface
