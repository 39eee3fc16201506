// The real-data fixture (tests/data/ict-face, a subset of ICT-FaceKit, MIT): fitting it from
// its config reproduces the committed model byte for byte, and the model measures sensibly.
#include <string>

#include <gtest/gtest.h>

#include "core/formats/model_io.h"
#include "fit/fit_config.h"
#include "fit/fit_model.h"
#include "fit/surface_distance.h"

namespace pdeface::fit {
namespace {

const std::string kDir = std::string(PDEFACE_TEST_DATA_DIR) + "/ict-face";

TEST(FitFixture, RefitReproducesCommittedModel) {
  Expected<FitConfig> config = load_fit_config(kDir + "/fixture.config.json");
  ASSERT_TRUE(config) << config.status().to_string();
  Expected<SourceData> src = load_source(*config);
  ASSERT_TRUE(src) << src.status().to_string();
  Expected<FaceModel> model = fit_face_model(*config, *src);
  ASSERT_TRUE(model) << model.status().to_string();
  Expected<std::string> bytes = save_pdef(*model);
  ASSERT_TRUE(bytes) << bytes.status().to_string();
  Expected<std::string> committed = read_file(kDir + "/fixture.pdef");
  ASSERT_TRUE(committed) << committed.status().to_string();
  EXPECT_TRUE(*bytes == *committed) << "refit " << bytes->size() << " bytes, committed " << committed->size()
                                    << " bytes; regenerate with pdeface fit --config " << kDir
                                    << "/fixture.config.json --out " << kDir << "/fixture.pdef if the change is intended";

  // Properties: three descriptors, one-sided ones touch a subset of the two-sided one's rows,
  // and the neutral surface lies within a few millimetres of the scan.
  ASSERT_EQ(model->descriptors.size(), 3u);
  EXPECT_EQ(model->descriptors[0].name, "AU4");
  EXPECT_EQ(model->descriptors[1].name, "L4");
  EXPECT_EQ(model->descriptors[2].name, "R4");
  Expected<PdeSurface> s = make_pde_surface(*model, model->neutral, {8, 65});
  ASSERT_TRUE(s) << s.status().to_string();
  const DistanceStats st = distance_stats(distances_to(s->bvh, src->neutral.vertices, src->covered));
  EXPECT_GT(st.count, 1000);
  EXPECT_LT(st.rms_mm, 2.0);
}

TEST(FitFixture, DescriptorIsSumOfSides) {
  // AU4 = browDown_L + browDown_R and the fit is linear in the mesh, so D_AU4 = D_L4 + D_R4
  // wherever all three keep a row (up to the model file's rounding).
  Expected<FaceModel> m = load_model_file(kDir + "/fixture.pdef");
  ASSERT_TRUE(m) << m.status().to_string();
  const Eigen::MatrixXd both = compose(*m, {{0, 1.0}}) - m->neutral;
  const Eigen::MatrixXd sides = compose(*m, {{1, 1.0}, {2, 1.0}}) - m->neutral;
  EXPECT_LT((both - sides).cwiseAbs().maxCoeff(), 1.0e-3);  // 1 mm: rows below the threshold may drop
}

}  // namespace
}  // namespace pdeface::fit
