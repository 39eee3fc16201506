// The model a benchmark runs on, shared by the Google Benchmark programs: `--model FILE`
// (taken out of argv before Google Benchmark sees it), else the bundled ict-hifi, else the
// synthetic analytic head.
#pragma once

#include <string>

#include "core/model/face_model.h"

namespace pdeface::bench {

struct BenchModel {
  FaceModel model;
  std::string origin;  // the file, or "synthetic"
};

// Exits with status 2 and the loader's message when the file does not load.
BenchModel take_bench_model(int* argc, char** argv);

// The start of a benchmark program: takes the model (take_bench_model), prints
// "model: ID (ORIGIN)WHAT" to stderr, and hands the rest of argv to Google Benchmark.
FaceModel start_bench(int* argc, char** argv, const std::string& what = {});

}  // namespace pdeface::bench
