// Closed meshes with interior geometry: OBJ groups, surface selection by
// groups / ranges / exclusions / box, front-face rays, and openings cut by landmarks (rim) on a
// closed synthetic head: a sphere whose "mouth" is a 30 mm pit pushed into it, with a second
// sphere inside (helper geometry). The curves must lie on the outer surface; the same head
// read as an open scan would be (first hit, both faces, no rim) puts curve samples in the pit,
// which the test checks too, so it can fail.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "fit/curve_extraction.h"
#include "fit/fit_config.h"
#include "fit/fit_model.h"
#include "fit/mesh_bvh.h"
#include "fit/obj_reader.h"
#include "tests/fit/fit_test_files.h"

namespace pdeface::fit {
namespace {

using testing::temp_dir;
using testing::write;

constexpr double kR = 0.1;            // head radius (m)
constexpr double kCz = -0.1;          // centre z: the front pole (nose tip) is at the origin
constexpr int kLat = 36, kLon = 72;   // grid: kLat bands from top to bottom, kLon around
constexpr double kPit = 0.03;         // mouth pit depth (m)
// Mouth: latitude rows (vertex rings) 20..22 and longitudes -5..5 around the front; the rim is
// the rectangle's border, the vertices strictly inside are pushed kPit toward the centre.
constexpr int kMouthTop = 20, kMouthBottom = 22, kMouthHalf = 5;

struct Head {
  std::string obj;
  std::vector<int> rim;  // landmarks on the mouth's rim (0-based vertex ids), in order
  int nose_tip = -1;
};

// Ring i (1..kLat-1) and longitude j (0..kLon-1): vertex id 2 + (i-1)*kLon + j (0 = top pole, 1 = bottom).
int vid(int i, int j) { return 2 + (i - 1) * kLon + ((j % kLon) + kLon) % kLon; }

Head make_head(bool with_helper) {
  std::ostringstream o;
  o.precision(17);
  Head h;
  auto pos = [](int i, int j, double r) {
    const double th = std::numbers::pi * i / kLat, ph = 2 * std::numbers::pi * j / kLon;
    return Eigen::Vector3d(r * std::sin(th) * std::sin(ph), r * std::cos(th), kCz + r * std::sin(th) * std::cos(ph));
  };
  o << "v 0 " << kR << " " << kCz << "\nv 0 " << -kR << " " << kCz << "\n";
  for (int i = 1; i < kLat; ++i) {
    for (int j = 0; j < kLon; ++j) {
      int jj = j > kLon / 2 ? j - kLon : j;
      const bool inside = i > kMouthTop && i < kMouthBottom && std::abs(jj) < kMouthHalf;
      const Eigen::Vector3d p = pos(i, j, inside ? kR - kPit : kR);
      o << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
    }
  }
  h.nose_tip = vid(kLat / 2, 0);
  // Outward winding: counter-clockwise seen from outside (+z at the front pole).
  o << "g head\n";
  auto f = [&](int a, int b, int c) { o << "f " << a + 1 << " " << b + 1 << " " << c + 1 << "\n"; };
  for (int j = 0; j < kLon; ++j) {
    f(0, vid(1, j), vid(1, j + 1));
    f(1, vid(kLat - 1, j + 1), vid(kLat - 1, j));
  }
  for (int i = 1; i + 1 < kLat; ++i) {
    for (int j = 0; j < kLon; ++j) {
      f(vid(i, j), vid(i + 1, j), vid(i + 1, j + 1));
      f(vid(i, j), vid(i + 1, j + 1), vid(i, j + 1));
    }
  }
  if (with_helper) {
    // An interior sphere (as MakeHuman's eye and teeth helpers), radius 40 mm.
    const int base = 2 + (kLat - 1) * kLon;
    const int n = 12;
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j < n; ++j) {
        const double th = std::numbers::pi * i / n, ph = 2 * std::numbers::pi * j / n;
        o << "v " << 0.04 * std::sin(th) * std::sin(ph) << " " << 0.04 * std::cos(th) << " "
          << kCz + 0.04 * std::sin(th) * std::cos(ph) << "\n";
      }
    }
    o << "g helper-inner\n";
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        const int a = base + i * n + j, b = base + (i + 1) * n + j, c = base + (i + 1) * n + (j + 1) % n,
                  d = base + i * n + (j + 1) % n;
        f(a, b, c);
        f(a, c, d);
      }
    }
  }
  // Rim landmarks: the rectangle's corners and edge midpoints, in order around it.
  h.rim = {vid(kMouthTop, -kMouthHalf), vid(kMouthTop, 0),    vid(kMouthTop, kMouthHalf),
           vid(kMouthBottom, kMouthHalf), vid(kMouthBottom, 0), vid(kMouthBottom, -kMouthHalf)};
  h.obj = o.str();
  return h;
}

std::string list(const std::vector<int>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

std::string head_config(const Head& h, const std::string& extra_top, const std::string& curves_extra) {
  return R"({"neutral": "head.obj", "units": "m", "landmarks": {"nose_tip": )" + std::to_string(h.nose_tip) + "}, " +
         extra_top + R"("curves": {"count": 7, "top": 0.04, "bottom": -0.06, "projection": "cylindrical",
         "axis_depth": 0.1, "half_width_max": 0.9, "samples": 25, "spacing": "uniform")" + curves_extra +
         R"(}, "modes": 4, "smoothing": 1.0})";
}

Expected<SourceData> load(const std::string& dir, const Head& h, const std::string& json) {
  write(dir + "/head.obj", h.obj);
  write(dir + "/config.json", json);
  Expected<FitConfig> c = load_fit_config(dir + "/config.json");
  if (!c) return c.status();
  return load_source(*c);
}

// Smallest distance of any curve sample from the head's centre (m), in the model frame.
double innermost_sample(const SourceData& s) {
  double r = 1e9;
  for (int c = 0; c < s.curves.curve_count(); ++c) {
    const Eigen::MatrixXd p = curve_positions(s.curves, c, s.neutral.vertices, s.neutral.triangles);
    for (Eigen::Index j = 0; j < p.rows(); ++j) {
      r = std::min(r, (p.row(j).transpose() - Eigen::Vector3d(0, 0, kCz)).norm());
    }
  }
  return r;
}

TEST(FitClosedMesh, ObjGroupsAreRead) {
  const std::string text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\ng body skin\nf 2 4 3\ng helper-l-eye\nf 1 2 4 3\ng body\nf 1 3 4\n";
  Expected<TriangleMesh> m = parse_obj(text, "groups.obj");
  ASSERT_TRUE(m.has_value()) << m.status().to_string();
  ASSERT_EQ(m->group_names, (std::vector<std::string>{"body", "helper-l-eye"}));
  // The quad is split into two triangles, both in its group; "g body" again is the same group.
  EXPECT_EQ(m->triangle_group, (std::vector<int>{-1, 0, 1, 1, 0}));
}

TEST(FitClosedMesh, GroupsRangesExclusionsAndBoxSelectWhatTheySay) {
  // Four triangles in a row along x, vertices 0..5 (triangle t uses t, t+1, t+2).
  const std::string text =
      "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nv 4 1 0\nv 5 1 0\n"
      "g a\nf 1 2 3\nf 2 3 4\ng b\nf 3 4 5\nf 4 5 6\n";
  Expected<TriangleMesh> m = parse_obj(text, "row.obj");
  ASSERT_TRUE(m.has_value());
  SurfaceSelection s;
  EXPECT_EQ(*select_surface(*m, s), (std::vector<int>{0, 1, 2, 3}));
  s.groups = {"b"};
  EXPECT_EQ(*select_surface(*m, s), (std::vector<int>{2, 3}));
  s.groups.clear();
  s.ranges = {{0, 2}, {3, 4}};  // two ranges: triangles 0, 1 and 2 lie in their union
  EXPECT_EQ(*select_surface(*m, s), (std::vector<int>{0, 1, 2}));
  s.exclude = {{0, 0}};
  EXPECT_EQ(*select_surface(*m, s), (std::vector<int>{1, 2}));
  s = {};
  s.has_box = true;
  s.box_min = {-1, -1, -1};
  s.box_max = {4.5, 0.5, 1};  // vertex 4 (y = 1) and 5 are outside
  EXPECT_EQ(*select_surface(*m, s), (std::vector<int>{0, 1}));
  s = {};
  s.groups = {"c"};
  Expected<std::vector<int>> missing = select_surface(*m, s);
  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.status().field(), "surface_groups");
  s = {};
  s.ranges = {{0, 9}};
  Expected<std::vector<int>> beyond = select_surface(*m, s);
  ASSERT_FALSE(beyond.has_value());
  EXPECT_EQ(beyond.status().field(), "surface_vertices");
}

TEST(FitClosedMesh, FrontFacesOnlySkipsTrianglesFacingAway) {
  // Two parallel triangles; the near one faces away from the ray (-z), the far one toward it.
  Eigen::MatrixX3d v(6, 3);
  v << 0, 0, 0, 0, 1, 0, 1, 0, 0,   // z = 0, clockwise from +z: normal -z
      0, 0, -1, 1, 0, -1, 0, 1, -1;  // z = -1, counter-clockwise from +z: normal +z
  Eigen::MatrixX3i t(2, 3);
  t << 0, 1, 2, 3, 4, 5;
  MeshBvh bvh(v, t);
  const Eigen::Vector3d o(0.2, 0.2, 5), d(0, 0, -1);
  EXPECT_EQ(bvh.raycast(o, d).triangle, 0);
  bvh.set_front_faces_only(true);
  EXPECT_EQ(bvh.raycast(o, d).triangle, 1);
}

TEST(FitClosedMesh, AnOpenScanReadingPutsSamplesInThePit) {
  // The negative control: first hit on both faces and no rim, as for an open scan, reads the
  // closed head's mouth pit (30 mm deep) into the curves.
  const std::string dir = temp_dir();
  const Head h = make_head(false);
  Expected<SourceData> s = load(dir, h, head_config(h, "", ""));
  ASSERT_TRUE(s.has_value()) << s.status().to_string();
  EXPECT_LT(innermost_sample(*s), kR - 0.01);  // 14 mm in, measured
}

TEST(FitClosedMesh, RimCutAndFrontFacesFindTheOuterSurface) {
  for (const bool groups : {true, false}) {
    SCOPED_TRACE(groups ? "helper left out by surface_groups" : "helper dropped as a piece apart from the face");
    const std::string dir = temp_dir() + (groups ? "/groups" : "/pieces");
    std::filesystem::create_directories(dir);
    const Head h = make_head(true);
    const std::string opening = R"(, "ray_faces": "front", "openings": [{"name": "mouth", "curve": 3, "rim": )" +
                                list(h.rim) + "}]";
    Expected<SourceData> s = load(dir, h, head_config(h, groups ? R"("surface_groups": ["head"], )" : "", opening));
    ASSERT_TRUE(s.has_value()) << s.status().to_string();
    // Every sample is on the outer sphere or on a chord across the mouth (sagitta < 3 mm).
    EXPECT_GT(innermost_sample(*s), kR - 0.003);
    // The pit and the helper are gone from the surface; the mouth is an opening of curve 3.
    ASSERT_EQ(s->curves.splits.size(), 1u);
    EXPECT_EQ(s->curves.splits[0].curve, 3);
    ASSERT_EQ(s->curves.splits[0].openings.size(), 1u);
    EXPECT_EQ(s->curves.splits[0].openings[0].name, "mouth");
    const int sphere_triangles = 2 * kLon + 2 * kLon * (kLat - 2);
    const int pit_quads = (kMouthBottom - kMouthTop) * (2 * kMouthHalf);  // quads inside the rim
    EXPECT_EQ(int(s->surface_ids.size()), sphere_triangles - 2 * pit_quads);
  }
}

TEST(FitClosedMesh, RimErrorsNameTheField) {
  const std::string dir = temp_dir();
  const Head h = make_head(false);
  // Three rim vertices in a row on one ring enclose nothing.
  const std::string bad = R"(, "openings": [{"name": "mouth", "curve": 3, "rim": [)" + std::to_string(vid(10, 0)) + ", " +
                          std::to_string(vid(10, 1)) + ", " + std::to_string(vid(10, 2)) + "]}]";
  Expected<SourceData> s = load(dir, h, head_config(h, "", bad));
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.status().field(), "curves.openings[0].rim");
  const std::string off = R"(, "openings": [{"name": "mouth", "curve": 3, "rim": [1, 2, 999999]}]})";
  Expected<SourceData> s2 = load(dir, h, head_config(h, "", off.substr(0, off.size() - 1)));
  ASSERT_FALSE(s2.has_value());
  EXPECT_EQ(s2.status().field(), "curves.openings[0].rim");
  // Two vertices are no loop.
  const std::string two = R"(, "openings": [{"name": "mouth", "curve": 3, "rim": [1, 2]}])";
  Expected<SourceData> s3 = load(dir, h, head_config(h, "", two));
  ASSERT_FALSE(s3.has_value());
  EXPECT_EQ(s3.status().field(), "curves.openings[0].rim");
}

TEST(FitClosedMesh, TargetFilesAreSparseDeltas) {
  const std::string text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  Expected<TriangleMesh> base = parse_obj(text, "base.obj");
  ASSERT_TRUE(base.has_value());
  Expected<TriangleMesh> t = parse_target("# a comment\n1 0.5 0 -.25\n\n2 0 .1 0\n", "x.target", *base);
  ASSERT_TRUE(t.has_value()) << t.status().to_string();
  EXPECT_EQ(t->vertices.row(0), Eigen::RowVector3d(0, 0, 0));
  EXPECT_EQ(t->vertices.row(1), Eigen::RowVector3d(1.5, 0, -0.25));
  EXPECT_DOUBLE_EQ(t->vertices(2, 1), 1.1);
  Expected<TriangleMesh> bad = parse_target("3 0 0 0\n", "x.target", *base);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.status().message().find("x.target:1"), std::string::npos) << bad.status().message();
  EXPECT_FALSE(parse_target("1 0 nan 0\n", "x.target", *base).has_value());
  // The OBJ reader's line and token bounds: a line past limits.max_line_bytes, too many values.
  const std::string padded = "1 0 0 0" + std::string(4096, ' ') + "\n";
  Expected<TriangleMesh> long_line = parse_target("2 0 0 0\n" + padded, "x.target", *base);
  ASSERT_FALSE(long_line.has_value());
  EXPECT_EQ(long_line.status().message(), "x.target:2: line longer than 4096 bytes");
  ObjLimits wide;
  wide.max_line_bytes = 8192;
  EXPECT_TRUE(parse_target(padded, "x.target", *base, wide).has_value());
  Expected<TriangleMesh> many = parse_target("1 0 0 0 0 0 0 0 0\n", "x.target", *base);
  ASSERT_FALSE(many.has_value());
  EXPECT_EQ(many.status().message(), "x.target:1: too many values");
}

}  // namespace
}  // namespace pdeface::fit
