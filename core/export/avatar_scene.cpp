#include "core/export/avatar_scene.h"

namespace pdeface {

std::vector<SceneMaterial> avatar_materials() {
  // Linear base colours of untextured parts; the skin's is the face's own.
  std::vector<SceneMaterial> materials(kAvatarMaterialCount);
  materials[0] = {"skin", {0.8f, 0.62f, 0.52f, 1.0f}, 0.0f, 0.6f, true};
  materials[1] = {"eye", {0.9f, 0.88f, 0.85f, 1.0f}, 0.0f, 0.15f, false};
  materials[2] = {"teeth", {0.85f, 0.82f, 0.72f, 1.0f}, 0.0f, 0.3f, false};
  materials[3] = {"mouth", {0.45f, 0.12f, 0.12f, 1.0f}, 0.0f, 0.5f, true};
  materials[4] = {"iris", {0.16f, 0.24f, 0.34f, 1.0f}, 0.0f, 0.15f, false};
  materials[5] = {"pupil", {0.01f, 0.01f, 0.012f, 1.0f}, 0.0f, 0.1f, false};
  return materials;
}

std::vector<ScenePart> avatar_scene(const std::vector<AvatarMeshPart>& parts, size_t* vertices, size_t* triangles) {
  std::vector<ScenePart> scene;
  size_t nv = 0, nt = 0;
  for (const AvatarMeshPart& p : parts) {
    scene.push_back({p.name, &p.mesh, int(p.material), nullptr});
    nv += p.mesh.vertex_count();
    nt += p.mesh.triangle_count();
  }
  if (vertices) *vertices = nv;
  if (triangles) *triangles = nt;
  return scene;
}

}  // namespace pdeface
