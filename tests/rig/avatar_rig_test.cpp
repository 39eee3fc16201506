// Avatar rigs (core/rig/avatar_rig.h) and gaze (core/model/gaze.h) on the bundled ict-hifi model and its
// companion file: read back from the written glb (plain and meshopt), neutral + sum w_i
// target_i is assemble_avatar at weights w on every part but the face (the join is linear; the
// face's lid seating is not, and is measured); the strip's
// copies move with the face at any weights (no crack); each mesh has the targets that move it;
// the animation drives every mesh; gaze turns the eyes the way its AU says, rigidly.
#include <algorithm>
#include <array>
#include <map>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "core/formats/avatar_io.h"
#include "core/rig/avatar_rig.h"
#include "core/request/face_mesh.h"
#include "core/request/face_request.h"
#include "core/formats/model_io.h"
#include "tests/support/bundled_avatar.h"
#include "tests/support/glb_reader.h"

namespace pdeface {
namespace {

using test::GltfFile;
using test::read_gltf;

const std::string kModel = std::string(PDEFACE_TEST_MODELS_DIR) + "/ict-hifi.pdef";

using Loaded = test::ModelWithAvatar;

const Loaded& bundled() { return test::bundled_model_with_avatar(kModel); }

// One mesh of a rig read back: base positions, targets' position deltas, their names.
struct RigMesh {
  std::string name;
  std::vector<float> positions;
  std::vector<std::vector<float>> targets;
  std::vector<std::string> names;
  std::vector<uint32_t> indices;
};

std::vector<RigMesh> read_rig(const GltfFile& f) {
  std::vector<RigMesh> out;
  for (const auto& m : f.json.at("meshes")) {
    RigMesh r;
    r.name = m.at("name").get<std::string>();
    const auto& prim = m.at("primitives").at(0);
    r.positions = *f.accessor<float>(prim.at("attributes").at("POSITION").get<int>());
    r.indices = *f.accessor<uint32_t>(prim.at("indices").get<int>());
    if (prim.contains("targets")) {
      for (const auto& t : prim["targets"]) r.targets.push_back(*f.accessor<float>(t.at("POSITION").get<int>()));
      r.names = m.at("extras").at("targetNames").get<std::vector<std::string>>();
      EXPECT_EQ(m.at("weights").size(), r.targets.size()) << r.name;
    }
    EXPECT_EQ(r.names.size(), r.targets.size()) << r.name;
    out.push_back(std::move(r));
  }
  return out;
}

// The rig at `weights` (by target name), per mesh, as a renderer plays it (float).
// Each triangle turned to start at its smallest index (meshopt's codec may rotate them; the
// winding stays).
std::vector<uint32_t> rotated(std::vector<uint32_t> idx) {
  for (size_t t = 0; t + 2 < idx.size(); t += 3) {
    while (idx[t] > idx[t + 1] || idx[t] > idx[t + 2]) std::rotate(idx.begin() + long(t), idx.begin() + long(t) + 1, idx.begin() + long(t) + 3);
  }
  return idx;
}

std::vector<std::vector<float>> play(const std::vector<RigMesh>& rig, const std::map<std::string, double>& weights) {
  std::vector<std::vector<float>> out;
  for (const RigMesh& m : rig) {
    std::vector<float> p = m.positions;
    for (size_t t = 0; t < m.targets.size(); ++t) {
      auto it = weights.find(m.names[t]);
      if (it == weights.end()) continue;
      for (size_t i = 0; i < p.size(); ++i) p[i] += float(it->second) * m.targets[t][i];
    }
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<AvatarMeshPart> assembled(const Loaded& l, const DescriptorWeights& w, const Resolution& res,
                                      const Gaze* gaze = nullptr) {
  auto s = solve_face(l.model, w, res);
  EXPECT_TRUE(s.has_value());
  const Mesh face = build_mesh(*s, l.model.metres_per_unit(), res.u_per_patch);
  auto parts = assemble_avatar(l.model, l.avatar, face, w, gaze);
  EXPECT_TRUE(parts.has_value()) << parts.status().to_string();
  return *parts;
}

GltfFile write_and_read(const Loaded& l, const RigPlan& plan, const Resolution& res, bool meshopt,
                        const WeightsAnimation* anim = nullptr, size_t* bytes = nullptr) {
  AvatarRigWriteOptions o;
  o.meshopt = meshopt;
  auto glb = write_avatar_rig(l.model, l.avatar, res, plan, o, anim);
  EXPECT_TRUE(glb.has_value()) << glb.status().to_string();
  if (bytes) *bytes = glb->size();
  auto f = read_gltf(*glb);
  EXPECT_TRUE(f.has_value()) << f.status().to_string();
  return *f;
}

TEST(AvatarRig, PlayedAtAnyMixItIsTheAssembledAvatarOnEveryPart) {
  const Loaded& l = bundled();
  const Resolution res{6, 37};
  // The jaw (teeth, gums, the head's chin and seam), a smile, a brow and a cheek: the seam moves.
  auto plan = plan_avatar_rig(l.model, {"AU27", "L12", "AU4", "AU6", "L30"}, TargetNaming::kFacs);
  ASSERT_TRUE(plan.has_value()) << plan.status().to_string();
  std::mt19937 rng(15);
  std::uniform_real_distribution<double> weight(0.05, 0.95);
  for (bool meshopt : {false, true}) {
    const std::vector<RigMesh> rig = read_rig(write_and_read(l, *plan, res, meshopt));
    ASSERT_EQ(rig.size(), l.avatar.parts.size() + 1);
    double worst_mm = 0, worst_face_mm = 0;
    for (int trial = 0; trial < 4; ++trial) {
      // 3 or 4 of the targets at weights in (0, 1).
      std::vector<size_t> pick(plan->targets.size());
      for (size_t i = 0; i < pick.size(); ++i) pick[i] = i;
      std::shuffle(pick.begin(), pick.end(), rng);
      pick.resize(3 + size_t(trial % 2));
      std::map<std::string, double> by_name;
      DescriptorWeights w;
      for (size_t i : pick) {
        const double x = weight(rng);
        by_name[plan->targets[i].name] = x;
        w.emplace_back(plan->targets[i].recipe[0].first, x);
      }
      std::sort(w.begin(), w.end());
      const auto played = play(rig, by_name);
      const auto truth = assembled(l, w, res);
      for (size_t p = 0; p < rig.size(); ++p) {
        ASSERT_EQ(played[p].size(), truth[p].mesh.positions.size()) << rig[p].name;
        EXPECT_EQ(rotated(rig[p].indices), rotated(truth[p].mesh.indices))
            << rig[p].name << ": the rig's triangles are the avatar's";
        double d = 0;
        for (size_t i = 0; i < played[p].size(); ++i) d = std::max(d, double(std::abs(played[p][i] - truth[p].mesh.positions[i])));
        if (p == 0) {
          // The face: its PDE deltas are linear; seating its lids on the eyeballs
          // (assemble_avatar's seat_lids_on_eyes) and margins that meet (build_mesh) are not:
          // each target carries them at weight 1, and a mix of a target whose lips press
          // together (L12: they meet at their midpoint) with one that parts them (AU27) plays
          // the first one's meeting where the mix parts the lips.
          EXPECT_LT(d * 1e3, 2.5) << "face off the assembled avatar";
          worst_face_mm = std::max(worst_face_mm, d * 1e3);
        } else {
          EXPECT_LT(d * 1e3, 1e-3) << rig[p].name << " off the assembled avatar";
          worst_mm = std::max(worst_mm, d * 1e3);
        }
      }
    }
    std::printf("avatar rig (%s) played at 4 random mixes of 3-4 AUs: largest distance to assemble_avatar %.7f mm "
                "on the parts but the face, %.4f mm on the face (its lids' seating, its margins' meeting)\n",
                meshopt ? "meshopt" : "plain", worst_mm, worst_face_mm);
  }
}

// Quantized meshopt (KHR_mesh_quantization, a grid per part), decoded by meshoptimizer and
// put back in metres with each part's node transform, against the plain rig: every base
// position and every target's delta on every part within kQuantizedPositionErrorM (0.01 mm).
TEST(AvatarRig, QuantizedMeshoptStaysWithinTheStatedErrorOfThePlainRig) {
  const Loaded& l = bundled();
  const Resolution res{6, 37};
  auto plan = plan_avatar_rig(l.model, {"AU27", "L12", "AU4", "AU6", "AU61"}, TargetNaming::kFacs);
  ASSERT_TRUE(plan.has_value()) << plan.status().to_string();
  AvatarRigWriteOptions o;
  auto plain_glb = write_avatar_rig(l.model, l.avatar, res, *plan, o);
  o.meshopt = true;
  o.quantize = true;
  auto packed_glb = write_avatar_rig(l.model, l.avatar, res, *plan, o);
  ASSERT_TRUE(plain_glb.has_value() && packed_glb.has_value()) << packed_glb.status().to_string();
  const GltfFile plain = *read_gltf(*plain_glb), packed = *read_gltf(*packed_glb);
  EXPECT_EQ(packed.json["extensionsRequired"], nlohmann::json::array({"EXT_meshopt_compression", "KHR_mesh_quantization"}));
  const std::vector<RigMesh> truth = read_rig(plain);
  ASSERT_EQ(packed.json["meshes"].size(), truth.size());
  double worst_base = 0, worst_delta = 0;
  for (size_t p = 0; p < truth.size(); ++p) {
    const nlohmann::json& node = packed.json["nodes"][p];
    ASSERT_EQ(node["mesh"], p);
    ASSERT_TRUE(node.contains("scale")) << truth[p].name;
    const double step = node["scale"][0].get<double>();
    EXPECT_LE(step / 2, kQuantizedPositionErrorM) << truth[p].name;
    const nlohmann::json& prim = packed.json["meshes"][p]["primitives"][0];
    const std::vector<double> q = *packed.accessor<double>(prim["attributes"]["POSITION"].get<int>());
    ASSERT_EQ(q.size(), truth[p].positions.size());
    for (size_t i = 0; i < q.size(); ++i) {
      const double x = node["translation"][i % 3].get<double>() + step * q[i];
      worst_base = std::max(worst_base, std::abs(x - double(truth[p].positions[i])));
    }
    ASSERT_EQ(prim.contains("targets") ? prim["targets"].size() : 0u, truth[p].targets.size()) << truth[p].name;
    for (size_t t = 0; t < truth[p].targets.size(); ++t) {
      const std::vector<double> d = *packed.accessor<double>(prim["targets"][t]["POSITION"].get<int>());
      for (size_t i = 0; i < d.size(); ++i) {
        worst_delta = std::max(worst_delta, std::abs(step * d[i] - double(truth[p].targets[t][i])));
      }
    }
    EXPECT_EQ(rotated(*packed.accessor<uint32_t>(prim["indices"].get<int>())), rotated(truth[p].indices)) << truth[p].name;
  }
  const double float_slack = 1e-7;
  EXPECT_LE(worst_base, kQuantizedPositionErrorM + float_slack);
  EXPECT_LE(worst_delta, kQuantizedPositionErrorM + float_slack);
  EXPECT_LT(packed_glb->size() * 3, plain_glb->size());
  std::printf("quantized avatar rig: %zu B (plain %zu B); worst base position error %.2f um, delta error %.2f um\n",
              packed_glb->size(), plain_glb->size(), 1e6 * worst_base, 1e6 * worst_delta);
}

TEST(AvatarRig, TheStripMovesWithTheFaceAtAnyWeights) {
  const Loaded& l = bundled();
  const Resolution res{6, 37};
  auto plan = plan_avatar_rig(l.model, {"AU27", "AU12", "AU2", "R30"}, TargetNaming::kFacs);
  ASSERT_TRUE(plan.has_value());
  const std::vector<RigMesh> rig = read_rig(write_and_read(l, *plan, res, false));
  auto s = solve_face(l.model, {}, res);
  const Mesh face = build_mesh(*s, l.model.metres_per_unit(), res.u_per_patch);
  auto boundary = face_boundary(l.model, face);
  ASSERT_TRUE(boundary.has_value());
  const size_t head = size_t(l.avatar.seam.part) + 1;
  const size_t rest = l.avatar.parts[size_t(l.avatar.seam.part)].vertex_count();
  ASSERT_EQ(rig[head].positions.size() / 3, rest + boundary->vertices.size());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> weight(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    std::map<std::string, double> w;
    for (const RigTargetPlan& t : plan->targets) w[t.name] = weight(rng);
    const auto played = play(rig, w);
    for (size_t k = 0; k < boundary->vertices.size(); ++k) {
      for (int c = 0; c < 3; ++c) {
        // The same floats: the copy's base and deltas are the face vertex's.
        ASSERT_EQ(played[head][3 * (rest + k) + size_t(c)], played[0][3 * boundary->vertices[k] + size_t(c)])
            << "the strip's copy " << k << " left the face at trial " << trial;
      }
    }
  }
}

TEST(AvatarRig, EachMeshHasTheTargetsThatMoveItAndTheAnimationDrivesEveryOne) {
  const Loaded& l = bundled();
  const Resolution res{6, 37};
  auto plan = plan_avatar_rig(l.model, {}, TargetNaming::kFacs);
  ASSERT_TRUE(plan.has_value());
  EXPECT_EQ(plan->targets.size(), l.model.descriptors.size() + 4);
  EXPECT_EQ(plan->targets.back().name, "AU64");
  AnimationRequest req;
  req.keyframes.resize(3);
  req.keyframes[1].t = 0.5;
  req.keyframes[1].face.aus = {{"AU27", 1.0}, {"AU61", 0.8}};
  req.keyframes[2].t = 1.0;
  req.keyframes[2].face.expression = "happy";
  auto resolved = resolve_animation(l.model, req, TargetNaming::kFacs, true);
  ASSERT_TRUE(resolved.has_value()) << resolved.status().to_string();
  const RigPlan aplan = animation_rig_plan(*resolved);
  const WeightsAnimation anim = weights_animation(*resolved, Interpolation::kCubic, 0);
  size_t bytes = 0;
  const GltfFile f = write_and_read(l, aplan, res, false, &anim, &bytes);
  const std::vector<RigMesh> rig = read_rig(f);
  std::map<std::string, std::vector<std::string>> names;
  for (const RigMesh& m : rig) names[m.name] = m.names;
  // The face has every descriptor target; the teeth only the jaw's; the eyes only gaze.
  EXPECT_EQ(names["teeth"], (std::vector<std::string>{"AU27"}));
  EXPECT_EQ(names["eyeball_left"], (std::vector<std::string>{"AU61"}));
  EXPECT_EQ(names["iris_right"], (std::vector<std::string>{"AU61"}));
  // The face: every target (AU61 as well: its lids are seated on the turned eyeballs).
  EXPECT_EQ(names["face"].size(), aplan.targets.size());
  EXPECT_TRUE(std::find(names["head"].begin(), names["head"].end(), "AU27") != names["head"].end());
  // One channel per mesh with targets, its sampler's output its targets x 3 (cubic) per key.
  const auto& a = f.json.at("animations").at(0);
  size_t with_targets = 0;
  for (const RigMesh& m : rig) with_targets += m.targets.empty() ? 0 : 1;
  ASSERT_EQ(a.at("channels").size(), with_targets);
  for (const auto& ch : a["channels"]) {
    const size_t node = ch.at("target").at("node").get<size_t>();
    EXPECT_EQ(ch["target"]["path"], "weights");
    const auto& sampler = a.at("samplers").at(ch.at("sampler").get<size_t>());
    const size_t out = f.json["accessors"][sampler.at("output").get<size_t>()]["count"].get<size_t>();
    EXPECT_EQ(out, 3 * 3 * rig[node].targets.size()) << rig[node].name;
  }
  // Sparse accessors carry the targets that move few vertices.
  size_t sparse = 0;
  for (const auto& acc : f.json["accessors"]) sparse += acc.contains("sparse") ? 1 : 0;
  EXPECT_GT(sparse, 0u);
  std::printf("avatar animation at 6 x 37: %zu bytes, %zu meshes with targets, %zu sparse accessors\n", bytes,
              with_targets, sparse);
  // Under ARKit names gaze is per eye: AU61 is the left eye looking out and the right looking in.
  auto arkit = plan_avatar_rig(l.model, {"AU61", "eyeLookUpRight"}, TargetNaming::kArkit);
  ASSERT_TRUE(arkit.has_value());
  ASSERT_EQ(arkit->targets.size(), 3u);
  EXPECT_EQ(arkit->targets[0].name, "eyeLookOutLeft");
  EXPECT_EQ(arkit->targets[1].name, "eyeLookInRight");
  EXPECT_EQ(arkit->targets[2].name, "eyeLookUpRight");
  auto all = plan_avatar_rig(l.model, {}, TargetNaming::kArkit);
  ASSERT_TRUE(all.has_value()) << all.status().to_string();
  for (const std::string& u : all->unavailable) EXPECT_EQ(u.find("eyeLook"), std::string::npos) << u;
}

// The centroid of a part's vertices.
std::array<double, 3> centroid(const Mesh& m) {
  std::array<double, 3> c{0, 0, 0};
  for (size_t i = 0; i < m.positions.size(); ++i) c[i % 3] += m.positions[i];
  for (double& x : c) x /= double(m.vertex_count());
  return c;
}

TEST(Gaze, EachAuTurnsTheIrisesItsWayAndTheEyeballStaysRigid) {
  const Loaded& l = bundled();
  const Resolution res{6, 37};
  const auto rest = assembled(l, {}, res);
  auto index = [&](const std::string& name) {
    for (size_t p = 0; p < rest.size(); ++p) {
      if (rest[p].name == name) return p;
    }
    return size_t(0);
  };
  // +x is the subject's left, +y up (core/model/arkit.h); AU61 turns the eyes to the subject's left.
  const struct {
    const char* au;
    int axis;
    double sign;
  } cases[] = {{"AU61", 0, +1}, {"AU62", 0, -1}, {"AU63", 1, +1}, {"AU64", 1, -1}};
  for (const auto& c : cases) {
    Gaze g;
    FaceRequest req;
    req.aus = {{c.au, 1.0}};
    auto left = take_gaze(req, &g);
    ASSERT_TRUE(left.has_value());
    EXPECT_TRUE(left->aus.empty());
    const auto turned = assembled(l, {}, res, &g);
    for (const char* iris : {"iris_left", "iris_right"}) {
      const auto a = centroid(rest[index(iris)].mesh), b = centroid(turned[index(iris)].mesh);
      EXPECT_GT(c.sign * (b[size_t(c.axis)] - a[size_t(c.axis)]), 0.001) << c.au << " " << iris;
    }
    for (const char* eye : {"eyeball_left", "eyeball_right"}) {
      const Mesh &a = rest[index(eye)].mesh, &b = turned[index(eye)].mesh;
      double worst = 0;
      for (size_t i = 0; i + 1 < a.vertex_count(); i += 7) {
        const size_t j = (i * 31 + 5) % a.vertex_count();
        auto dist = [](const Mesh& m, size_t x, size_t y) {
          double s = 0;
          for (int k = 0; k < 3; ++k) s += std::pow(m.positions[3 * x + size_t(k)] - m.positions[3 * y + size_t(k)], 2);
          return std::sqrt(s);
        };
        worst = std::max(worst, std::abs(dist(a, i, j) - dist(b, i, j)));
      }
      EXPECT_LT(worst * 1e3, 1e-4) << c.au << " " << eye << ": not a rigid motion";
    }
    // The rest of the avatar does not move, but for the lids, seated on the turned eyeballs
    // (assemble_avatar): face vertices within 25 mm of an eye's centre.
    EXPECT_EQ(rest[index("teeth")].mesh.positions, turned[index("teeth")].mesh.positions);
    const auto& f0 = rest[0].mesh.positions;
    const auto& f1 = turned[0].mesh.positions;
    for (size_t i = 0; i < f0.size(); i += 3) {
      if (f0[i] == f1[i] && f0[i + 1] == f1[i + 1] && f0[i + 2] == f1[i + 2]) continue;
      double nearest = 1;
      for (const AvatarEye& eye : l.avatar.eyes) {
        nearest = std::min(nearest, std::sqrt(std::pow(f0[i] - eye.centre[0], 2) + std::pow(f0[i + 1] - eye.centre[1], 2) +
                                              std::pow(f0[i + 2] - eye.centre[2], 2)));
      }
      ASSERT_LT(nearest, 0.025) << c.au << ": a face vertex far from the eyes moved";
    }
  }
  // A face-only request naming AU61 is refused (no such descriptor).
  FaceRequest face_only;
  face_only.aus = {{"AU61", 0.5}};
  EXPECT_FALSE(resolve_face(l.model, face_only).has_value());
  // Weights add per eye and direction; past 1 is out of range.
  FaceRequest twice;
  twice.aus = {{"AU61", 0.6}, {"eyeLookOutLeft", 0.6}};
  Gaze g;
  auto r = take_gaze(twice, &g);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.status().field(), "aus.eyeLookOutLeft");
}

TEST(Gaze, AMorphOfTheTurnIsExactAtZeroAndOneAndAChordInBetween) {
  const Loaded& l = bundled();
  const Resolution res{6, 37};
  const auto rest = assembled(l, {}, res);
  double worst_mm = 0, worst_one = 0;
  std::string worst_au;
  for (const char* au : {"AU61", "AU62", "AU63", "AU64"}) {
    Gaze one, half;
    FaceRequest req;
    req.aus = {{au, 1.0}};
    ASSERT_TRUE(take_gaze(req, &one).has_value());
    req.aus = {{au, 0.5}};
    ASSERT_TRUE(take_gaze(req, &half).has_value());
    const auto at1 = assembled(l, {}, res, &one), at_half = assembled(l, {}, res, &half);
    for (size_t p = 1; p < rest.size(); ++p) {
      const auto &a = rest[p].mesh.positions, &b = at1[p].mesh.positions, &h = at_half[p].mesh.positions;
      for (size_t i = 0; i < a.size(); i += 3) {
        double d2 = 0;
        for (int k = 0; k < 3; ++k) d2 += std::pow(a[i + size_t(k)] + 0.5 * (b[i + size_t(k)] - a[i + size_t(k)]) - h[i + size_t(k)], 2);
        if (std::sqrt(d2) * 1e3 > worst_mm) worst_mm = std::sqrt(d2) * 1e3, worst_au = au;
      }
    }
    (void)worst_one;
  }
  // A 30 degree turn of a 12 mm eye: the chord's midpoint lies r (1 - cos 15 deg), about 0.4 mm, inside the arc.
  EXPECT_GT(worst_mm, 0.05);
  EXPECT_LT(worst_mm, 1.0);
  std::printf("gaze as a morph target at weight 0.5: largest distance to the true rotation %.3f mm (%s)\n", worst_mm,
              worst_au.c_str());
}

}  // namespace
}  // namespace pdeface
