// Bad fit inputs fail with a message naming the culprit: a config naming a missing file, a
// mesh with NaN vertices, a mesh without faces.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "fit/fit_config.h"
#include "fit/fit_model.h"
#include "tests/fit/fit_test_files.h"

namespace pdeface::fit {
namespace {

using testing::temp_dir;
using testing::write;

const char* kMesh = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nv 0 0 0.2\nf 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\n";

std::string config_json(const std::string& neutral, const std::string& au_shape) {
  return R"({"neutral": ")" + neutral + R"(", "units": "m", "landmarks": {"nose_tip": 4},
             "aus": {"AU1": [")" + au_shape + R"("]}, "shape_file": "{name}.obj",
             "curves": {"count": 4, "top": 0.5, "bottom": -0.5, "projection": "planar", "samples": 9},
             "modes": 2, "smoothing": 1.0})";
}

Status load(const std::string& dir, const std::string& json) {
  write(dir + "/config.json", json);
  Expected<FitConfig> c = load_fit_config(dir + "/config.json");
  if (!c) return c.status();
  Expected<SourceData> s = load_source(*c);
  return s ? Status::ok() : s.status();
}

TEST(FitInputs, ValidInputsLoad) {
  const std::string dir = temp_dir();
  write(dir + "/neutral.obj", kMesh);
  write(dir + "/smile.obj", kMesh);
  const Status s = load(dir, config_json("neutral.obj", "smile"));
  EXPECT_TRUE(s.is_ok()) << s.to_string();
}

TEST(FitInputs, MissingNeutralIsNamed) {
  const std::string dir = temp_dir();
  const Status s = load(dir, config_json("missing_neutral.obj", "smile"));
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.to_string().find("missing_neutral.obj"), std::string::npos) << s.to_string();
}

TEST(FitInputs, MissingShapeIsNamed) {
  const std::string dir = temp_dir();
  write(dir + "/neutral.obj", kMesh);
  const Status s = load(dir, config_json("neutral.obj", "no_such_shape"));
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.to_string().find("no_such_shape.obj"), std::string::npos) << s.to_string();
}

TEST(FitInputs, MissingConfigIsNamed) {
  Expected<FitConfig> c = load_fit_config("/nonexistent/fit.config.json");
  ASSERT_FALSE(c);
  EXPECT_NE(c.status().to_string().find("/nonexistent/fit.config.json"), std::string::npos);
}

TEST(FitInputs, NanVertexIsNamed) {
  const std::string dir = temp_dir();
  write(dir + "/neutral.obj", kMesh);
  write(dir + "/nan_shape.obj", "v -1 -1 0\nv 1 -1 NaN\nv 1 1 0\nv -1 1 0\nv 0 0 0.2\nf 1 2 5\nf 2 3 5\nf 3 4 5\nf 4 1 5\n");
  const Status s = load(dir, config_json("neutral.obj", "nan_shape"));
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.to_string().find("nan_shape.obj:2"), std::string::npos) << s.to_string();
}

TEST(FitInputs, MeshWithoutFacesIsNamed) {
  const std::string dir = temp_dir();
  write(dir + "/faceless.obj", "v -1 -1 0\nv 1 -1 0\nv 1 1 0\n");
  const Status s = load(dir, config_json("faceless.obj", "smile"));
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.to_string().find("faceless.obj"), std::string::npos) << s.to_string();
  EXPECT_NE(s.to_string().find("no faces"), std::string::npos) << s.to_string();
}

TEST(FitInputs, BadConfigFieldIsNamed) {
  Expected<FitConfig> c = parse_fit_config(R"({"neutral": "n.obj", "landmarks": {"nose_tip": 0}, "modes": -3})", "");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.status().field(), "modes");
  c = parse_fit_config(R"({"neutral": "n.obj", "landmarks": {"nose_tip": 0}, "curves": {"count": 30}})", "");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.status().field(), "curves.count");
  c = parse_fit_config(R"({"neutral": "n.obj", "landmarks": {"nose_tip": 0}, "curves": {"spacing_smoothing": -1}})", "");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.status().field(), "curves.spacing_smoothing");
  c = parse_fit_config("{not json", "x.json");
  ASSERT_FALSE(c);
}

TEST(FitInputs, ArkitNamesNameTheConfigsAus) {
  const std::string head = R"({"neutral": "n.obj", "landmarks": {"nose_tip": 0}, "aus": {"AU26": ["26"], "AU4": ["4"]}, )";
  Expected<FitConfig> c =
      parse_fit_config(head + R"("arkit_names": {"jawOpen": {"AU26": 1}, "browDown_L": {"AU4": 0.5}}})", "");
  ASSERT_TRUE(c) << c.status().to_string();
  ASSERT_EQ(c->arkit_names.size(), 2u);
  EXPECT_EQ(c->arkit_names[0].name, "browDownLeft");  // ICT's spelling stored as ARKit's, ascending
  EXPECT_EQ(c->arkit_names[0].terms[0].weight, 0.5);
  EXPECT_EQ(c->arkit_names[1].name, "jawOpen");
  c = parse_fit_config(head + R"("arkit_names": {"jawOpen": {"AU27": 1}}})", "");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.status().field(), "arkit_names.jawOpen.AU27");
  c = parse_fit_config(head + R"("arkit_names": {"jawOpened": {"AU26": 1}}})", "");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.status().field(), "arkit_names.jawOpened");
}

// ICT's configs write ICT's table out in full: exactly the built-in one (core/model/arkit.h), so
// the fit stores none and ICT's models stay the files they were.
TEST(FitInputs, IctConfigsHoldIctsTable) {
  for (const char* id : {"ict", "ict-hifi", "ict-thesis"}) {
    const std::string path = std::string(PDEFACE_TEST_DATA_DIR) + "/../../models/" + id + ".config.json";
    std::ifstream in(path);
    ASSERT_TRUE(in) << path;
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    Expected<FitConfig> c = parse_fit_config(text, path, "/nonexistent");
    ASSERT_TRUE(c) << c.status().to_string();
    const std::vector<ArkitShape>& ict = ict_name_table();
    ASSERT_EQ(c->arkit_names.size(), ict.size()) << id;
    for (size_t i = 0; i < ict.size(); ++i) {
      EXPECT_EQ(c->arkit_names[i].name, ict[i].name) << id;
      ASSERT_EQ(c->arkit_names[i].terms.size(), ict[i].terms.size()) << id << " " << ict[i].name;
      EXPECT_EQ(c->arkit_names[i].terms[0].au, ict[i].terms[0].au) << id << " " << ict[i].name;
      EXPECT_EQ(c->arkit_names[i].terms[0].weight, ict[i].terms[0].weight) << id << " " << ict[i].name;
    }
  }
}

TEST(FitInputs, MissNotesNameGoals) {
  const std::string head = R"({"neutral": "n.obj", "landmarks": {"nose_tip": 0}, "report": {"goals": {"neutral_rms_mm": 0.5}, )";
  Expected<FitConfig> c = parse_fit_config(head + R"("miss_notes": {"neutral_rms_mm": "too few curves"}}})", "");
  ASSERT_TRUE(c) << c.status().to_string();
  EXPECT_EQ(c->miss_notes.at("neutral_rms_mm"), "too few curves");
  c = parse_fit_config(head + R"("miss_notes": {"inner_rms_mm": "no such goal here"}}})", "");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.status().field(), "report.miss_notes.inner_rms_mm");
  c = parse_fit_config(head + R"("miss_notes": {"neutral_rms_mm": 3}}})", "");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.status().field(), "report.miss_notes.neutral_rms_mm");
}

}  // namespace
}  // namespace pdeface::fit
