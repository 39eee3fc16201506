// grid_size, the one count of a face's grid: the solver's samples, the mesh and the resolution
// check all agree with it, split rows included.
#include <gtest/gtest.h>

#include "core/model/synthetic_models.h"
#include "core/surface/tessellate.h"

namespace pdeface {
namespace {

TEST(GridSize, CountsTheSplitRowsTheSolverDraws) {
  const FaceModel m = make_opening_model();
  ASSERT_EQ(m.splits.size(), 1u);
  for (const Resolution res : {Resolution{1, 3}, Resolution{6, 41}, Resolution{}}) {
    auto s = solve_surface(m, compose(m, {}), res);
    ASSERT_TRUE(s.has_value()) << s.status().to_string();
    const GridSize g = grid_size(m, res);
    EXPECT_EQ(g.rows, size_t(s->rows));
    EXPECT_EQ(g.cols, size_t(s->cols));
    EXPECT_EQ(g.vertices(), size_t(s->rows) * size_t(s->cols));
  }
}

// The cap counts the split rows: the largest u_per_patch whose grid fits without them but not
// with them is refused, naming the resolution.
TEST(GridSize, TheVertexCapCountsTheSplitRows) {
  const FaceModel m = make_opening_model();
  const int patches = m.patch_count();
  const int splits = int(m.splits.size());
  for (int v = 3; v <= kMaxVSamples; ++v) {
    for (int u = 1; u <= kMaxUPerPatch; ++u) {
      const int64_t without = int64_t(patches * u + 1) * v;
      const int64_t with = int64_t(patches * u + 1 + splits) * v;
      if (without <= kMaxGridVertices && with > kMaxGridVertices) {
        const Status s = validate_resolution({u, v}, m);
        EXPECT_FALSE(s.is_ok()) << u << " x " << v;
        EXPECT_EQ(s.field(), "resolution");
        return;
      }
    }
  }
  GTEST_SKIP() << "no resolution of this model lands between the two counts";
}

}  // namespace
}  // namespace pdeface
