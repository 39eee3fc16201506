// Writes the seed corpora for the model-loader fuzzers from the synthetic models
// (core/synthetic_models.h): make_seeds OUT_DIR writes OUT_DIR/model_pdef/* and
// OUT_DIR/model_json/*. The committed fuzz/corpus/ was made with it; small models keep the
// fuzzer fast (a mutation of a 300-curve model costs as much as a hundred small ones).
#include <cstdio>
#include <string>

#include "core/model_io.h"
#include "core/synthetic_models.h"

namespace {

bool put(const std::string& path, const pdeface::Expected<std::string>& bytes) {
  if (!bytes || !pdeface::write_file_atomic(path, *bytes).is_ok()) {
    std::fprintf(stderr, "make_seeds: cannot write %s\n", path.c_str());
    return false;
  }
  return true;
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
  return ok ? 0 : 1;
}
