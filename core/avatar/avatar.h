// An avatar: the PDE face joined to the rest of a head. The non-PDE parts of the
// scan (head and neck with the scan's face outside the PDE sheet, mouth socket, gums and
// tongue, teeth, eyeballs, eye sockets) come from the model's companion file
// (core/formats/avatar_io.h, proto/avatar-format.md) with, per descriptor of the model, the sparse
// deltas the same scan shapes give those parts. assemble_avatar() poses them with a request's
// weights and joins the head to the solved face along the face's outer boundary: the head's
// seam ring is snapped onto the face's boundary, the head vertices near it follow with a
// falloff, and a strip of triangles between the face's boundary vertices and the ring closes
// what is left, so the two meet without a crack at every resolution and under every AU.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/model/face_model.h"
#include "core/model/gaze.h"
#include "core/base/status.h"
#include "core/surface/tessellate.h"

namespace pdeface {

// kEye is the sclera (the eyeball with its cornea), kIris the iris and kPupil the pupil (caps
// laid just in front of the cornea), kMouth the mouth interior (socket, gums, tongue).
enum class AvatarMaterial : uint8_t { kSkin = 0, kEye = 1, kTeeth = 2, kMouth = 3, kIris = 4, kPupil = 5 };
inline constexpr int kAvatarMaterialCount = 6;
const char* avatar_material_name(AvatarMaterial m);  // "skin", "eye", "teeth", "mouth", "iris", "pupil"

// One rigid-topology part at rest (the neutral), in the model's frame, metres.
struct AvatarPart {
  std::string name;  // "head", "teeth", "eyeball_left", ...: [A-Za-z0-9._-], 1..64 bytes
  AvatarMaterial material = AvatarMaterial::kSkin;
  std::vector<float> positions;   // 3 per vertex, metres
  std::vector<float> uvs;         // 2 per vertex (the scan's UV layout)
  std::vector<uint32_t> indices;  // 3 per triangle, counter-clockwise from outside
  size_t vertex_count() const { return positions.size() / 3; }
};

// What a descriptor does to one part: `vertices` (ascending) move by `deltas` (3 each, m).
struct AvatarPartDelta {
  std::vector<uint32_t> vertices;
  std::vector<float> deltas;
};

// A scan shape's deltas on every part (parts.size() entries, many empty): ICT's mouthSmile_L,
// jawOpen, ... Stored once however many descriptors use it.
struct AvatarShape {
  std::string name;
  std::vector<AvatarPartDelta> parts;
};

// A descriptor, named as the model's descriptor it belongs to: the weighted sum of the shapes
// the fit config maps it to (AU12 = mouthSmile_L + mouthSmile_R, AU26 = 0.5 jawOpen). The sum
// is never formed: a pose adds each shape at its weight, so a shape is held once in memory.
struct AvatarDescriptor {
  std::string name;
  std::vector<std::pair<uint32_t, float>> terms;  // (index into shapes, weight)
};

// Where the head meets the face. The face's outer boundary is parametrised by t in [0, 4):
// [0, 1) the top row left to right (v / pi), [1, 2) the v = pi side top to bottom (u), [2, 3)
// the bottom row right to left, [3, 4) the v = 0 side bottom to top; u is the global
// parameter down the face, (patch + step / u_per_patch) / patches. t is intrinsic to the
// surface, so the join is the same at every resolution.
struct AvatarSeam {
  int part = 0;                  // the head part
  std::vector<uint32_t> ring;    // head vertices on the seam, in ascending t
  std::vector<float> ring_t;     // their t, strictly ascending, in [0, 4)
  // Head vertices near the seam (not on it) follow ring vertex blend_ring[i] (an index into
  // `ring`) with weight blend_weight[i] in (0, 1].
  std::vector<uint32_t> blend_vertices;
  std::vector<uint32_t> blend_ring;
  std::vector<float> blend_weight;
};

// An eyeball part and its centre (m, fitted to the sclera), the pivot of gaze rotations.
struct AvatarEye {
  int part = 0;
  float centre[3] = {0, 0, 0};
};

struct AvatarModel {
  std::string model_id;  // the FaceModel::id it belongs to
  std::vector<AvatarPart> parts;
  std::vector<AvatarShape> shapes;
  std::vector<AvatarDescriptor> descriptors;  // a subset of the model's, by name
  AvatarSeam seam;
  std::vector<AvatarEye> eyes;
  size_t vertex_count() const;
  size_t triangle_count() const;
  size_t held_bytes() const;  // what its arrays hold in memory
};

// Caps the loader and validate_avatar enforce.
inline constexpr size_t kMaxAvatarParts = 32;
inline constexpr size_t kMaxAvatarVertices = 1u << 20;  // all parts together
inline constexpr size_t kMaxAvatarTriangles = 1u << 21;
inline constexpr float kMaxAvatarCoordinate = 1e4f;  // |position| (m) and |uv|

// Every invariant: names, counts, indices in range, finite numbers, ascending vertex lists
// and ring t, seam part and blend entries in range, weights in (0, 1]. The first violation,
// naming the field ("parts[2].indices", "seam.ring_t").
Status validate_avatar(const AvatarModel& avatar);
// The avatar belongs to `model`: same id and every descriptor name is one of the model's.
Status check_avatar_matches(const AvatarModel& avatar, const FaceModel& model);

// The face mesh's outer boundary: its vertices in ascending t (see AvatarSeam), one loop.
// Needs a kReflect model and the mesh build_mesh made of it.
struct FaceBoundary {
  std::vector<uint32_t> vertices;
  std::vector<double> t;
};
Expected<FaceBoundary> face_boundary(const FaceModel& model, const Mesh& face);
// The point of the boundary loop at parameter t (linear between its vertices), metres.
void boundary_point(const FaceBoundary& b, const Mesh& face, double t, float out[3]);

// A posed part ready for the writers (Mesh's grid fields unused: rows = cols = 0).
struct AvatarMeshPart {
  std::string name;
  AvatarMaterial material = AvatarMaterial::kSkin;
  Mesh mesh;
};

// The avatar for a solved face: parts[0] is the face itself (`face`, as build_mesh made it,
// name "face", skin), then the avatar's parts posed with `weights` (descriptor indices of
// `model`; descriptors the avatar lacks move nothing) and the head joined to the face.
// Normals are area-weighted vertex normals, the face's own on the join. `gaze` (may be null)
// turns each eye's parts (AvatarModel::eyes: the subject's left eye is the one at +x) about its
// centre by eye_rotation (core/model/gaze.h), a rigid rotation, before the face's lids are seated on
// the (turned) eyeballs (seat_lids_on_eyes with its defaults).
Expected<std::vector<AvatarMeshPart>> assemble_avatar(const FaceModel& model, const AvatarModel& avatar,
                                                      const Mesh& face, const DescriptorWeights& weights,
                                                      const Gaze* gaze = nullptr);

// How well the head meets the face in an assembled avatar (parts from assemble_avatar), mm.
struct SeamMeasure {
  double gap_mm = 0;         // largest distance from a face boundary vertex to the head's surface
  double ring_gap_mm = 0;    // largest distance from a head ring vertex to the face's boundary polyline
  double strip_width_mm = 0; // largest distance from a face boundary vertex to the head's ring polyline
  size_t boundary_vertices = 0, ring_vertices = 0;
};
Expected<SeamMeasure> measure_seam(const FaceModel& model, const AvatarModel& avatar,
                                   const std::vector<AvatarMeshPart>& parts);

// The teeth against the lips: the closest distance (mm) from a teeth vertex to the face's
// triangles within `lip_radius_m` of the mouth opening's margins, and the teeth vertices in
// front of the lips (nearer the viewer, +z, than the lip surface straight ahead of them).
struct TeethLipMeasure {
  double closest_mm = 0;
  size_t teeth_in_front = 0;
  size_t lip_triangles = 0;
};
Expected<TeethLipMeasure> measure_teeth_lips(const FaceModel& model, const std::vector<AvatarMeshPart>& parts,
                                             double lip_radius_m = 0.012);

// The lids against the eyeballs in an assembled avatar (parts from assemble_avatar), mm. Each
// face vertex within reach of an eyeball (a part of material kEye with an AvatarEye centre)
// is measured along the ray from the eyeball's centre through it, against where that ray
// leaves the posed eyeball's triangles (so the cornea's bulge counts): inside is
// penetration. The margins are the face's opening rims (boundary edges off the outer
// boundary) within 10 mm of an eyeball's surface: their gap is how far they stand off it
// (negative inside). A closed lid (AU45 at 1) should show a gap near zero and no penetration.
struct EyeLidMeasure {
  double penetration_mm = 0;   // deepest face vertex inside an eyeball (0: none inside)
  size_t inside_vertices = 0;  // face vertices inside an eyeball
  double margin_gap_max_mm = 0, margin_gap_min_mm = 0;  // over the margin vertices
  size_t margin_vertices = 0;
};
Expected<EyeLidMeasure> measure_lids_eyes(const AvatarModel& avatar, const std::vector<AvatarMeshPart>& parts);

// Each eye as a viewer sees it from the front: the assembled avatar (parts from
// assemble_avatar) drawn orthographically along -z (the camera on the +z side) into square
// pixels of `pixel_m` over the posed eyeball's extent in x and y, each pixel taking the
// nearest surface. The opening is the pixels that show the eyeball, its iris or its pupil
// (material kEye, kIris, kPupil); the iris share is the iris and pupil's part of it. One per
// AvatarModel::eyes entry whose part is a sclera, in that order.
struct EyeView {
  size_t opening_pixels = 0, iris_pixels = 0, pupil_pixels = 0;  // iris_pixels excludes the pupil's
  double iris_share = 0;   // (iris + pupil) / opening; 0 when no opening shows
  double pupil_share = 0;  // pupil / opening
  // The pupil's centroid (m, x and y; NaN when no pupil shows), and whether, on the pixel
  // row through it, the sclera shows on both sides of the iris (left of its leftmost and
  // right of its rightmost iris or pupil pixel).
  double pupil_x = 0, pupil_y = 0;
  bool sclera_both_sides = false;
  double iris_width_m = 0;  // the iris's extent on that row (m)
};
Expected<std::vector<EyeView>> measure_eyes_front(const AvatarModel& avatar, const std::vector<AvatarMeshPart>& parts,
                                                  double pixel_m = 0.0001);

// Lids that meet the eyeballs: moves the face's vertices (parts[0]) of an assembled avatar
// onto the posed eyeballs, along rays from each eyeball's centre (r: where the ray leaves
// the eyeball's triangles, so the cornea's bulge counts; r' = r + margin_m).
//   1. Seating: the opening rims (the face's boundary vertices) that stand off an eyeball by
//      less than seat_reach_m go onto r', and the lid within seat_radius_m of them follows
//      with weight (1 - s / seat_radius_m)^2 (s the distance to the nearest seated rim
//      vertex), inward only: the fitted sheet leaves the lid margins 0.5 mm off the eyeball
//      along the lids and up to 3-4 mm at the corners (measure_lids_eyes). The corners are
//      left where they are (beyond seat_reach_m): pulled back 3 mm they drag a groove out
//      along the welded margin row.
//   2. Push-out: a vertex at d goes to r' + smooth_max(d - r', 0), the quadratic smooth
//      maximum over [-falloff_m, falloff_m] (C1: none stays inside, those just outside move
//      a little, no kink).
// The normals of the moved vertices' triangles are recomputed (area-weighted). Returns how
// many vertices moved. assemble_avatar runs it with the defaults after posing the eyeballs.
struct LidSeating {
  double margin_m = 0.0003, falloff_m = 0.001;
  double seat_reach_m = 0.0015, seat_radius_m = 0.004;  // seat_radius_m 0: no seating
};
size_t seat_lids_on_eyes(const AvatarModel& avatar, std::vector<AvatarMeshPart>& parts, const LidSeating& options = {});

}  // namespace pdeface
