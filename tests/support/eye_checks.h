// The eyes as a viewer sees them from the front (measure_eyes_front) on a bundled avatar: the
// checks ict-hifi's and makehuman-facs's avatar tests share, and the damage that shows they fail.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/avatar/avatar.h"
#include "core/model/gaze.h"
#include "tests/support/bundled_avatar.h"

namespace pdeface::test {

// The share of the visible opening the iris (with its pupil) covers, front view: ict-hifi's
// eyes measure 0.563 and 0.564 at rest, 0.476 (R5) to 0.674 (L6) under its descriptors at
// weight 1 (makehuman-facs: 0.567 at rest, 0.401 to 0.598); below the range the iris is hidden
// (behind the eyeball or the lids), above it the opening shows almost no sclera.
inline constexpr double kIrisShareMin = 0.3, kIrisShareMax = 0.75;
// The pupil's share at rest: ict-hifi 0.040, makehuman-facs 0.036.
inline constexpr double kPupilShareMin = 0.01, kPupilShareMax = 0.1;

// Empty when both eyes read as eyes: an opening of at least `min_pixels`, an iris and pupil
// share within the ranges above and the sclera on both sides of the iris; else what fails.
inline std::string eyes_read_as_eyes(const std::vector<EyeView>& eyes, size_t min_pixels = 2000) {
  std::string why;
  if (eyes.size() != 2) return "expected 2 eyes, measured " + std::to_string(eyes.size());
  for (size_t i = 0; i < eyes.size(); ++i) {
    const EyeView& e = eyes[i];
    char b[256];
    std::snprintf(b, sizeof b, "eye %zu: opening %zu px, iris share %.3f, pupil share %.3f, sclera both sides %d; ", i,
                  e.opening_pixels, e.iris_share, e.pupil_share, int(e.sclera_both_sides));
    const bool ok = e.opening_pixels >= min_pixels && e.iris_share >= kIrisShareMin && e.iris_share <= kIrisShareMax &&
                    e.pupil_share >= kPupilShareMin && e.pupil_share <= kPupilShareMax && e.sclera_both_sides;
    if (!ok) why += b;
  }
  return why;
}

// Prints one line per eye.
inline void print_eyes(const char* label, const std::vector<EyeView>& eyes) {
  for (size_t i = 0; i < eyes.size(); ++i) {
    const EyeView& e = eyes[i];
    std::printf("%s eye %zu: opening %zu px (0.1 mm), iris share %.3f, pupil share %.3f, sclera both sides %d, "
                "iris %.2f mm across, pupil at (%.2f, %.2f) mm\n",
                label, i, e.opening_pixels, e.iris_share, e.pupil_share, int(e.sclera_both_sides), 1e3 * e.iris_width_m,
                1e3 * e.pupil_x, 1e3 * e.pupil_y);
  }
}

// The iris and pupil caps of assembled parts turned half a turn about their eye's centre
// (behind the eyeball, as a cap laid about a wrong axis lies), or scaled about the axis
// through the centre and the pupil to cover `grow` times the angle: damaged eyes.
inline void damage_caps(const AvatarModel& avatar, std::vector<AvatarMeshPart>& parts, double grow = 0) {
  for (AvatarMeshPart& p : parts) {
    if (p.material != AvatarMaterial::kIris && p.material != AvatarMaterial::kPupil) continue;
    const AvatarEye* eye = nullptr;
    for (const AvatarEye& e : avatar.eyes) {
      if (p.mesh.vertex_count() && (p.mesh.positions[0] >= 0) == (e.centre[0] >= 0)) eye = &e;
    }
    if (!eye) continue;
    for (size_t v = 0; v < p.mesh.vertex_count(); ++v) {
      float* q = &p.mesh.positions[3 * v];
      if (grow <= 0) {
        // Half a turn about the vertical axis through the centre.
        q[0] = 2 * eye->centre[0] - q[0];
        q[2] = 2 * eye->centre[2] - q[2];
        continue;
      }
      // Spread outward in x and y about the centre's front (a wider cap, same depth order).
      q[0] = float(eye->centre[0] + grow * (q[0] - eye->centre[0]));
      q[1] = float(eye->centre[1] + grow * (q[1] - eye->centre[1]));
    }
  }
}

// The iris and pupil caps of assembled parts moved `metres` farther from their eye's centre
// (a cap laid outside the lids).
inline void lift_caps(const AvatarModel& avatar, std::vector<AvatarMeshPart>& parts, double metres) {
  for (AvatarMeshPart& p : parts) {
    if (p.material != AvatarMaterial::kIris && p.material != AvatarMaterial::kPupil) continue;
    for (const AvatarEye& e : avatar.eyes) {
      if (!p.mesh.vertex_count() || (p.mesh.positions[0] >= 0) != (e.centre[0] >= 0)) continue;
      for (size_t v = 0; v < p.mesh.vertex_count(); ++v) {
        float* q = &p.mesh.positions[3 * v];
        const double d[3] = {q[0] - e.centre[0], q[1] - e.centre[1], q[2] - e.centre[2]};
        const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        for (int c = 0; c < 3; ++c) q[c] = float(q[c] + metres * d[c] / r);
      }
    }
  }
}

// Under every descriptor of the model at weight 1: the iris share of each eye whose opening
// shows at least `min_pixels` (lids not closed), smallest first, with its descriptor.
inline std::vector<std::pair<double, std::string>> iris_shares_under_every_descriptor(const ModelWithAvatar& l,
                                                                                       size_t min_pixels = 2000);

// The avatar for `req` with both eyes turned by `gaze` (null: none), the face solved at the
// default resolution.
inline std::vector<AvatarMeshPart> assemble_gazed(const ModelWithAvatar& l, const Gaze* gaze, const FaceRequest& req = {}) {
  auto r = resolve_face(l.model, req);
  EXPECT_TRUE(r.has_value());
  if (!r) return {};
  const Resolution res;
  auto samples = solve_face(l.model, r->weights, res);
  EXPECT_TRUE(samples.has_value());
  if (!samples) return {};
  const Mesh face = build_mesh(*samples, l.model.metres_per_unit(), res.u_per_patch);
  auto parts = assemble_avatar(l.model, l.avatar, face, r->weights, gaze);
  EXPECT_TRUE(parts.has_value()) << parts.status().to_string();
  return parts ? *parts : std::vector<AvatarMeshPart>{};
}

// The shared test: at rest both eyes read as eyes, and not once their caps are damaged
// (hidden behind the eyeball, or spread over the whole opening); closed (AU45 at 1) no iris
// or pupil pixel shows; gaze to the subject's
// left (AU61) and up (AU63) at 0.5 moves both pupils that way by at least 1 mm and keeps
// them in view.
inline void check_eyes_front(const ModelWithAvatar& l, const char* label) {
  const std::vector<AvatarMeshPart> rest = assemble_gazed(l, nullptr);
  auto eyes = measure_eyes_front(l.avatar, rest);
  ASSERT_TRUE(eyes.has_value()) << eyes.status().to_string();
  print_eyes(label, *eyes);
  EXPECT_EQ(eyes_read_as_eyes(*eyes), "") << label;
  for (double grow : {0.0, 2.0}) {
    std::vector<AvatarMeshPart> damaged = rest;
    damage_caps(l.avatar, damaged, grow);
    auto bad = measure_eyes_front(l.avatar, damaged);
    ASSERT_TRUE(bad.has_value());
    print_eyes(grow > 0 ? "caps spread x2:" : "caps turned behind:", *bad);
    EXPECT_NE(eyes_read_as_eyes(*bad), "") << label << " damaged caps pass, grow " << grow;
  }
  // Closed (AU45 at 1), the lids hide the iris and the pupil: no cap in front of them. At most
  // 1% of the open eye's pixels: ict-hifi's left eye shows 10 iris pixels (0.1 mm^2, 0.06%)
  // 3.8 mm below the pupil, where the closed lid stands 0.1 mm off the eyeball and the iris
  // (lifted 0.1 mm) 6 um in front of it.
  FaceRequest blink;
  blink.aus = {{"AU45", 1.0}};
  std::vector<AvatarMeshPart> shut = assemble_gazed(l, nullptr, blink);
  auto closed = measure_eyes_front(l.avatar, shut);
  ASSERT_TRUE(closed.has_value());
  print_eyes((std::string(label) + " AU45 at 1:").c_str(), *closed);
  auto shows_caps = [&](const std::vector<EyeView>& v) {
    bool any = false;
    for (size_t i = 0; i < v.size() && i < eyes->size(); ++i) {
      any = any || double(v[i].iris_pixels + v[i].pupil_pixels) > 0.01 * double((*eyes)[i].opening_pixels);
    }
    return any;
  };
  ASSERT_EQ(closed->size(), eyes->size());
  EXPECT_FALSE(shows_caps(*closed)) << label << " AU45 at 1";
  lift_caps(l.avatar, shut, 0.001);
  auto lifted = measure_eyes_front(l.avatar, shut);
  ASSERT_TRUE(lifted.has_value());
  print_eyes("caps lifted 1 mm, AU45 at 1:", *lifted);
  EXPECT_TRUE(shows_caps(*lifted)) << label << " caps 1 mm out pass under closed lids";
  for (const char* au : {"AU61", "AU63"}) {
    Gaze g;
    g.add(*gaze_of_name(au), 0.5);
    auto turned = measure_eyes_front(l.avatar, assemble_gazed(l, &g));
    ASSERT_TRUE(turned.has_value());
    ASSERT_EQ(turned->size(), eyes->size());
    for (size_t i = 0; i < eyes->size(); ++i) {
      const double moved = std::string(au) == "AU61" ? (*turned)[i].pupil_x - (*eyes)[i].pupil_x
                                                     : (*turned)[i].pupil_y - (*eyes)[i].pupil_y;
      std::printf("%s %s at 0.5: eye %zu pupil moved %.2f mm, iris share %.3f\n", label, au, i, 1e3 * moved,
                  (*turned)[i].iris_share);
      EXPECT_GT(moved, 0.001) << label << " " << au << " eye " << i;
      EXPECT_GT((*turned)[i].pupil_pixels, 0u) << label << " " << au << " eye " << i;
    }
  }
}

inline std::vector<std::pair<double, std::string>> iris_shares_under_every_descriptor(const ModelWithAvatar& l,
                                                                                       size_t min_pixels) {
  std::vector<std::pair<double, std::string>> out;
  for (const Descriptor& d : l.model.descriptors) {
    FaceRequest req;
    req.aus = {{d.name, 1.0}};
    auto eyes = measure_eyes_front(l.avatar, assemble_gazed(l, nullptr, req));
    EXPECT_TRUE(eyes.has_value()) << d.name;
    if (!eyes) continue;
    for (const EyeView& e : *eyes) {
      if (e.opening_pixels >= min_pixels) out.push_back({e.iris_share, d.name});
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Every open eye under every descriptor at weight 1 keeps its iris share within
// [kIrisShareMin, kIrisShareMax]; prints the range under `label`.
inline void check_iris_in_view(const ModelWithAvatar& l, const char* label) {
  const auto shares = iris_shares_under_every_descriptor(l);
  ASSERT_FALSE(shares.empty());
  std::printf("%s: iris share of the open eyes over %zu (eye, descriptor) at weight 1: %.3f (%s) to %.3f (%s)\n", label,
              shares.size(), shares.front().first, shares.front().second.c_str(), shares.back().first,
              shares.back().second.c_str());
  EXPECT_GE(shares.front().first, kIrisShareMin) << shares.front().second;
  EXPECT_LE(shares.back().first, kIrisShareMax) << shares.back().second;
}

}  // namespace pdeface::test
