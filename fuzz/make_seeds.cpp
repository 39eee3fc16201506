// Writes the seed corpora for the model-loader fuzzers from the synthetic models
// (core/model/synthetic_models.h): make_seeds OUT_DIR writes OUT_DIR/model_pdef/*,
// OUT_DIR/model_json/* and OUT_DIR/avatar/* (a small avatar of three parts, whole and as its
// bare payload). The committed fuzz/corpus/ was made with it; small models keep the
// fuzzer fast (a mutation of a 300-curve model costs as much as a hundred small ones).
#include <zlib.h>

#include <cstdio>
#include <string>

#include "core/formats/avatar_io.h"
#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"

namespace {

bool put(const std::string& path, const pdeface::Expected<std::string>& bytes) {
  if (!bytes || !pdeface::write_file_atomic(path, *bytes).is_ok()) {
    std::fprintf(stderr, "make_seeds: cannot write %s\n", path.c_str());
    return false;
  }
  return true;
}

// An avatar small enough to mutate quickly with every section of the format in use: a head
// (two triangles) whose seam ring and blend list are set, an eyeball with its centre, teeth,
// two shapes (one moving two parts) and two descriptors, one of two weighted terms.
pdeface::AvatarModel small_avatar() {
  using pdeface::AvatarMaterial;
  pdeface::AvatarModel a;
  a.model_id = "analytic-head";
  a.parts = {{"head", AvatarMaterial::kSkin, {0, 0, 0, 0.1f, 0, 0, 0.1f, 0.1f, 0, 0, 0.1f, 0.02f},
              {0, 0, 1, 0, 1, 1, 0, 1}, {0, 1, 2, 0, 2, 3}},
             {"eyeball_left", AvatarMaterial::kEye, {0.03f, 0.05f, 0.01f, 0.04f, 0.05f, 0.01f, 0.035f, 0.06f, 0.015f},
              {0.5f, 0.5f, 0.6f, 0.5f, 0.55f, 0.6f}, {0, 1, 2}},
             {"teeth", AvatarMaterial::kTeeth, {0, -0.03f, 0.02f, 0.01f, -0.03f, 0.02f, 0.005f, -0.025f, 0.02f},
              {0.1f, 0.1f, 0.2f, 0.1f, 0.15f, 0.2f}, {0, 2, 1}}};
  pdeface::AvatarShape jaw{"jawOpen", {{{3}, {0, -0.002f, 0}}, {}, {{0, 1, 2}, {0, -0.01f, 0, 0, -0.01f, 0, 0, -0.01f, 0}}}};
  pdeface::AvatarShape smile{"mouthSmile_L", {{{1, 2}, {0.001f, 0.001f, 0, 0.0005f, 0, 0}}, {}, {}}};
  a.shapes = {jaw, smile};
  a.descriptors = {{"AU26", {{0, 0.5f}}}, {"AU12", {{1, 1.0f}, {0, 0.1f}}}};
  a.seam.part = 0;
  a.seam.ring = {0, 1, 2};
  a.seam.ring_t = {0.0f, 1.5f, 3.0f};
  a.seam.blend_vertices = {3};
  a.seam.blend_ring = {2};
  a.seam.blend_weight = {0.5f};
  a.eyes = {{1, {0.035f, 0.053f, 0.0f}}};
  return a;
}

// The inflated payload of a saved avatar (the fuzz target wraps bare input in a header again).
std::string avatar_payload(const std::string& file) {
  const unsigned char* h = reinterpret_cast<const unsigned char*>(file.data());
  const uLong raw_len = uLong(h[12]) | uLong(h[13]) << 8 | uLong(h[14]) << 16 | uLong(h[15]) << 24;
  std::string raw(raw_len, '\0');
  uLongf len = raw_len;
  if (uncompress(reinterpret_cast<Bytef*>(raw.data()), &len, reinterpret_cast<const Bytef*>(file.data() + 20),
                 uLong(file.size() - 20)) != Z_OK) {
    return {};
  }
  return raw;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: pdeface_fuzz_make_seeds OUT_DIR\n");
    return 2;
  }
  using pdeface::CoefficientEncoding;
  const std::string out = argv[1];
  const pdeface::FaceModel cylinder = pdeface::make_cylinder_model();
  pdeface::FaceModel vase = pdeface::make_six_patch_model(2);
  pdeface::FaceModel head = pdeface::make_analytic_head_model(2, 13);
  // Keep two descriptors of the head: enough to exercise the descriptor records.
  head.descriptors.resize(2);
  // The head with a name table of its own (format v3), as makehuman-facs has one.
  pdeface::FaceModel named = head;
  named.arkit_names = {{"browInnerUp", {{head.descriptors[0].name, 1}}},
                       {"browOuterUpLeft", {{head.descriptors[0].name, 0.5}, {head.descriptors[1].name, 0.5}}},
                       {"browOuterUpRight", {{head.descriptors[1].name, 0.5}}}};
  bool ok = true;
  for (const auto& [name, model] :
       {std::pair{"cylinder", &cylinder}, {"vase", &vase}, {"head", &head}, {"head-named", &named}}) {
    const std::string p = out + "/model_pdef/" + name;
    ok &= put(p + "-q16-deflate.pdef", pdeface::save_pdef(*model));
    ok &= put(p + "-f64.pdef", pdeface::save_pdef(*model, {CoefficientEncoding::kFloat64, false}));
    auto q16 = pdeface::save_pdef(*model, {CoefficientEncoding::kQ16, false});
    ok &= put(p + "-q16.pdef", q16);
    // The bare payload (header and checksum stripped): the fuzz target wraps it again.
    if (q16) ok &= put(p + "-q16.payload", q16->substr(16, q16->size() - 20));
    ok &= put(out + "/model_json/" + name + ".json", pdeface::save_model_json(*model));
  }
  auto avatar = pdeface::save_avatar(small_avatar());
  ok &= put(out + "/avatar/small.avatar", avatar);
  if (avatar) ok &= put(out + "/avatar/small.payload", avatar_payload(*avatar));
  return ok ? 0 : 1;
}
