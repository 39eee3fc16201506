// The openings' gaps on the served meshes of the bundled models (fit/face_metrics.h): the
// lids meet at AU45 = 1 (and L45, R45, both), the lips meet at rest; and each measure catches
// a model whose margins were pushed apart (a blink that stops short, lips held open).
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "core/formats/model_io.h"
#include "fit/face_metrics.h"

namespace pdeface::fit {
namespace {

FaceModel load(const std::string& id) {
  auto m = load_model_file(std::string(PDEFACE_MODELS_DIR) + "/" + id + ".pdef");
  EXPECT_TRUE(m.has_value()) << m.status().to_string();
  return m.has_value() ? *m : FaceModel{};
}

TEST(OpeningGaps, TheLidsMeetAtAu45AndTheLipsAtRestOnEveryBundledModel) {
  for (const char* id : {"ict-hifi", "ict-thesis", "makehuman-facs"}) {
    const FaceModel model = load(id);
    auto blink = blink_gap_mm(model);
    auto lips = lip_gap_mm(model);
    ASSERT_TRUE(blink.has_value() && lips.has_value()) << id;
    std::printf("%s: blink gap at AU45 %.3f mm, lip gap at rest %.3f mm\n", id, *blink, *lips);
    EXPECT_GE(*blink, 0.0) << id << " has AU45 and eye openings";
    EXPECT_LE(*blink, 0.3) << id;
    EXPECT_GE(*lips, 0.0) << id << " has a mouth opening";
    EXPECT_LE(*lips, 0.5) << id;
  }
}

// The lower margin row of the split whose opening is named `opening`.
int lower_row_of(const FaceModel& model, const std::string& opening) {
  for (size_t s = 0; s < model.splits.size(); ++s) {
    for (const Opening& o : model.splits[s].openings) {
      if (o.name == opening) return model.lower_row(s);
    }
  }
  return -1;
}

TEST(OpeningGaps, CatchAModelWhoseMarginsWerePushedApart) {
  const FaceModel bundled = load("ict-hifi");
  ASSERT_FALSE(bundled.splits.empty());
  const double mm = 1e-3 / bundled.metres_per_unit();
  // Lips held open: the mouth's lower margin 3 mm down (the curve's constant y term).
  FaceModel lips_apart = bundled;
  const int mouth = lower_row_of(lips_apart, "mouth");
  ASSERT_GE(mouth, 0);
  lips_apart.neutral(mouth, 1) -= 3 * mm;  // column k * 3 + d: k = 0, d = y
  auto lips = lip_gap_mm(lips_apart);
  ASSERT_TRUE(lips.has_value());
  EXPECT_GT(*lips, 2.5);
  // A blink that stops short: AU45, L45 and R45 at 70 % of their motion leave the lids a few
  // mm apart seen from the front, beyond the reach at which margins meet.
  FaceModel short_blink = bundled;
  for (Descriptor& d : short_blink.descriptors) {
    if (d.name == "AU45" || d.name == "L45" || d.name == "R45") d.delta *= 0.7;
  }
  auto blink = blink_gap_mm(short_blink);
  ASSERT_TRUE(blink.has_value());
  EXPECT_GT(*blink, 1.0);
  std::printf("pushed apart: lip gap %.3f mm, blink gap %.3f mm\n", *lips, *blink);
}

}  // namespace
}  // namespace pdeface::fit
