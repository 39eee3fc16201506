#include "bench/bench_model.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include <benchmark/benchmark.h>

#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"

namespace pdeface::bench {

BenchModel take_bench_model(int* argc, char** argv) {
  std::string path;
  for (int i = 1; i + 1 < *argc; ++i) {
    if (std::strcmp(argv[i], "--model") == 0) {
      path = argv[i + 1];
      for (int j = i; j + 2 < *argc; ++j) argv[j] = argv[j + 2];
      *argc -= 2;
      break;
    }
  }
  if (path.empty() && std::filesystem::exists(PDEFACE_MODELS_DIR "/ict-hifi.pdef")) path = PDEFACE_MODELS_DIR "/ict-hifi.pdef";
  if (path.empty()) return {make_analytic_head_model(), "synthetic"};
  auto m = load_model_file(path);
  if (!m) {
    std::fprintf(stderr, "%s\n", m.status().to_string().c_str());
    std::exit(2);
  }
  return {std::move(m).value(), path};
}

FaceModel start_bench(int* argc, char** argv, const std::string& what) {
  BenchModel chosen = take_bench_model(argc, argv);
  std::fprintf(stderr, "model: %s (%s)%s\n", chosen.model.id.c_str(), chosen.origin.c_str(), what.c_str());
  benchmark::Initialize(argc, argv);
  return std::move(chosen.model);
}

}  // namespace pdeface::bench
