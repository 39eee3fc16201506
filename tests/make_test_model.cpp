// Writes the synthetic analytic-head model (core/model/synthetic_models.h) to a file, for tests
// that need a model file without fitted data: make_test_model OUT.pdef [OUT.json]
#include <cstdio>

#include "core/formats/model_io.h"
#include "core/model/synthetic_models.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: pdeface_make_test_model OUT.pdef [OUT.json]\n");
    return 2;
  }
  const pdeface::FaceModel m = pdeface::make_analytic_head_model();
  auto bytes = pdeface::save_pdef(m);
  if (!bytes || !pdeface::write_file_atomic(argv[1], *bytes).is_ok()) return 1;
  if (argc > 2) {
    auto text = pdeface::save_model_json(m);
    if (!text || !pdeface::write_file_atomic(argv[2], *text).is_ok()) return 1;
  }
  return 0;
}
