// Rigs: targets are exact PDE blendshapes, read back from the written glTF (plain and
// EXT_meshopt_compression) they reproduce the direct solve at any weights, and the writer
// refuses what glTF cannot carry.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <set>

#include "core/request/face_request.h"
#include "core/formats/model_io.h"
#include "core/rig/rig.h"
#include "core/model/synthetic_models.h"
#include "tests/support/glb_reader.h"

namespace pdeface {
namespace {

using test::GltfFile;
using test::read_gltf;

const FaceModel& head() {
  static const FaceModel m = make_analytic_head_model();
  return m;
}

// The head's rig of every target, FACS names, normals, at a coarse 5 x 31 grid: what the
// writer tests encode every way.
Expected<Rig> small_head_rig() {
  const FaceModel& m = head();
  return build_rig(m, {5, 31}, *plan_rig(m, {}, TargetNaming::kFacs), true);
}

std::vector<std::string> names_of(const RigPlan& p) {
  std::vector<std::string> out;
  for (const auto& t : p.targets) out.push_back(t.name);
  return out;
}

// The direct solve (no basis) of the face with `weights`, as /v1/synthesize builds it.
Mesh direct_mesh(const FaceModel& m, const DescriptorWeights& weights, const Resolution& res) {
  auto s = solve_surface(m, compose(m, weights), res);
  EXPECT_TRUE(s.has_value());
  return build_mesh(*s, m.metres_per_unit(), res.u_per_patch);
}

TEST(RigPlan, DefaultFacsIsEveryDescriptorInOrder) {
  auto p = plan_rig(head(), {}, TargetNaming::kFacs);
  ASSERT_TRUE(p.has_value());
  ASSERT_EQ(p->targets.size(), head().descriptors.size());
  for (size_t i = 0; i < p->targets.size(); ++i) {
    EXPECT_EQ(p->targets[i].name, head().descriptors[i].name);
    EXPECT_EQ(p->targets[i].recipe, (DescriptorWeights{{int(i), 1.0}}));
  }
}

TEST(RigPlan, DefaultArkitIsEveryShapeTheModelCanMakeThenEveryOtherDescriptor) {
  auto p = plan_rig(head(), {}, TargetNaming::kArkit);
  ASSERT_TRUE(p.has_value());
  // The analytic head has AU1, L12, R12 and AU17 as single ARKit shapes; AU2, AU4, AU6, AU9,
  // AU15 exist only bilaterally, so their one-sided ARKit shapes are unavailable, and they
  // (with the bilateral AU12) keep targets under their FACS names: no descriptor is dropped.
  EXPECT_EQ(names_of(*p), (std::vector<std::string>{"mouthSmileLeft", "mouthSmileRight", "mouthShrugLower",
                                                     "browInnerUp", "AU2", "AU4", "AU6", "AU9", "AU12", "AU15"}));
  EXPECT_EQ(p->unavailable.size() + 4, 52u);
  EXPECT_NE(std::find(p->unavailable.begin(), p->unavailable.end(), "jawOpen"), p->unavailable.end());
}

// Every descriptor of `model` is in some target's recipe of its default ARKit rig, and the
// target names are unique.
void expect_every_descriptor_named(const FaceModel& model) {
  auto p = plan_rig(model, {}, TargetNaming::kArkit);
  ASSERT_TRUE(p.has_value()) << model.id << ": " << p.status().to_string();
  std::set<int> used;
  std::set<std::string> names;
  for (const RigTargetPlan& t : p->targets) {
    EXPECT_TRUE(names.insert(t.name).second) << model.id << ": target " << t.name << " twice";
    for (const auto& [index, w] : t.recipe) used.insert(index);
  }
  for (size_t i = 0; i < model.descriptors.size(); ++i) {
    EXPECT_TRUE(used.count(int(i))) << model.id << ": descriptor " << model.descriptors[i].name << " is in no target";
  }
}

TEST(RigPlan, ModelsOwnNameTableNamesItsTargets) {
  FaceModel m = head();
  // As makehuman-facs's config: a bilateral AU stands for a Left/Right pair, half on each side.
  m.arkit_names = {{"browDownLeft", {{"AU4", 0.5}}}, {"browDownRight", {{"AU4", 0.5}}}, {"jawOpen", {{"AU17", 1}}},
                   {"mouthSmileLeft", {{"L12", 1}}}};
  ASSERT_TRUE(validate_model(m).is_ok()) << validate_model(m).to_string();
  auto p = plan_rig(m, {}, TargetNaming::kArkit);
  ASSERT_TRUE(p.has_value());
  // Only the table's shapes are ARKit targets (mouthSmileRight is not in it: R12 keeps its
  // FACS name), then every descriptor no shape uses.
  EXPECT_EQ(names_of(*p), (std::vector<std::string>{"jawOpen", "mouthSmileLeft", "browDownLeft", "browDownRight",
                                                     "AU1", "AU2", "AU6", "AU9", "AU12", "R12", "AU15"}));
  expect_every_descriptor_named(m);
  // Asked for by FACS name under arkit: AU17 is jawOpen, AU4 its two halves.
  auto some = plan_rig(m, {"AU17", "AU4", "mouthSmile_R"}, TargetNaming::kArkit);
  ASSERT_TRUE(some.has_value()) << some.status().to_string();
  EXPECT_EQ(names_of(*some), (std::vector<std::string>{"jawOpen", "browDownLeft", "browDownRight"}));
  EXPECT_EQ(some->targets[1].recipe, (DescriptorWeights{{m.descriptor_index("AU4"), 0.5}}));
  EXPECT_EQ(some->skipped, (std::vector<std::string>{"mouthSmileRight"}));
  // Requests: both halves at 1 are AU4 at 1; jawOpen is AU17; a shape the table lacks is skipped.
  FaceRequest req;
  req.aus = {{"browDownLeft", 1}, {"browDown_R", 1}, {"jawOpen", 0.5}, {"mouthSmileRight", 1}};
  auto r = resolve_face(m, req);
  ASSERT_TRUE(r.has_value()) << r.status().to_string();
  EXPECT_DOUBLE_EQ(r->named.at("AU4"), 1.0);
  EXPECT_DOUBLE_EQ(r->named.at("AU17"), 0.5);
  EXPECT_EQ(r->named.size(), 2u);
  EXPECT_EQ(r->skipped, (std::vector<std::string>{"mouthSmileRight"}));
  // The same model without a table reads names through ICT's.
  req.aus = {{"jawOpen", 0.5}, {"mouthSmileRight", 1}};
  r = resolve_face(head(), req);
  ASSERT_TRUE(r.has_value());
  EXPECT_DOUBLE_EQ(r->named.at("R12"), 1.0);
  EXPECT_EQ(r->skipped, (std::vector<std::string>{"jawOpen"}));
}

// The bundled models: each default ARKit rig names every descriptor; makehuman-facs's own
// table gives it jawOpen (AU26) and mouthUpperUpLeft (L10), which ICT's table cannot.
TEST(RigPlan, BundledModelsNameEveryDescriptor) {
  for (const char* id : {"ict-hifi", "ict-thesis", "makehuman-facs"}) {
    auto m = load_model_file(std::string(PDEFACE_TEST_MODELS_DIR) + "/" + id + ".pdef");
    ASSERT_TRUE(m.has_value()) << m.status().to_string();
    expect_every_descriptor_named(*m);
  }
  auto mh = load_model_file(std::string(PDEFACE_TEST_MODELS_DIR) + "/makehuman-facs.pdef");
  ASSERT_TRUE(mh.has_value());
  EXPECT_FALSE(mh->arkit_names.empty());
  auto facs = plan_rig(*mh, {"jawOpen", "mouthUpperUpLeft"}, TargetNaming::kFacs);
  ASSERT_TRUE(facs.has_value()) << facs.status().to_string();
  EXPECT_EQ(names_of(*facs), (std::vector<std::string>{"AU26", "L10"}));
  auto arkit = plan_rig(*mh, {"AU26", "L10", "AU4"}, TargetNaming::kArkit);
  ASSERT_TRUE(arkit.has_value()) << arkit.status().to_string();
  EXPECT_EQ(names_of(*arkit), (std::vector<std::string>{"jawOpen", "mouthUpperUpLeft", "browDownLeft", "browDownRight"}));
  // ICT's models read their names through ICT's table (their files carry none).
  auto hifi = load_model_file(std::string(PDEFACE_TEST_MODELS_DIR) + "/ict-hifi.pdef");
  ASSERT_TRUE(hifi.has_value());
  EXPECT_TRUE(hifi->arkit_names.empty());
  arkit = plan_rig(*hifi, {"AU27", "L11"}, TargetNaming::kArkit);
  ASSERT_TRUE(arkit.has_value());
  EXPECT_EQ(names_of(*arkit), (std::vector<std::string>{"jawOpen", "mouthUpperUpLeft"}));
}

TEST(RigPlan, NamesFollowTheChosenVocabulary) {
  auto facs = plan_rig(head(), {"12", "mouthSmile_L", "R12", "browInnerUp"}, TargetNaming::kFacs);
  ASSERT_TRUE(facs.has_value()) << facs.status().to_string();
  EXPECT_EQ(names_of(*facs), (std::vector<std::string>{"AU12", "L12", "R12", "AU1"}));
  auto arkit = plan_rig(head(), {"L12", "mouthSmileRight", "AU1"}, TargetNaming::kArkit);
  ASSERT_TRUE(arkit.has_value()) << arkit.status().to_string();
  EXPECT_EQ(names_of(*arkit), (std::vector<std::string>{"mouthSmileLeft", "mouthSmileRight", "browInnerUp"}));
  // AU12 is two ARKit shapes: it becomes both, made of L12 and R12, so L12 after it is a duplicate.
  EXPECT_EQ(plan_rig(head(), {"AU12", "L12"}, TargetNaming::kArkit).status().field(), "aus.L12");
  arkit = plan_rig(head(), {"AU12", "AU1", "AU2"}, TargetNaming::kArkit);
  ASSERT_TRUE(arkit.has_value());
  EXPECT_EQ(names_of(*arkit), (std::vector<std::string>{"mouthSmileLeft", "mouthSmileRight", "browInnerUp", "AU2"}));
  EXPECT_EQ(arkit->targets[0].recipe, (DescriptorWeights{{head().descriptor_index("L12"), 1.0}}));
  EXPECT_EQ(arkit->targets[1].recipe, (DescriptorWeights{{head().descriptor_index("R12"), 1.0}}));
  // AU2 has no one-sided descriptors in the head: it keeps its FACS name.
}

TEST(RigPlan, ErrorsNameTheTarget) {
  struct Case {
    std::vector<std::string> aus;
    StatusCode code;
    std::string field;
  } cases[] = {
      {{"AU12", "AU99"}, StatusCode::kNotFound, "aus.AU99"},  // FACS has no AU99
      {{"smile"}, StatusCode::kInvalidArgument, "aus.smile"},
      {{"L12", "mouthSmileLeft"}, StatusCode::kInvalidArgument, "aus.mouthSmileLeft"},
  };
  for (const Case& c : cases) {
    auto p = plan_rig(head(), c.aus, TargetNaming::kFacs);
    ASSERT_FALSE(p.has_value()) << c.field;
    EXPECT_EQ(p.status().code(), c.code) << c.field;
    EXPECT_EQ(p.status().field(), c.field);
  }
  // What the model lacks is skipped, not an error: jawOpen (no AU27 here), tongueOut (no AU at
  // all), AU23, HeadYaw.
  auto skipped = plan_rig(head(), {"AU12", "jawOpen", "tongueOut", "AU23", "HeadYaw"}, TargetNaming::kFacs);
  ASSERT_TRUE(skipped.has_value()) << skipped.status().to_string();
  EXPECT_EQ(names_of(*skipped), (std::vector<std::string>{"AU12"}));
  EXPECT_EQ(skipped->skipped, (std::vector<std::string>{"jawOpen", "tongueOut", "AU23", "HeadYaw"}));
  std::vector<std::string> many(kMaxRigTargets + 1, "AU12");
  EXPECT_EQ(plan_rig(head(), many, TargetNaming::kFacs).status().code(), StatusCode::kOutOfRange);
}

// The property the issue asks for: neutral + sum w_i target_i, read back from the file, is the
// direct solve of the same weights within 1e-6 m per vertex, over random weights, several
// resolutions, and both encodings (which must decode to identical data).
TEST(Rig, ReadBackRigEqualsDirectSolveAtAnyWeights) {
  const FaceModel& m = head();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (const Resolution res : {Resolution{12, 73}, Resolution{3, 17}, Resolution{7, 40}}) {
    auto basis = FaceBasis::create(m, res);
    ASSERT_TRUE(basis.has_value());
    auto plan = plan_rig(m, {}, TargetNaming::kFacs);
    auto rig = build_rig(m, res, *plan, true, &*basis);
    ASSERT_TRUE(rig.has_value());
    // Without a basis (only the plan's descriptors solved) the rig is the same numbers.
    auto direct = build_rig(m, res, *plan, true);
    ASSERT_TRUE(direct.has_value());
    EXPECT_EQ(direct->neutral.positions, rig->neutral.positions);
    for (size_t t = 0; t < rig->targets.size(); ++t) {
      EXPECT_EQ(direct->targets[t].positions, rig->targets[t].positions);
      EXPECT_EQ(direct->targets[t].normals, rig->targets[t].normals);
    }
    std::vector<std::vector<float>> positions_by_encoding;
    for (bool meshopt : {false, true}) {
      for (bool binary : {true, false}) {
        RigWriteOptions o;
        o.meshopt = meshopt;
        o.binary = binary;
        auto bytes = write_rig_gltf(*rig, o);
        ASSERT_TRUE(bytes.has_value());
        auto file = read_gltf(*bytes);
        ASSERT_TRUE(file.has_value());
        const auto& prim = file->json["meshes"][0]["primitives"][0];
        auto base = file->accessor<float>(prim["attributes"]["POSITION"].get<int>());
        ASSERT_TRUE(base.has_value()) << base.status().to_string();
        ASSERT_EQ(prim["targets"].size(), m.descriptors.size());
        std::vector<std::vector<float>> deltas;
        for (const auto& t : prim["targets"]) {
          auto d = file->accessor<float>(t["POSITION"].get<int>());
          ASSERT_TRUE(d.has_value());
          deltas.push_back(*d);
        }
        std::vector<float> all = *base;
        for (const auto& d : deltas) all.insert(all.end(), d.begin(), d.end());
        positions_by_encoding.push_back(all);
        for (int trial = 0; trial < 4; ++trial) {
          DescriptorWeights w;
          for (size_t i = 0; i < deltas.size(); ++i) {
            if (uni(rng) < 0.7) w.emplace_back(int(i), uni(rng));
          }
          const Mesh expect = direct_mesh(m, w, res);
          double worst = 0;
          for (size_t v = 0; v < base->size(); ++v) {
            double x = (*base)[v];
            for (const auto& [i, wi] : w) x += wi * double(deltas[size_t(i)][v]);
            worst = std::max(worst, std::abs(x - double(expect.positions[v])));
          }
          EXPECT_LT(worst, 1e-6) << "resolution " << res.u_per_patch << "x" << res.v_samples;
        }
      }
    }
    for (const auto& p : positions_by_encoding) EXPECT_EQ(p, positions_by_encoding[0]) << "encodings disagree";
  }
}

TEST(Rig, MeshoptDecodesEveryViewToThePlainBytes) {
  auto rig = small_head_rig();
  ASSERT_TRUE(rig.has_value());
  RigWriteOptions plain, packed;
  packed.meshopt = true;
  auto a = read_gltf(*write_rig_gltf(*rig, plain));
  auto b = read_gltf(*write_rig_gltf(*rig, packed));
  ASSERT_TRUE(a.has_value() && b.has_value());
  ASSERT_EQ(a->json["bufferViews"].size(), b->json["bufferViews"].size());
  for (size_t v = 0; v < a->json["bufferViews"].size(); ++v) {
    auto x = a->view_bytes(int(v)), y = b->view_bytes(int(v));
    ASSERT_TRUE(x.has_value() && y.has_value()) << y.status().to_string();
    EXPECT_EQ(*x, *y) << "view " << v;
  }
  EXPECT_EQ(b->json["extensionsRequired"], nlohmann::json::array({"EXT_meshopt_compression"}));
  // The parent views point into the placeholder buffer, which is marked as the fallback.
  EXPECT_TRUE(b->json["buffers"][1]["extensions"]["EXT_meshopt_compression"]["fallback"].get<bool>());
  EXPECT_FALSE(b->json["buffers"][1].contains("uri"));
  for (const auto& v : b->json["bufferViews"]) {
    EXPECT_EQ(v["buffer"], 1);
    if (v.value("target", 0) == 34962) {
      EXPECT_EQ(v["byteStride"], v["extensions"]["EXT_meshopt_compression"]["byteStride"]);
    }
    if (v.value("target", 0) == 34963) {
      EXPECT_FALSE(v.contains("byteStride"));
    }
  }
  // Truncated compressed data is refused by the decoder, never read past.
  GltfFile cut = *b;
  cut.bin.resize(cut.bin.size() / 2);
  bool refused = false;
  for (size_t v = 0; v < cut.json["bufferViews"].size(); ++v) refused = refused || !cut.view_bytes(int(v)).has_value();
  EXPECT_TRUE(refused);
}

// Quantized meshopt (KHR_mesh_quantization), decoded by meshoptimizer's decoders and
// dequantized as glTF says (normalized integers, the node's translation and scale), against
// the plain rig's floats: positions and position deltas within kQuantizedPositionErrorM
// (0.01 mm) each, normals within 8-bit octahedral steps, normal deltas within half an 8-bit
// step, texture coordinates within half a 12-bit step, the same triangles.
TEST(Rig, QuantizedMeshoptStaysWithinTheStatedErrorOfThePlainRig) {
  auto rig = small_head_rig();
  ASSERT_TRUE(rig.has_value());
  RigWriteOptions plain, packed;
  packed.meshopt = true;
  packed.quantize = true;
  const std::string plain_bytes = *write_rig_gltf(*rig, plain), packed_bytes = *write_rig_gltf(*rig, packed);
  auto a = read_gltf(plain_bytes);
  auto b = read_gltf(packed_bytes);
  ASSERT_TRUE(a.has_value() && b.has_value());
  EXPECT_EQ(b->json["extensionsRequired"], nlohmann::json::array({"EXT_meshopt_compression", "KHR_mesh_quantization"}));
  const nlohmann::json& node = b->json["nodes"][0];
  ASSERT_TRUE(node.contains("scale") && node.contains("translation"));
  const double step = node["scale"][0].get<double>();
  EXPECT_LE(step / 2, kQuantizedPositionErrorM);
  const nlohmann::json& prim = b->json["meshes"][0]["primitives"][0];
  auto worst = [](const std::vector<double>& x, const std::vector<float>& y, const double* offset) {
    double w = 0;
    for (size_t i = 0; i < y.size(); ++i) w = std::max(w, std::abs(x[i] + (offset ? offset[i % 3] : 0.0) - double(y[i])));
    return w;
  };
  const double t[3] = {node["translation"][0].get<double>(), node["translation"][1].get<double>(),
                       node["translation"][2].get<double>()};
  auto scaled = [&](int accessor) {
    std::vector<double> v = *b->accessor<double>(accessor);
    for (double& x : v) x *= step;
    return v;
  };
  const double float_slack = 1e-7;  // the plain rig's floats round a 0.1 m coordinate by ~4e-9 m
  EXPECT_LE(worst(scaled(prim["attributes"]["POSITION"].get<int>()), rig->neutral.positions, t),
            kQuantizedPositionErrorM + float_slack);
  // Base normals: 8-bit octahedral, unit length after decoding, within 1 degree.
  const std::vector<double> nq = *b->accessor<double>(prim["attributes"]["NORMAL"].get<int>());
  double worst_cos = 1;
  for (size_t v = 0; v < rig->neutral.vertex_count(); ++v) {
    double dot = 0, len = 0;
    for (int d = 0; d < 3; ++d) {
      dot += nq[3 * v + size_t(d)] * double(rig->neutral.normals[3 * v + size_t(d)]);
      len += nq[3 * v + size_t(d)] * nq[3 * v + size_t(d)];
    }
    worst_cos = std::min(worst_cos, dot / std::sqrt(len));
  }
  EXPECT_GT(worst_cos, std::cos(1.0 * M_PI / 180));
  EXPECT_LE(worst(*b->accessor<double>(prim["attributes"]["TEXCOORD_0"].get<int>()), rig->neutral.uvs, nullptr),
            0.5 / 4095 + 1.0 / 65535);
  EXPECT_EQ(*b->accessor<uint32_t>(prim["indices"].get<int>()), rig->neutral.indices);
  ASSERT_EQ(prim["targets"].size(), rig->targets.size());
  double worst_delta = 0, worst_normal_delta = 0;
  for (size_t k = 0; k < rig->targets.size(); ++k) {
    const MorphTarget& target = rig->targets[k];
    worst_delta = std::max(worst_delta, worst(scaled(prim["targets"][k]["POSITION"].get<int>()), target.positions, nullptr));
    std::vector<float> clamped = target.normals;
    for (float& x : clamped) x = std::clamp(x, -1.0f, 1.0f);
    worst_normal_delta =
        std::max(worst_normal_delta, worst(*b->accessor<double>(prim["targets"][k]["NORMAL"].get<int>()), clamped, nullptr));
  }
  EXPECT_LE(worst_delta, kQuantizedPositionErrorM + float_slack);
  EXPECT_LE(worst_normal_delta, 0.5 / 127 + 1e-6);
  EXPECT_LT(packed_bytes.size() * 4, plain_bytes.size()) << "quantized meshopt should be under a quarter of plain";
  std::printf("quantized rig: %zu B (plain %zu B), worst position delta error %.2f um (step %.2f um)\n",
              packed_bytes.size(), plain_bytes.size(), 1e6 * worst_delta, 1e6 * step);
}

TEST(Rig, NamesWeightsAndDeterminism) {
  const FaceModel& m = head();
  auto plan = plan_rig(m, {"AU12", "mouthSmileLeft", "R12"}, TargetNaming::kFacs);
  auto rig = build_rig(m, {4, 21}, *plan, false);
  RigWriteOptions o;
  o.extras = {{"pdeface", {{"model", m.id}}}};
  auto bytes = write_rig_gltf(*rig, o);
  ASSERT_TRUE(bytes.has_value());
  EXPECT_EQ(*bytes, *write_rig_gltf(*rig, o));
  auto f = read_gltf(*bytes);
  const auto& mesh = f->json["meshes"][0];
  EXPECT_EQ(mesh["extras"]["targetNames"], nlohmann::json::array({"AU12", "L12", "R12"}));
  EXPECT_EQ(mesh["extras"]["pdeface"]["model"], m.id);
  EXPECT_EQ(mesh["weights"], nlohmann::json::array({0.0, 0.0, 0.0}));
  EXPECT_FALSE(mesh["primitives"][0]["targets"][0].contains("NORMAL"));
  EXPECT_FALSE(f->json.contains("extensionsUsed"));
  // glTF requires min/max on morph-target POSITION accessors.
  const int acc = mesh["primitives"][0]["targets"][0]["POSITION"].get<int>();
  EXPECT_TRUE(f->json["accessors"][size_t(acc)].contains("min"));
}

// Normal deltas are exact where a blendshape player can be exact: at weight 1 of one target,
// neutral + delta is the normal of the solved face. In between, the renormalised linear blend
// stays close to the true normal (measured on the analytic head: at most 0.52 degrees at
// weight 0.5; the bound has margin).
TEST(Rig, NormalTargetsAreExactAtWeightOneAndCloseBetween) {
  const FaceModel& m = head();
  const Resolution res{8, 41};
  auto rig = build_rig(m, res, *plan_rig(m, {}, TargetNaming::kFacs), true);
  ASSERT_TRUE(rig.has_value());
  for (size_t t = 0; t < rig->targets.size(); ++t) {
    for (double w : {1.0, 0.5}) {
      const Mesh expect = direct_mesh(m, {{int(t), w}}, res);
      double worst_deg = 0;
      for (size_t v = 0; v < rig->neutral.vertex_count(); ++v) {
        Eigen::Vector3d blended, truth;
        for (int d = 0; d < 3; ++d) {
          blended(d) = rig->neutral.normals[3 * v + size_t(d)] + w * rig->targets[t].normals[3 * v + size_t(d)];
          truth(d) = expect.normals[3 * v + size_t(d)];
        }
        // atan2 of |a x b| and a . b stays accurate for tiny angles (acos does not).
        const double angle = std::atan2(blended.cross(truth).norm(), blended.dot(truth));
        worst_deg = std::max(worst_deg, angle * 180.0 / M_PI);
      }
      if (w == 1.0) {
        EXPECT_LT(worst_deg, 1e-4) << m.descriptors[t].name;
      } else {
        EXPECT_LT(worst_deg, 2.0) << m.descriptors[t].name;
      }
    }
  }
}

TEST(GltfWriterTargets, RefusesWhatGltfCannotCarry) {
  const FaceModel& m = head();
  auto rig = build_rig(m, {2, 9}, *plan_rig(m, {"AU12"}, TargetNaming::kFacs), false);
  GltfOptions o;  // Draco on by default
  o.targets = rig->targets;
  EXPECT_EQ(write_gltf(rig->neutral, o).status().field(), "compression");
  o.draco = false;
  o.targets[0].positions.pop_back();
  EXPECT_EQ(write_gltf(rig->neutral, o).status().field(), "targets[0]");
  o.targets = rig->targets;
  o.animation = WeightsAnimation{};
  o.animation->times = {0.0f, 1.0f};
  o.animation->values = {0.0f};
  EXPECT_EQ(write_gltf(rig->neutral, o).status().field(), "animation.values");
  o.animation->times = {1.0f, 0.5f};
  o.animation->values = {0.0f, 1.0f};
  EXPECT_EQ(write_gltf(rig->neutral, o).status().field(), "animation.times");
  GltfOptions none;
  none.draco = false;
  none.animation = WeightsAnimation{};
  EXPECT_EQ(write_gltf(rig->neutral, none).status().field(), "animation");
  GltfOptions both;
  both.meshopt = true;
  EXPECT_EQ(write_gltf(rig->neutral, both).status().field(), "compression");
}

TEST(Rig, RefusesRigsOverTheByteCap) {
  const FaceModel& m = head();
  // 641 * 512 vertices * 24 bytes is about 7.9 MB per target with normals: 8 fit in 64 MiB, 9 do
  // not, and the refusal comes before any solving.
  RigPlan plan;
  for (int i = 0; i < 9; ++i) plan.targets.push_back({"t" + std::to_string(i), {{0, 1.0}}});
  auto r = build_rig(m, {64, 512}, plan, true);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(r.status().field(), "aus");
}

}  // namespace
}  // namespace pdeface
