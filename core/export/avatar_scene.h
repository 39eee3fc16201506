// The avatar as the glTF writer's scene: its materials and one part per assembled avatar part.
#pragma once

#include <cstddef>
#include <vector>

#include "core/avatar/avatar.h"
#include "core/export/gltf_writer.h"

namespace pdeface {

// The materials of the avatar's glb (encode_avatar's), by AvatarMaterial.
std::vector<SceneMaterial> avatar_materials();

// The writer's parts for assembled avatar parts (pointing into `parts`, which must outlive
// them; material index = AvatarMaterial, no extras), with their vertex and triangle totals.
std::vector<ScenePart> avatar_scene(const std::vector<AvatarMeshPart>& parts, size_t* vertices = nullptr,
                                    size_t* triangles = nullptr);

}  // namespace pdeface
