// ARKit-52 and ICT names map onto AUs through ICT's table, with one side convention, and are
// accepted wherever AU names are (resolve_request serves the CLI and the server).
#include <set>

#include <gtest/gtest.h>

#include "core/model/arkit.h"
#include "core/request/face_request.h"
#include "core/model/synthetic_models.h"

namespace pdeface {
namespace {

TEST(Arkit, TableHasThe52ShapesOnce) {
  std::set<std::string> names;
  for (const ArkitShape& s : arkit_shapes()) names.insert(s.name);
  EXPECT_EQ(arkit_shapes().size(), 52u);
  EXPECT_EQ(names.size(), 52u);
}

TEST(Arkit, IctAndArkitSpellingsAgreeAndFollowTheSubjectsSides) {
  struct Case {
    const char* name;
    const char* au;
    double weight;
  } cases[] = {
      {"mouthSmileLeft", "L12", 1},  {"mouthSmile_L", "L12", 1},  {"MOUTHSMILE_r", "R12", 1},
      {"browInnerUp", "AU1", 1},     {"browInnerUp_L", "L1", 1},  {"jawOpen", "AU27", 1},
      {"browOuterUp_R", "R2", 1},    {"eyeBlinkLeft", "L45", 1},  {"noseSneer_L", "L9", 1},
      {"mouthShrugLower", "AU17", 1}, {"mouthShrugUpper", "AU10", 1}, {"mouthRollLower", "AU28", 0.5},
      {"cheekPuff", "AU33", 1},      {"cheekPuff_R", "R33", 1},   {"jawLeft", "L30", 1},
  };
  for (const Case& c : cases) {
    const ArkitShape* s = find_arkit_shape(c.name);
    ASSERT_NE(s, nullptr) << c.name;
    ASSERT_EQ(s->terms.size(), 1u) << c.name;
    EXPECT_EQ(s->terms[0].au, c.au) << c.name;
    EXPECT_EQ(s->terms[0].weight, c.weight) << c.name;
  }
  for (const char* none : {"eyeLookUpLeft", "eyeLookIn_R", "tongueOut", "mouthClose", "cheekRaiser_L"}) {
    ASSERT_NE(find_arkit_shape(none), nullptr) << none;
    EXPECT_TRUE(find_arkit_shape(none)->terms.empty()) << none;
  }
  for (const char* bad : {"AU12", "L12", "smile", "", "mouthSmile_X", "mouthSmileLeft_L"}) {
    EXPECT_EQ(find_arkit_shape(bad), nullptr) << bad;
  }
  // Every one-sided mapping agrees with the shape's own side.
  for (const ArkitShape& s : arkit_shapes()) {
    const std::string n = s.name;
    for (const AuTerm& t : s.terms) {
      if (n.size() > 4 && n.substr(n.size() - 4) == "Left") {
        EXPECT_EQ(t.au[0], 'L') << n;
      }
      if (n.size() > 5 && n.substr(n.size() - 5) == "Right") {
        EXPECT_EQ(t.au[0], 'R') << n;
      }
    }
  }
}

TEST(Arkit, NameForAuIsUniqueOrEmpty) {
  EXPECT_EQ(arkit_name_for_au("L12"), "mouthSmileLeft");
  EXPECT_EQ(arkit_name_for_au("AU1"), "browInnerUp");
  EXPECT_EQ(arkit_name_for_au("AU27"), "jawOpen");
  EXPECT_EQ(arkit_name_for_au("AU12"), "");  // two shapes
  EXPECT_EQ(arkit_name_for_au("AU28"), "");  // two halves
}

TEST(Arkit, RequestsAcceptArkitNamesAndSkipWhatTheModelLacks) {
  const FaceModel m = make_analytic_head_model();
  FaceRequest req;
  req.aus = {{"mouthSmileLeft", 0.5}, {"mouthSmile_L", 0.25}, {"browInnerUp", 0.8},
             {"jawOpen", 0.3},        {"eyeLookUpLeft", 1.0},  {"tongueOut", 0.0}, {"AU17", 0.4}};
  auto r = resolve_request(m, req);
  ASSERT_TRUE(r.has_value()) << r.status().to_string();
  EXPECT_DOUBLE_EQ(r->named.at("L12"), 0.75);
  EXPECT_DOUBLE_EQ(r->named.at("AU1"), 0.8);
  EXPECT_DOUBLE_EQ(r->named.at("AU17"), 0.4);
  EXPECT_EQ(r->named.size(), 3u);
  // jawOpen (AU27, not in this model), eyeLookUpLeft and tongueOut (no AU) are skipped and
  // listed, whatever their weight.
  EXPECT_EQ(r->skipped, (std::vector<std::string>{"jawOpen", "eyeLookUpLeft", "tongueOut"}));
  // The weights are checked like any AU's.
  req.aus = {{"mouthSmileLeft", 1.5}};
  EXPECT_EQ(resolve_request(m, req).status().field(), "aus.mouthSmileLeft");
  // One policy: a FACS AU the model lacks is skipped too, and so is a tracker channel (in
  // radians: any finite value); an AU number FACS does not have is no name.
  req.aus = {{"AU27", 0.5}, {"27", 0.2}, {"HeadYaw", -0.4}};
  auto lacking = resolve_request(m, req);
  ASSERT_TRUE(lacking.has_value()) << lacking.status().to_string();
  EXPECT_EQ(lacking->skipped, (std::vector<std::string>{"AU27", "HeadYaw"}));
  EXPECT_TRUE(lacking->weights.empty());
  req.aus = {{"AU99", 0.5}};
  EXPECT_EQ(resolve_request(m, req).status().code(), StatusCode::kNotFound);
  req.aus = {{"AU27", 1.5}};
  EXPECT_EQ(resolve_request(m, req).status().field(), "aus.AU27");
}

}  // namespace
}  // namespace pdeface
