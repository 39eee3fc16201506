// OBJ reader: valid input parses to the right triangles; hostile input fails cleanly with a
// message naming the file and line.
#include <cstdint>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "fit/obj_reader.h"

namespace pdeface::fit {
namespace {

const char* kQuad =
    "# a unit square as one quad\n"
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "f 1/1 2/2 3/3 4/4\n";

TEST(ObjReader, QuadBecomesTwoTrianglesWithTexcoords) {
  Expected<TriangleMesh> m = parse_obj(kQuad, "quad.obj");
  ASSERT_TRUE(m) << m.status().to_string();
  EXPECT_EQ(m->vertex_count(), 4);
  ASSERT_EQ(m->triangle_count(), 2);
  EXPECT_EQ(m->triangles.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m->triangles.row(1), Eigen::RowVector3i(0, 2, 3));
  ASSERT_TRUE(m->has_texcoords());
  EXPECT_EQ(m->tex_triangles.row(1), Eigen::RowVector3i(0, 2, 3));
}

TEST(ObjReader, NegativeAndSlashForms) {
  Expected<TriangleMesh> m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf -3//1 -2//1 -1//1\n", "neg.obj");
  ASSERT_TRUE(m) << m.status().to_string();
  EXPECT_EQ(m->triangles.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_FALSE(m->has_texcoords());
}

TEST(ObjReader, NanVertexNamesFileAndLine) {
  Expected<TriangleMesh> m = parse_obj("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "bad.obj");
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().to_string().find("bad.obj:2"), std::string::npos) << m.status().to_string();
}

TEST(ObjReader, NoFacesNamesFile) {
  Expected<TriangleMesh> m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "points.obj");
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().to_string().find("points.obj"), std::string::npos);
  EXPECT_NE(m.status().to_string().find("no faces"), std::string::npos);
}

TEST(ObjReader, IndexOutOfRange) {
  Expected<TriangleMesh> m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "range.obj");
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().to_string().find("range.obj:4"), std::string::npos) << m.status().to_string();
}

TEST(ObjReader, CapsAreEnforced) {
  ObjLimits limits;
  limits.max_vertices = 2;
  EXPECT_FALSE(parse_obj(kQuad, "cap.obj", limits));
  limits = ObjLimits{};
  limits.max_line_bytes = 8;
  EXPECT_FALSE(parse_obj(kQuad, "cap.obj", limits));
}

TEST(ObjReader, EveryPrefixParsesOrFailsCleanly) {
  const std::string text = kQuad;
  for (size_t n = 0; n <= text.size(); ++n) {
    Expected<TriangleMesh> m = parse_obj(text.substr(0, n), "prefix.obj");
    if (m) {
      EXPECT_GT(m->triangle_count(), 0);
    } else {
      EXPECT_FALSE(m.status().message().empty());
    }
  }
}

TEST(ObjReader, MutatedInputParsesOrFailsCleanly) {
  // Deterministic byte mutations of a valid file (a cheap stand-in for the fuzzer).
  const std::string base = std::string(kQuad) + "f 1 2 3\nf -1 -2 -3\nvt 0.5 0.5\n";
  const char alphabet[] = "0123456789 -+./#\n\tefvnaiNIx";
  uint32_t state = 12345;
  auto next = [&state] { return state = state * 1664525u + 1013904223u; };
  for (int trial = 0; trial < 5000; ++trial) {
    std::string text = base;
    const int edits = 1 + int(next() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t at = next() % text.size();
      text[at] = alphabet[next() % (sizeof(alphabet) - 1)];
    }
    Expected<TriangleMesh> m = parse_obj(text, "mutated.obj");
    if (m) {
      ASSERT_GT(m->triangle_count(), 0);
      ASSERT_GE(m->triangles.minCoeff(), 0);
      ASSERT_LT(m->triangles.maxCoeff(), m->vertex_count());
      ASSERT_TRUE(m->vertices.allFinite());
    }
  }
}

TEST(ObjReader, TruncatedGzipFailsCleanly) {
  const std::string path = ::testing::TempDir() + "/truncated.obj.gz";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    const unsigned char header[] = {0x1f, 0x8b, 0x08, 0x00, 0, 0, 0, 0, 0, 3, 0x4b, 0x4c};
    std::fwrite(header, 1, sizeof header, f);
    std::fclose(f);
  }
  Expected<TriangleMesh> m = read_obj_file(path);
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().to_string().find("truncated.obj.gz"), std::string::npos) << m.status().to_string();
}

TEST(ObjReader, MissingFileNamesIt) {
  Expected<TriangleMesh> m = read_obj_file("/nonexistent/face.obj.gz");
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().to_string().find("/nonexistent/face.obj.gz"), std::string::npos);
}

}  // namespace
}  // namespace pdeface::fit
