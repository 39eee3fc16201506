// Properties of the report's software renderer (fit/render.h): a lit sphere is brightest
// where it faces the light and dims toward its limb, nothing is drawn where no triangle
// lies, the nearer surface wins, and PNG bytes are PNG.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "fit/render.h"

namespace pdeface::fit {
namespace {

// A unit sphere (m) centred at the origin: latitude-longitude grid, outward normals.
RenderMesh sphere(int rings = 48, int segments = 96, Eigen::Vector3d centre = Eigen::Vector3d::Zero()) {
  RenderMesh m;
  const int nv = (rings + 1) * segments;
  m.positions.resize(nv, 3);
  m.normals.resize(nv, 3);
  for (int r = 0; r <= rings; ++r) {
    const double th = M_PI * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double ph = 2 * M_PI * s / segments;
      const Eigen::Vector3d n(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
      m.positions.row(r * segments + s) = (centre + n).transpose();
      m.normals.row(r * segments + s) = n.transpose();
    }
  }
  m.triangles.resize(2 * rings * segments, 3);
  int t = 0;
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const int a = r * segments + s, b = r * segments + (s + 1) % segments;
      m.triangles.row(t++) << a, a + segments, b;
      m.triangles.row(t++) << b, a + segments, b + segments;
    }
  }
  return m;
}

int brightness(const Image& img, int x, int y) {
  const Eigen::Vector3i p = img.pixel(x, y);
  return p.sum();
}

TEST(Render, LitSphereIsBrightestInTheCentreAndLeavesTheBackground) {
  View view;
  view.width = view.height = 128;
  view.half_height_m = 1.25;
  Light light;
  light.direction = Eigen::Vector3d(0, 0, 1);  // from the camera
  Expected<Image> img = render(sphere(), view, light);
  ASSERT_TRUE(img) << img.status().to_string();
  ASSERT_EQ(img->width, 128);
  ASSERT_EQ(img->rgb.size(), size_t(128 * 128 * 3));
  // Centre: facing the light, ambient + diffuse = 1, i.e. the base colour.
  const Eigen::Vector3i centre = img->pixel(64, 64);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(centre[k], std::lround(255 * light.base[k]), 3);
  // Near the limb (radius 0.95 of the disc: the sphere is 51 pixels in radius) it is darker.
  EXPECT_GT(brightness(*img, 64, 64), brightness(*img, 64 + 48, 64) + 100);
  EXPECT_GT(brightness(*img, 64, 64), brightness(*img, 64, 64 - 48) + 100);
  // Corners: nothing drawn, the background colour.
  for (auto [x, y] : {std::pair{0, 0}, std::pair{127, 0}, std::pair{0, 127}, std::pair{127, 127}}) {
    const Eigen::Vector3i p = img->pixel(x, y);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(p[k], std::lround(255 * light.background[k]));
  }
}

TEST(Render, ASpecularHighlightBrightensOnlyWhereTheSurfaceMirrorsTheLight) {
  View view;
  view.width = view.height = 128;
  view.half_height_m = 1.25;
  Light matte;
  matte.direction = Eigen::Vector3d(0, 0, 1);
  Light shiny = matte;
  shiny.specular = 0.3;
  shiny.shininess = 32;
  Expected<Image> a = render(sphere(), view, matte), b = render(sphere(), view, shiny);
  ASSERT_TRUE(a && b);
  // The centre mirrors the light (n = h): 0.3 brighter, clamped at white; the limb barely changes.
  EXPECT_GT(brightness(*b, 64, 64), brightness(*a, 64, 64) + 3 * 30);
  EXPECT_LE(std::abs(brightness(*b, 64 + 48, 64) - brightness(*a, 64 + 48, 64)), 3);
}

TEST(Render, TheNearerSurfaceHidesTheFartherOne) {
  // A red-hot sphere (scalars at the maximum) in front of a blue-cold one, seen from the front.
  RenderMesh a = sphere(16, 32, Eigen::Vector3d(0, 0, 0.5)), b = sphere(16, 32, Eigen::Vector3d(0, 0, -2));
  a.scalars.assign(size_t(a.positions.rows()), 30.0);
  b.scalars.assign(size_t(b.positions.rows()), 0.0);
  RenderMesh both = a;
  const Eigen::Index nv = a.positions.rows();
  both.positions.conservativeResize(2 * nv, 3);
  both.positions.bottomRows(nv) = b.positions;
  both.normals.conservativeResize(2 * nv, 3);
  both.normals.bottomRows(nv) = b.normals;
  both.triangles.conservativeResize(2 * a.triangles.rows(), 3);
  both.triangles.bottomRows(a.triangles.rows()) = b.triangles.array() + int(nv);
  both.scalars.insert(both.scalars.end(), b.scalars.begin(), b.scalars.end());
  View view;
  view.width = view.height = 64;
  view.half_height_m = 1.5;
  // Drawn in both orders, the centre pixel is the front (red) sphere's.
  for (int order = 0; order < 2; ++order) {
    RenderMesh m = both;
    if (order) m.triangles.colwise().reverseInPlace();
    Expected<Image> img = render(m, view);
    ASSERT_TRUE(img);
    const Eigen::Vector3i c = img->pixel(32, 32);
    EXPECT_GT(c[0], 2 * c[2]) << "order " << order;
  }
}

TEST(Render, RejectsBadSizesAndScalarCounts) {
  View view;
  view.width = 0;
  EXPECT_FALSE(render(sphere(4, 8), view));
  view.width = 16;
  view.supersample = 5;
  EXPECT_FALSE(render(sphere(4, 8), view));
  view.supersample = 1;
  RenderMesh m = sphere(4, 8);
  m.scalars = {1.0, 2.0};
  EXPECT_FALSE(render(m, view));
  m.scalars.clear();
  m.colours = Eigen::MatrixX3d::Ones(2, 3);
  EXPECT_FALSE(render(m, view));
}

// Per-vertex colours take the base colour's place: a sphere coloured pure red renders with
// no green or blue where it is lit (the light's highlight off), the background unchanged.
TEST(Render, VertexColoursReplaceTheBaseColour) {
  RenderMesh m = sphere(16, 32);
  m.colours = Eigen::MatrixX3d::Zero(m.positions.rows(), 3);
  m.colours.col(0).setOnes();
  View view;
  view.width = view.height = 64;
  view.half_height_m = 1.2;
  Expected<Image> img = render(m, view);
  ASSERT_TRUE(img) << img.status().to_string();
  const Eigen::Vector3i centre = img->pixel(32, 32), corner = img->pixel(0, 0);
  EXPECT_GT(centre[0], 150);
  EXPECT_EQ(centre[1], 0);
  EXPECT_EQ(centre[2], 0);
  EXPECT_EQ(corner, Eigen::Vector3i::Constant(int(0.12 * 255 + 0.5)));
}

TEST(Render, PngBytesStartWithTheSignature) {
  View view;
  view.width = 40;
  view.height = 30;
  Expected<Image> img = render(sphere(8, 16), view);
  ASSERT_TRUE(img);
  Expected<std::string> png = encode_png(*img);
  ASSERT_TRUE(png) << png.status().to_string();
  ASSERT_GT(png->size(), 8u);
  EXPECT_EQ(png->substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  // IHDR: width and height big-endian at bytes 16..23.
  EXPECT_EQ(uint8_t((*png)[19]), 40);
  EXPECT_EQ(uint8_t((*png)[23]), 30);
  EXPECT_EQ(uint8_t((*png)[25]), 0);  // colour type grey: the default light has no colour
  // A heat map is colour (type 2, RGB).
  RenderMesh hot = sphere(8, 16);
  hot.scalars.assign(size_t(hot.positions.rows()), 30.0);
  Expected<Image> red = render(hot, view);
  ASSERT_TRUE(red);
  Expected<std::string> red_png = encode_png(*red);
  ASSERT_TRUE(red_png);
  EXPECT_EQ(uint8_t((*red_png)[25]), 2);
  EXPECT_FALSE(encode_png(Image{}));
}

TEST(Render, SideBySideJoinsTwoImagesOfOneHeight) {
  View view;
  view.width = view.height = 32;
  Expected<Image> a = render(sphere(8, 16), view);
  ASSERT_TRUE(a);
  Expected<Image> both = side_by_side(*a, *a, 4);
  ASSERT_TRUE(both);
  EXPECT_EQ(both->width, 68);
  EXPECT_EQ(both->height, 32);
  EXPECT_EQ(both->pixel(16, 16), a->pixel(16, 16));
  EXPECT_EQ(both->pixel(36 + 16, 16), a->pixel(16, 16));
  Image shorter = *a;
  shorter.height = 31;
  shorter.rgb.resize(size_t(32 * 31 * 3));
  EXPECT_FALSE(side_by_side(*a, shorter));
  const Image bar = with_colour_bar(*a);
  EXPECT_GT(bar.height, a->height);
}

TEST(Render, HeatColourRunsFromBlueToRed) {
  const Eigen::Vector3d cold = heat_colour(0), hot = heat_colour(1), over = heat_colour(7);
  EXPECT_GT(cold.z(), cold.x());
  EXPECT_GT(hot.x(), hot.z());
  EXPECT_EQ(hot, over);
}

TEST(Render, FramingViewCentresTheBox) {
  const View v = framing_view(Eigen::Vector3d(-0.08, -0.1, -0.05), Eigen::Vector3d(0.08, 0.12, 0.02), 30, 0.0);
  EXPECT_NEAR(v.target.y(), 0.01, 1e-12);
  EXPECT_NEAR(v.half_height_m, 0.11, 1e-12);
  EXPECT_EQ(v.yaw_deg, 30);
}

}  // namespace
}  // namespace pdeface::fit
