// The avatar on the bundled ict-hifi model and its companion file: the file
// round-trips and refuses damaged bytes; the head meets the face without a crack under every
// expression and every AU at weight 1 (the seam's largest gap, measured); the teeth stay
// behind the lips at neutral and with the jaw open (AU27 at 1); the lids rest on the eyeballs
// and never pass through them; parts move with the AUs.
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

const std::string kModel = std::string(PDEFACE_MODELS_DIR) + "/ict-hifi.pdef";

using Loaded = test::ModelWithAvatar;

const Loaded& bundled() { return test::bundled_model_with_avatar(kModel); }

std::vector<AvatarMeshPart> assemble(const Loaded& l, const FaceRequest& req, const Resolution& res = {}) {
  return test::assemble_for(l, req, res);
}

TEST(Avatar, CompanionFileLoadsAndSavesToTheSameBytes) {
  const Loaded& l = bundled();
  EXPECT_EQ(l.avatar.model_id, "ict-hifi");
  EXPECT_TRUE(check_avatar_matches(l.avatar, l.model).is_ok());
  auto again = save_avatar(l.avatar);
  ASSERT_TRUE(again.has_value()) << again.status().to_string();
  EXPECT_EQ(*again, l.avatar_bytes) << "save(load(file)) must be the file";
  std::printf("ict-hifi.avatar: %zu bytes, %zu parts, %zu vertices, %zu triangles, %zu shapes, %zu descriptors, "
              "%zu bytes in memory\n",
              l.avatar_bytes.size(), l.avatar.parts.size(), l.avatar.vertex_count(), l.avatar.triangle_count(),
              l.avatar.shapes.size(), l.avatar.descriptors.size(), l.avatar.held_bytes());
  // The jaw carries the lower teeth: AU27's deltas move the teeth part.
  bool teeth_move = false;
  for (const AvatarDescriptor& d : l.avatar.descriptors) {
    if (d.name != "AU27") continue;
    for (const auto& [shape, w] : d.terms) {
      for (size_t p = 0; p < l.avatar.parts.size(); ++p) {
        if (l.avatar.parts[p].name == "teeth") teeth_move = teeth_move || !l.avatar.shapes[shape].parts[p].vertices.empty();
      }
    }
  }
  EXPECT_TRUE(teeth_move);
}

TEST(Avatar, DamagedFilesAreRefusedWhole) {
  const std::string& bytes = bundled().avatar_bytes;
  // Every prefix up to the header and beyond, and a spread of longer ones.
  for (size_t n = 0; n < bytes.size(); n += (n < 64 ? 1 : bytes.size() / 97 + 1)) {
    auto a = load_avatar(std::string_view(bytes).substr(0, n));
    ASSERT_FALSE(a.has_value()) << "prefix of " << n << " bytes loaded";
    EXPECT_EQ(a.status().code(), StatusCode::kDataLoss) << a.status().to_string();
  }
  for (size_t i = 0; i < bytes.size(); i += bytes.size() / 61 + 1) {
    std::string flipped = bytes;
    flipped[i] = char(flipped[i] ^ 0x10);
    EXPECT_FALSE(load_avatar(flipped).has_value()) << "a flipped bit at " << i << " loaded";
  }
  std::string other_version = bytes;
  other_version[4] = 2;
  auto v = load_avatar(other_version);
  ASSERT_FALSE(v.has_value());
  EXPECT_NE(v.status().message().find("version"), std::string::npos);
}

TEST(Avatar, NoCrackBetweenHeadAndFaceUnderEveryExpressionAndEveryAu) {
  const Loaded& l = bundled();
  std::vector<std::pair<std::string, FaceRequest>> cases;
  cases.push_back({"neutral", {}});
  for (const Expression& e : expressions()) {
    FaceRequest r;
    r.expression = e.name;
    cases.push_back({e.name, r});
  }
  for (const Descriptor& d : l.model.descriptors) {
    FaceRequest r;
    r.aus = {{d.name, 1.0}};
    cases.push_back({d.name, r});
  }
  double worst_gap = 0, worst_ring = 0, worst_strip = 0;
  std::string worst_strip_case;
  for (const auto& [name, req] : cases) {
    for (const Resolution res : {Resolution{}, Resolution{6, 37}}) {
      const std::vector<AvatarMeshPart> parts = assemble(l, req, res);
      auto s = measure_seam(l.model, l.avatar, parts);
      ASSERT_TRUE(s.has_value()) << s.status().to_string();
      EXPECT_LT(s->gap_mm, 1e-3) << name;
      EXPECT_LT(s->ring_gap_mm, 1e-3) << name;
      worst_gap = std::max(worst_gap, s->gap_mm);
      worst_ring = std::max(worst_ring, s->ring_gap_mm);
      if (s->strip_width_mm > worst_strip) worst_strip = s->strip_width_mm, worst_strip_case = name;
    }
  }
  // The strip is the band the zipper fills between the face's boundary and the snapped ring.
  EXPECT_LT(worst_strip, 3.0);
  std::printf("seam over %zu cases x 2 resolutions: largest gap %.6f mm, ring off the boundary %.6f mm, "
              "widest strip %.3f mm (%s)\n",
              cases.size(), worst_gap, worst_ring, worst_strip, worst_strip_case.c_str());
}

TEST(Avatar, TeethStayBehindTheLips) {
  const Loaded& l = bundled();
  FaceRequest neutral, open;
  open.aus = {{"AU27", 1.0}};
  for (const auto& [name, req] : {std::pair{"neutral", neutral}, std::pair{"AU27", open}}) {
    const std::vector<AvatarMeshPart> parts = assemble(l, req);
    auto m = measure_teeth_lips(l.model, parts);
    ASSERT_TRUE(m.has_value()) << m.status().to_string();
    EXPECT_GT(m->lip_triangles, 100u) << name;
    EXPECT_EQ(m->teeth_in_front, 0u) << name;
    EXPECT_GT(m->closest_mm, 0.5) << name;
    std::printf("teeth vs lips at %s: closest %.2f mm, %zu teeth vertices in front of the lips (%zu lip triangles)\n",
                name, m->closest_mm, m->teeth_in_front, m->lip_triangles);
  }
}

// The lids against the eyeballs, over the poses that move them: neutral, the blinks (AU45 and
// one side each) at 1 and 0.5, the lid AUs and every preset. Assembled, no face vertex is
// inside an eyeball and the lid margins rest within 0.3-0.6 mm of it along the lids (the
// corners stand off a few mm); without seat_lids_on_eyes the margins stand off further and
// AU45 pushes lids into the eyeballs, which the same checks catch.
TEST(Avatar, LidsRestOnTheEyeballsAndNeverPassThrough) {
  const Loaded& l = bundled();
  std::vector<std::pair<std::string, FaceRequest>> cases;
  cases.push_back({"neutral", {}});
  for (const char* au : {"AU45", "L45", "R45", "AU5", "AU6", "AU7", "AU43"}) {
    for (double w : {0.5, 1.0}) {
      FaceRequest r;
      r.aus = {{au, w}};
      if (resolve_face(l.model, r).has_value()) cases.push_back({std::string(au) + "=" + std::to_string(w), r});
    }
  }
  for (const Expression& e : expressions()) {
    FaceRequest r;
    r.expression = e.name;
    cases.push_back({e.name, r});
  }
  double worst_inside = 0, widest = 0;
  size_t seated_along_lids = 0, margins = 0;
  for (const auto& [name, req] : cases) {
    std::vector<AvatarMeshPart> parts = assemble(l, req);
    auto m = measure_lids_eyes(l.avatar, parts);
    ASSERT_TRUE(m.has_value()) << m.status().to_string();
    EXPECT_GT(m->margin_vertices, 20u) << name;  // both eyes' rims at the default resolution
    EXPECT_EQ(m->inside_vertices, 0u) << name;
    EXPECT_GE(m->margin_gap_min_mm, 0.29) << name;
    // Seated rims sit at margin + falloff / 4 = 0.55 mm; the corners, left alone, further.
    EXPECT_LT(m->margin_gap_min_mm, 0.6) << name;
    worst_inside = std::max(worst_inside, m->penetration_mm);
    widest = std::max(widest, m->margin_gap_max_mm);
    margins += m->margin_vertices;
    // The pass is idempotent: a second run moves nothing further out of the eyeballs.
    const size_t again = seat_lids_on_eyes(l.avatar, parts);
    auto m2 = measure_lids_eyes(l.avatar, parts);
    ASSERT_TRUE(m2.has_value());
    EXPECT_EQ(m2->inside_vertices, 0u) << name;
    EXPECT_NEAR(m2->margin_gap_min_mm, m->margin_gap_min_mm, 0.3) << name;
    seated_along_lids += again > 0 ? 1 : 0;
  }
  std::printf("lids vs eyeballs over %zu poses: deepest inside %.3f mm, margin gap up to %.2f mm (%zu margin "
              "vertices measured, %zu poses where a second pass still moved vertices)\n",
              cases.size(), worst_inside, widest, margins, seated_along_lids);
  // A face pushed into an eyeball on purpose is pushed back out, smoothly: no vertex inside,
  // and the moved region's normals stay unit length.
  std::vector<AvatarMeshPart> parts = assemble(l, {});
  const AvatarEye& eye = l.avatar.eyes.front();
  Mesh& face = parts[0].mesh;
  size_t pushed = 0;
  for (size_t v = 0; v < face.vertex_count(); ++v) {
    float* p = &face.positions[3 * v];
    const double dx = p[0] - eye.centre[0], dy = p[1] - eye.centre[1], dz = p[2] - eye.centre[2];
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (d < 0.025 && d > 0) {
      const double f = 0.9;  // 10 % toward the centre: 1.5-2.5 mm deep
      p[0] = float(eye.centre[0] + f * dx), p[1] = float(eye.centre[1] + f * dy), p[2] = float(eye.centre[2] + f * dz);
      ++pushed;
    }
  }
  ASSERT_GT(pushed, 50u);
  auto before = measure_lids_eyes(l.avatar, parts);
  ASSERT_TRUE(before.has_value());
  EXPECT_GT(before->penetration_mm, 0.5);
  EXPECT_GT(seat_lids_on_eyes(l.avatar, parts), 0u);
  auto after = measure_lids_eyes(l.avatar, parts);
  ASSERT_TRUE(after.has_value());
  EXPECT_EQ(after->inside_vertices, 0u);
  for (size_t i = 0; i + 2 < face.normals.size(); i += 3) {
    const float* n = &face.normals[i];
    ASSERT_NEAR(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0, 1e-5);
  }
}

// The blink on the assembled avatar: AU45, L45, R45 and both at weight 1 leave the lids of
// the eyes they close at most 0.3 mm apart (the widest 3D gap across the opening, after the
// lids are seated on the eyeballs); the irises and pupils lie in front of their eyeballs.
TEST(Avatar, TheLidsMeetWhenTheEyesCloseAndTheIrisesShow) {
  const Loaded& l = bundled();
  const Resolution res;
  const std::vector<std::pair<std::string, std::vector<std::string>>> blinks = {
      {"AU45", {"eye_left", "eye_right"}}, {"L45", {"eye_left"}}, {"R45", {"eye_right"}}, {"L45+R45", {"eye_left", "eye_right"}}};
  for (const auto& [name, eyes] : blinks) {
    FaceRequest req;
    if (name == "L45+R45") {
      req.aus = {{"L45", 1.0}, {"R45", 1.0}};
    } else {
      req.aus = {{name, 1.0}};
    }
    auto r = resolve_face(l.model, req);
    ASSERT_TRUE(r.has_value()) << name;
    auto samples = solve_face(l.model, r->weights, res);
    ASSERT_TRUE(samples.has_value());
    const std::vector<AvatarMeshPart> parts = assemble(l, req);
    const std::vector<OpeningGap> gaps = opening_gaps(samples->openings, parts[0].mesh);
    for (const OpeningGap& g : gaps) {
      if (std::find(eyes.begin(), eyes.end(), g.name) == eyes.end()) continue;
      std::printf("%s at 1: %s lids %.3f mm apart at the widest\n", name.c_str(), g.name.c_str(), g.widest_mm);
      EXPECT_LE(g.widest_mm, 0.3) << name << " " << g.name;
    }
  }
  const std::vector<AvatarMeshPart> parts = assemble(l, {});
  auto part = [&](const std::string& n) -> const Mesh& {
    for (const AvatarMeshPart& p : parts) {
      if (p.name == n) return p.mesh;
    }
    ADD_FAILURE() << "no part " << n;
    return parts[0].mesh;
  };
  for (const char* side : {"left", "right"}) {
    const Mesh& ball = part(std::string("eyeball_") + side);
    const Mesh& iris = part(std::string("iris_") + side);
    const Mesh& pupil = part(std::string("pupil_") + side);
    float ball_front = -1e9f, pupil_front = -1e9f;
    for (size_t v = 0; v < ball.vertex_count(); ++v) ball_front = std::max(ball_front, ball.positions[3 * v + 2]);
    for (size_t v = 0; v < pupil.vertex_count(); ++v) pupil_front = std::max(pupil_front, pupil.positions[3 * v + 2]);
    // Each iris vertex stands off the eyeball: farther from the eye's centre than where the ray
    // from the centre through it leaves the eyeball's triangles.
    const AvatarEye* eye = nullptr;
    for (const AvatarEye& e : l.avatar.eyes) {
      if ((e.centre[0] >= 0) == (std::string(side) == "left")) eye = &e;
    }
    ASSERT_NE(eye, nullptr);
    auto sub = [](const float* a, const float* b, double* o) { for (int c = 0; c < 3; ++c) o[c] = double(a[c]) - b[c]; };
    auto crs = [](const double* a, const double* b, double* o) {
      o[0] = a[1] * b[2] - a[2] * b[1], o[1] = a[2] * b[0] - a[0] * b[2], o[2] = a[0] * b[1] - a[1] * b[0];
    };
    auto dt = [](const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
    double worst = 1e9;
    for (size_t v = 0; v < iris.vertex_count(); ++v) {
      double d[3];
      sub(&iris.positions[3 * v], eye->centre, d);
      const double rp = std::sqrt(dt(d, d));
      for (double& x : d) x /= rp;
      double exit = -1;
      for (size_t t = 0; t + 2 < ball.indices.size(); t += 3) {
        const float* v0 = &ball.positions[3 * ball.indices[t]];
        double e1[3], e2[3], h[3], sv[3], q[3];
        sub(&ball.positions[3 * ball.indices[t + 1]], v0, e1);
        sub(&ball.positions[3 * ball.indices[t + 2]], v0, e2);
        crs(d, e2, h);
        const double det = dt(e1, h);
        if (std::abs(det) < 1e-18) continue;
        sub(eye->centre, v0, sv);
        const double u = dt(sv, h) / det;
        if (u < 0 || u > 1) continue;
        crs(sv, e1, q);
        const double w = dt(d, q) / det;
        if (w < 0 || u + w > 1) continue;
        exit = std::max(exit, dt(e2, q) / det);
      }
      if (exit > 0) worst = std::min(worst, 1e3 * (rp - exit));
    }
    std::printf("%s eye: pupil front %.2f mm before the cornea's apex; iris at least %.3f mm off the eyeball, "
                "%zu iris and %zu pupil vertices\n",
                side, 1e3 * (pupil_front - ball_front), worst, iris.vertex_count(), pupil.vertex_count());
    EXPECT_GT(pupil_front, ball_front) << side;
    EXPECT_GT(worst, 0.05) << side;
    EXPECT_GT(iris.vertex_count(), 50u);
    EXPECT_GT(pupil.vertex_count(), 10u);
  }
}

TEST(Avatar, JawOpenMovesTheLowerTeethAndTheAvatarEncodes) {
  const Loaded& l = bundled();
  FaceRequest open;
  open.aus = {{"AU27", 1.0}};
  const std::vector<AvatarMeshPart> rest = assemble(l, {}), moved = assemble(l, open);
  ASSERT_EQ(rest.size(), moved.size());
  for (size_t p = 0; p < rest.size(); ++p) {
    const double largest = test::largest_move(rest[p], moved[p]);
    if (rest[p].name == "teeth" || rest[p].name == "gums_tongue") {
      EXPECT_GT(largest, 0.005) << rest[p].name;
    }
    if (rest[p].name == "eyeball_left") {
      EXPECT_EQ(largest, 0.0);
    }
    // Normals stay unit length on every part.
    for (size_t i = 0; i + 2 < moved[p].mesh.normals.size(); i += 3) {
      const float* n = &moved[p].mesh.normals[i];
      ASSERT_NEAR(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1.0, 1e-5) << moved[p].name;
    }
  }
  auto r = resolve_face(l.model, open);
  ASSERT_TRUE(r.has_value());
  const Resolution res;
  auto samples = solve_face(l.model, r->weights, res);
  ASSERT_TRUE(samples.has_value());
  const Mesh face = build_mesh(*samples, l.model.metres_per_unit(), res.u_per_patch);
  FaceEncoding enc;
  size_t nv = 0, nt = 0;
  auto glb = encode_avatar(l.model, l.avatar, face, r->weights, r->named, res, enc, &nv, &nt);
  ASSERT_TRUE(glb.has_value()) << glb.status().to_string();
  EXPECT_EQ(glb->substr(0, 4), "glTF");
  EXPECT_GT(nv, face.vertex_count() + l.avatar.vertex_count() - 1);
  enc.format = MeshFormat::kObj;
  auto obj = encode_avatar(l.model, l.avatar, face, r->weights, r->named, res, enc);
  ASSERT_FALSE(obj.has_value());
  EXPECT_EQ(obj.status().field(), "part");
}

// The eyes from the front, as a viewer sees them (tests/support/eye_checks.h): within the
// lids a white sclera on both sides of the iris, the iris and its pupil at their shares of
// the opening; gaze moves the pupils.
TEST(Avatar, TheEyesReadAsEyesFromTheFront) { test::check_eyes_front(bundled(), "ict-hifi"); }

// Under every descriptor at weight 1, each open eye (at least 2000 pixels of 0.1 mm) keeps its
// iris share within the range (the caps move with the eyeball, the lids do not bury them).
TEST(Avatar, EveryDescriptorKeepsTheIrisInView) { test::check_iris_in_view(bundled(), "ict-hifi"); }

}  // namespace
}  // namespace pdeface
