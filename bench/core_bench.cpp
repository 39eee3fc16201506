// Core benchmarks (Google Benchmark): direct solve against the fast path, mesh building,
// Draco encoding at each speed and quantization, and plain glb writing, all on one model
// at the default resolution. Reply bytes are reported as the "bytes" counter.
//   build/bench/pdeface_core_bench [--model FILE] [Google Benchmark flags]
// Without --model it uses models/ict-hifi.pdef when present, else the synthetic head.
#include <benchmark/benchmark.h>

#include <string>

#include "bench/bench_model.h"
#include "core/export/gltf_writer.h"
#include "core/export/obj_writer.h"
#include "core/surface/tessellate.h"

namespace pdeface {
namespace {

FaceModel g_model;
DescriptorWeights g_weights;

const Resolution kDefault{};

void BM_DirectSolve(benchmark::State& state) {
  for (auto _ : state) {
    auto s = solve_surface(g_model, compose(g_model, g_weights), kDefault);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_DirectSolve)->Unit(benchmark::kMicrosecond);

void BM_FastPath(benchmark::State& state) {
  auto basis = FaceBasis::create(g_model, kDefault);
  for (auto _ : state) {
    SurfaceSamples s = basis->evaluate(g_weights);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_FastPath)->Unit(benchmark::kMicrosecond);

void BM_BuildMesh(benchmark::State& state) {
  auto basis = FaceBasis::create(g_model, kDefault);
  const SurfaceSamples s = basis->evaluate(g_weights);
  for (auto _ : state) {
    Mesh m = build_mesh(s, g_model.metres_per_unit(), kDefault.u_per_patch);
    benchmark::DoNotOptimize(m);
  }
}
BENCHMARK(BM_BuildMesh)->Unit(benchmark::kMicrosecond);

// Times `write` (mesh -> bytes, an Expected or a string) and reports the size of its output
// as the "bytes" counter.
template <typename Write>
void time_output(benchmark::State& state, Write write) {
  size_t bytes = 0;
  for (auto _ : state) {
    auto out = write();
    if constexpr (requires { out->size(); }) bytes = out->size();
    else bytes = out.size();
    benchmark::DoNotOptimize(out);
  }
  state.counters["bytes"] = double(bytes);
}

Mesh default_mesh() {
  auto basis = FaceBasis::create(g_model, kDefault);
  return build_mesh(basis->evaluate(g_weights), g_model.metres_per_unit(), kDefault.u_per_patch);
}

// Args: position bits, speed.
void BM_DracoEncode(benchmark::State& state) {
  const Mesh mesh = default_mesh();
  DracoOptions o;
  o.position_bits = int(state.range(0));
  o.speed = int(state.range(1));
  o.normal_prediction = state.range(2) ? NormalPrediction::kGeometric : NormalPrediction::kDifference;
  time_output(state, [&] { return encode_draco(mesh, o); });
}
BENCHMARK(BM_DracoEncode)
    ->ArgNames({"pos_bits", "speed", "geometric_normals"})
    ->ArgsProduct({{11, 14, 16}, {0, 3, 5, 7, 10}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);

void BM_WriteGlbPlain(benchmark::State& state) {
  const Mesh mesh = default_mesh();
  GltfOptions o;
  o.draco = false;
  time_output(state, [&] { return write_gltf(mesh, o); });
}
BENCHMARK(BM_WriteGlbPlain)->Unit(benchmark::kMicrosecond);

void BM_WriteObj(benchmark::State& state) {
  const Mesh mesh = default_mesh();
  time_output(state, [&] { return write_obj(mesh); });
}
BENCHMARK(BM_WriteObj)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace pdeface

int main(int argc, char** argv) {
  pdeface::g_model = pdeface::bench::start_bench(&argc, argv);
  // A representative request: the first three descriptors at 0.7 (happy-like mixes touch
  // two or three AUs).
  for (int i = 0; i < std::min<int>(3, int(pdeface::g_model.descriptors.size())); ++i) pdeface::g_weights.emplace_back(i, 0.7);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
