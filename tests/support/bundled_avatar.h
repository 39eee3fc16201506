// A bundled model and its .avatar companion, loaded once per test program, and the avatar
// assembled for a request: the fixture the avatar, avatar-rig and profile tests share.
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/avatar/avatar.h"
#include "core/formats/avatar_io.h"
#include "core/request/face_mesh.h"
#include "core/request/face_request.h"
#include "core/formats/model_io.h"

namespace pdeface::test {

struct ModelWithAvatar {
  FaceModel model;
  AvatarModel avatar;
  std::string avatar_bytes;  // the .avatar file as read
};

// Loads `pdef` and the companion beside it (avatar_path_for); failures are test failures.
inline ModelWithAvatar load_model_with_avatar(const std::string& pdef) {
  ModelWithAvatar x;
  auto m = load_model_file(pdef);
  EXPECT_TRUE(m.has_value()) << m.status().to_string();
  if (m) x.model = *m;
  auto b = read_file(avatar_path_for(pdef), kMaxAvatarFileBytes);
  EXPECT_TRUE(b.has_value()) << b.status().to_string();
  if (!b) return x;
  x.avatar_bytes = *b;
  auto a = load_avatar(x.avatar_bytes);
  EXPECT_TRUE(a.has_value()) << a.status().to_string();
  if (a) x.avatar = *a;
  return x;
}

// load_model_with_avatar(pdef), once per test program and path.
inline const ModelWithAvatar& bundled_model_with_avatar(const std::string& pdef) {
  static std::map<std::string, ModelWithAvatar> loaded;
  auto it = loaded.find(pdef);
  if (it == loaded.end()) it = loaded.emplace(pdef, load_model_with_avatar(pdef)).first;
  return it->second;
}

// The largest change of any position coordinate (m) between two poses of one part.
inline double largest_move(const AvatarMeshPart& a, const AvatarMeshPart& b) {
  double largest = 0;
  for (size_t i = 0; i < a.mesh.positions.size(); ++i) {
    largest = std::max(largest, double(std::abs(a.mesh.positions[i] - b.mesh.positions[i])));
  }
  return largest;
}

// The avatar's parts for `req`, the face solved at `res`.
inline std::vector<AvatarMeshPart> assemble_for(const ModelWithAvatar& l, const FaceRequest& req,
                                                const Resolution& res = {}) {
  auto r = resolve_face(l.model, req);
  EXPECT_TRUE(r.has_value()) << r.status().to_string();
  if (!r) return {};
  auto samples = solve_face(l.model, r->weights, res);
  EXPECT_TRUE(samples.has_value());
  if (!samples) return {};
  const Mesh face = build_mesh(*samples, l.model.metres_per_unit(), res.u_per_patch);
  auto parts = assemble_avatar(l.model, l.avatar, face, r->weights);
  EXPECT_TRUE(parts.has_value()) << parts.status().to_string();
  return parts ? *parts : std::vector<AvatarMeshPart>{};
}

}  // namespace pdeface::test
