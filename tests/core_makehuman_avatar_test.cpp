// The bundled makehuman-facs avatar (models/makehuman-facs.avatar, built from MakeHuman's
// base.obj helper groups by models/makehuman.avatar.json) under the checks ict-hifi's passes
// (tests/core_avatar_test.cpp): the head meets the face without a crack under every expression
// and every AU at weight 1; the teeth stay behind the lips at rest and with the jaw dropped
// (FACSHuman's AU26 at 1); the lids never pass into the eyeballs and rest on them; the blink
// closes the lids; the jaw drop moves the teeth and the tongue, not the eyes.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "core/model/action_units.h"
#include "core/avatar/avatar.h"
#include "core/formats/avatar_io.h"
#include "core/request/face_mesh.h"
#include "core/request/face_request.h"
#include "core/formats/model_io.h"
#include "tests/support/bundled_avatar.h"
#include "tests/support/eye_checks.h"

namespace pdeface {
namespace {

const std::string kModel = std::string(PDEFACE_MODELS_DIR) + "/makehuman-facs.pdef";

using Loaded = test::ModelWithAvatar;

const Loaded& bundled() {
  static const Loaded l = [] {
    Loaded x = test::load_model_with_avatar(kModel);
    EXPECT_TRUE(check_avatar_matches(x.avatar, x.model).is_ok());
    return x;
  }();
  return l;
}

std::vector<AvatarMeshPart> assemble(const Loaded& l, const FaceRequest& req, const Resolution& res = {}) {
  return test::assemble_for(l, req, res);
}

FaceRequest aus(const std::string& name, double w) {
  FaceRequest r;
  r.aus = {{name, w}};
  return r;
}

TEST(MakeHumanAvatar, NoCrackBetweenHeadAndFaceUnderEveryExpressionAndEveryAu) {
  const Loaded& l = bundled();
  std::vector<std::pair<std::string, FaceRequest>> cases = {{"neutral", {}}};
  for (const Expression& e : expressions()) {
    FaceRequest r;
    r.expression = e.name;
    cases.push_back({e.name, r});
  }
  for (const Descriptor& d : l.model.descriptors) cases.push_back({d.name, aus(d.name, 1.0)});
  double worst_gap = 0, worst_strip = 0;
  std::string worst_strip_case;
  for (const auto& [name, req] : cases) {
    for (const Resolution res : {Resolution{}, Resolution{6, 37}}) {
      auto s = measure_seam(l.model, l.avatar, assemble(l, req, res));
      ASSERT_TRUE(s.has_value()) << s.status().to_string();
      EXPECT_LT(s->gap_mm, 1e-3) << name;
      EXPECT_LT(s->ring_gap_mm, 1e-3) << name;
      worst_gap = std::max(worst_gap, s->gap_mm);
      if (s->strip_width_mm > worst_strip) worst_strip = s->strip_width_mm, worst_strip_case = name;
    }
  }
  std::printf("makehuman-facs seam over %zu cases x 2 resolutions: largest gap %.6f mm, widest strip %.3f mm (%s)\n",
              cases.size(), worst_gap, worst_strip, worst_strip_case.c_str());
  // The band the zipper fills between the face's boundary and the head's ring: ict-hifi's bound
  // is 3 mm; hm08's head quads are coarser (5-9 mm on the forehead), 3.23 mm measured (AU20).
  EXPECT_LT(worst_strip, 4.0);
}

TEST(MakeHumanAvatar, TeethStayBehindTheLips) {
  const Loaded& l = bundled();
  for (const auto& [name, req] : {std::pair{"neutral", FaceRequest{}}, std::pair{"AU26", aus("AU26", 1.0)}}) {
    auto m = measure_teeth_lips(l.model, assemble(l, req));
    ASSERT_TRUE(m.has_value()) << m.status().to_string();
    std::printf("makehuman-facs teeth vs lips at %s: closest %.2f mm, %zu teeth vertices in front of the lips (%zu lip "
                "triangles)\n",
                name, m->closest_mm, m->teeth_in_front, m->lip_triangles);
    EXPECT_GT(m->lip_triangles, 100u) << name;
    EXPECT_EQ(m->teeth_in_front, 0u) << name;
    EXPECT_GT(m->closest_mm, 0.5) << name;
  }
}

TEST(MakeHumanAvatar, LidsNeverPassIntoTheEyeballs) {
  const Loaded& l = bundled();
  std::vector<std::pair<std::string, FaceRequest>> cases = {{"neutral", {}}};
  for (const char* au : {"AU45", "L45", "R45", "AU5", "AU6", "AU7"}) {
    for (double w : {0.5, 1.0}) cases.push_back({std::string(au) + "=" + std::to_string(w), aus(au, w)});
  }
  for (const Expression& e : expressions()) {
    FaceRequest r;
    r.expression = e.name;
    cases.push_back({e.name, r});
  }
  double widest = 0, deepest = 0;
  for (const auto& [name, req] : cases) {
    auto m = measure_lids_eyes(l.avatar, assemble(l, req));
    ASSERT_TRUE(m.has_value()) << m.status().to_string();
    EXPECT_GT(m->margin_vertices, 20u) << name;
    EXPECT_EQ(m->inside_vertices, 0u) << name;
    EXPECT_GE(m->margin_gap_min_mm, 0.29) << name;
    widest = std::max(widest, m->margin_gap_max_mm);
    deepest = std::max(deepest, m->penetration_mm);
  }
  std::printf("makehuman-facs lids vs eyeballs over %zu poses: deepest inside %.3f mm, margin gap up to %.2f mm\n",
              cases.size(), deepest, widest);
}

TEST(MakeHumanAvatar, TheLidsMeetWhenTheEyesClose) {
  const Loaded& l = bundled();
  const Resolution res;
  const std::vector<std::pair<std::string, std::vector<std::string>>> blinks = {
      {"AU45", {"eye_left", "eye_right"}}, {"L45", {"eye_left"}}, {"R45", {"eye_right"}}};
  for (const auto& [name, eyes] : blinks) {
    const FaceRequest req = aus(name, 1.0);
    auto r = resolve_face(l.model, req);
    ASSERT_TRUE(r.has_value()) << name;
    auto samples = solve_face(l.model, r->weights, res);
    ASSERT_TRUE(samples.has_value());
    const std::vector<AvatarMeshPart> parts = assemble(l, req);
    for (const OpeningGap& g : opening_gaps(samples->openings, parts[0].mesh)) {
      if (std::find(eyes.begin(), eyes.end(), g.name) == eyes.end()) continue;
      std::printf("makehuman-facs %s at 1: %s lids %.3f mm apart at the widest\n", name.c_str(), g.name.c_str(), g.widest_mm);
      EXPECT_LE(g.widest_mm, 0.3) << name << " " << g.name;
    }
  }
}

TEST(MakeHumanAvatar, JawDropMovesTheTeethAndTongueNotTheEyes) {
  const Loaded& l = bundled();
  const std::vector<AvatarMeshPart> rest = assemble(l, {}), moved = assemble(l, aus("AU26", 1.0));
  ASSERT_EQ(rest.size(), moved.size());
  size_t checked = 0;
  for (size_t p = 0; p < rest.size(); ++p) {
    const double largest = test::largest_move(rest[p], moved[p]);
    if (rest[p].name == "teeth" || rest[p].name == "gums_tongue") {
      EXPECT_GT(largest, 0.005) << rest[p].name;
      ++checked;
    }
    if (rest[p].name == "eyeball_left" || rest[p].name == "eyeball_right") {
      EXPECT_EQ(largest, 0.0) << rest[p].name;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 4u);
}

// The eyes from the front, as a viewer sees them (tests/support/eye_checks.h): within the
// lids a white sclera on both sides of the iris, the iris and its pupil at their shares of
// the opening; gaze moves the pupils.
TEST(MakeHumanAvatar, TheEyesReadAsEyesFromTheFront) { test::check_eyes_front(bundled(), "makehuman-facs"); }

// Under every descriptor at weight 1, each open eye (at least 2000 pixels of 0.1 mm) keeps its
// iris share within the range (the caps move with the eyeball, the lids do not bury them).
TEST(MakeHumanAvatar, EveryDescriptorKeepsTheIrisInView) { test::check_iris_in_view(bundled(), "makehuman-facs"); }

}  // namespace
}  // namespace pdeface
