// The landmark layout (fit/fit_config.h Layout, resolve_layout): lengths scaled by the face's
// size from two landmark pairs, levels and box sides given by a vertex and an offset, errors that
// name the field and the landmark; a config without layout keeps its metres bit for bit.
#include <string>

#include <gtest/gtest.h>

#include "fit/fit_config.h"
#include "tests/fit/fit_test_files.h"

namespace pdeface::fit {
namespace {

using testing::temp_dir;
using testing::write;

// A face 0.2 m wide and 0.3 m tall around its nose tip (vertex 4 at the origin after the tip
// moves there): 0 left, 1 right, 2 bottom (chin), 3 top (brow).
const char* kMesh = "v -0.1 0 0\nv 0.1 0 0\nv 0 -0.2 0\nv 0 0.1 0\nv 0 0 0.05\nf 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\n";

std::string config(const std::string& curves, const std::string& extra) {
  return R"({"neutral": "face.obj", "units": "m", "landmarks": {"nose_tip": 4}, "aus": {}, )" + extra +
         R"("curves": {"count": 4, "projection": "planar", "axis_depth": 0.1, )" + curves + "}}";
}

Expected<FitConfig> load(const std::string& json) {
  const std::string dir = temp_dir();
  write(dir + "/face.obj", kMesh);
  write(dir + "/config.json", json);
  return load_fit_config(dir + "/config.json");
}

TEST(FitLayout, ScalesMetresAndFollowsLandmarks) {
  // Reference 0.1 x 0.15: this face is twice that on x and y (z: the mean, 2).
  const Expected<FitConfig> c = load(config(
      R"("top": {"vertex": 3, "offset": 0.01}, "bottom": -0.05, "half_width_max": 0.03)",
      R"("layout": {"width": [0, 1], "height": [3, 2], "reference": [0.1, 0.15]},
         "surface_box": {"min": [-0.04, {"vertex": 2, "offset": -0.005}, -0.1], "max": [0.04, 0.2, 0.01]},)"));
  ASSERT_TRUE(c.has_value()) << c.status().to_string();
  EXPECT_DOUBLE_EQ(c->layout.scale[0], 2.0);
  EXPECT_DOUBLE_EQ(c->layout.scale[1], 2.0);
  EXPECT_DOUBLE_EQ(c->top, 0.1 + 0.02);     // the brow (y 0.1 above the tip) + 10 mm x 2
  EXPECT_DOUBLE_EQ(c->bottom, -0.1);        // -50 mm x 2
  EXPECT_DOUBLE_EQ(c->surface.box_min[0], -0.08);
  EXPECT_DOUBLE_EQ(c->surface.box_min[1], -0.2 - 0.01);  // the chin - 5 mm x 2
  EXPECT_DOUBLE_EQ(c->surface.box_max[2], 0.02);
  EXPECT_DOUBLE_EQ(c->axis_depth, 0.2);
  EXPECT_DOUBLE_EQ(c->half_width_max, 0.06);  // planar: metres on x
  EXPECT_NE(c->top_origin.find("vertex 3"), std::string::npos) << c->top_origin;
}

TEST(FitLayout, WithoutLayoutTheMetresStayAsWritten) {
  const std::string dir = temp_dir();
  // The neutral is not even read: no layout, no landmark lengths.
  write(dir + "/config.json", R"({"neutral": "absent.obj", "units": "m", "landmarks": {"nose_tip": 4}, "aus": {},
      "surface_box": {"min": [-0.078, -0.09, -0.085], "max": [0.078, 0.11, 0.01]},
      "curves": {"count": 4, "top": 0.094, "bottom": -0.075, "axis_depth": 0.12}})");
  const Expected<FitConfig> c = load_fit_config(dir + "/config.json");
  ASSERT_TRUE(c.has_value()) << c.status().to_string();
  EXPECT_EQ(c->top, 0.094);
  EXPECT_EQ(c->bottom, -0.075);
  EXPECT_EQ(c->surface.box_min[1], -0.09);
  EXPECT_EQ(c->axis_depth, 0.12);
  EXPECT_FALSE(c->layout.resolved);
}

TEST(FitLayout, ErrorsNameTheFieldAndTheLandmark) {
  Expected<FitConfig> c = load(config(R"("top": 0.1, "bottom": -0.1)", R"("layout": {"width": [0, 1], "height": [3, 2]},)"));
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.status().field(), "layout.reference");
  c = load(config(R"("top": 0.1, "bottom": -0.1)", R"("layout": {"width": [0, 1], "height": [3, 99], "reference": [0.1, 0.1]},)"));
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.status().field(), "layout.height");
  EXPECT_NE(c.status().message().find("vertex 99"), std::string::npos) << c.status().to_string();
  // 3 and 2 lie on the mid-line: no width between them.
  c = load(config(R"("top": 0.1, "bottom": -0.1)", R"("layout": {"width": [3, 2], "height": [3, 2], "reference": [0.1, 0.1]},)"));
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.status().field(), "layout.width");
  c = load(config(R"("top": {"offset": 0.01}, "bottom": -0.1)", ""));
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.status().field(), "curves.top");
  // The brow's landmark 10 mm below the chin's: the top is not above the bottom on this mesh.
  c = load(config(R"("top": {"vertex": 2, "offset": 0.0}, "bottom": {"vertex": 3, "offset": 0.0})", ""));
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.status().field(), "curves.top");
  EXPECT_NE(c.status().message().find("vertex 3"), std::string::npos) << c.status().to_string();
  c = load(config(R"("top": {"vertex": 3, "offset": 0.0, "scale": 2}, "bottom": -0.1)", ""));
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.status().field(), "curves.top");
}

}  // namespace
}  // namespace pdeface::fit
