// One face, every way of encoding it, timed side by side in one process (bench/side_by_side.sh
// reads its output). Writes the mesh as OBJ, plain glb and Draco glb for the reference tools,
// then prints "key value" lines:
//   mesh_vertices, mesh_triangles            the face at the default resolution
//   fast_path_us                             FaceBasis::evaluate + build_mesh, median
//   ours_encode_us, ours_drc_bytes           encode_draco (our settings), median
//   ours_decode_us                           draco::Decoder on that bitstream, median
//   ours_glb_us, ours_glb_bytes              write_gltf with Draco, median
//   ref_encode_us, ref_drc_bytes             Google's Draco encoder on the mesh read back from
//                                            the OBJ by draco's own reader (what draco_encoder
//                                            does), same quantization and speed, median; timed
//                                            in turn with ours_encode_us (the OBJ's text rounds
//                                            the floats: the same size, other bytes)
//   ref_same_mesh_encode_us, same_bytes      Google's encoder alone on a draco::Mesh it filled
//                                            from our very floats (set-up not timed), in the same
//                                            rounds; same_bytes 1: its bitstream is ours
//   plain_glb_bytes, obj_bytes
//
//   pdeface_encode_probe [--model FILE] [--au NAME=W]... [--speed S] [--qp B] [--qn B] [--qt B]
//                        [--normal-prediction geometric|difference] [--repeat N] --out-dir DIR
// Without --model: models/ict-hifi.pdef when present, else the synthetic head.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>  // draco/io headers need it first
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/io/mesh_io.h>

#include "core/request/face_request.h"
#include "core/export/gltf_writer.h"
#include "core/formats/model_io.h"
#include "core/export/obj_writer.h"
#include "core/model/synthetic_models.h"
#include "core/surface/tessellate.h"

namespace {

using Clock = std::chrono::steady_clock;

template <class F>
double median_us(int repeat, F&& f) {
  std::vector<double> t;
  t.reserve(size_t(repeat));
  f();  // warm-up
  for (int i = 0; i < repeat; ++i) {
    const auto a = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Medians of the functions timed in turn (one of each per round): a fair comparison on a
// machine whose load changes while it runs.
std::vector<double> median_rounds_us(int repeat, const std::vector<std::function<void()>>& fs) {
  std::vector<std::vector<double>> t(fs.size());
  for (const auto& f : fs) f();  // warm-up
  for (int i = 0; i < repeat; ++i) {
    for (size_t k = 0; k < fs.size(); ++k) {
      const auto a = Clock::now();
      fs[k]();
      t[k].push_back(std::chrono::duration<double, std::micro>(Clock::now() - a).count());
    }
  }
  std::vector<double> out;
  for (auto& v : t) {
    std::sort(v.begin(), v.end());
    out.push_back(v[v.size() / 2]);
  }
  return out;
}

// Google's own way of filling a draco::Mesh (what its readers do: one SetAttributeValue per
// point), from our mesh's floats: the reference for the encoder alone on the very same numbers.
std::unique_ptr<draco::Mesh> reference_mesh(const pdeface::Mesh& m) {
  auto dm = std::make_unique<draco::Mesh>();
  const uint32_t n = uint32_t(m.vertex_count());
  dm->set_num_points(n);
  auto add = [&](draco::GeometryAttribute::Type type, const std::vector<float>& data, int dims) {
    draco::GeometryAttribute ga;
    ga.Init(type, nullptr, uint8_t(dims), draco::DT_FLOAT32, false, sizeof(float) * size_t(dims), 0);
    draco::PointAttribute* pa = dm->attribute(dm->AddAttribute(ga, true, n));
    for (uint32_t p = 0; p < n; ++p) pa->SetAttributeValue(draco::AttributeValueIndex(p), &data[size_t(dims) * p]);
  };
  add(draco::GeometryAttribute::POSITION, m.positions, 3);
  add(draco::GeometryAttribute::NORMAL, m.normals, 3);
  add(draco::GeometryAttribute::TEX_COORD, m.uvs, 2);
  for (size_t t = 0; t < m.triangle_count(); ++t) {
    dm->AddFace({draco::PointIndex(m.indices[3 * t]), draco::PointIndex(m.indices[3 * t + 1]),
                 draco::PointIndex(m.indices[3 * t + 2])});
  }
  return dm;
}

[[noreturn]] void die(const std::string& msg) {
  std::fprintf(stderr, "encode_probe: %s\n", msg.c_str());
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_path, out_dir;
  pdeface::FaceRequest request;
  pdeface::DracoOptions draco;
  int repeat = 51;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) die("missing value after " + a);
      return argv[++i];
    };
    if (a == "--model") model_path = next();
    else if (a == "--out-dir") out_dir = next();
    else if (a == "--repeat") repeat = std::max(1, std::atoi(next().c_str()));
    else if (a == "--speed") draco.speed = std::atoi(next().c_str());
    else if (a == "--qp") draco.position_bits = std::atoi(next().c_str());
    else if (a == "--qn") draco.normal_bits = std::atoi(next().c_str());
    else if (a == "--qt") draco.texcoord_bits = std::atoi(next().c_str());
    else if (a == "--normal-prediction") {
      const auto np = pdeface::parse_normal_prediction(next());
      if (!np) die("--normal-prediction wants geometric or difference");
      draco.normal_prediction = *np;
    }
    else if (a == "--au") {
      const std::string v = next();
      const auto eq = v.find('=');
      if (eq == std::string::npos) die("--au wants NAME=WEIGHT, got " + v);
      request.aus.emplace_back(v.substr(0, eq), std::atof(v.c_str() + eq + 1));
    } else die("unknown argument " + a);
  }
  if (out_dir.empty()) die("--out-dir is required");
  std::filesystem::create_directories(out_dir);
  if (model_path.empty() && std::filesystem::exists(PDEFACE_MODELS_DIR "/ict-hifi.pdef"))
    model_path = PDEFACE_MODELS_DIR "/ict-hifi.pdef";

  pdeface::FaceModel model;
  if (!model_path.empty()) {
    auto m = pdeface::load_model_file(model_path);
    if (!m) die(m.status().to_string());
    model = std::move(m).value();
  } else {
    model = pdeface::make_analytic_head_model();
  }
  auto resolved = pdeface::resolve_request(model, request);
  if (!resolved) die(resolved.status().to_string());
  const pdeface::Resolution res{};
  auto basis = pdeface::FaceBasis::create(model, res);
  if (!basis) die(basis.status().to_string());

  pdeface::Mesh mesh;
  const double fast_us = median_us(repeat, [&] {
    mesh = pdeface::build_mesh(basis->evaluate(resolved->weights), model.metres_per_unit(), res.u_per_patch);
  });

  std::string drc, glb;
  drc = pdeface::encode_draco(mesh, draco).value();
  // What a client pays: draco::Decoder on our bitstream (the wasm decoder in a browser is slower).
  const double dec_us = median_us(repeat, [&] {
    draco::DecoderBuffer in;
    in.Init(drc.data(), drc.size());
    draco::Decoder decoder;
    if (!decoder.DecodeMeshFromBuffer(&in).ok()) die("our bitstream does not decode");
  });
  pdeface::GltfOptions go;
  go.draco_options = draco;
  const double glb_us = median_us(repeat, [&] { glb = pdeface::write_gltf(mesh, go).value(); });
  go.draco = false;
  const std::string plain = pdeface::write_gltf(mesh, go).value();
  const std::string obj = pdeface::write_obj(mesh);

  auto write = [&](const char* name, const std::string& bytes) {
    const std::string p = out_dir + "/" + name;
    if (!pdeface::write_file_atomic(p, bytes).is_ok()) die("cannot write " + p);
  };
  write("face.obj", obj);
  write("plain.glb", plain);
  write("draco.glb", glb);
  write("ours.drc", drc);

  // The reference: Google's encoder on the mesh as draco's OBJ reader sees it.
  auto ref_mesh = draco::ReadMeshFromFile(out_dir + "/face.obj");
  if (!ref_mesh.ok()) die("draco cannot read the OBJ: " + ref_mesh.status().error_msg_string());
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, draco.position_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, draco.normal_bits);
  enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, draco.texcoord_bits);
  enc.SetSpeedOptions(draco.speed, draco.speed);
  enc.SetAttributePredictionScheme(draco::GeometryAttribute::NORMAL,
                                   draco.normal_prediction == pdeface::NormalPrediction::kGeometric
                                       ? draco::MESH_PREDICTION_GEOMETRIC_NORMAL
                                       : draco::PREDICTION_DIFFERENCE);
  size_t ref_bytes = 0;
  std::string same_mesh_drc;
  const std::unique_ptr<draco::Mesh> same_mesh = reference_mesh(mesh);
  const std::vector<double> us = median_rounds_us(
      repeat, {[&] { drc = pdeface::encode_draco(mesh, draco).value(); },
               [&] {
                 draco::EncoderBuffer buffer;
                 if (!enc.EncodeMeshToBuffer(*ref_mesh.value(), &buffer).ok()) die("reference encode failed");
                 ref_bytes = buffer.size();
               },
               [&] {
                 draco::EncoderBuffer buffer;
                 if (!enc.EncodeMeshToBuffer(*same_mesh, &buffer).ok()) die("reference encode failed");
                 same_mesh_drc.assign(buffer.data(), buffer.size());
               }});
  const double enc_us = us[0], ref_us = us[1], same_us = us[2];

  std::printf("model %s\n", model.id.c_str());
  std::printf("mesh_vertices %zu\nmesh_triangles %zu\n", mesh.vertex_count(), mesh.triangle_count());
  std::printf("ref_mesh_points %u\nref_mesh_faces %u\n", ref_mesh.value()->num_points(), ref_mesh.value()->num_faces());
  std::printf("draco_speed %d\nqp %d\nqn %d\nqt %d\nnormal_prediction %s\n", draco.speed, draco.position_bits,
              draco.normal_bits, draco.texcoord_bits, pdeface::normal_prediction_name(draco.normal_prediction));
  std::printf("fast_path_us %.1f\n", fast_us);
  std::printf("ours_encode_us %.1f\nours_drc_bytes %zu\n", enc_us, drc.size());
  std::printf("ours_decode_us %.1f\n", dec_us);
  std::printf("ours_glb_us %.1f\nours_glb_bytes %zu\n", glb_us, glb.size());
  std::printf("ref_encode_us %.1f\nref_drc_bytes %zu\n", ref_us, ref_bytes);
  std::printf("ref_same_mesh_encode_us %.1f\nsame_bytes %d\n", same_us, int(drc == same_mesh_drc));
  std::printf("plain_glb_bytes %zu\nobj_bytes %zu\n", plain.size(), obj.size());
  return 0;
}
