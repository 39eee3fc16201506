// A face from resolved weights to its bytes, in steps that return values: solve the surface
// (from a basis or directly), then encode the mesh as OBJ or glTF with the extras that name
// what the bytes show. The CLI's synth and the server's mesh replies both go through here,
// so the same request gives the same bytes from either (tests/cli_test.sh checks this).
#pragma once

#include <map>
#include <string>

#include "core/avatar/avatar.h"
#include "core/model/face_model.h"
#include "core/export/gltf_writer.h"
#include "core/base/status.h"
#include "core/surface/tessellate.h"

namespace pdeface {

enum class MeshFormat { kGlb, kGltf, kObj };
const char* mesh_format_name(MeshFormat f);  // "glb", "gltf", "obj"
// The inverse of mesh_format_name; an invalid_argument naming `field` otherwise.
Expected<MeshFormat> parse_mesh_format(std::string_view name, const std::string& field);

// The surface of `weights` at `resolution`: basis->evaluate when a basis of that model and
// resolution is given (nullptr: a direct solve of only this face). Errors: the resolution.
Expected<SurfaceSamples> solve_face(const FaceModel& model, const DescriptorWeights& weights,
                                    const Resolution& resolution, const FaceBasis* basis = nullptr);

struct FaceEncoding {
  MeshFormat format = MeshFormat::kGlb;
  bool draco = true;  // glb / gltf only
  DracoOptions draco_options;
  // With draco, when set: how long the Draco encode alone took, milliseconds (Server-Timing).
  double* draco_ms = nullptr;
};

// Upper bounds, in bytes, of what encoding a mesh of `vertices` vertices needs while it runs
// (the samples, the mesh, the encoder's buffers and the output; Draco's encoder is the largest)
// and of the file it makes, by format. Calibrated against the resident-set growth of one
// request on a fresh server (bench/request_peaks.py, docs/BENCHMARKS.md (5)); the server holds
// them in its work budget before it builds.
size_t encode_work_bound(size_t vertices, MeshFormat format, bool draco);
size_t encoded_bytes_bound(size_t vertices, MeshFormat format, bool draco);

// The file bytes of a face's mesh. `named` is the resolved weights by canonical descriptor
// name (ResolvedRequest::named), written in the OBJ header or in glTF mesh.extras.pdeface
// with the model id, the resolution and, for models with openings, the mesh's openings.
// Only what the request determines goes in (the server's ETags name these bytes).
Expected<std::string> encode_face(const FaceModel& model, const Mesh& mesh,
                                  const std::map<std::string, double>& named, const Resolution& resolution,
                                  const FaceEncoding& encoding);

// What a mesh reply shows: the PDE face alone (the default) or the avatar (the face joined to
// the model's companion parts: head, eyes, teeth, mouth interior).
enum class MeshPart { kFace, kAvatar };
const char* mesh_part_name(MeshPart p);  // "face", "avatar"
Expected<MeshPart> parse_mesh_part(std::string_view name, const std::string& field);

// The file bytes of an avatar: assemble_avatar(model, avatar, mesh, weights), one glTF node
// per part with the skin (double-sided), eye, iris, pupil, teeth and mouth-interior materials;
// mesh.extras.pdeface on the face as encode_face writes it, plus "part": "avatar". glb or
// gltf only (OBJ is an invalid_argument naming "part"). `gaze` (may be null) turns the eyes
// (extras.pdeface.gaze lists its weights per eye when it is not zero). `encoding.draco_ms` is
// not set (each primitive is encoded by the scene writer). Counts of all parts in *vertices / *triangles.
Expected<std::string> encode_avatar(const FaceModel& model, const AvatarModel& avatar, const Mesh& mesh, const DescriptorWeights& weights,
                                    const std::map<std::string, double>& named, const Resolution& resolution,
                                    const FaceEncoding& encoding, size_t* vertices = nullptr,
                                    size_t* triangles = nullptr, const Gaze* gaze = nullptr);

// The MIME type of a format's bytes (model/gltf-binary, model/gltf+json, text/plain; charset=utf-8).
const char* mesh_content_type(MeshFormat f);

}  // namespace pdeface
