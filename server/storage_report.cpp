#include "server/storage_report.h"

#include "core/model/thesis_figures.h"

namespace pdeface::server {

using ojson = nlohmann::ordered_json;

ojson storage_report(const ModelRegistry& registry, const std::function<size_t(const std::string&)>& basis_bytes,
                     const std::function<Expected<EncodedFaceSize>(const std::string&, MeshFormat, bool, MeshPart)>& encode) {
  ojson models = ojson::array();
  for (const auto& lm : registry.models()) {
    const FaceModel& m = lm->model;
    ojson descriptors = ojson::array();
    size_t descriptor_bytes = 0;
    for (const Descriptor& d : m.descriptors) {
      const size_t b = size_t(d.delta.size()) * sizeof(double) + d.rows.size() * sizeof(int);
      descriptor_bytes += b;
      descriptors.push_back({{"name", d.name}, {"curves", d.rows.size()}, {"bytes", b}});
    }
    const size_t neutral_bytes = size_t(m.neutral.size()) * sizeof(double);
    const Resolution r;
    ojson face = {{"expression", "happy"},
                  {"expression_weight", 1.0},
                  {"resolution", {{"u_per_patch", r.u_per_patch}, {"v_samples", r.v_samples}}}};
    size_t sizes[3] = {0, 0, 0};
    const MeshFormat formats[3] = {MeshFormat::kObj, MeshFormat::kGlb, MeshFormat::kGlb};
    const bool draco[3] = {false, false, true};
    for (int i = 0; i < 3; ++i) {
      auto e = encode(m.id, formats[i], draco[i], MeshPart::kFace);
      if (!e) continue;
      sizes[i] = e->bytes;
      face["vertices"] = e->vertices;
      face["triangles"] = e->triangles;
    }
    face["obj_bytes"] = sizes[0];
    face["glb_bytes"] = sizes[1];
    face["draco_glb_bytes"] = sizes[2];
    auto ratio = [](size_t a, size_t b) { return b ? double(a) / double(b) : 0.0; };
    ojson avatar = nullptr;
    if (lm->avatar) {
      const AvatarModel& a = *lm->avatar;
      const size_t held = a.held_bytes();
      const auto plain = encode(m.id, MeshFormat::kGlb, false, MeshPart::kAvatar);
      const auto packed = encode(m.id, MeshFormat::kGlb, true, MeshPart::kAvatar);
      avatar = {{"file_bytes", lm->avatar_file_bytes},
                {"in_memory_bytes", held},
                {"parts", a.parts.size()},
                {"part_vertices", a.vertex_count()},
                {"part_triangles", a.triangle_count()},
                {"descriptors", a.descriptors.size()},
                {"file_per_pdef_file", ratio(lm->avatar_file_bytes, lm->file_bytes)},
                {"glb_bytes", plain ? plain->bytes : 0},
                {"draco_glb_bytes", packed ? packed->bytes : 0},
                {"vertices", packed ? packed->vertices : 0},
                {"triangles", packed ? packed->triangles : 0}};
    }
    models.push_back({{"model", m.id},
                      {"synthetic", lm->synthetic},
                      {"in_memory",
                       {{"neutral_bytes", neutral_bytes},
                        {"uv_bytes", size_t(m.uv.size()) * sizeof(double)},
                        {"descriptors_bytes", descriptor_bytes},
                        {"total_bytes", in_memory_bytes(m)},
                        {"descriptors", std::move(descriptors)}}},
                      {"pdef_file_bytes", lm->file_bytes},
                      {"basis_bytes_default_resolution", basis_bytes(m.id)},
                      {"face", std::move(face)},
                      {"ratios",
                       {{"obj_per_pdef_file", ratio(sizes[0], lm->file_bytes)},
                        {"glb_per_pdef_file", ratio(sizes[1], lm->file_bytes)},
                        {"draco_glb_per_pdef_file", ratio(sizes[2], lm->file_bytes)},
                        {"obj_per_draco_glb", ratio(sizes[0], sizes[2])},
                        {"glb_per_draco_glb", ratio(sizes[1], sizes[2])},
                        {"obj_per_neutral_in_memory", ratio(sizes[0], neutral_bytes)}}},
                      {"avatar", std::move(avatar)}});
  }
  const ThesisStorageFigures& t = kThesisStorage;
  return {{"units", "bytes"},
          {"models", std::move(models)},
          {"thesis",
           {{"neutral_bytes", t.neutral_bytes},
            {"mesh_bytes_min", t.mesh_bytes_min},
            {"mesh_bytes_max", t.mesh_bytes_max},
            {"note", t.note}}}};
}

}  // namespace pdeface::server
